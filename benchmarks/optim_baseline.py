"""Gradient-based versus gradient-free on study (a): the sun and carrier radial support stiffness
of the sugar-mill reducer's stage I minimising the smooth dynamic load-sharing coefficient
(:mod:`optim.studies.support_stiffness`).

Methods, all on the same unconstrained variables (log-sigmoid of the bounds) from the same start:
- gradient-free baseline: Nelder–Mead (Nelder & Mead 1965; scipy, bench-only extra), run to its
  own convergence (``xatol`` 1e-8, ``fatol`` 1e-12);
- optax Adam as :func:`optim.loop.optimise` runs it (the study's default step 0.3);
- BFGS (Nocedal & Wright 2006, Alg. 6.1; scipy driver) on gearjax's exact gradient;
- Newton-CG and the trust-region Newton–Lanczos method ``trust-krylov`` (Nocedal & Wright 2006,
  Alg. 7.1 and §7.1; Gould, Lucidi, Roma & Toint 1999) on gearjax's exact gradient and Hessian
  through the solver (:meth:`optim.problem.Problem.value_grad_hessian`);
- projected Newton in the bounds (:func:`optim.newton.projected_newton`; Bertsekas 1982) on the
  exact gradient and Hessian in the box coordinates (each variable's fraction of its log range,
  the same start), which reaches an optimum on a bound exactly.

Multi-start: the study's start, then the random starts, each method run to its own convergence
from each, one start after the other, counted cumulatively until the best objective so far is
within δ of the best any method found from any start (a global search from the same starts in
the same order).

Counted: simulations = runs of the solver, each with whatever derivatives the method asks for, and
forward-run equivalents (each run weighted by its measured cost relative to a forward run).
Reported: the runs each method needs before its best objective is within δ of Nelder–Mead's best
(δ = 1e-4 … 1e-8 and 0), at the study's start and, as a check of how much that depends on the
start, over `--starts` random starts in the bounds (the objective is multimodal).

Run: ``python benchmarks/optim_baseline.py``; writes ``benchmarks/optim_baseline.json`` and
appends a section to ``benchmarks/RESULTS_optim.md``.
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

DELTAS = (1e-4, 1e-6, 1e-8, 0.0)


def _timed(fn, z, repeat=5):
    jax.block_until_ready(fn(z))
    t = time.perf_counter()
    for _ in range(repeat):
        jax.block_until_ready(fn(z))
    return (time.perf_counter() - t) / repeat


def runs_from(problem, z0, adam_steps: int, adam_lr: float):
    """Objective trace (one entry per solver run) of every method from unconstrained start z0."""
    import optax
    from scipy.optimize import minimize

    from optim.loop import optimise
    from optim.variables import Variable

    loss = jax.jit(problem.loss)
    vg = problem.value_and_grad("reverse")
    vgh = problem.value_grad_hessian()
    traces = {}

    tr = []
    minimize(lambda z: tr.append(float(loss(jnp.asarray(z)))) or tr[-1], z0, method="Nelder-Mead",
             options={"maxfev": 400, "xatol": 1e-8, "fatol": 1e-12})
    traces["Nelder–Mead"] = tr

    start = [float(v.to_physical(jnp.asarray(zi))) for v, zi in zip(problem.variables, z0)]
    res = optimise(problem, steps=adam_steps, optimizer=optax.adam(adam_lr), mode="reverse", progress=False,
                   start=start)
    traces[f"Adam (step {adam_lr})"] = [h["objective"] for h in res.history]

    tr = []

    def fg(z):
        v, g = vg(jnp.asarray(z))
        tr.append(float(v))
        return float(v), np.asarray(g)

    minimize(fg, z0, jac=True, method="BFGS", options={"maxiter": 100, "gtol": 1e-12})
    traces["BFGS (exact gradient)"] = tr

    for method, opts in (("Newton-CG", {"xtol": 1e-12}), ("trust-krylov", {"gtol": 1e-12})):
        traces[f"{method} (exact Hessian)"] = hessian_method_trace(vgh, z0, method, opts)

    from optim.newton import projected_newton

    u0 = np.asarray(Variable.fraction(jnp.asarray(z0, float)))  # the same start in the box coordinates
    res = projected_newton(problem.fraction_value_grad_hessian(), u0)
    traces["projected Newton in the bounds (exact Hessian)"] = [h["objective"] for h in res.history]
    return traces


class _Converged(Exception):
    """Raised to end a scipy run that has nothing left to do (see hessian_method_trace)."""


def hessian_method_trace(vgh, z0, method: str, opts: dict) -> list[float]:
    """Objective trace (one entry per solver run, i.e. per new point) of scipy's `method` on the
    value, gradient and Hessian of `vgh` (each point evaluated once, all three together)."""
    from scipy.optimize import minimize

    tr, cache = [], {}

    def get(z):
        key = tuple(np.asarray(z))
        if key not in cache:
            # scipy's trust-krylov, run past convergence (gradient ~1e-12), proposes a non-finite
            # step: the method has nothing left to do (a non-finite point is not counted)
            if not np.all(np.isfinite(z)):
                raise _Converged
            v, g, h = vgh(jnp.asarray(z))
            if not np.isfinite(float(v)):
                raise _Converged
            cache[key] = (float(v), np.asarray(g), np.asarray(h))
            tr.append(float(v))
        return cache[key]

    try:
        minimize(lambda z: get(z)[0], z0, jac=lambda z: get(z)[1], hess=lambda z: get(z)[2], method=method,
                 options={"maxiter": 60, **opts})
    except _Converged:
        pass
    return tr


def append_results(lines: list[str]) -> None:
    """Append a section to benchmarks/RESULTS_optim.md and print it."""
    with open(ROOT / "benchmarks" / "RESULTS_optim.md", "a") as fh:
        fh.write("\n".join(lines) + "\n")
    print("\n".join(lines))


def reach(trace, level):
    acc = np.minimum.accumulate(np.asarray(trace))
    return int(np.argmax(acc <= level)) + 1 if np.any(acc <= level) else None


def random_starts(problem, n: int, seed: int = 0) -> list[list[float]]:
    """`n` physical starts, log-uniform between half a decade above each variable's lower bound and
    0.2 decades below its upper (numpy ``default_rng(seed)``): the starts both benchmarks share."""
    rng = np.random.default_rng(seed)
    return [[10 ** rng.uniform(np.log10(v.lower) + 0.5, np.log10(v.upper) - 0.2) for v in problem.variables]
            for _ in range(n)]


def start_orders(n_starts: int, count: int = 2000, seed: int = 1) -> list[np.ndarray]:
    """`count` random orders of `n_starts` starts (numpy ``default_rng(seed)``)."""
    rng = np.random.default_rng(seed)
    return [rng.permutation(n_starts) for _ in range(count)]


def runs_over_orders(per_start: list[list[float]], level: float, orders) -> np.ndarray:
    """Cumulative runs a multi-start needs to reach `level` when it takes the starts (their traces
    `per_start`) in each of `orders` (inf where it does not get there)."""
    return np.array([reach([v for i in order for v in per_start[i]], level) or np.inf for order in orders])


def main(argv=None):
    from optim.specs import problem_from_spec
    from optim.studies.support_stiffness import spec

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--adam-steps", type=int, default=40)
    ap.add_argument("--adam-lr", type=float, default=0.3)
    ap.add_argument("--starts", type=int, default=8, help="random starts for the start-dependence check (0: none)")
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args(argv)

    problem = problem_from_spec(spec())
    z0 = np.asarray(problem.start())
    zj = jnp.asarray(z0)
    cost = {"forward_s": _timed(jax.jit(problem.loss), zj)}
    cost["value_grad_s"] = _timed(problem.value_and_grad("reverse"), zj)
    cost["value_grad_hessian_s"] = _timed(problem.value_grad_hessian(), zj)
    weight = {"Nelder–Mead": 1.0, "Adam": cost["value_grad_s"] / cost["forward_s"],
              "BFGS": cost["value_grad_s"] / cost["forward_s"],
              "Newton-CG": cost["value_grad_hessian_s"] / cost["forward_s"],
              "trust-krylov": cost["value_grad_hessian_s"] / cost["forward_s"],
              "projected Newton": cost["value_grad_hessian_s"] / cost["forward_s"]}

    def w(name):
        return next(v for k, v in weight.items() if name.startswith(k))

    t = time.perf_counter()
    traces = runs_from(problem, z0, a.adam_steps, a.adam_lr)
    best_nm = min(traces["Nelder–Mead"])
    rows = []
    for name, tr in traces.items():
        hits = [reach(tr, best_nm + d) for d in DELTAS]
        rows.append({"method": name, "runs": len(tr), "best": min(tr), "runs_to_within": dict(zip(map(str, DELTAS), hits)),
                     "cost_per_run": w(name), "trace": tr})
    wall_main = time.perf_counter() - t

    starts = [np.array([v.to_unconstrained(x) for v, x in zip(problem.variables, phys)])
              for phys in random_starts(problem, a.starts, a.seed)]
    multi = []
    all_traces = [traces]
    for zs in starts:
        tr = runs_from(problem, zs, a.adam_steps, a.adam_lr)
        all_traces.append(tr)
        b = min(tr["Nelder–Mead"])
        multi.append({"start_z": zs.tolist(), "nm_best": b,
                      "runs_to_nm_best_1e-8": {k: reach(v, b + 1e-8) for k, v in tr.items()},
                      "best": {k: min(v) for k, v in tr.items()}, "traces": tr})
    global_best = min(min(v) for tr in all_traces for v in tr.values())
    multistart = {}
    perms = start_orders(len(all_traces)) if multi else []

    def order_counts(name, level):
        return runs_over_orders([tr[name] for tr in all_traces], level, perms)

    for name in traces:
        chained = [v for tr in all_traces for v in tr[name]]
        multistart[name] = {"runs": len(chained), "best": min(chained),
                            "runs_to_within": {str(d): reach(chained, global_best + d) for d in DELTAS[:3]}}
    nm_orders = {str(d): order_counts("Nelder–Mead", global_best + d) for d in DELTAS[:3]} if multi else {}
    for name in traces:
        if not multi or name == "Nelder–Mead":
            continue
        stats = {}
        for d in map(str, DELTAS[:3]):
            counts = order_counts(name, global_best + float(d))
            ratio = nm_orders[d] / counts
            stats[d] = None if not np.isfinite(np.median(counts)) else {
                "median_runs": float(np.median(counts)), "median_ratio": float(np.median(ratio)),
                "p10_ratio": float(np.percentile(ratio, 10))}
        multistart[name]["random_orders"] = stats

    doc = {"machine": platform.machine(), "jax": jax.__version__, "cost": cost, "nm_best": best_nm, "study_start": rows,
           "random_starts": multi, "global_best": global_best, "multistart": multistart, "wall_s": wall_main}
    (ROOT / "benchmarks" / "optim_baseline.json").write_text(json.dumps(doc, indent=1))

    lines = ["", "## Gradient-based vs gradient-free on study (a) (`python benchmarks/optim_baseline.py`, CPU)", "",
             f"One forward run {cost['forward_s'] * 1e3:.1f} ms; value + gradient (reverse) "
             f"{cost['value_grad_s'] * 1e3:.1f} ms ({weight['BFGS']:.2f}×); value + gradient + Hessian "
             f"{cost['value_grad_hessian_s'] * 1e3:.1f} ms ({weight['Newton-CG']:.2f}×). Nelder–Mead's best "
             f"{best_nm:.10f}.", "",
             "Solver runs until the best objective so far is within δ of Nelder–Mead's best, from the study's start "
             "(in brackets: forward-run equivalents; ratio = Nelder–Mead's runs / the method's runs):", "",
             "| method | runs made | best objective | " + " | ".join(f"δ = {d:g}" for d in DELTAS) + " |",
             "|---|---|---|" + "---|" * len(DELTAS)]
    nm_hits = rows[0]["runs_to_within"]
    for r in rows:
        cells = []
        for d in map(str, DELTAS):
            n = r["runs_to_within"][d]
            if n is None:
                cells.append("not reached")
            elif r is rows[0]:
                cells.append(f"{n}")
            else:
                cells.append(f"{n} [{n * r['cost_per_run']:.1f}] ({nm_hits[d] / n:.1f}×)" if nm_hits[d] else f"{n}")
        lines.append(f"| {r['method']} | {len(r['trace'])} | {r['best']:.10f} | " + " | ".join(cells) + " |")
    if multi:
        names = list(multi[0]["runs_to_nm_best_1e-8"])
        lines += ["", f"Start dependence: {len(multi)} random starts (log-uniform in the bounds, numpy default_rng({a.seed})); "
                  "per start, runs to within 1e-8 of that start's Nelder–Mead best (– not reached; the objective "
                  "is multimodal and a method may settle in another basin, better or worse):", "",
                  "| start (z_sun, z_carrier) | NM best | " + " | ".join(names) + " |",
                  "|---|---|" + "---|" * len(names)]
        for m in multi:
            cells = []
            for k in names:
                n = m["runs_to_nm_best_1e-8"][k]
                cells.append("–" if n is None else str(n))
            lines.append(f"| ({m['start_z'][0]:.2f}, {m['start_z'][1]:.2f}) | {m['nm_best']:.6f} | " + " | ".join(cells) + " |")
        nm_ms = multistart["Nelder–Mead"]["runs_to_within"]
        lines += ["", f"Multi-start: the study's start, then the {len(multi)} random starts in that order, each method "
                  f"to its own convergence from each; cumulative runs until within δ of the best objective any "
                  f"method found from any start ({global_best:.10f}); ratio = Nelder–Mead's runs / the method's:",
                  "", "| method | runs made | best objective | " + " | ".join(f"δ = {d:g}" for d in DELTAS[:3]) + " |",
                  "|---|---|---|" + "---|" * 3]
        for name, m in multistart.items():
            cells = []
            for d in map(str, DELTAS[:3]):
                n = m["runs_to_within"][d]
                cells.append("not reached" if n is None else
                             f"{n} ({nm_ms[d] / n:.1f}×)" if nm_ms[d] and name != "Nelder–Mead" else f"{n}")
            lines.append(f"| {name} | {m['runs']} | {m['best']:.10f} | " + " | ".join(cells) + " |")
        lines += ["", "The same over 2000 random orders of the nine starts (numpy default_rng(1)), the two methods "
                  "taking the starts in the same order: median runs of the method, and the median and 10th "
                  "percentile over the orders of the ratio Nelder–Mead's runs / the method's:", "",
                  "| method | " + " | ".join(f"δ = {d:g}" for d in DELTAS[:3]) + " |", "|---|" + "---|" * 3]
        for name, m in multistart.items():
            if "random_orders" not in m:
                continue
            cells = ["not reached" if m["random_orders"][d] is None else
                     "{median_runs:g} runs, ratio {median_ratio:.1f}× (p10 {p10_ratio:.1f}×)".format(**m["random_orders"][d])
                     for d in map(str, DELTAS[:3])]
            lines.append(f"| {name} | " + " | ".join(cells) + " |")
    append_results(lines)


if __name__ == "__main__":
    main()
