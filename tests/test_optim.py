"""optim: bounded design variables, gradient of the objective, and an optax run that improves it."""

import warnings

import jax
import numpy as np
import pytest

from gearjax import builders
from optim.design import Bounds, minimise
from optim.load_sharing import static_load_sharing_objective


@pytest.fixture(scope="module")
def problem():
    pins = np.zeros((3, 2))
    pins[0, 0] = 20e-6
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        model, info = builders.planetary_stage_from_geometry(
            z_sun=24, z_planet=30, z_ring=84, module=3e-3, face_width=0.03, n_planets=3,
            input_speed=300.0, input_torque=200.0, floating=("sun",), pin_errors=pins,
        )
    return static_load_sharing_objective(model, info, "sun", n_points=4)


def test_bounds_round_trip_and_errors():
    b = Bounds(1e6, 1e10, log=True)
    z = b.to_unconstrained(3e8)
    np.testing.assert_allclose(float(b.to_physical(z)), 3e8, rtol=1e-12)
    with pytest.raises(ValueError, match="inside"):
        b.to_unconstrained(1e11)
    with pytest.raises(ValueError, match="lower"):
        Bounds(0.0, 1.0, log=True)


def test_objective_gradient_matches_central_difference(problem):
    vg = jax.jit(jax.value_and_grad(lambda lk: problem({"k_sun": 10.0**lk})))  # one compilation
    g = float(vg(8.5)[1])
    h = 1e-4
    fd = (float(vg(8.5 + h)[0]) - float(vg(8.5 - h)[0])) / (2 * h)
    assert g > 0  # stiffer sun support → worse sharing
    np.testing.assert_allclose(g, fd, rtol=1e-4)


def test_minimise_softens_the_sun_support_and_improves_sharing(problem, capsys):
    res = minimise(problem, {"k_sun": 1e9}, {"k_sun": Bounds(1e5, 1e10, log=True)}, steps=15,
                   learning_rate=0.5)
    first, best = res.history[0], res.objective
    assert first["objective"] > 1.04  # a stiff sun cannot compensate the pin-hole error
    assert best < first["objective"] - 0.03
    assert res.design["k_sun"] < 1e9
    assert "[optim] step" in capsys.readouterr().out  # progress is shown


# ------------------------------------------------------------------ declarative problems (optim.problem)
import jax.numpy as jnp  # noqa: E402
import optax  # noqa: E402

from optim import objectives as objs  # noqa: E402
from optim.loop import multistart, optimise  # noqa: E402
from optim.problem import Problem  # noqa: E402
from optim.variables import OptimisationInputError, Variable  # noqa: E402


@pytest.fixture(scope="module")
def small():
    from test_gradients import small_stage

    return small_stage()


def _kvars(start=(5e7, 1e8)):
    return [Variable("sun.radial_stiffness", 1e6, 1e9, start=start[0]),
            Variable("carrier.radial_stiffness", 1e6, 1e9, start=start[1])]


def test_bad_input_errors_name_the_item(small):
    with pytest.raises(OptimisationInputError, match=r"'planet\.radial_stiffness'.*unknown member 'planet'"):
        Problem(small, [Variable("planet.radial_stiffness", 1e6, 1e9)], objs.static_lsc())
    with pytest.raises(OptimisationInputError, match="unknown quantity 'stiffnes'"):
        Variable("sun.stiffnes", 1e6, 1e9)
    with pytest.raises(OptimisationInputError, match=r"'sun\.radial_stiffness'.*reversed.*lower 1e\+09 must be < upper 1e\+06"):
        Variable("sun.radial_stiffness", 1e9, 1e6)
    with pytest.raises(OptimisationInputError, match=r"start 2e\+09 must lie strictly inside its bounds"):
        Variable("sun.radial_stiffness", 1e6, 1e9, start=2e9)
    with pytest.raises(OptimisationInputError, match="unknown clutch"):
        Problem(small, [Variable("clutch.mu", 0.05, 0.3)], objs.static_lsc())

    def nan_grad(model, run):  # finite value, NaN derivative: sqrt at 0 times a zero inner slope
        return jnp.sqrt(jnp.abs(model.stiffness[0, 0] - jax.lax.stop_gradient(model.stiffness[0, 0]))) + 1.0

    prob = Problem(small, _kvars(), nan_grad, simulate=dict(method="adaptive"))
    with pytest.raises(OptimisationInputError, match=r"non-finite gradient with respect to \['sun\.radial_stiffness'"):
        optimise(prob, steps=1, progress=False)


def test_misspelt_simulate_key_of_a_spec_is_refused():
    from optim.specs import problem_from_spec
    from optim.studies.support_stiffness import spec

    sp = spec()
    sp["simulate"]["n_transeint"] = 50
    with pytest.raises(OptimisationInputError, match=r"unknown key 'n_transeint'.*valid: .*n_transient"):
        problem_from_spec(sp)


def test_an_optimum_at_a_bound_is_reported_and_warned(small):
    """An objective that falls towards the lower bound (log of the sun's support stiffness, no
    simulation) ends pinned there with a warning; an interior optimum is not reported."""
    from optim.loop import pinned_at_bounds

    i = small.dof_labels.index("sun.x")
    var = [Variable("sun.radial_stiffness", 1e6, 1e9, start=3e6)]

    def falling(model, run):
        return jnp.log(model.stiffness[i, i])

    prob = Problem(small, var, falling)
    with pytest.warns(UserWarning, match=r"sun\.radial_stiffness at its lower bound 1e\+06"):
        res = optimise(prob, steps=40, learning_rate=0.5, progress=False)
    assert res.at_bounds == {"sun.radial_stiffness": "lower"}
    assert res.values["sun.radial_stiffness"] < 1e6 * 10 ** (3 * 1e-2)

    def bowl(model, run):
        return (jnp.log(model.stiffness[i, i]) - jnp.log(3e7)) ** 2

    prob = Problem(small, var, bowl)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        res = optimise(prob, steps=60, learning_rate=0.3, progress=False)
    assert res.at_bounds == {}
    assert res.values["sun.radial_stiffness"] == pytest.approx(3e7, rel=1e-2)
    # the rule itself: inside the band but the gradient points inwards → not pinned
    assert pinned_at_bounds(prob, np.array([-8.0]), np.array([-1.0])) == {}
    assert pinned_at_bounds(prob, np.array([8.0]), np.array([-1.0])) == {"sun.radial_stiffness": "upper"}


def test_bounds_reparameterisation_round_trip():
    v = Variable("sun.radial_stiffness", 1e6, 1e10, start=3e8)
    assert v.scale_ == "log"
    np.testing.assert_allclose(float(v.to_physical(v.to_unconstrained())), 3e8, rtol=1e-12)
    assert float(v.to_physical(-40.0)) == pytest.approx(1e6, rel=1e-12)
    assert float(v.to_physical(40.0)) == pytest.approx(1e10, rel=1e-12)
    assert 1e6 < float(v.to_physical(-5.0)) and float(v.to_physical(5.0)) < 1e10
    m = Variable("clutch.mu", 0.11, 0.17)
    assert m.scale_ == "sigmoid" and m.start_ == pytest.approx(0.14)
    assert Variable.parse("sun.radial_stiffness=2e8:1e6:1e10").start_ == 2e8


def test_multistart_vmap_equals_one_by_one(small):
    """vmap over starts gives the iterates of the starts run one by one. Objective: a known
    quadratic in log stiffness, minimum at (3e7, 2e8), read from the designed model's K_s."""
    i, j = small.dof_labels.index("sun.x"), small.dof_labels.index("carrier.x")
    ks, kc = float(small.stiffness[i, i]), float(small.stiffness[j, j])  # before the variables

    def bowl(model, run):
        del run
        return jnp.log((model.stiffness[i, i] - ks) / 3e7) ** 2 + jnp.log((model.stiffness[j, j] - kc) / 2e8) ** 2

    prob = Problem(small, _kvars(), bowl, simulate=dict(method="adaptive"))
    starts = np.array([[5e7, 1e8], [5e8, 2e7], [2e6, 8e8]])
    many = multistart(prob, starts, steps=30, optimizer=optax.adam(0.3))
    for row, m in zip(starts, many):
        one = optimise(prob, steps=30, optimizer=optax.adam(0.3), start=row, progress=False, mode="reverse")
        assert [h["objective"] for h in m.history] == pytest.approx([h["objective"] for h in one.history], rel=1e-9, abs=1e-14)
        for k in one.values:
            assert m.values[k] == pytest.approx(one.values[k], rel=1e-9)
        assert one.objective < 0.05 * one.initial_objective


def test_default_run_takes_a_shooting_step_where_simulate_has_one(small):
    """The problem's default run ends its transient with one shooting step onto the period-1 orbit;
    the step is dropped where ``simulate`` has none, unless asked for (then simulate refuses it)."""
    var = _kvars()
    assert Problem(small, var, objs.dynamic_lsc()).simulate_options["shooting"] == 1
    assert Problem(small, var, objs.dynamic_lsc(), simulate=dict(shooting=0)).simulate_options["shooting"] == 0
    for sim in (dict(method="adaptive"), dict(saveat=[0.5, 0.6]), dict(transient_gradient="full")):
        assert "shooting" not in Problem(small, var, objs.dynamic_lsc(), simulate=sim).simulate_options, sim
    asked = Problem(small, var, objs.dynamic_lsc(), simulate=dict(method="adaptive", shooting=1))
    with pytest.raises(ValueError, match="`shooting` is implemented on the fixed-step path"):
        asked.value([5e7, 1e8])


def test_optimum_resimulates_with_plain_simulate_and_saves(small, tmp_path):
    prob = Problem(small, _kvars(), objs.dynamic_lsc(), simulate=dict(n_per_period=8))  # default run
    res = optimise(prob, steps=1, learning_rate=0.3, progress=False)
    again = prob.resimulate([res.values[v.path] for v in prob.variables])
    assert again == pytest.approx(res.objective, abs=1e-6)
    doc = __import__("json").loads(res.save(tmp_path / "r.json", prob).read_text())
    assert doc["gearjax_version"] and doc["problem"]["variables"][0]["path"] == "sun.radial_stiffness"
    assert doc["problem"]["simulate"]["steps_per_period"] == prob.simulate_options["steps_per_period"]


def test_cli_optimise_json_and_its_saved_optimum_resimulates(capsys, tmp_path):
    """`gearjax optimise ... --json` (one Adam step on the carrier support of the sugar-mill stage I;
    the quasi-static objective keeps the test short, the path through spec, problem, loop and save
    is the dynamic one's): the JSON contract, the default simulate options saved with the result,
    and the saved optimum re-evaluated from its config gives the reported objective."""
    import json

    from gearjax.cli import main
    from optim.loop import reproduce

    rc = main(["optimise", "--preset", "ngw3-sugar-mill", "--stage", "I", "--vars",
               "carrier.radial_stiffness=3e9:1e7:1e10", "--objective", "static_lsc", "--steps", "1",
               "--out", str(tmp_path / "o"), "--json"])
    assert rc == 0
    doc = json.loads(capsys.readouterr().out)
    assert set(doc) >= {"initial_objective", "final_objective", "variables", "evaluations", "at_bounds", "result"}
    assert doc["evaluations"] == 2 and doc["final_objective"] <= doc["initial_objective"]
    saved = json.loads(open(doc["result"]).read())
    assert saved["problem"]["spec"]["simulate"]["shooting"] == 1
    obj, again = reproduce(doc["result"])
    assert obj == doc["final_objective"] and again == pytest.approx(obj, rel=1e-12)


def test_cli_optimise_newton_multistart_saves_every_start_and_resimulates(capsys, tmp_path):
    """`gearjax optimise --method newton --starts 2` on the quasi-static objective of the carrier
    support (the path through spec, problem, box_newton and save is the dynamic one's): three starts
    run to their own stopping rule, the best is reported and saved with every start, and the saved
    optimum re-evaluated from its config gives the reported objective; the same with Adam, whose
    starts run together under vmap."""
    import json

    from gearjax.cli import main
    from optim.loop import reproduce

    rc = main(["optimise", "--preset", "ngw3-sugar-mill", "--stage", "I", "--vars",
               "carrier.radial_stiffness=3e9:1e7:1e10", "--objective", "static_lsc", "--method", "newton",
               "--starts", "2", "--steps", "6", "--out", str(tmp_path / "o"), "--json"])
    assert rc == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["method"] == "projected-newton" and len(doc["starts"]) == 3
    assert doc["final_objective"] == min(s["objective"] for s in doc["starts"]) <= doc["initial_objective"]
    assert doc["evaluations"] == sum(s["runs"] for s in doc["starts"]) and all(s["runs"] <= 6 for s in doc["starts"])
    saved = json.loads(open(doc["result"]).read())
    assert saved["method"] == "projected-newton" and len(saved["starts"]) == 3
    obj, again = reproduce(doc["result"])
    assert obj == doc["final_objective"] and again == pytest.approx(obj, rel=1e-12)
    # Adam from the same three starts, together under vmap: the best of them is kept and saved
    rc = main(["optimise", "--preset", "ngw3-sugar-mill", "--stage", "I", "--vars",
               "carrier.radial_stiffness=3e9:1e7:1e10", "--objective", "static_lsc", "--starts", "2", "--steps", "2",
               "--out", str(tmp_path / "a"), "--json"])
    assert rc == 0
    adam = json.loads(capsys.readouterr().out)
    assert adam["method"] == "adam" and len(adam["starts"]) == 3 and adam["evaluations"] == 9
    assert adam["final_objective"] == min(s["objective"] for s in adam["starts"])
    assert [s["values"] for s in adam["starts"]][1:] != [s["values"] for s in doc["starts"]][1:]  # own optima
    assert adam["initial_objective"] == pytest.approx(doc["initial_objective"], rel=1e-12)  # the same first start
    obj, again = reproduce(adam["result"])
    assert again == pytest.approx(obj, rel=1e-12)


def test_cli_optimise_bad_variables_are_one_line_errors(capsys, tmp_path):
    from gearjax.cli import main

    rc = main(["optimise", "--preset", "ngw3-sugar-mill", "--vars", "sun.radial_stiffness=1e9:1e6",
               "--steps", "1", "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert rc == 2 and "sun.radial_stiffness" in err and "reversed" in err
    rc = main(["optimise", "--preset", "ngw3-sugar-mill", "--vars", "sun.radial_stiffness=1e8:1e6:1e10",
               "--objective", "nope", "--out", str(tmp_path / "o")])
    assert rc == 2 and "--objective" in capsys.readouterr().err
