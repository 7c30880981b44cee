"""optim.newton: projected Newton in the bounds reaches an optimum on a bound exactly, an interior one
quadratically, and refuses bad input by name."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from optim.newton import box_newton, projected_newton, random_fractions
from optim.problem import Problem
from optim.variables import OptimisationInputError, Variable


def _vgh(f):
    return jax.jit(lambda x: (f(x), jax.grad(f)(x), jax.hessian(f)(x)))


def _rosenbrock(x):
    return (1.0 - x[0]) ** 2 + 100.0 * (x[1] - x[0] ** 2) ** 2


def test_bounded_rosenbrock_ends_on_its_bound_with_the_kkt_point():
    # x₀ ≤ 0.5 binds: min over x₁ of 100 (x₁ − x₀²)² gives x₁ = x₀² and f = (1 − x₀)², least at x₀ = 0.5
    res = projected_newton(_vgh(_rosenbrock), np.array([-1.2, 1.0]), lower=[-2.0, -2.0], upper=[0.5, 2.0])
    np.testing.assert_allclose(res.x, [0.5, 0.25], rtol=0, atol=1e-12)
    assert res.objective == pytest.approx(0.25, abs=1e-14) and res.active == [0]
    # the interior optimum (1, 1), quadratically: the last accepted steps square the error
    res = projected_newton(_vgh(_rosenbrock), np.array([-1.2, 1.0]), lower=-2.0, upper=2.0)
    np.testing.assert_allclose(res.x, [1.0, 1.0], atol=1e-9)
    err = [np.linalg.norm(np.asarray(h["x"]) - 1.0) for h in res.history if h["accepted"]]
    tail = [e for e in err if 1e-13 < e < 2e-3]
    assert len(tail) >= 3 and all(b < 50.0 * a ** 2 for a, b in zip(tail, tail[1:]))


def test_quadratic_with_its_minimum_at_a_corner():
    # f = ½(x₀ − 2)² + 3/2 (x₁ + 1)² + ½ x₀x₁ on [0, 1]²: the KKT point is the corner (1, 0)
    # (∂f/∂x₀ = −1 < 0 at the upper bound, ∂f/∂x₁ = 3.5 > 0 at the lower), f = 2
    def q(x):
        return 0.5 * (x[0] - 2.0) ** 2 + 1.5 * (x[1] + 1.0) ** 2 + 0.5 * x[0] * x[1]

    res = projected_newton(_vgh(q), np.array([0.3, 0.4]))
    np.testing.assert_array_equal(res.x, [1.0, 0.0])
    assert res.objective == 2.0 and res.active == [0, 1] and res.runs <= 3


def test_bad_input_is_named():
    vgh = _vgh(_rosenbrock)
    with pytest.raises(OptimisationInputError, match="start .* inside the box"):
        projected_newton(vgh, np.array([1.5, 0.5]))
    with pytest.raises(OptimisationInputError, match="lower bound must be below its upper"):
        projected_newton(vgh, np.array([0.5, 0.5]), lower=[0.0, 1.0], upper=[1.0, 0.5])
    with pytest.raises(OptimisationInputError, match="non-finite objective"):
        projected_newton(_vgh(lambda x: jnp.log(x[0] - 0.5) + x[1]), np.array([0.2, 0.5]))


def test_box_newton_on_a_problem_puts_a_falling_variable_on_its_bound(small_model):
    """Objective log k_sun + (log k_carrier − log 3e7)² of the support stiffnesses (no simulation;
    each is its member's diagonal stiffness less the base model's, the variable adding to it): the sun
    ends exactly on its lower bound, the carrier at 3e7 N/m, in a few runs."""
    i = small_model.dof_labels.index("sun.x")
    j = small_model.dof_labels.index("carrier.x")
    base_i, base_j = float(small_model.stiffness[i, i]), float(small_model.stiffness[j, j])
    variables = [Variable("sun.radial_stiffness", 1e6, 1e9, start=3e7),
                 Variable("carrier.radial_stiffness", 1e6, 1e9, start=2e6)]

    def objective(model, run):
        k_sun, k_carrier = model.stiffness[i, i] - base_i, model.stiffness[j, j] - base_j
        return jnp.log(k_sun) + (jnp.log(k_carrier) - jnp.log(3e7)) ** 2

    prob = Problem(small_model, variables, objective)
    out = box_newton(prob, progress=False)
    assert out.values["sun.radial_stiffness"] == pytest.approx(1e6, rel=1e-12)
    assert out.values["carrier.radial_stiffness"] == pytest.approx(3e7, rel=1e-9)
    assert out.at_bounds == {"sun.radial_stiffness": "lower"}
    assert out.evaluations <= 4 and out.method == "projected-newton"
    with pytest.raises(OptimisationInputError, match=r"'sun\.radial_stiffness'.*must lie inside its bounds"):
        box_newton(prob, [2e9, 1e7])


def test_box_newton_multistart_keeps_the_best_basin_and_saves_every_start(small_model, tmp_path):
    """Two basins in t = ln(k_carrier / 3e7): (t² − 1)² + 0.3 t has local minima near t = +0.96
    (the start's side) and t = −1.04 (lower by about 0.6, found from a random start), each reached
    to its stationary point; the best is reported, with one summary per start, and saved."""
    import json

    j = small_model.dof_labels.index("carrier.x")
    base = float(small_model.stiffness[j, j])

    def objective(model, run):
        t = jnp.log((model.stiffness[j, j] - base) / 3e7)
        return (t ** 2 - 1.0) ** 2 + 0.3 * t

    prob = Problem(small_model, [Variable("carrier.radial_stiffness", 1e6, 1e9, start=1e8)], objective)
    one = box_newton(prob, progress=False)
    many = box_newton(prob, random_starts=4, seed=0, progress=False)
    roots = np.roots([4.0, 0.0, -4.0, 0.3])  # f'(t) = 4t³ − 4t + 0.3
    t_low, t_high = float(np.min(roots.real)), float(np.max(roots.real))

    def t(run):
        return np.log(run.values["carrier.radial_stiffness"] / 3e7)

    assert t(one) == pytest.approx(t_high, abs=1e-8)
    assert t(many) == pytest.approx(t_low, abs=1e-8)
    assert many.objective == pytest.approx((t_low ** 2 - 1) ** 2 + 0.3 * t_low, abs=1e-12)
    assert len(many.starts) == 5 and many.starts[0]["objective"] == pytest.approx(one.objective, abs=1e-14)
    assert many.evaluations == sum(s["runs"] for s in many.starts) == len(many.history)
    assert [h["start"] for h in many.history] == sorted(h["start"] for h in many.history)
    doc = json.loads(many.save(tmp_path / "r.json", prob).read_text())
    assert doc["method"] == "projected-newton" and len(doc["starts"]) == 5
    u = random_fractions(1, 4, seed=0)
    assert np.all((u >= 0.05) & (u <= 0.95)) and np.array_equal(u, random_fractions(1, 4, seed=0))
    with pytest.raises(OptimisationInputError, match="count"):
        random_fractions(1, -1)


@pytest.fixture(scope="module")
def small_model():
    from test_gradients import small_stage

    return small_stage()
