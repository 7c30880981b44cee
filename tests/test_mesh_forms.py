"""Stiffness forms: rectangular-wave series (two-speed transmission paper, eqs 1–4), harmonic (Sun, Wu, Yan & Zhao eqs 7–8), fits."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import gearjax  # noqa: F401  (float64)
from gearjax.mesh_forms import (
    ConstantStiffness,
    FourierStiffness,
    HarmonicStiffness,
    RectangularWaveStiffness,
    fourier_fit,
)


def test_rectangular_series_converges_to_wave():
    wave = RectangularWaveStiffness(k_low=4e8, k_delta=3e8, contact_ratio=1.6684)
    p = jnp.linspace(0.0, 1.0, 20001, endpoint=False)
    exact = wave(p)
    errors = []
    for R in (1, 2, 5, 10, 20, 40, 80):
        approx = wave.series(R)(p)
        errors.append(float(jnp.sqrt(jnp.mean((approx - exact) ** 2))))
    # L2 error of a jump function's Fourier series falls like R^(-1/2).
    assert all(e2 < e1 for e1, e2 in zip(errors, errors[1:])), errors
    assert errors[-1] < 0.35 * errors[2], errors
    ratio = errors[2] / errors[-1]
    assert 2.0 < ratio < 8.0, f"L2 error should fall ~sqrt(R): ratio {ratio}"


def test_rectangular_mean_and_harmonics_match_two_speed_paper_eqs_2_3():
    eps, k_tp = 1.5564, 2.2356e8
    wave = RectangularWaveStiffness.from_pair_stiffness(k_tp, eps)
    k0, a, b = wave.fourier(5)
    # two-speed paper eq 2: mean / k_tp = ε
    np.testing.assert_allclose(k0, k_tp * eps, rtol=1e-12)
    r = np.arange(1, 6)
    amp = k_tp * np.sqrt(2 - 2 * np.cos(2 * np.pi * r * (eps - 1))) / (np.pi * r)  # eq 3
    np.testing.assert_allclose(np.hypot(a, b), amp, rtol=1e-12)
    # eq 4: φ_r = atan((1 − cos)/sin) is the phase of k_r cos(2π r p − φ_r)
    phi = np.arctan2(1 - np.cos(2 * np.pi * r * (eps - 1)), np.sin(2 * np.pi * r * (eps - 1)))
    np.testing.assert_allclose(np.arctan2(b, a), phi, atol=1e-12)
    # numerical mean of the wave
    p = jnp.linspace(0, 1, 100000, endpoint=False)
    np.testing.assert_allclose(jnp.mean(wave(p)), k0, rtol=1e-4)
    # coefficients by numerical projection of the exact wave (independent of mesh_forms' formulas)
    kp = np.asarray(wave(p))
    pn = np.asarray(p)
    for i, ri in enumerate(r):
        a_num = 2 * np.mean(kp * np.cos(2 * np.pi * ri * pn))
        b_num = 2 * np.mean(kp * np.sin(2 * np.pi * ri * pn))
        np.testing.assert_allclose([a_num, b_num], [a[i], b[i]], atol=2e-4 * k_tp)


def test_harmonic_form_fluctuation_coefficient():
    form = HarmonicStiffness.from_fluctuation(5e8, 0.3, phase=0.7)
    np.testing.assert_allclose(form.fluctuation_coefficient(), 0.3, rtol=1e-12)
    p = jnp.linspace(0, 1, 7)
    fs = FourierStiffness(*form.fourier(3))
    np.testing.assert_allclose(fs(p), form(p), rtol=1e-12)
    np.testing.assert_allclose(form(0.0), 5e8 + 1.5e8 * np.cos(0.7), rtol=1e-12)


def test_fourier_fit_recovers_coefficients_and_wave():
    true = FourierStiffness(1e9, jnp.array([1e8, -2e7, 5e6]), jnp.array([3e7, 0.0, -1e6]))
    p = jnp.asarray(np.random.default_rng(0).uniform(0, 3, 200))  # non-uniform, several cycles
    fit = fourier_fit(p, true(p), 3)
    np.testing.assert_allclose(fit.cos, true.cos, rtol=1e-9, atol=1e-3)
    np.testing.assert_allclose(fit.sin, true.sin, rtol=1e-9, atol=1e-3)
    np.testing.assert_allclose(fit.k_mean, 1e9, rtol=1e-12)


def test_fourier_fit_bad_input():
    with pytest.raises(ValueError, match="n_harmonics"):
        fourier_fit(jnp.linspace(0, 1, 5), jnp.ones(5), 3)
    with pytest.raises(ValueError, match="NaN"):
        fourier_fit(jnp.linspace(0, 1, 9), jnp.full(9, jnp.nan), 2)


def test_forms_are_differentiable_and_vmappable():
    def mean_sq(dk):
        wave = RectangularWaveStiffness(4e8, dk, 1.7)
        k0, a, b = wave.fourier(5)
        return k0 + jnp.sum(a**2 + b**2) * 1e-9

    g = jax.grad(mean_sq)(3e8)
    h = 1e3
    fd = (mean_sq(3e8 + h) - mean_sq(3e8 - h)) / (2 * h)
    np.testing.assert_allclose(g, fd, rtol=1e-7)
    ks = jax.vmap(lambda k: ConstantStiffness(k)(0.3))(jnp.array([1.0, 2.0]))
    np.testing.assert_allclose(ks, [1.0, 2.0])
