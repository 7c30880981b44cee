"""Box-constrained Newton on the exact Hessian through the solver.

The optax loop (:mod:`optim.loop`) holds bounds by a sigmoid of an unconstrained variable, which
reaches a bound only as z → ±∞: where the optimum lies *on* a bound (study (a)'s carrier support
wants to be as soft as allowed) it creeps towards it. Here each variable is its fraction
u ∈ [0, 1] of the bounds along its scale (:meth:`optim.variables.Variable.from_fraction`), and the
bounds are held by projection, so an optimum on a bound is reached exactly, and Newton's method on
the exact Hessian converges quadratically on the free variables.

Method: projected Newton (Bertsekas 1982, "Projected Newton methods for optimization problems with
simple constraints", SIAM J. Control Optim. 20(2), 221–246, §2–3): variables at a bound whose
gradient points outwards (within ε = min(ε₀, ‖u − P(u − ∇f)‖), eq. (30)) take a gradient step, the
others the Newton step of their block of the Hessian; the step is projected onto the box and
backtracked (Armijo rule along the projection arc, on the projected displacement as in Kelley
1999, *Iterative Methods for Optimization*, SIAM, §5.5). An indefinite block is made
positive definite by taking absolute eigenvalues with a floor (Nocedal & Wright 2006, *Numerical
Optimization*, §3.4), so every step is a descent step. Every trial point is one solver run (value,
gradient and Hessian together, :meth:`optim.problem.Problem.fraction_value_grad_hessian`).

:func:`box_newton` runs it on a :class:`~optim.problem.Problem` from the given start and then from
seeded random starts (a multi-start: the dynamic objectives are multimodal), and returns the same
:class:`~optim.loop.OptimisationRun` as the optax loop, so the result saves and re-simulates alike.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence

import jax.numpy as jnp
import numpy as np

from .variables import OptimisationInputError, values_dict

__all__ = ["NewtonResult", "projected_newton", "box_newton", "random_fractions"]


@dataclasses.dataclass
class NewtonResult:
    """Outcome of :func:`projected_newton`: the best point `x` and its `objective`, `runs` (points
    evaluated, each one solver run with value, gradient and Hessian), `history` (one entry per run:
    objective, projected-gradient norm, point, whether the step was accepted), `stopped` (reason),
    `active` (indices of the variables held at a bound at the end)."""

    x: np.ndarray
    objective: float
    runs: int
    history: list[dict]
    stopped: str
    active: list[int]


def _pinned(x, g, lo, hi, eps: float) -> np.ndarray:
    """Variables within `eps` of a bound with the gradient pointing out of the box (Bertsekas 1982, eq. (30))."""
    return ((x <= lo + eps) & (g > 0)) | ((x >= hi - eps) & (g < 0))


def _positive_definite_inverse_step(h: np.ndarray, g: np.ndarray, floor: float) -> np.ndarray:
    w, v = np.linalg.eigh(h)
    w = np.maximum(np.abs(w), floor * max(1.0, float(np.max(np.abs(w)))))
    return -v @ ((v.T @ g) / w)


def projected_newton(vgh: Callable, x0, *, lower=0.0, upper=1.0, gtol: float = 1e-10, ftol: float = 1e-15,
                     max_runs: int = 60, sigma: float = 1e-4, eps0: float = 1e-3, eig_floor: float = 1e-8,
                     max_halvings: int = 30, callback: Callable | None = None) -> NewtonResult:
    """Minimise f on the box [lower, upper]ⁿ from `x0` (Bertsekas 1982, module docstring).

    `vgh(x)` returns (f, ∇f, ∇²f). Stops when the projected gradient ‖x − P(x − ∇f)‖ ≤ `gtol`, when
    an accepted step lowers f by less than `ftol`·(1 + |f|), when the backtracking fails after
    `max_halvings` halvings, or after `max_runs` evaluations. `callback(k, entry)` sees each history
    entry (progress; k counts the runs from 1)."""
    lo = np.broadcast_to(np.asarray(lower, float), np.shape(x0)).copy()
    hi = np.broadcast_to(np.asarray(upper, float), np.shape(x0)).copy()
    if np.any(~(lo < hi)):
        raise OptimisationInputError(f"projected_newton: every lower bound must be below its upper bound "
                                     f"(lower {lo}, upper {hi})")
    x = np.asarray(x0, float)
    if not np.all(np.isfinite(x)) or np.any(x < lo) or np.any(x > hi):
        raise OptimisationInputError(f"projected_newton: start {x} must be finite and inside the box [{lo}, {hi}]")

    def proj(y):
        return np.minimum(hi, np.maximum(lo, y))

    history: list[dict] = []

    def evaluate(y):
        v, g, h = vgh(jnp.asarray(y))
        v, g, h = float(v), np.asarray(g, float), np.asarray(h, float)
        if not (np.isfinite(v) and np.all(np.isfinite(g)) and np.all(np.isfinite(h))):
            raise OptimisationInputError(f"projected_newton: non-finite objective, gradient or Hessian at x = {y} "
                                         f"(objective {v}, gradient {g})")
        entry = {"objective": v, "projected_gradient": float(np.linalg.norm(y - proj(y - g))), "x": y.tolist()}
        history.append(entry)
        if callback is not None:
            callback(len(history), entry)
        return v, g, h

    f, g, h = evaluate(x)
    history[-1]["accepted"] = True
    stopped = f"max_runs ({max_runs})"
    while len(history) < max_runs:
        pg = np.linalg.norm(x - proj(x - g))
        if pg <= gtol:
            stopped = f"projected gradient {pg:.2e} <= gtol"
            break
        active = _pinned(x, g, lo, hi, min(eps0, pg))
        free = ~active
        d = np.where(active, -g, 0.0)
        if free.any():
            d[free] = _positive_definite_inverse_step(h[np.ix_(free, free)], g[free], eig_floor)
        alpha, done = 1.0, False
        for _ in range(max_halvings + 1):
            xn = proj(x + alpha * d)
            fn, gn, hn = evaluate(xn)
            # sufficient decrease along the projection arc measured on the projected displacement,
            # f(x) − f(x(α)) ≥ σ ∇f·(x − x(α)) (Kelley 1999, §5.5): Bertsekas's eq. (32) takes the
            # free variables' unprojected step α·d, which rejects a long step that the bound cuts short
            decrease = sigma * float(g @ (x - xn))
            if f - fn >= decrease:
                history[-1]["accepted"] = True
                done = True
                break
            history[-1]["accepted"] = False
            if len(history) >= max_runs:
                break
            alpha *= 0.5
        if not done:
            stopped = (f"max_runs ({max_runs})" if len(history) >= max_runs
                       else f"line search failed after {max_halvings} halvings")
            break
        small = f - fn <= ftol * (1.0 + abs(f))
        x, f, g, h = xn, fn, gn, hn
        if small:
            stopped = "objective decrease below ftol"
            break
    return NewtonResult(x=x, objective=f, runs=len(history), history=history, stopped=stopped,
                        active=np.flatnonzero(_pinned(x, g, lo, hi, 0.0)).tolist())


def random_fractions(n_variables: int, count: int, seed: int = 0, *, margin: float = 0.05) -> np.ndarray:
    """`count` random starts in the box coordinates, uniform in [margin, 1 − margin]ⁿ (numpy
    ``default_rng(seed)``: the same seed gives the same starts)."""
    if not (isinstance(count, int) and count >= 0):
        raise OptimisationInputError(f"random starts: `count` must be an integer ≥ 0, got {count!r}")
    return np.random.default_rng(seed).uniform(margin, 1.0 - margin, size=(count, n_variables))


def box_newton(problem, start: Sequence[float] | None = None, *, random_starts: int = 0, seed: int = 0,
               progress: bool | Callable = True, **options):
    """:func:`projected_newton` on `problem`'s variables in their bounds (fractions along each
    variable's scale, :meth:`optim.variables.Variable.from_fraction`) from physical `start`
    (default each variable's start), then from `random_starts` random starts
    (:func:`random_fractions` with `seed`), one after the other: a multi-start for a multimodal
    objective. `options` go to :func:`projected_newton` (``max_runs`` is per start).

    Returns an :class:`optim.loop.OptimisationRun` (``method="projected-newton"``) for the best
    optimum over the starts: ``evaluations`` counts the solver runs of all starts (each with value,
    gradient and Hessian), ``history`` has one entry per run (``start`` index, ``objective``,
    ``grad_norm`` = the projected-gradient norm in the box coordinates, ``values``, ``accepted``),
    ``starts`` one summary per start (start and optimum values, objective, runs, stopped,
    at_bounds); ``at_bounds`` names the variables held at a bound at the best optimum. ``save``
    and :func:`optim.loop.reproduce` work as for the optax loop. `progress`: print a line per run
    (or a callable receiving each history entry)."""
    import time

    from .loop import OptimisationRun

    variables = problem.variables
    if start is not None and len(start) != len(variables):
        raise OptimisationInputError(f"box_newton: start has {len(start)} values for {len(variables)} variables")
    u_starts = [np.array([v.to_fraction(None if start is None else start[i]) for i, v in enumerate(variables)])]
    u_starts += list(random_fractions(len(variables), random_starts, seed))
    fvgh = problem.fraction_value_grad_hessian()
    t0 = time.perf_counter()

    def physical(u) -> dict[str, float]:
        u = np.asarray(u, float)
        x = np.asarray(problem.from_fractions(jnp.asarray(u)), float)
        # exp(log(bound)) may miss the bound by an ulp: a variable on its bound reports the bound
        return values_dict(variables, [float(v.lower) if ui <= 0.0 else float(v.upper) if ui >= 1.0 else float(xi)
                                       for ui, xi, v in zip(u, x, variables)])

    runs, done = [], 0
    for s, u0 in enumerate(u_starts):
        history: list[dict] = []

        def record(k, entry, s=s, history=history):
            h = {"step": k - 1, "objective": entry["objective"], "grad_norm": entry["projected_gradient"],
                 "values": physical(entry["x"])}
            history.append(h)
            if callable(progress):
                progress({**h, "step": done + k - 1, "start": s})
            elif progress:
                print(f"[box_newton] start {s + 1}/{len(u_starts)} run {k}: objective {h['objective']:.10g}, "
                      f"projected gradient {h['grad_norm']:.2e}", flush=True)

        t_s = time.perf_counter()
        res = projected_newton(fvgh, u0, callback=record, **options)
        done += res.runs
        for h, r in zip(history, res.history):
            h["accepted"] = bool(r.get("accepted", False))
        runs.append(OptimisationRun(
            values=physical(res.x), objective=res.objective, initial_objective=history[0]["objective"],
            history=history, evaluations=res.runs, stopped=res.stopped, seconds=time.perf_counter() - t_s,
            gradient_mode="forward over reverse (Hessian)", method="projected-newton",
            at_bounds={variables[i].path: ("lower" if res.x[i] <= 0.0 else "upper") for i in res.active}))
    return dataclasses.replace(OptimisationRun.best_of(runs), seconds=time.perf_counter() - t0)
