"""The optimiser loop: optax (Adam by default, any ``optax.GradientTransformation``) on the
unconstrained variables of a :class:`~optim.problem.Problem`, with progress, history
(objective, gradient norm, variables), early stopping, multi-start via ``vmap``, and results saved
with the problem's config and the gearjax version so the optimum re-simulates with the plain
simulator (:func:`reproduce`).

Adam: Kingma & Ba 2015, "Adam: A method for stochastic optimization", Algorithm 1.
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
import warnings
from collections.abc import Callable
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import optax

from .problem import Problem
from .variables import OptimisationInputError, values_dict

__all__ = ["OptimisationRun", "optimise", "multistart", "reproduce", "load_result", "pinned_at_bounds",
           "BOUND_FRACTION"]

#: A variable is reported pinned at a bound when its best value lies within this fraction of its
#: range (in its scale: log or linear) from the bound and the objective still falls towards it.
BOUND_FRACTION = 1e-2


def pinned_at_bounds(problem: Problem, z, grad) -> dict[str, str]:
    """{path: "lower" | "upper"} for the variables at unconstrained `z` that sit within
    :data:`BOUND_FRACTION` of a bound with the gradient `grad` (∂objective/∂z) pointing out of the
    box. The sigmoid reparameterisation reaches a bound only as z → ∓∞, so such an optimum is the
    bound itself, approached ever more slowly: widen the bound if the design allows, or fix the
    variable there."""
    out = {}
    for i, v in enumerate(problem.variables):
        s, g = float(v.fraction(z[i])), float(grad[i])
        if s < BOUND_FRACTION and g > 0:
            out[v.path] = "lower"
        elif s > 1.0 - BOUND_FRACTION and g < 0:
            out[v.path] = "upper"
    return out


def _warn_pinned(pinned: dict[str, str], problem: Problem) -> None:
    if not pinned:
        return
    bounds = {v.path: (v.lower, v.upper) for v in problem.variables}
    items = ", ".join(f"{p} at its {side} bound {bounds[p][0 if side == 'lower' else 1]:g}"
                      for p, side in pinned.items())
    warnings.warn(f"optimise: {items}, with the objective still falling towards it: the optimum is the bound "
                  "itself (the sigmoid reparameterisation approaches it only asymptotically). Widen the bound "
                  "if the design allows it, or fix the variable at the bound.", UserWarning, stacklevel=3)


@dataclasses.dataclass
class OptimisationRun:
    """Result of :func:`optimise`: the best `values` (path → physical value) and `objective`,
    `initial_objective`, `history` (one dict per evaluation: step, objective, grad_norm, values),
    `evaluations` (objective + gradient evaluations), `stopped` (reason), `seconds`, `at_bounds`
    (:func:`pinned_at_bounds` at the best iterate: variables whose optimum is a bound), `method`
    ("adam", "optax" for a given transformation, "projected-newton" for
    :func:`optim.newton.box_newton`) and `starts` (one summary per start of a multi-start)."""

    values: dict[str, float]
    objective: float
    initial_objective: float
    history: list[dict]
    evaluations: int
    stopped: str
    seconds: float
    gradient_mode: str = "reverse"
    at_bounds: dict[str, str] = dataclasses.field(default_factory=dict)
    method: str = "adam"
    starts: list[dict] = dataclasses.field(default_factory=list)

    @classmethod
    def best_of(cls, runs: "list[OptimisationRun]") -> "OptimisationRun":
        """One run for a multi-start (:func:`multistart`): the best run's optimum, the first run's
        initial objective, every run's history (entries tagged with their ``start`` index, ``step``
        counting the evaluations of all starts), the evaluations summed, one summary per start in
        `starts`."""
        if not runs:
            raise OptimisationInputError("best_of: no runs")
        i = min(range(len(runs)), key=lambda k: runs[k].objective)
        history, summaries = [], []
        for k, r in enumerate(runs):
            for h in r.history:
                history.append({**h, "step": len(history), "start": k})
            summaries.append({"start": r.history[0]["values"], "values": r.values, "objective": r.objective,
                              "runs": r.evaluations, "stopped": r.stopped, "at_bounds": r.at_bounds})
        b = runs[i]
        return cls(values=b.values, objective=b.objective, initial_objective=runs[0].initial_objective,
                   history=history, evaluations=len(history),
                   stopped=b.stopped if len(runs) == 1 else f"start {i + 1} of {len(runs)}: {b.stopped}",
                   seconds=max(r.seconds for r in runs), gradient_mode=b.gradient_mode, at_bounds=b.at_bounds,
                   method=b.method, starts=summaries)

    def save(self, path, problem: Problem, *, extra: dict | None = None) -> Path:
        """JSON with the problem's config (:meth:`Problem.describe`), the gearjax version, the
        optimum and the history."""
        import gearjax

        p = Path(path)
        p.parent.mkdir(parents=True, exist_ok=True)
        doc = {"gearjax_version": gearjax.__version__, "problem": problem.describe(),
               "values": self.values, "objective": self.objective, "initial_objective": self.initial_objective,
               "evaluations": self.evaluations, "stopped": self.stopped, "seconds": self.seconds,
               "gradient_mode": self.gradient_mode, "at_bounds": self.at_bounds, "method": self.method,
               "starts": self.starts, "history": self.history,
               **(extra or {})}
        p.write_text(json.dumps(doc, indent=2, default=float))
        return p


def _check_finite(k, val, grad, problem, z):
    if not math.isfinite(float(val)):
        raise OptimisationInputError(
            f"non-finite objective ({float(val)}) at step {k}, values {values_dict(problem.variables, problem.physical(z))}")
    g = np.asarray(grad)
    if not np.all(np.isfinite(g)):
        bad = [problem.variables[i].path for i in np.flatnonzero(~np.isfinite(g))]
        raise OptimisationInputError(
            f"non-finite gradient with respect to {bad} at step {k}, values "
            f"{values_dict(problem.variables, problem.physical(z))}")


def optimise(problem: Problem, *, steps: int = 20, optimizer: optax.GradientTransformation | None = None,
             learning_rate: float = 0.2, tol: float = 0.0, patience: int = 3, start=None,
             progress: bool | Callable = True, mode: str | None = None) -> OptimisationRun:
    """Minimise the problem's objective.

    - `steps`: optimiser updates at most (steps + 1 evaluations); `optimizer` any optax
      transformation (default ``optax.adam(learning_rate)`` on the unconstrained variables).
    - early stop: after `patience` consecutive steps whose improvement of the best objective is
      below `tol` (relative; 0 = never).
    - `start`: physical start values (default the variables' `start`); `progress`: print one line
      per step (or a callable receiving each history entry); `mode`: "forward"/"reverse" (default
      by the number of variables).
    Raises :class:`~optim.variables.OptimisationInputError` on a non-finite objective/gradient;
    warns when the best iterate is pinned at a bound (:func:`pinned_at_bounds`).
    """
    if not (isinstance(steps, int) and steps >= 0):
        raise OptimisationInputError(f"`steps` must be an integer ≥ 0, got {steps!r}")
    vg = problem.value_and_grad(mode)
    if start is None:
        z = jnp.asarray(problem.start())
    else:
        z = jnp.asarray([v.to_unconstrained(s) for v, s in zip(problem.variables, start)])
    opt = optimizer if optimizer is not None else optax.adam(learning_rate)
    state = opt.init(z)
    history, best, best_z, best_g, stall = [], math.inf, z, None, 0
    t0 = time.perf_counter()
    stopped = "steps"
    for k in range(steps + 1):
        val, grad = vg(z)
        _check_finite(k, val, grad, problem, z)
        lv = float(val)
        entry = {"step": k, "objective": lv, "grad_norm": float(jnp.linalg.norm(grad)),
                 "values": values_dict(problem.variables, problem.physical(z))}
        history.append(entry)
        if callable(progress):
            progress(entry)
        elif progress:
            shown = ", ".join(f"{n}={v:.4g}" for n, v in entry["values"].items())
            print(f"[optimise] step {k:3d}/{steps}  objective {lv:.6g}  |g| {entry['grad_norm']:.2e}  {shown}", flush=True)
        improved = best - lv
        if lv < best:
            best, best_z, best_g = lv, z, grad
        if tol > 0 and k > 0:
            stall = stall + 1 if improved < tol * abs(best) else 0
            if stall >= patience:
                stopped = f"no relative improvement ≥ {tol:g} for {patience} steps"
                break
        if k == steps:
            break
        updates, state = opt.update(grad, state, z)
        z = optax.apply_updates(z, updates)
    pinned = pinned_at_bounds(problem, best_z, best_g)
    _warn_pinned(pinned, problem)
    return OptimisationRun(values=values_dict(problem.variables, problem.physical(best_z)), objective=best,
                           initial_objective=history[0]["objective"], history=history, evaluations=len(history),
                           stopped=stopped, seconds=time.perf_counter() - t0, gradient_mode=mode or problem.mode(),
                           at_bounds=pinned, method="adam" if optimizer is None else "optax")


def multistart(problem: Problem, starts, *, steps: int = 20, optimizer: optax.GradientTransformation | None = None,
               learning_rate: float = 0.2, progress: bool | Callable = False) -> list[OptimisationRun]:
    """Run :func:`optimise` from several physical `starts` (K, n) at once: the objective, its
    gradient and the optax update are ``vmap``-ed over the starts (one compiled program). Same
    iterates as running the starts one by one (tests). `progress`: print a line per step, or a
    callable receiving ``{"step": k, "objectives": [...]}``; :meth:`OptimisationRun.best_of`
    makes one run of the result."""
    starts = np.atleast_2d(np.asarray(starts, dtype=float))
    if starts.shape[1] != problem.n:
        raise OptimisationInputError(f"`starts` must be (K, {problem.n}), got {starts.shape}")
    z = jnp.asarray([[v.to_unconstrained(s) for v, s in zip(problem.variables, row)] for row in starts])
    vg = jax.jit(jax.vmap(problem.value_and_grad("reverse")))
    opt = optimizer if optimizer is not None else optax.adam(learning_rate)
    state = jax.vmap(opt.init)(z)
    update = jax.jit(jax.vmap(opt.update))
    K = starts.shape[0]
    hist = [[] for _ in range(K)]
    best = np.full(K, math.inf)
    best_z, best_g = np.asarray(z).copy(), np.zeros_like(np.asarray(z))  # for the bound check
    t0 = time.perf_counter()
    for k in range(steps + 1):
        vals, grads = vg(z)
        improved = np.asarray(vals) < best
        best = np.where(improved, np.asarray(vals), best)
        best_z[improved], best_g[improved] = np.asarray(z)[improved], np.asarray(grads)[improved]
        for i in range(K):
            _check_finite(k, vals[i], grads[i], problem, z[i])
            hist[i].append({"step": k, "objective": float(vals[i]), "grad_norm": float(jnp.linalg.norm(grads[i])),
                            "values": values_dict(problem.variables, problem.physical(z[i]))})
        if callable(progress):
            progress({"step": k, "objectives": [float(v) for v in np.asarray(vals)]})
        elif progress:
            print(f"[multistart] step {k}/{steps}  objectives {np.asarray(vals)}", flush=True)
        if k == steps:
            break
        updates, state = update(grads, state, z)
        z = optax.apply_updates(z, updates)
    out = []
    secs = time.perf_counter() - t0
    for i in range(K):
        b = min(hist[i], key=lambda h: h["objective"])
        pinned = pinned_at_bounds(problem, best_z[i], best_g[i])
        _warn_pinned(pinned, problem)
        out.append(OptimisationRun(values=b["values"], objective=b["objective"], initial_objective=hist[i][0]["objective"],
                                   history=hist[i], evaluations=len(hist[i]), stopped="steps", seconds=secs,
                                   gradient_mode="reverse", at_bounds=pinned,
                                   method="adam" if optimizer is None else "optax"))
    return out


def load_result(path) -> dict:
    return json.loads(Path(path).read_text())


def reproduce(path) -> tuple[float, float]:
    """Rebuild the saved problem from its config (:func:`optim.specs.problem_from_spec`) and
    re-simulate the saved optimum with plain :func:`gearjax.solve.simulate` → (saved objective,
    re-simulated objective)."""
    from .specs import problem_from_saved

    doc = load_result(path)
    problem = problem_from_saved(doc["problem"])
    vals = [doc["values"][v.path] for v in problem.variables]
    return float(doc["objective"]), problem.resimulate(vals)
