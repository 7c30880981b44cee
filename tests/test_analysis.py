"""Load-sharing coefficients, smooth max, dynamic factor, DTE, spectrum (gearjax.analysis)."""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from test_dynamics import make_torsional_stage

import gearjax  # noqa: F401  (float64)
from gearjax.analysis import (
    dynamic_factor,
    load_sharing,
    load_sharing_from_forces,
    mesh_groups,
    planet_meshes,
    rms_dte,
    smooth_load_sharing,
    smooth_max,
    mesh_order_peaks,
    spectrum,
)


def test_load_sharing_definition_sun_wu_yan_zhao_eq1():
    f = jnp.array([[100.0, 100.0, 100.0], [120.0, 90.0, 90.0], [0.0, 150.0, 150.0]])
    ls = load_sharing_from_forces(f)
    np.testing.assert_allclose(np.asarray(ls.per_planet[1]), [1.2, 0.9, 0.9])
    np.testing.assert_allclose(np.asarray(ls.curve), [1.0, 1.2, 1.5])
    assert float(ls.max) == pytest.approx(1.5) and float(ls.mean) == pytest.approx(3.7 / 3)
    # smooth max: ≥ max, ≤ max + τ log N
    tau = 0.01
    assert np.all(np.asarray(ls.smooth_curve) >= np.asarray(ls.curve) - 1e-15)
    assert np.all(np.asarray(ls.smooth_curve) <= np.asarray(ls.curve) + tau * math.log(3) + 1e-15)
    assert float(ls.smooth_peak) >= float(ls.max)


def test_smooth_max_converges_and_is_differentiable():
    x = jnp.array([1.0, 1.3, 1.29])
    for t in (0.1, 0.01, 0.001):
        assert 0 <= float(smooth_max(x, t)) - 1.3 <= t * math.log(3)
    g = jax.grad(lambda z: smooth_max(z, 0.01))(x)
    assert float(jnp.sum(g)) == pytest.approx(1.0) and np.all(np.asarray(g) >= 0)


def test_grouping_by_stage_and_kind():
    model = make_torsional_stage()
    groups = mesh_groups(model)
    assert groups[(0, "sun-planet")] == (0, 1, 2) and groups[(0, "ring-planet")] == (3, 4, 5)
    assert planet_meshes(model, kind="ring-planet") == (3, 4, 5)
    with pytest.raises(ValueError, match="planet-planet"):
        planet_meshes(model, kind="planet-planet")
    f = jnp.ones((4, 6)).at[:, 4].set(2.0)
    ls = load_sharing(model, f, kind="ring-planet")
    assert ls.meshes == (3, 4, 5)
    np.testing.assert_allclose(np.asarray(ls.curve), 1.5)
    assert float(smooth_load_sharing(model, f, kind="ring-planet")) >= 1.5
    assert float(smooth_load_sharing(model, f, reduce="peak")) == pytest.approx(1.0 + 0.01 * math.log(3) + 0.01 * math.log(4), rel=1e-12)  # 4 equal times


def test_dynamic_factor_and_dte():
    t = jnp.linspace(0, 1, 64, endpoint=False)
    fs = jnp.array([100.0, 200.0])
    fd = fs[None, :] * (1 + jnp.array([0.3, 0.1])[None, :] * jnp.sin(2 * jnp.pi * 3 * t)[:, None])
    np.testing.assert_allclose(np.asarray(dynamic_factor(fd, fs)), [1.3, 1.1], rtol=1e-3)
    d = 1e-6 + 2e-7 * jnp.sin(2 * jnp.pi * 5 * t)
    assert float(rms_dte(d[:, None])[0]) == pytest.approx(2e-7 / math.sqrt(2), rel=1e-12)


def test_spectrum_amplitudes():
    n, dt = 256, 1e-4
    t = np.arange(n) * dt
    f1 = 1 / (n * dt) * 8  # exactly 8 cycles in the window
    x = 0.5 + 2.0 * np.sin(2 * np.pi * f1 * t) + 0.3 * np.cos(2 * np.pi * 3 * f1 * t)
    f, a = spectrum(x, dt)
    a = np.asarray(a)
    assert f[8] == pytest.approx(f1)
    assert a[0] == pytest.approx(0.5) and a[8] == pytest.approx(2.0) and a[24] == pytest.approx(0.3)
    assert np.max(np.delete(a, [0, 8, 24])) < 1e-12
    f2, a2 = spectrum(np.stack([x, 2 * x], axis=1), ts=t)
    np.testing.assert_allclose(np.asarray(a2[:, 1]), 2 * a, rtol=1e-12, atol=1e-14)
    with pytest.raises(ValueError, match="dt"):
        spectrum(x)


def test_mesh_order_peaks_label_harmonics_subharmonics_and_incommensurate_lines(tmp_path):
    fm, n_per, periods = 1000.0, 16, 40
    dt = 1.0 / (fm * n_per)
    t = np.arange(n_per * periods) * dt
    x = (1.0 * np.sin(2 * np.pi * fm * t) + 0.4 * np.sin(2 * np.pi * 2 * fm * t)
         + 0.2 * np.cos(2 * np.pi * 0.5 * fm * t) + 0.05 * np.sin(2 * np.pi * fm * 27 / 40 * t))
    f, a = spectrum(x, dt)
    peaks = mesh_order_peaks(f, a, fm, max_denominator=4)
    got = [(p["label"], round(p["amplitude"], 9)) for p in peaks]
    assert got == [("1", 1.0), ("2", 0.4), ("1/2", 0.2), (None, 0.05)]  # 27/40 is not p/q with q ≤ 4
    assert peaks[3]["order"] == pytest.approx(27 / 40)
    assert not any(p["leaked"] for p in peaks)
    # found in review: over 8 periods every bin's order is k/8, so a line between bins (order 0.53,
    # e.g. a decaying natural vibration) was labelled "1/2", a subharmonic; it is now a leaked line
    t8 = np.arange(n_per * 8) * dt
    x8 = np.sin(2 * np.pi * fm * t8) + 0.3 * np.sin(2 * np.pi * 0.53 * fm * t8)
    f8, a8 = spectrum(x8, dt)
    pk = {p["order"]: p for p in mesh_order_peaks(f8, a8, fm)}
    assert pk[1.0]["label"] == "1" and not pk[1.0]["leaked"]
    assert pk[0.5]["label"] is None and pk[0.5]["leaked"]
    # a genuine subharmonic over 8 periods keeps its label, with or without a Hann window
    x8 = np.sin(2 * np.pi * fm * t8) + 0.3 * np.sin(2 * np.pi * 0.5 * fm * t8)
    for window in (None, "hann"):
        f8, a8 = spectrum(x8, dt, window=window)
        pk = {p["order"]: p for p in mesh_order_peaks(f8, a8, fm, window=window)}
        assert (pk[0.5]["label"], pk[1.0]["label"]) == ("1/2", "1"), window
    with pytest.raises(ValueError, match="window"):
        mesh_order_peaks(f8, a8, fm, window="hamming")
    with pytest.raises(ValueError, match="mesh_frequency"):
        mesh_order_peaks(f, a, -1.0)
    from gearjax.plot import spectrum_figure

    assert spectrum_figure(f, a, fm, tmp_path / "s.png", ylabel="x", max_order=3).stat().st_size > 0
