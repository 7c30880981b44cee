"""gearjax.mesh_stiffness: every method yields a form whose mean agrees with its source."""

import jax.numpy as jnp
import numpy as np
import pytest

from gearjax import geometry, energy_method as ts
from gearjax.mesh_stiffness import mesh_stiffness_form


@pytest.fixture(scope="module")
def pair():
    g1 = geometry.Gear(30, 3e-3, np.radians(20.0), 0.0, 20e-3)
    g2 = geometry.Gear(45, 3e-3, np.radians(20.0), 0.0, 20e-3)
    return geometry.GearPair(g1, g2)


def test_forms_agree_with_energy_curve(pair):
    mat = ts.Material()
    theta, k = ts.mesh_stiffness_curve(pair, mat, n_samples=512)
    p = np.asarray(theta) * 30 / (2 * np.pi)
    k = np.asarray(k)
    energy = mesh_stiffness_form(pair, mat, method="energy", n_harmonics=40)
    np.testing.assert_allclose(energy.mean(), k.mean(), rtol=1e-10)
    # away from the jumps the 40-term fit follows the curve closely
    err = np.abs(np.asarray(energy(p)) - k) / k.mean()
    assert np.median(err) < 0.01, np.median(err)
    rect = mesh_stiffness_form(pair, mat, method="rectangular")
    np.testing.assert_allclose(rect.mean(), k.mean(), rtol=0.02)
    np.testing.assert_allclose(rect.contact_ratio, pair.contact_ratio, rtol=1e-12)
    harm = mesh_stiffness_form(pair, mat, method="harmonic")
    np.testing.assert_allclose(harm.mean(), k.mean(), rtol=1e-10)
    k0, a, b = energy.fourier(1)
    np.testing.assert_allclose(harm(jnp.asarray(p)), k0 + a[0] * np.cos(2 * np.pi * p) + b[0] * np.sin(2 * np.pi * p), rtol=1e-10)
    iso = mesh_stiffness_form(pair, method="iso6336")
    np.testing.assert_allclose(iso.mean(), ts.iso6336_stiffness(pair)["c_gamma_times_b"], rtol=1e-12)


def test_unknown_method(pair):
    with pytest.raises(ValueError, match="method"):
        mesh_stiffness_form(pair, method="magic")
