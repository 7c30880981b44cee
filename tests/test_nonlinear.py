"""Nonlinear diagnostics (gearjax.nonlinear) against independent references:

- the largest Lyapunov exponent of a damped linear oscillator is the slowest decay rate −ζω_n
  (Re of the eigenvalues of the first-order system), also under ``jax.vmap`` over systems;
- an undamped linear oscillator forced at a frequency incommensurate with ω_n (rotation number
  the golden mean), sampled at the forcing period, is quasi-periodic: λ₁ ≈ 0, not period-n, 0–1
  test K ≈ 0;
- the Kahraman & Singh (1990, J. Sound Vib. 142) dimensionless gear-pair backlash oscillator
  x'' + 2ζx' + g(x) = F_m + F_a cos Ωt (dead zone, half-gap 1) built as a 1-dof gearjax model:
  chaotic at ζ = 0.05, F_m = 0.1, F_a = 0.3, Ω = 0.8 (found by a scan: λ₁ ≈ 0.07–0.08, K ≈ 1),
  period-1 with λ₁ = −ζ at the non-resonant Ω = 3 (the teeth stay in contact: linear);
- the 0–1 test on the logistic map (chaotic at r = 4, period-4 at r = 3.5).
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from test_dynamics import _model, make_oscillator

import gearjax  # noqa: F401  (float64)
from gearjax.dynamics import make_system
from gearjax.nonlinear import (
    classify_motion,
    is_quasi_periodic,
    largest_lyapunov_exponent,
    period_n,
    poincare_points,
    zero_one_test,
)
from gearjax.solve import simulate

GOLDEN = (math.sqrt(5.0) - 1.0) / 2.0


def kahraman_singh(zeta=0.05, f_m=0.1, f_a=0.3, omega=0.8, law="deadzone"):
    """x'' + 2ζx' + g(x) = F_m + F_a cos(Ωt), g the dead zone of half-gap 1 (unit mass, unit
    mesh stiffness: ω_n = 1 rad/s, so times are the dimensionless times of Kahraman & Singh)."""
    f = omega / (2 * math.pi)
    return _model([[1.0]], [[0.0]], [[1.0]], damping=[[2 * zeta]], k_mean=1.0, backlash=1.0,
                  backlash_law=law, load_const=[f_m], load_amp=[f_a], load_freq=[f],
                  mesh_freq=f, dof_labels=["x"])


def _stack(systems):
    return jax.tree.map(lambda *xs: jnp.stack(xs), *systems)


def test_lyapunov_damped_oscillator_is_minus_zeta_omega_n_vmapped():
    m, k = 2.0, 8.0e6
    wn = math.sqrt(k / m)  # 2000 rad/s
    zetas = [0.02, 0.05, 0.1]
    systems = [make_system(make_oscillator(m=m, k=k, c=2 * z * math.sqrt(k * m))) for z in zetas]
    T = 1.37 * 2 * math.pi / wn  # a period incommensurate with the natural one
    sp = 64
    y0 = jnp.array([1e-6, 0.0])
    lam = jax.vmap(lambda s: largest_lyapunov_exponent(
        s, y0, h=T / sp, steps_per_period=sp, n_periods=600))(_stack(systems))
    # reference: the eigenvalues of [[0, 1], [-k/m, -c/m]] (underdamped: Re = -ζω_n)
    ref = []
    for z in zetas:
        a = np.array([[0.0, 1.0], [-k / m, -2 * z * wn]])
        ref.append(np.max(np.linalg.eigvals(a).real))
    np.testing.assert_allclose(ref, [-z * wn for z in zetas], rtol=1e-12)
    np.testing.assert_allclose(np.asarray(lam), ref, rtol=1e-3)


def test_quasi_periodic_forced_undamped_oscillator():
    m, k = 2.0, 8.0e6
    wn = math.sqrt(k / m)
    omega_f = wn * GOLDEN  # rotation number ω_n/Ω per forcing period = 1/golden (irrational)
    model = make_oscillator(m=m, k=k, c=0.0, f_amp=100.0, f_freq=omega_f / (2 * math.pi))
    T = 2 * math.pi / omega_f
    sp = 64
    y0 = (jnp.array([3e-5]), jnp.array([0.0]))
    res = simulate(model, n_periods=1000, period=T, method="fixed", steps_per_period=sp, y0=y0)
    pts = poincare_points(res, "q0", model=model)
    assert int(period_n(pts, 1e-3)) == 0
    K = float(zero_one_test(pts))
    assert K < 0.1, K
    system = make_system(model)
    lam = float(largest_lyapunov_exponent(system, jnp.array([3e-5, 0.0]), h=T / sp,
                                          steps_per_period=sp, n_periods=500))
    assert abs(lam) < 1e-5 * wn, lam  # |λ| < 0.02 1/s against ω_n = 2000 rad/s
    assert is_quasi_periodic(pts, lam, lyap_tol=1e-3 * wn)
    motion = classify_motion(pts, lam, lyap_tol=1e-3 * wn)
    assert motion.label == "quasi-periodic", motion


def test_kahraman_singh_chaotic():
    model = kahraman_singh(f_a=0.3, omega=0.8)
    T = 2 * math.pi / 0.8
    sp = 256
    y0 = jnp.array([1.1, 0.0])
    lam = float(largest_lyapunov_exponent(make_system(model), y0, h=T / sp, steps_per_period=sp,
                                          n_periods=1000, n_transient_periods=200))
    assert lam > 0.03, lam  # measured 0.073 (0.079 with 512 steps per period)
    res = simulate(model, n_periods=1500, n_transient=200, method="fixed", steps_per_period=sp,
                   y0=(y0[:1], y0[1:]))
    pts = poincare_points(res, "x", model=model)
    assert int(period_n(pts)) == 0
    motion = classify_motion(pts, lam, lyap_tol=5e-3)
    assert motion.label == "chaotic", motion
    assert motion.k01 > 0.8, motion


def test_kahraman_singh_period_one_off_resonance():
    zeta, omega = 0.05, 3.0
    model = kahraman_singh(zeta=zeta, f_a=0.1, omega=omega)
    T = 2 * math.pi / omega
    sp = 128
    y0 = jnp.array([1.1, 0.0])
    system = make_system(model)
    # vmapped over initial states (both settle on the same orbit)
    lams = jax.vmap(lambda y: largest_lyapunov_exponent(
        system, y, h=T / sp, steps_per_period=sp, n_periods=1000, n_transient_periods=100))(
        jnp.array([[1.1, 0.0], [1.3, -0.05]]))
    # the teeth never separate (|x − 1.1| ≈ F_a/(Ω² − 1) ≪ 0.1): linear, λ₁ = −ζω_n = −ζ
    np.testing.assert_allclose(np.asarray(lams), -zeta, rtol=1e-3)
    lam = float(lams[0])
    res = simulate(model, n_periods=64, n_transient=300, method="fixed", steps_per_period=sp,
                   saveat="dense", n_per_period=8, y0=(y0[:1], y0[1:]))
    pts = poincare_points(res, "x", model=model)
    assert pts.shape == (64,)
    np.testing.assert_allclose(np.asarray(pts), np.asarray(res.q[::8, 0]))
    motion = classify_motion(pts, lam, lyap_tol=5e-3)
    assert motion.label == "period-1" and motion.n == 1, motion
    # the full state and the mesh deflection give the same verdict
    assert int(period_n(poincare_points(res))) == 1
    assert int(period_n(poincare_points(res, "mesh0", model=model))) == 1


def test_period_n_synthetic_and_zero_one_logistic():
    base = np.array([0.3, -1.2, 2.0])
    pts = np.tile(base, 40) + 1e-7 * np.random.default_rng(0).standard_normal(120)
    assert int(period_n(pts, 1e-4)) == 3
    assert int(period_n(pts, 1e-12, atol=0.0)) == 0
    assert int(jax.jit(lambda p: period_n(p, 1e-4))(jnp.asarray(pts))) == 3

    def logistic(r, n=2000, x0=0.2, skip=500):
        x, out = x0, []
        for i in range(n + skip):
            x = r * x * (1 - x)
            if i >= skip:
                out.append(x)
        return np.array(out)

    assert float(zero_one_test(logistic(4.0))) > 0.9  # chaotic (Gottwald & Melbourne 2004)
    assert abs(float(zero_one_test(logistic(3.5)))) < 0.1  # period-4
    assert int(period_n(logistic(3.5), 1e-6)) == 4


def test_argument_errors():
    system = make_system(kahraman_singh())
    with pytest.raises(ValueError, match="multiple"):
        largest_lyapunov_exponent(system, jnp.zeros(2), h=0.1, steps_per_period=8, n_periods=5,
                                  renormalise_every=2)
    with pytest.raises(ValueError, match="shape"):
        largest_lyapunov_exponent(system, jnp.zeros(3), h=0.1, steps_per_period=8, n_periods=4)


def test_classify_without_lyapunov_uses_period_and_zero_one():
    """`classify_motion(points, None)`: period-n from the points, otherwise the 0–1 test alone
    (logistic map at r = 4: chaotic, K → 1; a rotation by the golden mean: quasi-periodic, K → 0;
    Gottwald & Melbourne 2004)."""
    k = np.arange(600)
    p2 = np.where(k % 2 == 0, 1.0, -0.5)
    m = classify_motion(p2, None)
    assert (m.label, m.n) == ("period-2", 2) and math.isnan(m.lyapunov)
    x = np.empty(600)
    x[0] = 0.3
    for i in range(599):
        x[i + 1] = 4.0 * x[i] * (1.0 - x[i])
    m = classify_motion(x, None)
    assert m.label == "chaotic" and m.k01 > 0.9
    golden = 0.5 * (math.sqrt(5.0) - 1.0)
    m = classify_motion(np.cos(2 * math.pi * golden * k), None)
    assert m.label == "quasi-periodic" and m.k01 < 0.2
    assert classify_motion(x[:10], None).label == "non-periodic"  # too few points for the 0–1 test
    with pytest.raises(ValueError, match="lyap_tol"):
        classify_motion(x, 0.1)


def test_zero_one_test_refuses_bad_arguments():
    """Found in review: n_c = 0 gave a JAX TypeError, c_range reaching 0 a NaN (1 − cos c = 0 in
    the modified mean-square displacement), a NaN series a NaN K."""
    import math

    from gearjax.nonlinear import zero_one_test

    x = np.cos(0.7 * np.arange(300))
    with pytest.raises(ValueError, match="n_c"):
        zero_one_test(x, n_c=0)
    with pytest.raises(ValueError, match="c_range"):
        zero_one_test(x, c_range=(0.0, 1.0))
    with pytest.raises(ValueError, match="c_range"):
        zero_one_test(x, c_range=(1.0, math.pi))
    with pytest.raises(ValueError, match="non-finite"):
        zero_one_test(np.where(np.arange(300) == 5, np.nan, x))
    assert abs(float(zero_one_test(x))) < 0.2  # periodic: K ≈ 0


def test_period_n_default_tolerance_recognises_an_adaptive_period_one_orbit():
    """Found in review: the default absolute tolerance, 1e-9 of the points' scale, read the
    Poincaré points of an adaptive run at its default rtol (1e-8), scattered by 2e-9 of their
    value, as aperiodic. The default is now 1e-6 of the scale (`PERIOD_ATOL`); the same points with
    the old tolerance still fail (so this checks the change, not the orbit)."""
    model = kahraman_singh(zeta=0.05, f_a=0.1, omega=3.0)  # in contact throughout: linear
    res = simulate(model, n_periods=64, n_transient=300, y0=(jnp.array([1.1]), jnp.array([0.0])))
    x = np.asarray(poincare_points(res, "x", model=model))
    scale = np.max(np.abs(x)) + np.ptp(x)
    assert 1e-9 * scale < np.ptp(x) < 1e-7 * scale  # the adaptive scatter sits between the two
    assert int(period_n(x, atol=1e-9 * scale)) == 0
    assert int(period_n(x)) == 1
    assert classify_motion(x, None).label == "period-1"


def test_classify_settling_and_too_few_points():
    """A slowly decaying transient (points converging onto a fixed point over the window) is not
    quasi-periodic, and fewer than MIN_ZERO_ONE_POINTS points give no 0–1 verdict: at 100 points the
    0–1 test called 9 of 20 quasi-periodic rotations chaotic (measured for `MIN_ZERO_ONE_POINTS`)."""
    from gearjax.nonlinear import MIN_ZERO_ONE_POINTS, settling_period

    k = np.arange(400)
    decay = 1.0 + 0.5 * np.exp(-k / 150.0) * np.cos(2 * math.pi * GOLDEN * k)
    assert settling_period(decay) == 1
    m = classify_motion(decay, None)
    assert m.label == "transient/unknown" and "settling" in m.note, m
    assert not is_quasi_periodic(decay)
    # a two-branch orbit converging: every second point contracts
    two = np.where(k % 2 == 0, 1.0, -1.0) + 0.3 * np.exp(-k / 200.0) * np.cos(0.37 * k)
    assert settling_period(two) == 2
    # a steady torus is not settling; with ≥ MIN_ZERO_ONE_POINTS points it is quasi-periodic
    torus = np.cos(2 * math.pi * GOLDEN * k) + 0.3 * np.cos(4 * math.pi * GOLDEN * k + 1.0)
    assert settling_period(torus) == 0
    assert classify_motion(torus[:MIN_ZERO_ONE_POINTS], None).label == "quasi-periodic"
    m = classify_motion(torus[:100], None)
    assert (m.label, m.n) == ("non-periodic", 0) and math.isnan(m.k01), m
    # a slowly drifting torus looks like a transient from its points alone; with λ₁ ≈ 0 it is not
    # tested for settling (0.3 of a turn in the window)
    drift = np.cos(2 * math.pi * 1e-3 * k[:300] + math.pi / 2)
    assert settling_period(drift) == 1
    assert classify_motion(drift, 0.0, lyap_tol=1e-3, use_zero_one=False).label == "quasi-periodic"
    assert classify_motion(drift, -1.0, lyap_tol=1e-3).label == "transient/unknown"
    # why the threshold (zero_one_test itself): at 100 points rotations read as chaotic too often
    rng = np.random.default_rng(1)
    n_chaotic = 0
    for _ in range(20):
        a = rng.uniform(0.02, 0.49) + 1e-3 * math.sqrt(2.0)
        x = np.cos(2 * math.pi * a * k[:100] + rng.uniform(0, 2 * math.pi)) + 0.3 * np.cos(4 * math.pi * a * k[:100] + 1.0)
        n_chaotic += float(zero_one_test(x)) > 0.7
    assert n_chaotic >= 3


def test_lyapunov_with_a_free_rigid_body_mode():
    """Two gears (inertias J₁, J₂, base radii r₁ ≠ r₂, angles in rad: unequal solver scales) joined
    by a damped mesh δ = r₁θ₁ + r₂θ₂ turn freely as a whole. Without the model the tangent
    vector's rigid velocity component grows the estimate like ln(t)/t > 0 for a motion that decays;
    with `model=` the free mode is projected out and λ₁ is the mesh mode's decay rate −c μ⁻¹/2,
    μ⁻¹ = r₁²/J₁ + r₂²/J₂ (Re of the eigenvalues of δ'' + c μ⁻¹ δ' + k μ⁻¹ δ = 0)."""
    j1, j2, r1, r2, k, c = 1e-3, 4e-3, 0.05, 0.1, 1.0e6, 30.0
    model = _model([[j1, 0.0], [0.0, j2]], np.zeros((2, 2)), [[r1, r2]], k_mean=k, mesh_damping=c,
                   dof_labels=["a", "b"], dof_units=["rad", "rad"])
    system = make_system(model)
    s = np.asarray(system.scales.q_scale)
    assert s[0] == pytest.approx(2 * s[1])  # the scaling S⁻¹QS matters
    inv_mu = r1**2 / j1 + r2**2 / j2
    wn = math.sqrt(k * inv_mu)
    T = 1.37 * 2 * math.pi / wn
    sp = 64
    y0 = jnp.array([1e-6 / r1, 0.0, 0.0, 0.0])
    # a generic tangent vector (all ones happens to be M-orthogonal to the rigid mode here)
    kw = dict(h=T / sp, steps_per_period=sp, n_periods=400, v0=jnp.array([1.0, 0.3, -0.7, 0.5]))
    lam_free = float(largest_lyapunov_exponent(system, y0, **kw))
    lam = float(largest_lyapunov_exponent(system, y0, model=model, **kw))
    ref = -0.5 * c * inv_mu
    assert abs(ref) < wn  # underdamped
    assert lam_free > 0.0
    np.testing.assert_allclose(lam, ref, rtol=1e-3)
    with pytest.raises(ValueError, match="dofs"):
        largest_lyapunov_exponent(system, y0, model=kahraman_singh(), **kw)


def test_spread_within_atol_is_the_period_one_band():
    """One rule for the sweep CLI and the two-speed example: every component's spread below
    10 atol is period-1 at that resolution; a wider component, a NaN or no points are not."""
    from gearjax.nonlinear import PERIOD_ONE_SPREAD, spread_within_atol

    assert PERIOD_ONE_SPREAD == 10.0
    rng = np.random.default_rng(1)
    base = 1.0 + 0.5e-6 * rng.uniform(size=(50, 2))  # spread just under 5e-7 per component
    assert spread_within_atol(base, 1e-7)
    assert not spread_within_atol(base, 4e-8)  # 10 × 4e-8 = 4e-7 < spread
    wide = base.copy()
    wide[:, 1] += np.linspace(0.0, 2e-6, 50)  # one component drifts past 10 atol
    assert spread_within_atol(wide[:, 0], 1e-7) and not spread_within_atol(wide, 1e-7)
    bad = base.copy()
    bad[3, 0] = np.nan
    assert not spread_within_atol(bad, 1.0)
    assert not spread_within_atol(np.zeros((0, 2)), 1.0)
    # the CLI's default tolerance for a set of points: PERIOD_ATOL × the largest finite |p|
    from gearjax.nonlinear import PERIOD_ATOL, points_atol

    assert points_atol(bad) == pytest.approx(PERIOD_ATOL * np.nanmax(np.abs(bad)), rel=1e-15)
    assert points_atol(np.zeros(4)) == PERIOD_ATOL and points_atol(np.full(3, np.nan)) == PERIOD_ATOL
