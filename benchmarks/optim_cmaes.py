"""CMA-ES as the gradient-free baseline on study (a), next to Nelder–Mead (benchmarks/optim_baseline.py).

Study (a): sun and carrier radial support stiffness of the sugar-mill reducer's stage I minimising
the smooth dynamic load-sharing coefficient (:mod:`optim.studies.support_stiffness`), on the same
unconstrained variables and from the same start as the other methods.

- CMA-ES (Hansen & Ostermeier 2001; Hansen 2016, "The CMA Evolution Strategy: A Tutorial";
  the `cma` package, a bench-only extra) with its default population (4 + ⌊3 ln n⌋ = 6 for n = 2),
  initial step `--sigma0` in the unconstrained variables, stopped at ``tolx`` 1e-9 / ``tolfun``
  1e-12; stochastic, so it is run for `--repeats` random-generator values and reported per run.
- trust-region Newton (scipy ``trust-krylov``) on the exact gradient and Hessian through the solver
  (:meth:`optim.problem.Problem.value_grad_hessian`), the best method of optim_baseline.py.

- multi-start trust-krylov: the study's start, then the random starts of optim_baseline.py
  (log-uniform in the bounds, numpy ``default_rng(0)``), each run to its own convergence, one after
  the other; its runs are counted cumulatively over the starts (a global search with local
  gradient methods).
- box-constrained projected Newton (:func:`optim.newton.projected_newton`, Bertsekas 1982) on the
  exact gradient and Hessian in the bounded coordinates (fraction of each variable's log range),
  which reaches an optimum on a bound exactly where the sigmoid variables only approach it: from
  the study's start, and multi-start over the same starts in the same order. Because a multi-start
  count depends on the order of the starts, it is also reported as the median and the 90th
  percentile over 2000 random orders of the same nine starts.

Counted: solver runs (one per objective evaluation for CMA-ES; one per new point, with gradient and
Hessian, for trust-krylov). Reported per CMA-ES run: its best, the runs it needed to come within δ
of that best, and the runs trust-krylov needs from the study's start for the same (if it gets there:
the objective is multimodal, and CMA-ES may find another basin), and the cumulative runs of the
multi-start trust-krylov.

Run: ``python benchmarks/optim_cmaes.py``; writes ``benchmarks/optim_cmaes.json`` and appends a
section to ``benchmarks/RESULTS_optim.md``.
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from optim_baseline import (  # noqa: E402  (the same starts and counting as that benchmark)
    append_results, hessian_method_trace, random_starts, reach, runs_over_orders, start_orders)

DELTAS = (1e-4, 1e-6, 1e-8)


def cmaes_trace(loss, z0, sigma0: float, rng_value: int, max_evals: int):
    import cma

    trace = []
    es = cma.CMAEvolutionStrategy(list(z0), sigma0, {"seed": rng_value, "tolx": 1e-9, "tolfun": 1e-12,
                                                     "maxfevals": max_evals, "verbose": -9})
    while not es.stop():
        zs = es.ask()
        fs = [float(loss(jnp.asarray(z))) for z in zs]
        trace += fs
        es.tell(zs, fs)
    return trace, dict(es.stop())


def trust_krylov_trace(vgh, z0):
    return hessian_method_trace(vgh, z0, "trust-krylov", {"gtol": 1e-12})


def main(argv=None):
    from optim.specs import problem_from_spec
    from optim.studies.support_stiffness import spec

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sigma0", type=float, default=1.0, help="CMA-ES initial step in the unconstrained variables")
    ap.add_argument("--repeats", type=int, default=5, help="CMA-ES runs (random-generator values 1..N)")
    ap.add_argument("--max-evals", type=int, default=2000)
    ap.add_argument("--starts", type=int, default=8, help="random starts of the multi-start trust-krylov")
    a = ap.parse_args(argv)

    problem = problem_from_spec(spec())
    z0 = np.asarray(problem.start())
    loss = jax.jit(problem.loss)
    vgh = problem.value_grad_hessian()
    tk = trust_krylov_trace(vgh, z0)
    starts = random_starts(problem, a.starts)  # those of optim_baseline.py
    multi = list(tk)
    for phys in starts:
        multi += trust_krylov_trace(vgh, np.array([v.to_unconstrained(x) for v, x in zip(problem.variables, phys)]))
    from optim.newton import projected_newton

    fvgh = problem.fraction_value_grad_hessian()
    box_starts = [np.array([v.to_fraction() for v in problem.variables])]
    box_starts += [np.array([v.to_fraction(x) for v, x in zip(problem.variables, phys)]) for phys in starts]
    pn_traces = []
    for u0 in box_starts:
        res = projected_newton(fvgh, u0)
        pn_traces.append([h["objective"] for h in res.history])
        print(f"projected Newton from {np.round(u0, 3)}: {res.runs} runs, {res.objective:.10f}, {res.stopped}",
              flush=True)
    pn = pn_traces[0]
    pn_multi = [v for tr in pn_traces for v in tr]
    perms = start_orders(len(pn_traces))

    def order_stats(level):
        med, p90 = np.percentile(runs_over_orders(pn_traces, level, perms), [50, 90])
        return None if not np.isfinite(med) else (float(med), float(p90))

    runs = []
    for r in range(1, a.repeats + 1):
        tr, why = cmaes_trace(loss, z0, a.sigma0, r, a.max_evals)
        best = min(tr)
        cm = {str(d): reach(tr, best + d) for d in DELTAS}
        tkr = {str(d): reach(tk, best + d) for d in DELTAS}
        msr = {str(d): reach(multi, best + d) for d in DELTAS}
        pnr = {str(d): reach(pn, best + d) for d in DELTAS}
        pnm = {str(d): reach(pn_multi, best + d) for d in DELTAS}
        pno = {str(d): order_stats(best + d) for d in DELTAS}
        runs.append({"rng": r, "evaluations": len(tr), "best": best, "stop": {k: str(v) for k, v in why.items()},
                     "cmaes_runs_to_within": cm, "trust_krylov_runs_to_within": tkr,
                     "multistart_trust_krylov_runs_to_within": msr, "projected_newton_runs_to_within": pnr,
                     "multistart_projected_newton_runs_to_within": pnm,
                     "multistart_projected_newton_random_orders_median_p90": pno})
        print(f"CMA-ES run {r}: {len(tr)} evaluations, best {best:.10f}, within δ: {cm}; trust-krylov: {tkr}",
              flush=True)

    doc = {"machine": platform.machine(), "jax": jax.__version__, "sigma0": a.sigma0, "trust_krylov_trace": tk,
           "trust_krylov_best": min(tk), "multistart_trace": multi, "multistart_best": min(multi),
           "box_starts": [u.tolist() for u in box_starts], "projected_newton_traces": pn_traces, "cmaes": runs}
    (ROOT / "benchmarks" / "optim_cmaes.json").write_text(json.dumps(doc, indent=1))

    def cell(n_cma, n_tk):
        if n_cma is None:
            return "–"
        if n_tk is None:
            return f"{n_cma} / not reached"
        if isinstance(n_tk, (tuple, list)):  # (median, 90th percentile) over orders of the starts
            return f"{n_cma} / {n_tk[0]:g} ({n_cma / n_tk[0]:.1f}×), p90 {n_tk[1]:g} ({n_cma / n_tk[1]:.1f}×)"
        return f"{n_cma} / {n_tk} ({n_cma / n_tk:.1f}×)"

    lines = ["", "## CMA-ES as the gradient-free baseline on study (a) (`python benchmarks/optim_cmaes.py`, CPU)", "",
             f"CMA-ES (`cma` package, default population 6, σ0 = {a.sigma0:g} in the unconstrained variables, "
             f"tolx 1e-9) from the study's start, {a.repeats} runs with random-generator values 1…{a.repeats}; "
             f"trust-region Newton on the exact Hessian from the same start (its best {min(tk):.10f} in "
             f"{len(tk)} runs) and, from that start and then {a.starts} random starts one after the other, "
             f"multi-start trust-krylov (best {min(multi):.10f} in {len(multi)} runs); projected Newton in the "
             f"bounds from the study's start (best {min(pn):.10f} in {len(pn)} runs) and multi-start over the same "
             f"starts (best {min(pn_multi):.10f} in {len(pn_multi)} runs; also the median and 90th percentile "
             "over 2000 random orders of the starts). Cells: solver runs "
             "CMA-ES / the gradient method need to come within δ of that CMA-ES run's best (ratio CMA-ES / "
             "gradient method; 'not reached': it ends in another basin):", "",
             "| CMA-ES run | evaluations | best objective | gradient method | "
             + " | ".join(f"δ = {d:g}" for d in DELTAS) + " |",
             "|---|---|---|---|" + "---|" * len(DELTAS)]
    for r in runs:
        for label, key in (("trust-krylov, study start", "trust_krylov_runs_to_within"),
                           ("multi-start trust-krylov", "multistart_trust_krylov_runs_to_within"),
                           ("projected Newton, study start", "projected_newton_runs_to_within"),
                           ("multi-start projected Newton", "multistart_projected_newton_runs_to_within"),
                           ("multi-start projected Newton, random orders (median)",
                            "multistart_projected_newton_random_orders_median_p90")):
            cells = [cell(r["cmaes_runs_to_within"][str(d)], r[key][str(d)]) for d in DELTAS]
            lines.append(f"| {r['rng']} | {r['evaluations']} | {r['best']:.10f} | {label} | " + " | ".join(cells) + " |")
    append_results(lines)


if __name__ == "__main__":
    main()
