"""Quasi-static load sharing with contact loss (gearjax.static)."""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from test_dynamics import make_floating_sun_stage, make_torsional_stage

import gearjax  # noqa: F401  (float64)
from gearjax.analysis import load_sharing
from gearjax.static import rigid_body_modes, static_equilibrium, static_load_sharing

FS = 2000.0  # sun tangential load T_s / r_bs [N] in the hand models


def test_equal_planets_share_equally_with_rigid_body_mode():
    """Free carrier → singular stiffness (one rigid-body mode) with a self-equilibrated load."""
    model = make_torsional_stage(carrier_k=0.0, k_var=0.3, torque_force=FS)
    assert rigid_body_modes(model).shape == (5, 1)
    res, ls = static_load_sharing(model, n_points=16)
    assert bool(jnp.all(res.converged))
    np.testing.assert_allclose(np.asarray(ls.curve), 1.0, atol=1e-8)
    f_sun = res.mesh_force[:, :3].sum(axis=1)
    np.testing.assert_allclose(np.asarray(f_sun), FS, rtol=1e-9)  # Σ F_n r_bs = T_s
    np.testing.assert_allclose(np.asarray(res.mesh_force[:, 3:]), np.asarray(res.mesh_force[:, :3]), rtol=1e-9)


def test_pinhole_error_unequal_sharing_fixed_sun():
    model = make_torsional_stage(carrier_k=0.0, pinhole=5e-6, k_var=0.2, torque_force=FS)
    res, ls = static_load_sharing(model, n_points=16)
    assert float(ls.max) > 1.05
    # the planet with the error carries the most
    assert np.all(np.argmax(np.asarray(ls.per_planet), axis=1) == 0)
    np.testing.assert_allclose(np.asarray(res.mesh_force[:, :3].sum(axis=1)), FS, rtol=1e-9)
    # also with a grounded carrier (non-singular stiffness): same balance
    model2 = make_torsional_stage(carrier_k=2e8, pinhole=5e-6, torque_force=FS)
    res2, ls2 = static_load_sharing(model2, n_points=4)
    assert float(ls2.max) > 1.05
    np.testing.assert_allclose(np.asarray(res2.mesh_force[:, :3].sum(axis=1)), FS, rtol=1e-9)


def test_unbalanced_load_on_rigid_body_mode_raises():
    model = make_torsional_stage(carrier_k=0.0, torque_force=FS)
    bad = eqx.tree_at(lambda m: m.load_const, model, model.load_const.at[4].set(0.0))
    with pytest.raises(ValueError, match="self-equilibrated"):
        static_equilibrium(bad, n_points=2)


def test_simulation_start_of_a_linear_model_is_newtons_answer():
    """simulate's static start, and static_equilibrium itself, take one linear solve when every law
    is linear; that is the point Newton (`_static_core`) starts from and stops at with zero
    iterations, to the last bit, in every output. The unbalanced-load case still falls back to the
    linear mean-stiffness deflection, with a warning; a dead-zone model still goes through Newton."""
    from gearjax.solve import _static_start
    from gearjax.static import _static_core, is_linear_static

    model = make_torsional_stage(carrier_k=0.0, pinhole=5e-6, k_var=0.2, torque_force=FS)
    assert is_linear_static(model)
    t0 = 1.3e-4
    st = static_equilibrium(model, ts=jnp.asarray([t0]))
    assert int(st.iterations[0]) == 0
    np.testing.assert_array_equal(np.asarray(_static_start(model, t0)), np.asarray(st.q[0]))
    # static_equilibrium itself skips the Newton loop here: its every output is Newton's
    newton = _static_core(model, jnp.asarray([t0]), None, "none", model.mesh_backlash_width, 1e-11, 60)
    for got, want in zip((st.q, st.iterations, st.residual, st.converged, st.mesh_deflection, st.mesh_force,
                          st.in_contact), newton, strict=True):
        np.testing.assert_array_equal(np.asarray(got), np.asarray(want))
    bad = eqx.tree_at(lambda m: m.load_const, model, model.load_const.at[4].set(0.0))
    with pytest.warns(UserWarning, match="no static equilibrium.*self-equilibrated"):
        q_bad = _static_start(bad)
    np.testing.assert_array_equal(np.asarray(q_bad), np.asarray(gearjax.dynamics.linear_static(bad)))
    dz = make_torsional_stage(carrier_k=0.0, pinhole=5e-6, k_var=0.2, torque_force=FS, backlash=1e-6,
                              law="deadzone")
    assert not is_linear_static(dz) and is_linear_static(dz, law="none")
    st_dz = static_equilibrium(dz, ts=jnp.asarray([t0]))
    assert int(st_dz.iterations[0]) > 0  # the gap moves the equilibrium: Newton iterates
    np.testing.assert_allclose(np.asarray(_static_start(dz, t0)), np.asarray(st_dz.q[0]), rtol=1e-12, atol=0)


def test_floating_sun_equalises_load():
    """Zero radial sun support, N = 3: the sun floats and the shares are equal despite the error."""
    model = make_floating_sun_stage(k_sb=0.0, pinhole=8e-6, k_var=0.2, torque_force=FS)
    res, ls = static_load_sharing(model, n_points=16)
    assert bool(jnp.all(res.in_contact))
    np.testing.assert_allclose(np.asarray(ls.curve), 1.0, atol=1e-6)
    np.testing.assert_allclose(np.asarray(res.mesh_force[:, :3].sum(axis=1)), FS, rtol=1e-9)
    # the sun has moved off-centre to absorb the error
    assert float(jnp.max(jnp.hypot(res.q[:, 0], res.q[:, 1]))) > 1e-6
    # a stiff radial bearing restores unequal sharing
    stiff = make_floating_sun_stage(k_sb=1e9, pinhole=8e-6, k_var=0.2, torque_force=FS)
    _, ls2 = static_load_sharing(stiff, n_points=4)
    assert float(ls2.max) > 1.05


@pytest.mark.parametrize("law", ["deadzone", "smooth"])
def test_contact_loss_through_backlash(law):
    """A pin-hole error larger than the load deflection (but within the gap): planet 1 loses
    contact on both of its meshes and floats in its backlash."""
    b = 20e-6
    model = make_torsional_stage(carrier_k=2e8, pinhole=-10e-6, backlash=b, law="deadzone",
                                 torque_force=FS)
    res = static_equilibrium(model, n_points=4, law=law, sharpness=2000.0)
    assert bool(jnp.all(res.converged))
    f = np.asarray(res.mesh_force)
    if law == "deadzone":
        assert np.all(np.abs(f[:, 0]) < 1e-6 * FS) and not np.any(np.asarray(res.in_contact[:, 0]))
    else:
        assert np.all(np.abs(f[:, 0]) < 1e-2 * FS)
    np.testing.assert_allclose(f[:, :3].sum(axis=1), FS, rtol=1e-9)
    ls = load_sharing(model, res.mesh_force)
    assert float(ls.max) > 1.4  # two planets carry all the load: ≈ 1.5


def test_smooth_law_converges_to_exact_static():
    # planet 1 lightly loaded: its deflection sits ~1 µm past the gap edge b = 20 µm
    model = make_torsional_stage(carrier_k=2e8, pinhole=-3e-6, backlash=20e-6, law="deadzone",
                                 torque_force=FS)
    exact = static_equilibrium(model, n_points=2).mesh_force
    errs = [float(jnp.max(jnp.abs(static_equilibrium(model, n_points=2, law="smooth", sharpness=s)
                                  .mesh_force - exact))) for s in (20.0, 200.0, 2000.0)]
    print(errs)
    assert errs[0] > errs[1] > errs[2] and errs[2] < 1e-3 * FS


def test_nonconvergence_raises():
    model = make_torsional_stage(carrier_k=2e8, pinhole=-10e-6, backlash=20e-6, law="deadzone",
                                 torque_force=FS)
    with pytest.raises(RuntimeError, match="did not converge"):
        static_equilibrium(model, n_points=2, max_iter=1)
    r = static_equilibrium(model, n_points=2, max_iter=1, check=False)
    assert not bool(jnp.all(r.converged))


def test_bad_arguments():
    model = make_torsional_stage(backlash=2e-6, law="deadzone")
    with pytest.raises(ValueError, match="sharpness"):
        static_equilibrium(model, n_points=2, law="smooth", sharpness=0.0)
    with pytest.raises(ValueError, match="law"):
        static_equilibrium(model, n_points=2, law="hard")
    with pytest.raises(ValueError, match="mesh_backlash"):  # a relative sharpness needs b > 0
        static_equilibrium(make_torsional_stage(), n_points=2, law="smooth", sharpness=50.0)
    # the smooth law's own width is absolute: with b = 0 it is exactly the linear law
    lin = static_equilibrium(make_torsional_stage(), n_points=2, law="none")
    smooth = static_equilibrium(make_torsional_stage(), n_points=2, law="smooth")
    np.testing.assert_allclose(smooth.mesh_force, lin.mesh_force, rtol=1e-9)


@pytest.mark.parametrize("law", ["none", "deadzone"])
def test_static_gradient_matches_finite_difference(law):
    """d(static load sharing)/d(sun bearing stiffness): through the linear solve (law "none", no
    Newton loop) and by implicit differentiation (custom_root) of Newton's answer (a dead zone
    whose gap every mesh closes, so both laws give the same equilibrium up to the gap)."""
    base = make_floating_sun_stage(k_sb=2e8, pinhole=8e-6, torque_force=FS,
                                   backlash=1e-9 if law == "deadzone" else 0.0, law=law)
    kdiag = jnp.diag(jnp.array([1.0, 1.0, 0, 0, 0, 0]))

    def f(k_sb):
        m = eqx.tree_at(lambda x: x.stiffness, base, k_sb * kdiag)
        res = static_equilibrium(m, ts=jnp.array([0.0]), check=False)
        return load_sharing(m, res.mesh_force).smooth_mean

    k0 = 2e8
    vg = jax.jit(jax.value_and_grad(f))  # one compilation; the differences use its value
    g = float(vg(jnp.asarray(k0))[1])
    h = 1e-3 * k0
    fd = (float(vg(jnp.asarray(k0 + h))[0]) - float(vg(jnp.asarray(k0 - h))[0])) / (2 * h)
    assert g == pytest.approx(fd, rel=1e-5)
    it = static_equilibrium(eqx.tree_at(lambda x: x.stiffness, base, k0 * kdiag), ts=jnp.array([0.0])).iterations
    assert (int(it[0]) == 0) == (law == "none")
    if law == "none":  # the linear solve's derivative is Newton's implicit one (measured: equal)
        from gearjax.static import _static_core

        def f_newton(k_sb):
            m = eqx.tree_at(lambda x: x.stiffness, base, k_sb * kdiag)
            force = _static_core(m, jnp.array([0.0]), None, "none", m.mesh_backlash_width, 1e-11, 60)[5]
            return load_sharing(m, force).smooth_mean

        g_newton = float(jax.jit(jax.grad(f_newton))(jnp.asarray(k0)))
        assert g == pytest.approx(g_newton, rel=1e-12)


def test_lumped_file_input_torque_loads_the_stage():
    """`[stage] input_torque_N_m` of a lumped file: with equal planets each sun–planet mesh carries
    T/(N r_bs) and each ring–planet mesh the same (the planet's torque balance, equal base radii),
    Σ F r_bs = T."""
    import copy

    from gearjax import builders, config

    cfg = copy.deepcopy(config.load_preset("lin-parker-1999"))
    cfg["stage"]["input_torque_N_m"] = 500.0
    # Lin & Parker's Table 1 radii and pressure angles are not kinematically consistent (warned)
    with pytest.warns(UserWarning, match="speed ratio"):
        model, info = builders.lumped_stage_from_table(cfg)
    r_bs = float(cfg["sun"]["base_diameter_mm"]) / 2000.0 if "base_diameter_mm" in cfg["sun"] else float(
        cfg["sun"]["base_radius_m"])
    res = static_equilibrium(model, jnp.asarray([0.0]))
    n = info.n_planets
    f = np.asarray(res.mesh_force[0])
    np.testing.assert_allclose(f[:n], 500.0 / (n * r_bs), rtol=1e-9)
    np.testing.assert_allclose(f[n:], f[:n], rtol=1e-9)
    cfg["stage"]["input_torque_N_m"] = "big"
    with pytest.raises(ValueError, match="input_torque_N_m"):
        builders.lumped_stage_from_table(cfg)


def test_translational_back_flank_force_and_torque_balance():
    """In a translational model the back flank has its own line (V' ≠ −V): a large radial pin-hole
    error (200 µm on planet 1, half-gap 10 µm) closes the gap of two other planets' sun meshes,
    which then touch on both flanks (a wedged mesh). The reported forces must be the mesh
    family's drive minus back forces, and the sun's mesh forces must balance its input torque
    (found in review: they were k·g(δ) with the torsional back line −V, 3 % off the torque)."""
    import warnings

    from gearjax import config

    cfg = config.load_preset("ngw3-sugar-mill")
    pins = np.zeros((3, 2))
    pins[0, 0] = 200e-6
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # Sainsot fit range notes
        model, info = config.stage_model_from_config(cfg, stage="I", pin_errors=pins, backlash=10e-6,
                                                     backlash_law="deadzone")
    res = static_equilibrium(model, n_points=2, period=1.0 / info.mesh_frequency)
    mf = model.meshes
    back = np.asarray(res.q @ mf.back_rows.T - mf.transmission_error(res.ts)[0])
    assert np.any(back > 10e-6)  # a back flank does touch
    want = np.stack([np.asarray(mf.line_forces(t, q, jnp.zeros_like(q))) for t, q in zip(res.ts, res.q)])
    np.testing.assert_allclose(np.asarray(res.mesh_force), want, rtol=1e-12, atol=1e-9)
    np.testing.assert_array_equal(np.asarray(res.in_contact), (np.asarray(res.mesh_deflection) > 10e-6) | (back > 10e-6))
    sun = [j for j, lab in enumerate(model.mesh_labels) if lab.startswith("sun")]
    r_bs = float(model.meshes.rows[sun[0], model.dof_labels.index("sun.u")])  # u = r θ: the row is 1
    assert r_bs == pytest.approx(1.0)
    # the sun's u-equation: Σ sun-mesh forces (tangential, u = r_b θ) equals the tangential input load
    f_in = float(np.asarray(model.load_const)[model.dof_labels.index("sun.u")])
    np.testing.assert_allclose(np.asarray(res.mesh_force)[:, sun].sum(axis=1), abs(f_in), rtol=1e-9)


def test_lumped_file_backlash_gives_contact_loss():
    """A lumped file's [stage] backlash_m > 0 selects the dead-zone law: it used to be stored with
    the law "none", so the gap changed nothing (found in review)."""
    import copy

    from gearjax import builders, config

    import warnings

    cfg = copy.deepcopy(config.load_preset("lin-parker-1999"))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # Table 1's radii are not kinematically consistent (warned)
        closed, _ = builders.lumped_stage_from_table(cfg)
        cfg["stage"]["backlash_m"] = 20e-6
        gap, _ = builders.lumped_stage_from_table(cfg)
        smooth, _ = builders.lumped_stage_from_table(cfg, backlash_law="smooth", backlash_sharpness=20.0)
    assert closed.meshes.backlash_law == "none" and gap.meshes.backlash_law == "deadzone"
    assert smooth.meshes.backlash_law == "smooth"
    np.testing.assert_allclose(np.asarray(gap.meshes.backlash), 20e-6)
