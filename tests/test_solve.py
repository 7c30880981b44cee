"""simulate(): conservation, frequency response, convergence, scaling, failure reporting."""

from __future__ import annotations

import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from test_dynamics import make_floating_sun_stage, make_gear_pair, make_oscillator

import gearjax  # noqa: F401  (float64)
from gearjax.dynamics import effective_stiffness, natural_frequencies
from gearjax.solve import fixed_step_count, simulate


def _energy(model, q, qd):
    kmat = effective_stiffness(model)  # K_s − K_Ω + Vᵀ k̄ V (constant stiffness here)
    return 0.5 * jnp.einsum("ti,ij,tj->t", qd, model.mass, qd) + 0.5 * jnp.einsum(
        "ti,ij,tj->t", q, kmat, q
    )


def _gyro_model(zeta=0.0):
    """Floating-sun stage with the sun on a bearing, plus carrier-frame gyroscopic (skew) and
    centripetal terms on the sun translations: G = 2 m Ω J, K_Ω = m Ω² I."""
    m = make_floating_sun_stage(k_sb=5e7, zeta=zeta, c_sb=0.0 if zeta == 0 else None, torque_force=0.0)
    om, ms = 300.0, 1.2
    g = np.zeros((6, 6))
    g[0, 1], g[1, 0] = -2 * ms * om, 2 * ms * om
    kc = np.zeros((6, 6))
    kc[0, 0] = kc[1, 1] = ms * om**2
    return eqx.tree_at(lambda x: (x.gyroscopic, x.centripetal), m, (jnp.asarray(g), jnp.asarray(kc)))


@pytest.mark.parametrize("which", ["pair", "gyro"])
def test_undamped_free_vibration_conserves_energy(which):
    if which == "pair":
        model = make_gear_pair(zeta=0.0)
        q0 = jnp.array([2e-5, -1e-5])
    else:
        model = _gyro_model()
        q0 = jnp.array([1e-5, -2e-5, 3e-5, 1e-5, -1e-5, 0.5e-5])
    w1 = float(natural_frequencies(model)[0])
    T = 2 * math.pi / w1
    res = simulate(model, n_periods=100, period=T, y0=(q0, jnp.zeros_like(q0)), saveat="dense",
                   n_per_period=4, rtol=1e-11, atol=1e-13)
    e = _energy(model, res.q, res.qdot)
    drift = float(jnp.max(jnp.abs(e / e[0] - 1)))
    print(f"energy drift over 100 periods ({which}): {drift:.2e}")
    assert drift < 1e-6  # acceptance bound; Tsit5 at rtol 1e-11 gives ~1e-9


def test_damped_energy_never_increases():
    model = _gyro_model(zeta=0.03)
    q0 = jnp.array([1e-5, -2e-5, 3e-5, 1e-5, -1e-5, 0.5e-5])
    w1 = float(natural_frequencies(model)[0])
    res = simulate(model, n_periods=100, period=2 * math.pi / w1, y0=(q0, jnp.zeros(6)),
                   saveat="dense", n_per_period=4, rtol=1e-11, atol=1e-13)
    e = np.asarray(_energy(model, res.q, res.qdot))
    assert e[-1] < 0.5 * e[0]
    assert np.all(np.diff(e) <= 1e-9 * e[0])  # non-increasing up to the integration error


def test_frequency_response_matches_linear_solution():
    base = make_gear_pair(zeta=0.1)
    w1 = float(natural_frequencies(base)[0])
    errs = []
    for ratio in (0.5, 1.0, 1.7):
        wf = ratio * w1
        model = eqx.tree_at(
            lambda m: (m.load_amp, m.load_freq, m.load_phase), base,
            (jnp.array([300.0, 0.0]), jnp.array([wf / (2 * math.pi), 0.0]), jnp.array([0.4, 0.0])),
        )
        T = 2 * math.pi / wf
        n_tr = int(math.ceil(30 * ratio))  # ~30 periods of the slowest mode: e^{−ζωt} < 1e-7
        res = simulate(model, n_transient=n_tr, n_periods=3, period=T, y0="zero", saveat="dense",
                       n_per_period=8, rtol=1e-10, atol=1e-12)
        kmat = np.asarray(effective_stiffness(model))
        cmat = np.asarray(model.damping + model.mesh_rows.T @ (model.mesh_damping[:, None] * model.mesh_rows))
        F = np.array([300.0 * np.exp(0.4j), 0.0])
        X = np.linalg.solve(kmat - wf**2 * np.asarray(model.mass) + 1j * wf * cmat, F)
        ts = np.asarray(res.ts)
        q_ref = np.real(X[None, :] * np.exp(1j * wf * ts)[:, None])
        err = np.max(np.abs(np.asarray(res.q) - q_ref)) / np.max(np.abs(q_ref))
        errs.append(err)
    print("FRF relative errors:", errs)
    assert max(errs) < 1e-4


def test_oscillator_frf_no_meshes():
    model = make_oscillator(c=400.0, f_amp=100.0, f_freq=250.0)
    wf = 2 * math.pi * 250.0
    res = simulate(model, n_transient=40, n_periods=1, period=1 / 250.0, y0="zero", saveat="dense",
                   n_per_period=8, rtol=1e-10, atol=1e-12)
    X = 100.0 / (8e6 - wf**2 * 2.0 + 1j * wf * 400.0)
    q_ref = np.real(X * np.exp(1j * wf * np.asarray(res.ts)))
    assert np.max(np.abs(np.asarray(res.q[:, 0]) - q_ref)) < 1e-5 * abs(X)


@pytest.fixture(scope="module")
def smooth_pair():
    return make_gear_pair(k_var=0.25, n_harm=3, load=1000.0, te_amp=2e-6)


def test_adaptive_error_falls_with_tolerance(smooth_pair):
    kw = dict(n_transient=3, n_periods=3, saveat="dense", n_per_period=8)
    ref = simulate(smooth_pair, rtol=1e-13, atol=1e-15, **kw)
    scale = float(jnp.max(jnp.abs(ref.q)))
    errs = []
    for rtol in (1e-4, 1e-6, 1e-8, 1e-10):
        r = simulate(smooth_pair, rtol=rtol, atol=rtol * 1e-2, **kw)
        errs.append(float(jnp.max(jnp.abs(r.q - ref.q))) / scale)
    print("adaptive error vs rtol:", errs)
    assert all(e2 < e1 for e1, e2 in zip(errs, errs[1:]))
    assert errs[-1] < 1e-8


def test_fixed_step_fourth_order(smooth_pair):
    kw = dict(n_transient=3, n_periods=3, saveat="dense", n_per_period=8)
    ref = simulate(smooth_pair, rtol=1e-13, atol=1e-15, **kw)
    scale = float(jnp.max(jnp.abs(ref.q)))
    sp0 = fixed_step_count(smooth_pair, n_per_period=8)
    errs = []
    for sp in (sp0, 2 * sp0, 4 * sp0):
        r = simulate(smooth_pair, method="fixed", steps_per_period=sp, **kw)
        errs.append(float(jnp.max(jnp.abs(r.q - ref.q))) / scale)
        assert r.steps_per_period == sp and float(r.dt) == pytest.approx(float(r.period) / sp)
    orders = [math.log2(e1 / e2) for e1, e2 in zip(errs, errs[1:])]
    print(f"fixed step: steps/period {sp0}: errors {errs}, observed orders {orders}")
    assert all(3.5 < p < 4.6 for p in orders)


def test_fixed_step_count_uses_stability_limit(smooth_pair):
    from gearjax.dynamics import max_rate

    T = 1 / float(smooth_pair.mesh_frequency[0])
    sp = fixed_step_count(smooth_pair, n_per_period=8)
    rho = max_rate(smooth_pair)
    assert rho * T / sp <= 1.0 and sp % 8 == 0
    r = simulate(smooth_pair, method="fixed", n_transient=1, n_periods=1)
    assert float(r.dt) * rho <= 1.0
    # the written-out RK4 kernel equals diffrax's RK4 tableau driven through `solver.step`
    from gearjax.solve import RK4

    r2 = simulate(smooth_pair, method="fixed", n_transient=1, n_periods=1, solver=RK4(scan_kind="lax"))
    np.testing.assert_allclose(np.asarray(r2.q), np.asarray(r.q), rtol=1e-11, atol=1e-18)


def test_scaled_and_dimensional_runs_agree(smooth_pair):
    kw = dict(n_transient=2, n_periods=3, saveat="dense", n_per_period=8)
    # fixed step: RK4 is invariant under the linear change of variables → agreement to rounding
    a = simulate(smooth_pair, method="fixed", **kw)
    b = simulate(smooth_pair, method="fixed", scaled=False, **kw)
    rel = float(jnp.max(jnp.abs(a.q - b.q)) / jnp.max(jnp.abs(a.q)))
    assert rel < 1e-10
    # adaptive, both tight (physical tolerances: atol in metres)
    c = simulate(smooth_pair, rtol=1e-12, atol=1e-14, **kw)
    d = simulate(smooth_pair, scaled=False, rtol=1e-12, atol=1e-20, **kw)
    rel2 = float(jnp.max(jnp.abs(c.q - d.q)) / jnp.max(jnp.abs(c.q)))
    print(f"scaled vs dimensional: fixed {rel:.1e}, adaptive {rel2:.1e}")
    assert rel2 < 1e-8


def test_saveat_layouts(smooth_pair):
    p = simulate(smooth_pair, n_transient=2, n_periods=3)
    d = simulate(smooth_pair, n_transient=2, n_periods=3, saveat="dense", n_per_period=8)
    T = float(p.period)
    np.testing.assert_allclose(np.asarray(p.ts), 2 * T + T * np.arange(3), rtol=1e-12)
    np.testing.assert_allclose(np.asarray(d.ts[::8]), np.asarray(p.ts), rtol=1e-12)
    np.testing.assert_allclose(np.asarray(d.q[::8]), np.asarray(p.q), rtol=1e-6, atol=1e-13)
    assert d.mesh_force.shape == (24, 1) and d.periods(d.mesh_force).shape == (3, 8, 1)
    assert float(p.t_end) == pytest.approx(5 * T)
    ts = jnp.linspace(2.5 * T, 3.5 * T, 5)
    e = simulate(smooth_pair, n_transient=2, n_periods=2, saveat=ts)
    np.testing.assert_allclose(np.asarray(e.ts), np.asarray(ts))
    # explicit times with the fixed step (Hermite interpolation of RK4)
    f = simulate(smooth_pair, n_transient=2, n_periods=2, saveat=ts, method="fixed")
    assert float(jnp.max(jnp.abs(f.q - e.q)) / jnp.max(jnp.abs(e.q))) < 1e-3


def test_implicit_method_agrees(smooth_pair):
    kw = dict(n_transient=2, n_periods=3, saveat="dense", n_per_period=8)
    a = simulate(smooth_pair, rtol=1e-10, atol=1e-12, **kw)
    b = simulate(smooth_pair, method="implicit", rtol=1e-8, atol=1e-10, **kw)
    assert float(jnp.max(jnp.abs(a.q - b.q)) / jnp.max(jnp.abs(a.q))) < 1e-6


def test_rectangular_law_with_declared_jumps():
    model = make_gear_pair(stiffness_law="rectangular", k_delta=6e7, frac=0.6, load=1000.0)
    kw = dict(n_transient=3, n_periods=3, saveat="dense", n_per_period=8, rtol=1e-9, atol=1e-11)
    a = simulate(model, **kw)
    b = simulate(model, declare_jumps=False, **kw)
    # declared jumps: the controller steps exactly onto each switch → fewer rejected steps
    assert int(a.num_steps) < int(b.num_steps)
    assert float(jnp.max(jnp.abs(a.q - b.q)) / jnp.max(jnp.abs(a.q))) < 1e-6


def test_backlash_run_loses_contact():
    """Near resonance with small load the dead-zone pair separates (impacts)."""
    model = make_gear_pair(k_var=0.3, zeta=0.02, backlash=5e-6, law="deadzone", load=200.0)
    w1 = float(natural_frequencies(model)[0])
    model = eqx.tree_at(lambda m: m.mesh_frequency, model, jnp.array([0.95 * w1 / (2 * math.pi)]))
    r = simulate(model, n_transient=30, n_periods=3, saveat="dense", n_per_period=8)
    assert r.ok
    assert bool(jnp.any(jnp.abs(r.mesh_deflection) < 5e-6))


# ---------------------------------------------------------------- failures and bad arguments


def test_max_steps_raises(smooth_pair):
    with pytest.raises(RuntimeError, match="max_steps"):
        simulate(smooth_pair, n_transient=5, n_periods=5, max_steps=10)
    r = simulate(smooth_pair, n_transient=5, n_periods=5, max_steps=10, check=False)
    assert int(r.status) == 1


def test_nonfinite_raises(smooth_pair):
    bad = eqx.tree_at(lambda m: m.load_const, smooth_pair, jnp.array([jnp.nan, 0.0]))
    with pytest.raises(RuntimeError, match="non-finite"):
        simulate(bad, n_transient=1, n_periods=2, y0="zero", max_steps=200)
    with pytest.raises(RuntimeError, match="non-finite"):
        simulate(bad, n_transient=1, n_periods=2, y0="zero", method="fixed")
    # an explicit fixed step beyond the RK4 stability limit diverges
    with pytest.raises(RuntimeError, match="non-finite"):
        simulate(smooth_pair, n_transient=20, n_periods=2, method="fixed", steps_per_period=4)
    r = simulate(bad, n_transient=1, n_periods=2, y0="zero", method="fixed", check=False)
    assert int(r.status) == 2


@pytest.mark.parametrize(
    "kwargs, name",
    [
        (dict(n_periods=3, rtol=-1e-6), "rtol"),
        (dict(n_periods=3, atol=float("nan")), "atol"),
        (dict(n_periods=0), "n_periods"),
        (dict(n_periods=2.5), "n_periods"),
        (dict(t_steady=0.0), "t_steady"),
        (dict(n_periods=2, n_transient=-1), "n_transient"),
        (dict(n_periods=2, n_per_period=0, saveat="dense"), "n_per_period"),
        (dict(n_periods=2, max_steps=0), "max_steps"),
        (dict(n_periods=2, method="rk45"), "method"),
        (dict(n_periods=2, saveat="everything"), "saveat"),
        (dict(n_periods=2, period=-1.0), "period"),
        (dict(n_periods=2, method="fixed", stability=0.0), "stability"),
        (dict(n_periods=2, y0=jnp.zeros(3)), "y0"),
        (dict(), "n_periods"),
    ],
)
def test_bad_arguments_raise(smooth_pair, kwargs, name):
    with pytest.raises(ValueError, match=name):
        simulate(smooth_pair, **kwargs)


@pytest.mark.parametrize("sharp, b, name", [(0.0, 1e-5, "backlash_sharpness"),
                                            (-5.0, 1e-5, "backlash_sharpness"),
                                            (float("nan"), 1e-5, "backlash_sharpness")])
def test_bad_smooth_law_raises(sharp, b, name):
    model = make_gear_pair(backlash=b, law="smooth", sharpness=sharp)
    with pytest.raises(ValueError, match=name):
        simulate(model, n_periods=2)


def test_vmap_sweep_with_status():
    """check=False under vmap: a sweep over mesh frequency reports status per lane."""
    base = make_gear_pair(k_var=0.2, load=1000.0)
    sp = fixed_step_count(base, n_per_period=1)

    def run(f):
        m = eqx.tree_at(lambda x: (x.mesh_frequency, x.te_freq), base, (f[None], f[None, None]))
        r = simulate(m, method="fixed", steps_per_period=sp, n_transient=2, n_periods=2, check=False)
        return r.status, jnp.max(r.mesh_force)

    f0 = float(base.mesh_frequency[0])
    st, fmax = jax.jit(jax.vmap(run))(jnp.array([0.9, 1.0, 1.1]) * f0)
    assert np.all(np.asarray(st) == 0) and np.all(np.isfinite(np.asarray(fmax)))


def test_forward_and_reverse_gradients_agree():
    """d(mean mesh force)/d(k_mean) via ForwardMode and via RecursiveCheckpointAdjoint."""
    base = make_gear_pair(k_var=0.2, load=1000.0)

    def obj(k, adjoint):
        m = eqx.tree_at(lambda x: x.mesh_k_mean, base, k[None])
        r = simulate(m, n_periods=2, saveat="dense", n_per_period=4,
                     rtol=1e-10, atol=1e-12, adjoint=adjoint, y0="zero")
        return jnp.mean(r.mesh_force**2)

    k0 = jnp.asarray(float(base.mesh_k_mean[0]))
    # each derivative jitted whole: one compilation each instead of many eager pieces
    g_rev = jax.jit(jax.grad(obj), static_argnums=1)(k0, "recursive")
    g_fwd = jax.jit(jax.jacfwd(obj), static_argnums=1)(k0, "forward")
    assert np.isfinite(float(g_rev))
    assert float(g_fwd) == pytest.approx(float(g_rev), rel=1e-6)


def test_fixed_step_stability_beyond_accuracy_warns_and_beyond_rk4_limit_is_refused():
    """A fixed step at ρ·h = 10 once gave a 12 % wrong result silently. Above 1 warns, above 2√2 (RK4's
    stability boundary on the imaginary axis) is refused, naming the parameter and its range."""
    model = make_gear_pair(zeta=0.05)
    with pytest.raises(ValueError, match=r"`stability`.*\(0, 2\.828\]"):
        fixed_step_count(model, stability=10.0)
    with pytest.warns(UserWarning, match="accuracy bound"):
        fixed_step_count(model, stability=2.0)
    assert fixed_step_count(model, stability=2.0) < fixed_step_count(model, stability=1.0)
