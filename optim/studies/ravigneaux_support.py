"""Study (d): radial support stiffness of the two suns of the Ravigneaux set (preset
``ravigneaux-14ftm20``; Peng & Wu, AGMA 14FTM20) minimising the weighted smooth dynamic
load-sharing coefficient of its two sun–planet families (s1-a and s2-b, weight 1 each), with the
preset's pin-hole errors.

The compound builder (:func:`gearjax.compound.ravigneaux`) is not differentiable in its inputs
(it converts numbers to floats while building), so the set is built once with both suns floating
radially (``radial_stiffness`` 0 for s1 and s2) and the variables ``s1.radial_stiffness`` and
``s2.radial_stiffness`` are applied to the assembled model's leaves (``eqx.tree_at`` on K_s and
C_s, :mod:`optim.variables`). Writes ``ravigneaux_support.json`` and ``ravigneaux_support.png``.

Run: ``python -m optim.studies.ravigneaux_support --out out/study_d``
"""

from __future__ import annotations

import warnings
from pathlib import Path

from optim.loop import optimise
from optim.objectives import dynamic_lsc
from optim.problem import Problem
from optim.variables import Variable

from ._common import report, study_main


def build():
    from gearjax import compound

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        p = compound.load_ravigneaux_params(errors=True)
        rs = dict(p.radial_stiffness)
        start = {k: float(rs.get(k, 1e8)) or 1e8 for k in ("s1", "s2")}
        rs.update({"s1": 0.0, "s2": 0.0})
        model, info = compound.ravigneaux(p.replace(radial_stiffness=rs))
    return model, info, start


def run(out: Path, steps: int = 8, learning_rate: float = 0.3) -> dict:
    model, info, start = build()
    variables = [Variable("s1.radial_stiffness", 1e7, 1e10, start=start["s1"]),
                 Variable("s2.radial_stiffness", 1e7, 1e10, start=start["s2"])]
    objective = dynamic_lsc(groups=[("s1-a", 1.0), ("s2-b", 1.0)])
    problem = Problem(model, variables, objective,
                      simulate=dict(method="fixed", n_transient=60, n_periods=2, saveat="dense", n_per_period=16),
                      spec={"train": "ravigneaux", "preset": "ravigneaux-14ftm20", "floating": ["s1", "s2"]})
    res = optimise(problem, steps=steps, learning_rate=learning_rate, mode="reverse")
    path = res.save(out / "ravigneaux_support.json", problem)
    doc = {"initial_objective": res.initial_objective, "final_objective": res.objective, "values": res.values,
           "start": start, "evaluations": res.evaluations, "result": str(path)}
    return report(out, "ravigneaux_support", doc, res.history, title="Ravigneaux suns' support: LSC(s1-a) + LSC(s2-b)")


def main(argv=None):
    study_main(run, __doc__, out="out/study_d", steps=8, learning_rate=0.3, argv=argv)


if __name__ == "__main__":
    main()
