"""gearjax.mesh_stiffness: every method yields a form whose mean agrees with its source."""

import jax.numpy as jnp
import numpy as np
import pytest

from gearjax import energy_method as ts
from gearjax import geometry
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
    # exact path-integral coefficients: the mean is the exact cycle mean, and the harmonics are
    # the projections of a finely sampled curve (independent route: rectangle rule on 20000 points)
    np.testing.assert_allclose(energy.mean(), ts.mean_mesh_stiffness(pair, mat), rtol=1e-12)
    np.testing.assert_allclose(energy.mean(), k.mean(), rtol=1e-3)  # 512 samples: jump-position error
    th_f, k_f = (np.asarray(v) for v in ts.mesh_stiffness_curve(pair, mat, n_samples=20000))
    np.testing.assert_allclose(energy.mean(), k_f.mean(), rtol=3e-5)
    p_f = th_f * 30 / (2 * np.pi)
    k0, a, b = energy.fourier(5)
    amp = np.hypot(a, b)
    for r in range(1, 6):
        a_num = 2 * np.mean(k_f * np.cos(2 * np.pi * r * p_f))
        b_num = 2 * np.mean(k_f * np.sin(2 * np.pi * r * p_f))
        np.testing.assert_allclose([a[r - 1], b[r - 1]], [a_num, b_num], atol=2e-3 * amp[0])
    sampled = mesh_stiffness_form(pair, mat, method="energy-sampled", n_harmonics=40)
    np.testing.assert_allclose(sampled.mean(), k.mean(), rtol=1e-10)
    # away from the jumps the 40-term series follows the curve closely
    err = np.abs(np.asarray(energy(p)) - k) / k.mean()
    assert np.median(err) < 0.01, np.median(err)
    rect = mesh_stiffness_form(pair, mat, method="rectangular")
    np.testing.assert_allclose(rect.mean(), k.mean(), rtol=0.02)
    np.testing.assert_allclose(rect.contact_ratio, pair.contact_ratio, rtol=1e-12)
    harm = mesh_stiffness_form(pair, mat, method="harmonic")
    np.testing.assert_allclose(harm.mean(), energy.mean(), rtol=1e-12)
    k0, a, b = energy.fourier(1)
    np.testing.assert_allclose(harm(jnp.asarray(p)), k0 + a[0] * np.cos(2 * np.pi * p) + b[0] * np.sin(2 * np.pi * p), rtol=1e-10)
    iso = mesh_stiffness_form(pair, method="iso6336")
    np.testing.assert_allclose(iso.mean(), ts.iso6336_stiffness(pair)["c_gamma_times_b"], rtol=1e-12)


def test_unknown_method(pair):
    with pytest.raises(ValueError, match="method"):
        mesh_stiffness_form(pair, method="magic")
