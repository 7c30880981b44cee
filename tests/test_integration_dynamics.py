"""Dynamic load sharing end to end, and gradients through the dynamic solver."""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from test_dynamics import make_floating_sun_stage, make_torsional_stage

import gearjax  # noqa: F401  (float64)
from gearjax.analysis import load_sharing
from gearjax.solve import fixed_step_count, simulate
from gearjax.static import static_load_sharing


FS = 2000.0


@pytest.mark.parametrize("method", ["fixed", "adaptive"])
def test_equal_planets_dynamic_load_sharing_is_one(method):
    model = make_torsional_stage(k_var=0.3, torque_force=FS)
    r = simulate(model, n_transient=10, n_periods=3, saveat="dense", n_per_period=16, method=method)
    ls = load_sharing(model, r.mesh_force)
    np.testing.assert_allclose(np.asarray(ls.curve), 1.0, atol=1e-8)
    # the dynamic forces do fluctuate (mesh stiffness variation), so this is not trivial
    assert float(jnp.std(r.mesh_force[:, 0])) > 1e-3 * FS


def test_pinhole_error_dynamic_load_sharing_above_one():
    model = make_torsional_stage(k_var=0.2, pinhole=5e-6, torque_force=FS)
    r = simulate(model, n_transient=10, n_periods=3, saveat="dense", n_per_period=16, method="fixed")
    ls = load_sharing(model, r.mesh_force)
    _, ls_static = static_load_sharing(model, n_points=16)
    assert float(ls.max) > 1.05 and float(ls.mean) > 1.05
    # the dynamic mean sits near the quasi-static value below resonance
    assert abs(float(ls.mean) - float(ls_static.mean)) < 0.1 * float(ls_static.mean)


def test_floating_sun_improves_dynamic_load_sharing():
    """Peng & Wu (2014): a softer radial support of the central member improves load sharing."""
    vals = []
    for k_sb in (0.0, 5e7, 1e9):
        m = make_floating_sun_stage(k_sb=k_sb, pinhole=8e-6, k_var=0.2, torque_force=FS)
        r = simulate(m, n_transient=20, n_periods=3, saveat="dense", n_per_period=16, method="fixed")
        vals.append(float(load_sharing(m, r.mesh_force).mean))
    assert vals[0] < vals[1] < vals[2]
    assert vals[0] < 1.02  # nearly equal sharing with a free sun


@pytest.fixture(scope="module")
def grad_problem():
    base = make_floating_sun_stage(k_sb=5e7, pinhole=8e-6, k_var=0.2, torque_force=FS)
    kdiag = jnp.diag(jnp.array([1.0, 1.0, 0, 0, 0, 0]))
    sp = fixed_step_count(base, n_per_period=16)

    def objective(k_sb, transient_gradient="periodic", method="fixed", n_periods=4, **kw):
        m = eqx.tree_at(lambda x: x.stiffness, base, k_sb * kdiag)  # sun radial bearing [N/m]
        r = simulate(m, n_transient=40, n_periods=n_periods, saveat="dense", n_per_period=16,
                     method=method, steps_per_period=sp if method == "fixed" else None,
                     transient_gradient=transient_gradient, **kw)
        return load_sharing(m, r.mesh_force, temperature=0.01).smooth_mean

    return objective, 5e7


def test_grad_smooth_load_sharing_adaptive_matches_fd(grad_problem):
    f, k0 = grad_problem
    # one compiled program; the central difference (step 1e-3 k0) uses its primal output
    vg = jax.jit(jax.value_and_grad(lambda k: f(k, method="adaptive", rtol=1e-10, atol=1e-12)))
    h = 1e-3 * k0
    fd = (float(vg(jnp.asarray(k0 + h))[0]) - float(vg(jnp.asarray(k0 - h))[0])) / (2 * h)
    g = float(vg(jnp.asarray(k0))[1])
    assert abs(g - fd) / abs(fd) < 1e-4



def test_periodic_orbit_rule_second_derivatives_are_exact():
    """The periodic-orbit derivative rule (implicit function theorem on the period map) is exact
    to second order, in forward-over-forward and forward-over-reverse (what Newton methods use):
    on the map P(y, θ) = a(θ) y + b(θ) the fixed point is y* = b/(1 − a) in closed form. The
    rule's primal output must carry dy*/dθ to the outer derivative: returning the (stopped)
    start instead gave about half the Hessian on the sugar-mill study and an asymmetric one."""
    from gearjax.solve import _orbit_start_jvp

    def parts(th):
        a = jnp.stack([0.5 * jnp.tanh(th[0]), 0.3 * jnp.cos(th[1])])
        b = jnp.stack([jnp.sin(th[1]) + th[0] ** 2, th[0] * th[1]])
        return a, b

    def exact(th):
        a, b = parts(th)
        return b / (1.0 - a)

    def period_map(y, th):
        a, b = parts(th)
        return a * y + b

    def through_rule(th):
        return _orbit_start_jvp(period_map, jax.lax.stop_gradient(exact(th)), th)

    def objective(fy):
        return lambda th: jnp.sum(fy(th) ** 3) + fy(th)[0] * fy(th)[1]

    th0 = jnp.array([0.7, -0.4])
    np.testing.assert_allclose(jax.jit(jax.jacrev(through_rule))(th0), jax.jacfwd(exact)(th0), rtol=1e-12)
    h_ref = jax.hessian(objective(exact))(th0)
    for hess in (jax.jacfwd(jax.jacfwd(objective(through_rule))), jax.jacfwd(jax.grad(objective(through_rule)))):
        np.testing.assert_allclose(jax.jit(hess)(th0), h_ref, rtol=1e-12)
