"""Study (c): the two-speed transmission's clutch friction coefficient μ minimising the ring's
vibration amplitude over a band of ω_h (the paper "Research on nonlinear dynamic characteristics
of high-speed gear in two-speed transmission system", Table 1 train; its μ range 0.11–0.17).

μ must act on the dynamics: with the preset's ``load_from="sun_force"`` the clamp force is solved
from μ so the clutch torque — and every load — is independent of μ. Here the clamp force is
Table 1's F_cl (``load_from="clutch"``), so the slipping torque T_cl = (2/3) μ n F_n (R_o³ −
R_i³)/(R_o² − R_i²) (the paper's eq 6) sets the carrier torque and hence the sun and ring loads,
∝ μ. Variable ``clutch.mu`` (μ_d, μ_s scaled with it; bounds 0.05–0.3, start 0.14), smooth
backlash law (differentiable), objective √2·RMS of the ring's vibratory rotation u = r θ [m],
mean over ω_h ∈ `band`. Writes ``clutch_friction.json`` and ``clutch_friction.png``.

Run: ``python -m optim.studies.clutch_friction --out out/study_c``
"""

from __future__ import annotations

from pathlib import Path

from optim.loop import optimise
from optim.specs import problem_from_spec

from ._common import report, study_main

BAND = (0.5, 0.7, 0.9)
PAPER_RANGE = (0.11, 0.17)


def spec(band=BAND):
    return {"train": "two-speed", "omega_h": list(band), "load_from": "clutch", "backlash_law": "smooth",
            "variables": [{"path": "clutch.mu", "lower": 0.05, "upper": 0.3, "start": 0.14}],
            "objective": {"name": "vibration_amplitude", "dof": "ring.u"},
            "simulate": {"method": "fixed", "n_transient": 400, "n_periods": 2, "saveat": "dense", "n_per_period": 8}}


def run(out: Path, steps: int = 10, learning_rate: float = 0.3) -> dict:
    problem = problem_from_spec(spec())
    res = optimise(problem, steps=steps, learning_rate=learning_rate)
    path = res.save(out / "clutch_friction.json", problem)
    mu = res.values["clutch.mu"]
    inside = PAPER_RANGE[0] <= mu <= PAPER_RANGE[1]
    doc = {"initial_objective_m": res.initial_objective, "final_objective_m": res.objective, "mu": mu,
           "inside_paper_range": inside, "paper_range": PAPER_RANGE, "band_omega_h": BAND,
           "evaluations": res.evaluations, "result": str(path),
           "why": None if inside else (
               "the loads scale with μ when the clamp force is fixed, and the ring's vibration grows with the "
               "load, so the amplitude falls monotonically with μ and the optimum sits on the lower bound: a "
               "smaller μ transmits less torque. A load-normalised objective (amplitude per unit ring torque) or "
               "a torque-capacity constraint T_cl ≥ T_required would be needed to give an interior optimum.")}
    return report(out, "clutch_friction", doc, res.history, title="two-speed clutch μ: ring vibration",
                  ylabel="ring amplitude [m]")


def main(argv=None):
    study_main(run, __doc__, out="out/study_c", steps=10, learning_rate=0.3, argv=argv)


if __name__ == "__main__":
    main()
