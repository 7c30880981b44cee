"""Study (e): the robust version of study (a). Same stage, variables and stated pin-hole error
(20 µm tangential on planet 1), plus random pin-hole errors of every planet (tangential and
radial, uniform in ±10 µm, 6 Monte Carlo samples from ``PRNGKey(0)``), started from study (a)'s optimum
(a robust refinement of the nominal design; from (a)'s start if its result is missing, Adam step
0.05); the objective is the smooth 0.9-quantile of the dynamic load-sharing coefficient over the samples
(:func:`optim.objectives.smooth_quantile`). Compared with study (a)'s optimum under the *same*
samples. Writes ``robust_support.json`` and ``robust_support.png``.

Run: ``python -m optim.studies.robust_support --out out/study_e [--a-result out/study_a/support_stiffness.json]``
"""

from __future__ import annotations

import json
from pathlib import Path

from optim.loop import optimise
from optim.specs import problem_from_spec

from . import support_stiffness
from ._common import figure, planet_peak_share, study_main, write

ERRORS = {"tolerance": 10e-6, "n_samples": 6, "seed": 0, "statistic": "quantile", "p": 0.9}


def run(out: Path, steps: int = 8, learning_rate: float = 0.05, a_result: Path | None = None) -> dict:
    a = json.loads(Path(a_result).read_text()) if a_result is not None and Path(a_result).exists() else None
    start = None if a is None else (a["values"]["sun.radial_stiffness"], a["values"]["carrier.radial_stiffness"])
    sp = support_stiffness.spec() if start is None else support_stiffness.spec(start=start)
    sp["errors"] = ERRORS
    problem = problem_from_spec(sp)
    res = optimise(problem, steps=steps, learning_rate=learning_rate, mode="reverse")
    path = res.save(out / "robust_support.json", problem)
    doc = {"initial_quantile": res.initial_objective, "final_quantile": res.objective, "values": res.values,
           "evaluations": res.evaluations, "result": str(path), "errors": ERRORS}
    if a is not None:
        a_vals = [a["values"][v.path] for v in problem.variables]
        q_a = float(problem.value(a_vals))
        doc.update({"study_a_values": a["values"], "study_a_quantile_same_samples": q_a,
                    "robust_lower_by": q_a - res.objective})
    start = [v.start_ for v in support_stiffness.problem_variables()]
    best = [res.values[v.path] for v in problem.variables]
    nominal = problem_from_spec(support_stiffness.spec())
    fig = figure(out, "robust_support", res.history, planet_peak_share(nominal, start),
                 planet_peak_share(nominal, best), title="Stage I, robust: 0.9-quantile of dynamic LSC")
    doc["figure"] = str(fig)
    write(out, "robust_support_summary", doc)
    print(json.dumps({k: v for k, v in doc.items() if k != "errors"}, indent=1, default=str))
    return doc


def main(argv=None):
    def a_result(ap):
        ap.add_argument("--a-result", type=Path, default=Path("out/study_a/support_stiffness.json"),
                        help="study (a)'s saved result (its optimum is the start)")
        return lambda a: {"a_result": a.a_result}

    study_main(run, __doc__, out="out/study_e", steps=8, learning_rate=0.05, argv=argv, extra=a_result)


if __name__ == "__main__":
    main()
