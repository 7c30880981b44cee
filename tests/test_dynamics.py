"""Vector field, backlash laws, scaling. Also hosts the hand-built test models (imported by the
other test files of the dynamics/solve/static/analysis group).

Hand-model conventions (all SI; torsional coordinates u = r_b θ in metres):

- `make_oscillator`: 1 dof, a mass on a spring to ground, no meshes.
- `make_gear_pair`: dofs (u1, u2), one external mesh δ = u1 − u2 (+ e); each gear also sits on a
  torsional shaft spring to ground (expressed as k_t / r_b² on u), so there is no rigid-body mode.
- `make_torsional_stage`: dofs (u_s, u_1, u_2, u_3, u_c), ring fixed, u_c = r_c θ_c. Lin & Parker
  (1999) rows reduced to rotation with rigid planet bearings (η_n = u_c, ζ_n = 0):
  sun–planet δ_sn = u_s + u_n − u_c cos α_s, ring–planet δ_rn = −u_n − u_c cos α_r.
  Planet balance gives F_rn = F_sn; sun balance Σ F_sn = f_s = T_s / r_bs; carrier balance
  f_c = −cos α Σ (F_sn + F_rn). With `carrier_k=0` the train has one rigid-body mode
  (u_s, u_n, u_c) = (2 cos α, −cos α, 1); the load f_c = −2 cos α f_s is then self-equilibrated.
- `make_floating_sun_stage`: dofs (x_s, y_s, u_s, u_1, u_2, u_3), ring and carrier fixed. Lin &
  Parker rows: δ_sn = −x_s sin ψ_sn + y_s cos ψ_sn + u_s + u_n with ψ_sn = ψ_n − α_s,
  ψ_n = 2π(n−1)/3; δ_rn = −u_n. Sun radial bearing stiffness `k_sb` on x_s and y_s.
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import gearjax  # noqa: F401  (float64)
from gearjax.dynamics import (
    deadzone,
    from_scaled_state,
    make_system,
    mesh_deflections,
    mesh_forces,
    mesh_stiffness,
    natural_frequencies,
    physical_vector_field,
    smooth_deadzone,
    to_scaled_state,
    validate_model,
    vector_field,
)
from gearjax.forces import LoadFamily, MeshFamily
from gearjax.model import GearTrainModel

ALPHA = math.radians(20.0)


def _model(mass, stiffness, rows, *, damping=None, mesh_freq=None, mesh_phase=None, k_mean=None,
           k_cos=None, k_sin=None, k_low=None, k_delta=None, frac=None, mesh_damping=None,
           backlash=None, sharpness=50.0, te_const=None, te_amp=None, te_freq=None, te_phase=None,
           load_const=None, load_amp=None, load_freq=None, load_phase=None, dof_labels=None,
           dof_units=None, mesh_kinds=None, mesh_planet=None, mesh_stage=None,
           stiffness_law="fourier", backlash_law="none", gyroscopic=None, centripetal=None,
           damping_law="always"):
    mass = np.asarray(mass, float)
    n = mass.shape[0]
    rows = np.asarray(rows, float).reshape(-1, n)
    m = rows.shape[0]
    z = lambda *s: np.zeros(s)  # noqa: E731
    R = 0 if k_cos is None else np.asarray(k_cos).shape[1]
    K = 0 if te_amp is None else np.asarray(te_amp).shape[1]
    bl = z(m) if backlash is None else np.broadcast_to(backlash, (m,))
    meshes = MeshFamily(
        rows=rows,
        frequency=np.ones(m) * 1.0 if mesh_freq is None else np.broadcast_to(mesh_freq, (m,)),
        phase=z(m) if mesh_phase is None else mesh_phase,
        k_mean=z(m) if k_mean is None else np.broadcast_to(k_mean, (m,)),
        k_cos=z(m, R) if k_cos is None else k_cos,
        k_sin=z(m, R) if k_sin is None else k_sin,
        k_low=z(m) if k_low is None else np.broadcast_to(k_low, (m,)),
        k_delta=z(m) if k_delta is None else np.broadcast_to(k_delta, (m,)),
        double_fraction=z(m) if frac is None else np.broadcast_to(frac, (m,)),
        damping=z(m) if mesh_damping is None else np.broadcast_to(mesh_damping, (m,)),
        backlash=bl,
        # the smooth law's width relative to the gap, as `sharpness` (1 nm at zero gap)
        width=np.where(bl > 0, bl / sharpness, 1e-9),
        te_const=z(m) if te_const is None else te_const,
        te_amp=z(m, K) if te_amp is None else te_amp,
        te_freq=z(m, K) if te_freq is None else te_freq,
        te_phase=z(m, K) if te_phase is None else te_phase,
        labels=tuple(f"mesh{j}" for j in range(m)),
        kinds=tuple(mesh_kinds or ["external"] * m),
        planet=tuple(mesh_planet or [-1] * m),
        stage=tuple(mesh_stage or [0] * m),
        stiffness_law=stiffness_law,
        backlash_law=backlash_law,
        damping_law=damping_law,
    )
    return GearTrainModel(
        mass=mass,
        stiffness=np.asarray(stiffness, float),
        damping=z(n, n) if damping is None else damping,
        gyroscopic=z(n, n) if gyroscopic is None else gyroscopic,
        centripetal=z(n, n) if centripetal is None else centripetal,
        meshes=meshes,
        loads=LoadFamily(
            const=z(n) if load_const is None else load_const,
            amp=z(n) if load_amp is None else load_amp,
            freq=z(n) if load_freq is None else load_freq,
            phase=z(n) if load_phase is None else load_phase,
        ),
        dof_labels=tuple(dof_labels or [f"q{i}" for i in range(n)]),
        dof_units=tuple(dof_units or ["m"] * n),
    )


def make_oscillator(m=2.0, k=8.0e6, c=0.0, f_amp=0.0, f_freq=100.0):
    """1-dof m q̈ + c q̇ + k q = f_amp cos(2π f_freq t); ω_n = 2000 rad/s by default."""
    return _model([[m]], [[k]], np.zeros((0, 1)), damping=[[c]], load_amp=[f_amp],
                  load_freq=[f_freq])


def make_gear_pair(*, k_mean=2.0e8, k_var=0.0, n_harm=1, zeta=0.05, mesh_freq=None, backlash=0.0,
                   law="none", sharpness=50.0, load=0.0, f_amp=0.0, f_freq=0.0, te_amp=0.0,
                   stiffness_law="fourier", k_delta=0.0, frac=0.6):
    """Two gears on shafts (see module docstring). Returns the model."""
    m1, m2 = 0.5, 0.8
    ks1, ks2 = 4.0e7, 6.0e7
    me = m1 * m2 / (m1 + m2)
    c = 2 * zeta * math.sqrt(k_mean * me)
    w1 = math.sqrt(k_mean / me)
    f = 0.3 * w1 / (2 * math.pi) if mesh_freq is None else mesh_freq
    kc = np.zeros((1, n_harm))
    kc[0, 0] = k_var * k_mean
    if n_harm > 1:
        kc[0, 1:] = 0.3 * k_var * k_mean / np.arange(2, n_harm + 1)
    ks = np.zeros((1, n_harm))
    if n_harm > 1:
        ks[0, 1] = 0.2 * k_var * k_mean
    return _model(
        np.diag([m1, m2]), np.diag([ks1, ks2]), [[1.0, -1.0]],
        damping=np.diag([2 * zeta * math.sqrt(ks1 * m1), 2 * zeta * math.sqrt(ks2 * m2)]),
        mesh_freq=f, k_mean=k_mean, k_cos=kc, k_sin=ks, mesh_damping=c, backlash=backlash,
        sharpness=sharpness, backlash_law=law, load_const=[load, -load * 0.0],
        load_amp=[f_amp, 0.0], load_freq=[f_freq, 0.0],
        te_amp=[[te_amp]], te_freq=[[f]], te_phase=[[0.3]],
        stiffness_law=stiffness_law, k_low=k_mean - frac * k_delta, k_delta=k_delta, frac=frac,
    )


def make_torsional_stage(*, pinhole=0.0, carrier_k=2.0e8, k_var=0.0, phases=(0.0, 0.0, 0.0),
                         zeta=0.04, torque_force=2000.0, backlash=0.0, law="none", mesh_freq=None,
                         sharpness=50.0, f_amp=0.0, f_freq=0.0):
    """Torsional 2K-H stage, 3 planets, ring fixed (module docstring). `pinhole` [m] is a
    tangential pin-hole error of planet 1, entered as te_const on both of its meshes."""
    ms, mp, mc = 1.5, 0.4, 6.0
    ksp, krp = 3.0e8, 4.0e8
    ca = math.cos(ALPHA)
    n = 5
    rows = []
    for p in range(3):
        r = np.zeros(n)
        r[0], r[1 + p], r[4] = 1.0, 1.0, -ca
        rows.append(r)
    for p in range(3):
        r = np.zeros(n)
        r[1 + p], r[4] = -1.0, -ca
        rows.append(r)
    rows = np.array(rows)
    kmean = np.array([ksp] * 3 + [krp] * 3)
    csp = 2 * zeta * math.sqrt(ksp * ms * mp / (ms + mp))
    crp = 2 * zeta * math.sqrt(krp * mp)
    kstat = np.zeros((n, n))
    kstat[4, 4] = carrier_k
    damp = np.zeros((n, n))
    damp[4, 4] = 2 * zeta * math.sqrt(max(carrier_k, 1.0) * mc)
    te = np.zeros(6)
    te[0] = pinhole
    te[3] = pinhole
    ph = np.array(list(phases) + list(phases))
    fs = torque_force
    load = np.array([fs, 0, 0, 0, 0.0 if carrier_k > 0 else -2 * ca * fs])
    kc = np.zeros((6, 2))
    kc[:, 0] = k_var * kmean
    kc[:, 1] = 0.25 * k_var * kmean
    ks = np.zeros((6, 2))
    ks[:, 1] = 0.1 * k_var * kmean
    w_est = math.sqrt(ksp / mp)
    f = 0.25 * w_est / (2 * math.pi) if mesh_freq is None else mesh_freq
    return _model(
        np.diag([ms, mp, mp, mp, mc]), kstat, rows, damping=damp, mesh_freq=f, mesh_phase=ph,
        k_mean=kmean, k_cos=kc, k_sin=ks, mesh_damping=np.array([csp] * 3 + [crp] * 3),
        backlash=backlash, backlash_law=law, sharpness=sharpness, te_const=te, load_const=load,
        load_amp=np.array([f_amp, 0, 0, 0, 0]), load_freq=np.array([f_freq, 0, 0, 0, 0]),
        dof_labels=["u_s", "u_p1", "u_p2", "u_p3", "u_c"],
        mesh_kinds=["sun-planet"] * 3 + ["ring-planet"] * 3, mesh_planet=[0, 1, 2, 0, 1, 2],
    )


def make_floating_sun_stage(*, k_sb=0.0, pinhole=0.0, k_var=0.0, zeta=0.05, torque_force=2000.0,
                            mesh_freq=None, c_sb=None, backlash=0.0, law="none", sharpness=50.0):
    """Translational–torsional stage, sun (x, y, u) free or on a radial bearing `k_sb` [N/m],
    planets u only, ring and carrier fixed (module docstring)."""
    ms, js, mp = 1.2, 1.5, 0.4
    ksp, krp = 3.0e8, 4.0e8
    n = 6
    rows = []
    for p in range(3):
        psi = 2 * math.pi * p / 3 - ALPHA
        r = np.zeros(n)
        r[0], r[1], r[2], r[3 + p] = -math.sin(psi), math.cos(psi), 1.0, 1.0
        rows.append(r)
    for p in range(3):
        r = np.zeros(n)
        r[3 + p] = -1.0
        rows.append(r)
    rows = np.array(rows)
    kmean = np.array([ksp] * 3 + [krp] * 3)
    csp = 2 * zeta * math.sqrt(ksp * mp * js / (mp + js))
    crp = 2 * zeta * math.sqrt(krp * mp)
    kc = np.zeros((6, 1))
    kc[:, 0] = k_var * kmean
    te = np.zeros(6)
    te[0] = pinhole
    te[3] = pinhole
    stiff = np.diag([k_sb, k_sb, 0, 0, 0, 0.0])
    csb = (2 * zeta * math.sqrt(3 * ksp * ms)) if c_sb is None else c_sb
    damp = np.diag([csb, csb, 0, 0, 0, 0.0])
    f = 0.3 * math.sqrt(ksp / mp) / (2 * math.pi) if mesh_freq is None else mesh_freq
    return _model(
        np.diag([ms, ms, js, mp, mp, mp]), stiff, rows, damping=damp, mesh_freq=f,
        k_mean=kmean, k_cos=kc, mesh_damping=np.array([csp] * 3 + [crp] * 3), te_const=te,
        load_const=np.array([0, 0, torque_force, 0, 0, 0.0]), backlash=backlash, backlash_law=law,
        sharpness=sharpness,
        dof_labels=["x_s", "y_s", "u_s", "u_p1", "u_p2", "u_p3"],
        mesh_kinds=["sun-planet"] * 3 + ["ring-planet"] * 3, mesh_planet=[0, 1, 2, 0, 1, 2],
    )


# ------------------------------------------------------------------------------------------
# tests
# ------------------------------------------------------------------------------------------


def test_deadzone_matches_micro_planetary_paper_eq8():
    b = 2.0e-5
    d = jnp.array([-3e-5, -2e-5, -1e-5, 0.0, 1e-5, 2e-5, 3e-5])
    expect = np.array([-1e-5, 0, 0, 0, 0, 0, 1e-5])
    np.testing.assert_allclose(deadzone(d, b), expect, atol=1e-20)


def test_smooth_deadzone_converges_to_exact():
    b = 1.0e-5
    d = jnp.linspace(-4 * b, 4 * b, 4001)
    errs = []
    for s in (5.0, 20.0, 80.0, 320.0, 1280.0):
        err = float(jnp.max(jnp.abs(smooth_deadzone(d, b, b / s) - deadzone(d, b))))
        # documented bound: b ln2 / sharpness (attained at |δ| = b)
        assert err <= b * math.log(2) / s * (1 + 1e-9) + 1e-20
        errs.append(err)
    assert all(e2 < e1 for e1, e2 in zip(errs, errs[1:]))
    assert errs[-1] < 1e-3 * b
    # C¹: derivative continuous and in (0, 1)
    g = jax.vmap(jax.grad(lambda x: smooth_deadzone(x, b, b / 50.0)))(d)
    assert float(jnp.min(g)) >= 0 and float(jnp.max(g)) <= 1
    # continuity of the derivative: no jump larger than the slope change over one grid cell
    assert float(jnp.max(jnp.abs(jnp.diff(g)))) < 50.0 / b * float(d[1] - d[0])
    # odd
    np.testing.assert_allclose(smooth_deadzone(-d, b, b / 50.0), -smooth_deadzone(d, b, b / 50.0), rtol=1e-12, atol=1e-22)


def test_fourier_stiffness_recurrence_matches_direct():
    model = make_gear_pair(k_var=0.2, n_harm=6)
    t = jnp.linspace(0.0, 3.0 / float(model.mesh_frequency[0]), 777)
    k = mesh_stiffness(model, t)[:, 0]
    p = model.mesh_frequency[0] * t - model.mesh_phase[0]
    r = jnp.arange(1, 7)
    direct = model.mesh_k_mean[0] + jnp.sum(
        model.mesh_k_cos[0] * jnp.cos(2 * jnp.pi * r * p[:, None])
        + model.mesh_k_sin[0] * jnp.sin(2 * jnp.pi * r * p[:, None]), axis=-1)
    np.testing.assert_allclose(k, direct, rtol=1e-12)


def test_rectangular_law():
    model = make_gear_pair(stiffness_law="rectangular", k_delta=1.0e8, frac=0.6)
    f = float(model.mesh_frequency[0])
    t = jnp.array([0.1, 0.59, 0.61, 0.99, 1.3]) / f
    k = np.asarray(mesh_stiffness(model, t)[:, 0])
    lo = float(model.mesh_k_low[0])
    np.testing.assert_allclose(k, [lo + 1e8, lo + 1e8, lo, lo, lo + 1e8])


@pytest.mark.parametrize("law", ["none", "deadzone", "smooth"])
def test_scaled_field_equals_physical(law):
    """The scaled vector field, mapped back, equals the directly computed physical field."""
    model = make_torsional_stage(k_var=0.3, phases=(0.0, 0.33, 0.67), pinhole=3e-6,
                                 backlash=5e-6 if law != "none" else 0.0, law=law,
                                 f_amp=300.0, f_freq=700.0)
    sys = make_system(model)
    sc = sys.scales
    rng = np.random.default_rng(0)
    for _ in range(5):
        t = float(rng.uniform(0, 0.01))
        q = rng.normal(size=5) * 2e-5
        qd = rng.normal(size=5) * 0.05
        fy = physical_vector_field(t, jnp.concatenate([jnp.asarray(q), jnp.asarray(qd)]), model)
        y = to_scaled_state(sc, q, qd)
        dy = vector_field(sc.omega_ref * t, y, sys)
        # dx/dτ = x' (velocity), dx'/dτ = S⁻¹ q̈ / ω²
        n = 5
        qdd = dy[n:] * sc.q_scale * sc.omega_ref**2
        np.testing.assert_allclose(qdd, fy[n:], rtol=1e-10, atol=1e-10 * float(jnp.max(jnp.abs(fy[n:]))))
        qd_back = from_scaled_state(sc, dy)[0] * sc.omega_ref
        np.testing.assert_allclose(qd_back, qd, rtol=1e-12)


def test_unit_scaled_system_is_physical():
    model = make_gear_pair(k_var=0.2, backlash=1e-5, law="deadzone", load=500.0)
    sys = make_system(model, scaled=False)
    y = jnp.array([3e-5, -1e-5, 0.1, -0.2])
    np.testing.assert_allclose(vector_field(0.0123, y, sys), physical_vector_field(0.0123, y, model), rtol=1e-11)


def test_scales_choice():
    # backlash sets the length; ω_ref is the lowest non-zero natural frequency
    model = make_torsional_stage(carrier_k=0.0, backlash=7e-6, law="deadzone")
    sys = make_system(model)
    assert float(sys.scales.length) == pytest.approx(7e-6)
    w = np.asarray(natural_frequencies(model))
    assert w[0] < 1e-3 * w[-1]  # rigid-body mode
    assert float(sys.scales.omega_ref) == pytest.approx(w[1], rel=1e-12)
    # without backlash: static deflection
    model2 = make_gear_pair(load=1000.0)
    sys2 = make_system(model2)
    assert 1e-7 < float(sys2.scales.length) < 1e-4


def test_mesh_functions_vectorised():
    model = make_torsional_stage(k_var=0.2, phases=(0.0, 0.2, 0.4), pinhole=2e-6)
    ts = jnp.linspace(0, 1e-3, 7)
    q = jnp.ones((7, 5)) * 1e-5
    qd = jnp.ones((7, 5)) * 1e-3
    d = mesh_deflections(model, ts, q)
    f = mesh_forces(model, ts, q, qd)
    assert d.shape == (7, 6) and f.shape == (7, 6)
    f3 = mesh_forces(model, ts[3], q[3], qd[3])
    np.testing.assert_allclose(f[3], f3, rtol=1e-14)
    el, dm = mesh_forces(model, ts, q, qd, parts=True)
    np.testing.assert_allclose(el + dm, f, rtol=1e-14)
    # by hand from the model fields (no backlash): F = k(t)(Vq + e) + c(Vq̇ + ė), k from its Fourier
    # series, e constant (pin-hole error), ė = 0
    t = float(ts[3])
    V = np.asarray(model.mesh_rows)
    r = np.arange(1, model.mesh_k_cos.shape[1] + 1)
    p = np.asarray(model.mesh_frequency) * t - np.asarray(model.mesh_phase)
    arg = 2 * np.pi * p[:, None] * r
    k = np.asarray(model.mesh_k_mean) + np.sum(np.asarray(model.mesh_k_cos) * np.cos(arg)
                                               + np.asarray(model.mesh_k_sin) * np.sin(arg), axis=1)
    e = np.asarray(model.te_const) + np.sum(np.asarray(model.te_amp) * np.sin(
        2 * np.pi * np.asarray(model.te_freq) * t + np.asarray(model.te_phase)), axis=1)
    hand = k * (V @ np.asarray(q[3]) + e) + np.asarray(model.mesh_damping) * (V @ np.asarray(qd[3]))
    np.testing.assert_allclose(np.asarray(f3), hand, rtol=1e-10)


def test_validate_model_errors():
    # the smooth law's width is absolute: zero backlash is valid (the law is then g = δ)
    validate_model(make_gear_pair(backlash=0.0, law="smooth"))
    for bad in (0.0, -1.0, float("nan")):
        m = make_gear_pair(backlash=1e-5, law="smooth", sharpness=bad)
        with pytest.raises(ValueError, match="backlash_width|backlash_sharpness"):
            validate_model(m)
    m = make_gear_pair(backlash=-1e-5, law="deadzone")
    with pytest.raises(ValueError, match="mesh_backlash"):
        validate_model(m)
