"""Gradient-based (optax Adam, exact gradient through the solver) versus gradient-free (scipy
Nelder–Mead; Nelder & Mead 1965, bench-only) on study (a): the sun and carrier radial support
stiffness of the sugar-mill reducer's stage I minimising the smooth dynamic load-sharing
coefficient (:mod:`optim.studies.support_stiffness`).

Both work on the same unconstrained variables (log-sigmoid of the bounds) from the same start.
Counted: simulations (objective evaluations; a gradient evaluation counts as one simulation, its
measured cost relative to a forward run is reported alongside). Reported: Nelder–Mead's best
objective after `--nm-evals` simulations, and the number of simulations each method needs to
reach it (Adam's history is evaluated until it gets there or `--steps` runs out).

Run: ``python benchmarks/optim_baseline.py``; appends to ``benchmarks/RESULTS_optim.md`` and writes
``benchmarks/optim_baseline.json``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def main(argv=None):
    from scipy.optimize import minimize

    from optim.loop import optimise
    from optim.specs import problem_from_spec
    from optim.studies.support_stiffness import spec

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--nm-evals", type=int, default=60)
    ap.add_argument("--steps", type=int, default=25)
    ap.add_argument("--learning-rate", type=float, default=0.5)
    a = ap.parse_args(argv)

    problem = problem_from_spec(spec())
    f = jax.jit(problem.loss)
    z0 = problem.start()
    jax.block_until_ready(f(jnp.asarray(z0)))
    t = time.perf_counter()
    jax.block_until_ready(f(jnp.asarray(z0)))
    t_fwd = time.perf_counter() - t
    trace = []

    def fun(z):
        v = float(f(jnp.asarray(z)))
        trace.append(v)
        return v

    t = time.perf_counter()
    minimize(fun, z0, method="Nelder-Mead", options={"maxfev": a.nm_evals, "xatol": 1e-6, "fatol": 1e-9})
    t_nm = time.perf_counter() - t
    best_nm = min(trace)
    nm_reach = int(np.argmax(np.minimum.accumulate(trace) <= best_nm)) + 1

    vg = problem.value_and_grad("reverse")
    jax.block_until_ready(vg(jnp.asarray(z0)))
    t = time.perf_counter()
    jax.block_until_ready(vg(jnp.asarray(z0)))
    t_grad = time.perf_counter() - t
    import optax

    runs = []
    for lr, decay in ((a.learning_rate, 1.0), (a.learning_rate, 0.8), (a.learning_rate, 0.7), (0.3, 0.7)):
        opt = optax.adam(optax.exponential_decay(lr, 1, decay) if decay < 1 else lr)
        res = optimise(problem, steps=a.steps, optimizer=opt, mode="reverse", progress=False)
        objs = [h["objective"] for h in res.history]
        hit = [i for i, v in enumerate(objs) if v <= best_nm]
        runs.append({"learning_rate": lr, "decay_per_step": decay, "best": min(objs),
                     "simulations_to_nm_best": hit[0] + 1 if hit else None, "history": objs})
    def first(h, level):
        h = np.minimum.accumulate(np.asarray(h))
        return int(np.argmax(h <= level)) + 1 if np.any(h <= level) else None

    # looser targets: within δ of Nelder–Mead's best, for both methods
    tolerance_rows = []
    for d in (3e-5, 1e-4, 1e-3):
        tolerance_rows.append({"delta": d, "nm": first(trace, best_nm + d),
                               "adam": [first(r["history"], best_nm + d) for r in runs]})
    reach = [r["simulations_to_nm_best"] for r in runs if r["simulations_to_nm_best"]]
    adam_reach = min(reach) if reach else None
    doc = {"nm_best": best_nm, "nm_simulations_to_best": nm_reach, "nm_simulations": len(trace), "nm_seconds": t_nm,
           "adam_runs": runs, "forward_s": t_fwd, "gradient_s": t_grad, "gradient_cost_ratio": t_grad / t_fwd,
           "ratio_simulations_best_setting": (nm_reach / adam_reach) if adam_reach else None,
           "within_delta": tolerance_rows}
    (ROOT / "benchmarks" / "optim_baseline.json").write_text(json.dumps(doc, indent=2))
    print(json.dumps(doc, indent=1))
    lines = ["", "## Gradient-based vs gradient-free on study (a) (`python benchmarks/optim_baseline.py`, CPU)", "",
             f"Nelder–Mead (scipy, same unconstrained variables and start): best {best_nm:.6f} after {nm_reach} "
             f"simulations ({len(trace)} run). One forward simulation {t_fwd:.3f} s, one objective + gradient "
             f"{t_grad:.3f} s ({t_grad / t_fwd:.2f}×).", "",
             "| Adam step | decay per step | best objective | simulations to reach Nelder–Mead's best | ratio NM/Adam |",
             "|---|---|---|---|---|"]
    for r in runs:
        n = r["simulations_to_nm_best"]
        lines.append(f"| {r['learning_rate']} | {r['decay_per_step']} | {r['best']:.6f} | {n if n else 'not reached'} | "
                     f"{(nm_reach / n) if n else '–'} |")
    lines += ["", "Simulations to come within δ of Nelder–Mead's best (NM / each Adam setting above, in order):", "",
              "| δ | Nelder–Mead | Adam settings |", "|---|---|---|"]
    for t in tolerance_rows:
        lines.append(f"| {t['delta']:g} | {t['nm']} | {', '.join(str(x) for x in t['adam'])} |")
    with open(ROOT / "benchmarks" / "RESULTS_optim.md", "a") as fh:
        fh.write("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
