"""Gradients through the solver with the DEFAULT options match central finite differences.

Every variable kind of :mod:`optim.variables` — radial support stiffness of sun, ring and carrier,
mesh damping, clutch friction μ, the pin-hole error tolerance of a robust objective — on small
models in a period-1 regime, with ``simulate``'s default ``transient_gradient`` (no gradient
option given anywhere); a non-periodic start warns. Reference: central differences of the same
objective with a relative step of 1e-4 (truncation error O(h²)).
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import gearjax  # noqa: F401  (float64)
from gearjax import builders, solve
from gearjax.builders import Member
from gearjax.mesh_forms import HarmonicStiffness
from optim import objectives
from optim.problem import PinErrors, Problem
from optim.variables import Variable

# the problem's default run (a 20-period transient and one shooting step onto the period-1 orbit)
# with 8 samples per period
SIM = dict(n_per_period=8)


def small_stage(pin_error=20e-6):
    """Lumped 3-planet stage (masses and radii of the order of Lin & Parker 1999 Table 1), sun,
    ring and carrier floating radially, ring and carrier held torsionally, harmonic mesh stiffness, ζ = 0.05
    mesh damping, a tangential pin-hole error on planet 1."""
    pins = np.zeros((3, 2))
    pins[0, 0] = pin_error
    k = HarmonicStiffness(5e8, 1e8)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        m, _ = builders.planetary_stage(
            Member(mass=0.4, inertia_over_r2=0.39, base_radius=0.0386, teeth=24),
            Member(mass=2.35, inertia_over_r2=3.0, base_radius=0.1276, teeth=84, torsional_stiffness=1e9),
            Member(mass=5.43, inertia_over_r2=6.29, base_radius=0.0855, torsional_stiffness=1e9),
            Member(mass=0.66, inertia_over_r2=0.61, base_radius=0.0482, teeth=30, bearing_stiffness=1e8),
            n_planets=3, sun_mesh_stiffness=k, ring_mesh_stiffness=k, input_speed=300.0, input_torque=200.0,
            damping_ratio=0.05, pin_errors=pins, n_harmonics=1,
        )
    # radial support damping of the central members (ζ = 0.05 on a 1e8 N/m bearing)
    import equinox as eqx
    import jax.numpy as jnp

    c = np.asarray(m.damping).copy()
    for b, mass in (("sun", 0.4), ("ring", 2.35), ("carrier", 5.43)):
        for d in ("x", "y"):
            i = m.dof_labels.index(f"{b}.{d}")
            c[i, i] += 2 * 0.05 * np.sqrt(1e8 * mass)
    return eqx.tree_at(lambda mm: mm.damping, m, jnp.asarray(c))


def _fd(problem, x, i, rel=1e-4):
    """Central difference of the objective; the values come from the same compiled program as the
    gradient (its primal output), so the check costs no second compilation."""
    h = rel * x[i]
    xp, xm = list(x), list(x)
    xp[i] += h
    xm[i] -= h
    return (problem.physical_value_and_grad(xp)[0] - problem.physical_value_and_grad(xm)[0]) / (2 * h)


def _supported(m):
    """The stage on radial bearings (sun 5e7, ring 2e8, carrier 1e8 N/m)."""
    from optim.variables import apply_values, resolve

    vs = [Variable(f"{b}.radial_stiffness", 1e6, 1e9) for b in ("sun", "ring", "carrier")]
    import jax.numpy as jnp
    return apply_values(m, vs, resolve(m, vs), [jnp.asarray(5e7), jnp.asarray(2e8), jnp.asarray(1e8)])


@pytest.fixture(scope="module")
def stage():
    return small_stage()


def test_support_stiffness_and_mesh_damping_gradients_match_fd(stage):
    variables = [Variable("sun.radial_stiffness", 1e6, 1e9, start=5e7),
                 Variable("ring.radial_stiffness", 1e6, 1e9, start=2e8),
                 Variable("carrier.radial_stiffness", 1e6, 1e9, start=1e8),
                 Variable("sun-planet.damping", 10.0, 1e5, start=600.0)]
    prob = Problem(stage, variables, objectives.dynamic_lsc(), simulate=SIM)
    assert prob.mode() == "reverse"
    x = [v.start_ for v in variables]
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a period-1 response: no periodicity warning
        g = prob.physical_gradient(x)
    for i, v in enumerate(variables):
        # the damping derivative is small (objective change 1e-12 at a 1e-4 step): a larger step
        # keeps the difference above round-off
        fd = _fd(prob, x, i, rel=1e-4 if v.quantity != "damping" else 3e-3)
        print(f"{v.path}: grad {g[i]:.8e}  FD {fd:.8e}  rel {abs(g[i] - fd) / abs(fd):.1e}")
        assert g[i] == pytest.approx(fd, rel=1e-4, abs=0), v.path


def test_pin_error_tolerance_gradient_of_robust_objective_matches_fd(stage):
    variables = [Variable("pin_error.tolerance", 1e-6, 50e-6, start=10e-6)]
    stage = _supported(stage)
    prob = Problem(stage, variables, objectives.dynamic_lsc(), simulate=SIM,
                   errors=PinErrors(n_samples=3, statistic="quantile", p=0.8))
    assert prob.mode() == "forward"
    x = [10e-6]
    g = prob.physical_gradient(x)[0]
    fd = _fd(prob, x, 0)
    assert g > 0  # larger errors, worse sharing
    assert g == pytest.approx(fd, rel=1e-4, abs=0)


def test_clutch_mu_gradient_matches_fd():
    from gearjax import two_speed as ts

    p = ts.load_two_speed_preset().replace(load_from="clutch")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        m, _ = ts.two_speed(p, omega_h=0.6, backlash_law="smooth")
    variables = [Variable("clutch.mu", 0.05, 0.3, start=0.14)]
    prob = Problem(m, variables, objectives.vibration_amplitude("ring.u"),
                   simulate=SIM)
    x = [0.14]
    g = prob.physical_gradient(x)[0]
    fd = _fd(prob, x, 0)
    assert abs(fd) > 0  # μ changes the dynamics (the clutch torque sets the load)
    assert g == pytest.approx(fd, rel=1e-4, abs=0)


def test_non_periodic_start_warns(stage):
    """A one-period transient without the default shooting step is not the periodic orbit (one
    variable, forward mode: the warning comes from the periodic-orbit rule both modes go through)."""
    prob = Problem(stage, [Variable("carrier.radial_stiffness", 1e6, 1e9, start=1e8)],
                   objectives.dynamic_lsc(), simulate=dict(SIM, n_transient=1, shooting=0))
    with pytest.warns(UserWarning, match="not period-1"):
        prob.physical_gradient([1e8])


def test_default_gradient_with_shooting_is_the_derivative_of_the_shot_value(stage):
    """The problem's default run, a short transient + one shooting iteration: the periodic-orbit
    gradient equals the central difference of the same objective (no warning), and the value is
    that of a long transient."""
    m = _supported(stage)  # sun, ring and carrier on radial bearings
    var = [Variable("carrier.radial_stiffness", 1e6, 1e9, start=1e8)]
    prob = Problem(m, var, objectives.dynamic_lsc(), simulate=dict(n_per_period=8))
    sim = prob.simulate_options
    assert sim["shooting"] == 1 and sim["n_transient"] == 20  # the defaults
    x = [1e8]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        val, g = prob.physical_value_and_grad(x)
    h = 1e-4 * x[0]
    fd = (prob.physical_value_and_grad([x[0] + h])[0] - prob.physical_value_and_grad([x[0] - h])[0]) / (2 * h)
    assert g[0] == pytest.approx(fd, rel=1e-5, abs=0)
    # the value is the steady state's: a plain 400-period transient (forward run only)
    long = {**sim, "n_transient": 400, "shooting": 0}
    val_l = objectives.dynamic_lsc()(prob.designed(x), lambda mm, check=False: solve.simulate(mm, check=check, **long))
    assert val == pytest.approx(float(val_l), rel=1e-10)
