"""Study (a): radial support stiffness of the sun and the carrier of the sugar-mill reducer's
first stage (preset ``ngw3-sugar-mill``, stage I: 25/44/113 teeth, module 7 mm, 3 planets; Sun,
Wu, Yan & Zhao) minimising the smooth dynamic load-sharing coefficient of its sun–planet meshes,
under a stated pin-hole error: 20 µm tangential on planet 1 (the paper gives none; assumed).

The stage is built alone (its input torque and speed from the train's operating point,
600 kW at 1200 rpm; the train is statically determinate, so the stage's quasi-static loads are
those inside the train), sun and carrier floating radially with the variables as their supports
(log-scaled, 1e7–1e10 N/m, start 3e9 N/m — a stiff support of the order of the mesh stiffness — ζ = 0.02 bearing damping), mesh damping ζ = 0.05.
Dynamic objective through ``simulate(method="fixed")`` over the period-1 steady state: a
20-period transient, then one Newton-shooting iteration onto the periodic orbit (``shooting=1``;
the stage keeps contact, so the period map is affine and one iteration is exact to rounding),
with the default (periodic-orbit) gradient, reverse mode. A plain 100-period transient left the
window 7e-7 off the steady objective at the optimum and 3e-5 at a soft carrier, where the
periodic-orbit gradient then disagreed with the value it was the gradient of. Writes
``support_stiffness.json`` (config, version, history, optimum, the saved optimum re-simulated with
plain ``simulate``) and ``support_stiffness.png``.

The objective is multimodal, and its best optimum found has the carrier's support on its lower
bound, which Adam's sigmoid variables approach only asymptotically. ``--method newton`` runs
projected Newton in the bounds on the exact Hessian (:func:`optim.newton.box_newton`, at most 60
runs per start) from the study's start and then ``--starts`` random starts (default 8; ``--seed``, default 0),
and reports every local optimum it ends in.

Run: ``python -m optim.studies.support_stiffness --out out/study_a [--method newton]``
"""

from __future__ import annotations

from pathlib import Path

from optim.loop import optimise
from optim.specs import problem_from_spec

from ._common import figure, planet_peak_share, study_main, write

PIN_ERROR = 20e-6


def spec(start=(3e9, 3e9), n_transient: int = 20, shooting: int = 1):
    return {
        "train": "stage", "preset": "ngw3-sugar-mill", "stage": "I",
        "pin_errors": [[PIN_ERROR, 0.0], [0.0, 0.0], [0.0, 0.0]], "damping_ratio": 0.05,
        "variables": [{"path": "sun.radial_stiffness", "lower": 1e7, "upper": 1e10, "start": start[0]},
                      {"path": "carrier.radial_stiffness", "lower": 1e7, "upper": 1e10, "start": start[1]}],
        "objective": "dynamic_lsc",
        "simulate": {"method": "fixed", "n_transient": n_transient, "shooting": shooting, "n_periods": 2,
                     "saveat": "dense", "n_per_period": 16},
    }


def problem_variables():
    """The study's variables (with its start values)."""
    from optim.specs import _variables

    return _variables(spec())


def run(out: Path, steps: int = 15, learning_rate: float = 0.3, mode: str = "reverse", method: str = "adam",
        starts: int = 8, seed: int = 0) -> dict:
    """Adam (`steps`, `learning_rate`, `mode`) or, with ``method="newton"``, multi-start projected
    Newton (`starts` random starts after the study's, `seed`)."""
    from optim.loop import reproduce
    from optim.newton import box_newton

    problem = problem_from_spec(spec())
    if method == "newton":
        res = box_newton(problem, random_starts=starts, seed=seed)
    elif method == "adam":
        res = optimise(problem, steps=steps, learning_rate=learning_rate, mode=mode)
    else:
        raise ValueError(f"`method` must be 'adam' or 'newton', got {method!r}")
    path = res.save(out / "support_stiffness.json", problem)
    saved, again = reproduce(path)
    start = [v.start_ for v in problem.variables]
    best = [res.values[v.path] for v in problem.variables]
    before, after = planet_peak_share(problem, start), planet_peak_share(problem, best)
    fig = figure(out, "support_stiffness", res.history, before, after,
                 title="Stage I sun + carrier support: dynamic LSC"
                       + (f"\n{len(res.starts)}-start projected Newton in the bounds" if method == "newton" else ""))
    doc = {"initial_objective": res.initial_objective, "final_objective": res.objective,
           "reduction": res.initial_objective - res.objective, "values": res.values,
           "evaluations": res.evaluations, "resimulated_objective": again,
           "resimulation_error": abs(again - saved), "peak_share_before": before, "peak_share_after": after,
           "figure": str(fig), "result": str(path), "seconds": res.seconds, "method": res.method,
           "at_bounds": res.at_bounds}
    if method == "newton":
        doc["local_optima"] = [{"objective": s["objective"], "values": s["values"], "runs": s["runs"],
                                "at_bounds": s["at_bounds"]} for s in res.starts]
    write(out, "support_stiffness_summary", doc)
    print(f"dynamic LSC {res.initial_objective:.5f} → {res.objective:.5f} ({res.evaluations} evaluations); "
          f"re-simulated {again:.10f} (|Δ| = {abs(again - saved):.1e}); {res.values}")
    return doc


def _extra(ap):
    ap.add_argument("--method", choices=("adam", "newton"), default="adam",
                    help="adam (default; --steps, --learning-rate) or newton (multi-start projected Newton in the "
                         "bounds; --steps and --learning-rate unused)")
    ap.add_argument("--starts", type=int, default=8, help="newton: random starts after the study's (default 8)")
    ap.add_argument("--seed", type=int, default=0, help="newton: seed of the random starts (default 0)")
    return lambda a: {"method": a.method, "starts": a.starts, "seed": a.seed}


def main(argv=None):
    study_main(run, __doc__, out="out/study_a", steps=15, learning_rate=0.3, argv=argv, extra=_extra)


if __name__ == "__main__":
    main()
