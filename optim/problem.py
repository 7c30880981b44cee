"""A design problem: base model(s), design variables, an objective through the solver, and the
exact gradient (forward or reverse mode by the number of variables).

:class:`Problem` evaluates ``objective(apply(model, values), run)`` for every model of the
problem (one model, or one per speed of a band: the objective is then their mean) and, with
:class:`PinErrors`, over Monte Carlo samples of pin-hole position errors (``vmap`` with an
explicit PRNG key), reduced by the mean or a smooth upper quantile
(:func:`optim.objectives.smooth_quantile`).

Pin-hole errors enter each mesh as a transmission error e_j += n_j·(Δ_A − Δ_B) (Peng & Wu, AGMA
14FTM20, eqs 3–7, as :class:`gearjax.network.CentreError`). For a planet B displaced by Δ in
its carrier frame that is −n_j·Δ = V_j[ζ, η]·Δ: the planet's translation columns of the mesh
row V, so the error basis is read off the assembled model (translational models only).

Runs use ``simulate(method="fixed", n_transient=20, shooting=1)`` with the default
``transient_gradient="periodic"``: a short transient, one Newton step of the shooting method onto
the period-1 orbit (Keller 1977; Seydel 2010 §7.3), so the objective is the steady state's, and
the exact gradient of that steady response (see :mod:`gearjax.solve`); one compilation for every
design (``steps_per_period`` fixed from the stiffest design inside the bounds). Without the
shooting step a 20-period transient left study (a)'s lightly damped stage 2e-4 off its steady
objective, and every gradient warned that the window was not period-1.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping, Sequence

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from gearjax import solve

from .objectives import smooth_quantile
from .variables import OptimisationInputError, Variable, apply_values, resolve

__all__ = ["Problem", "PinErrors", "pin_error_basis", "FORWARD_MODE_MAX", "DEFAULT_SIMULATE"]

#: Forward mode (``jax.jacfwd``: cost ∝ number of variables) up to this many variables, reverse
#: mode (``jax.grad``: cost independent of it, ~3× a forward run) beyond.
FORWARD_MODE_MAX = 2

DEFAULT_SIMULATE = dict(method="fixed", n_transient=20, shooting=1, n_periods=2, saveat="dense", n_per_period=16)


def _merge_simulate(given: Mapping | None) -> dict:
    """:data:`DEFAULT_SIMULATE` updated with the user's options; the default shooting step is
    dropped where ``simulate`` has none (adaptive steps, explicit save times, an option object,
    ``transient_gradient="full"``) unless the user asked for it."""
    given = dict(given or {})
    opts = {**DEFAULT_SIMULATE, **given}
    if "shooting" not in given:
        applies = (opts.get("method") == "fixed" and isinstance(opts.get("saveat"), str)
                   and opts.get("transient_gradient", "periodic") != "full"
                   and "window" not in given and "step" not in given)
        if not applies:
            opts.pop("shooting")
    return opts


def pin_error_basis(model, n_planets: int | None = None) -> np.ndarray:
    """(m, 2N) map from pin-hole errors (tangential, radial per planet, [m], the builders'
    `pin_errors` order) to the mesh transmission errors of `model` [m] (module docstring)."""
    lab = {l: i for i, l in enumerate(model.dof_labels)}
    planets = sorted({model.dof_labels[i].rsplit(".", 1)[0] for i in range(model.n_dofs)
                      if model.dof_labels[i].endswith(".zeta")})
    if not planets:
        raise OptimisationInputError("pin-hole errors need a translational model (planet .zeta/.eta dofs)")
    planets.sort(key=lambda p: (len(p), p))
    if n_planets is not None:
        planets = planets[:n_planets]
    V = np.asarray(model.mesh_rows)
    cols = []
    for p in planets:
        cols.append(V[:, lab[f"{p}.eta"]])   # tangential
        cols.append(V[:, lab[f"{p}.zeta"]])  # radial
    return np.stack(cols, axis=1)


@dataclasses.dataclass(frozen=True)
class PinErrors:
    """Sampled pin-hole errors for a robust objective: errors = tolerance × ξ with ξ uniform in
    [−1, 1] per planet and direction (tangential, radial), `n_samples` draws from
    ``jax.random.PRNGKey(seed)``, added to the model's own errors. `statistic` "mean" or
    "quantile" (smooth `p`-quantile). The tolerance is `tolerance` [m] or the design variable
    ``pin_error.tolerance``."""

    tolerance: float = 10e-6
    n_samples: int = 8
    seed: int = 0
    statistic: str = "quantile"
    p: float = 0.9

    def __post_init__(self):
        if self.statistic not in ("mean", "quantile"):
            raise OptimisationInputError(f"PinErrors.statistic must be 'mean' or 'quantile', got {self.statistic!r}")
        if not (self.n_samples >= 2 and int(self.n_samples) == self.n_samples):
            raise OptimisationInputError(f"PinErrors.n_samples must be an integer ≥ 2, got {self.n_samples!r}")
        if not (math.isfinite(self.tolerance) and self.tolerance > 0):
            raise OptimisationInputError(f"PinErrors.tolerance must be > 0 [m], got {self.tolerance!r}")

    def unit_samples(self, n_cols: int) -> jax.Array:
        return jax.random.uniform(jax.random.PRNGKey(int(self.seed)), (int(self.n_samples), n_cols),
                                  minval=-1.0, maxval=1.0)

    def to_dict(self):
        return dataclasses.asdict(self)


def _value_grad_hessian(f: Callable) -> Callable:
    """x → (f, ∇f, symmetrised ∇²f): forward over reverse mode, one reverse pass per Hessian column."""

    def vgh(x):
        def grad_aux(xx):
            val, g = jax.value_and_grad(f)(xx)
            return g, (val, g)

        h, (val, g) = jax.jacfwd(grad_aux, has_aux=True)(x)
        return val, g, 0.5 * (h + h.T)

    return vgh


def _value_and_derivative(f: Callable, mode: str) -> Callable:
    """x → (f(x), ∂f/∂x) by forward mode (``jacfwd``, the value riding along as aux: one trace of
    the solver) or reverse mode (``value_and_grad``)."""
    if mode == "forward":
        def value_twice(x):
            val = f(x)
            return val, val

        def vg(x):
            g, val = jax.jacfwd(value_twice, has_aux=True)(x)
            return val, g

        return vg
    if mode == "reverse":
        return jax.value_and_grad(f)
    raise OptimisationInputError(f"`mode` must be 'forward' or 'reverse', got {mode!r}")


class Problem:
    """A design problem (module docstring).

    - `models`: a :class:`~gearjax.model.GearTrainModel` or a sequence of them with one structure
      (e.g. one per speed of a band); members whose radial stiffness is a variable must be built
      floating (the variable is their support).
    - `variables`: :class:`~optim.variables.Variable` s; `objective`: ``objective(model, run)``
      (:mod:`optim.objectives`).
    - `simulate`: options of :func:`gearjax.solve.simulate`, over :data:`DEFAULT_SIMULATE`
      (the default shooting step is dropped where it does not apply; give ``shooting=0`` for a
      plain transient); with the fixed method `steps_per_period` is fixed from the stiffest design.
    - `errors`: :class:`PinErrors` for a robust objective; `spec`: the JSON-able description the
      problem was built from (saved with results so :func:`optim.loop.reproduce` can rebuild it).
    """

    def __init__(self, models, variables: Sequence[Variable], objective: Callable, *,
                 simulate: Mapping | None = None, errors: PinErrors | None = None, spec: Mapping | None = None):
        self.models = list(models) if isinstance(models, (list, tuple)) else [models]
        if not self.models:
            raise OptimisationInputError("`models` is empty")
        self.variables = list(variables)
        if not self.variables:
            raise OptimisationInputError("no design variables given")
        for v in self.variables:
            if not isinstance(v, Variable):
                raise OptimisationInputError(f"variables must be optim.Variable, got {type(v).__name__}")
        self.edits = resolve(self.models[0], self.variables)
        for m in self.models[1:]:
            resolve(m, self.variables)
        self.objective = objective
        self.errors = errors
        self.spec = dict(spec or {})
        self.tol_index = next((i for i, v in enumerate(self.variables) if v.quantity == "tolerance"), None)
        if self.tol_index is not None and errors is None:
            raise OptimisationInputError("variable 'pin_error.tolerance' needs `errors=PinErrors(...)`")
        opts = _merge_simulate(simulate)
        if opts.get("method") == "fixed" and opts.get("steps_per_period") is None:
            hi = [v.upper if v.quantity in ("radial_stiffness",) else v.start_ for v in self.variables]
            spp = []
            for m in self.models:
                stiff = apply_values(m, self.variables, self.edits, [jnp.asarray(x) for x in hi])
                spp.append(solve.fixed_step_count(stiff, opts.get("period"), stability=opts.get("stability", solve.STABILITY_DEFAULT),
                                                  n_per_period=1 if opts.get("saveat") == "poincare"
                                                  else int(opts.get("n_per_period", 16))))
            opts["steps_per_period"] = int(max(spp))
        self.simulate_options = opts
        if errors is not None:
            self.basis = jnp.asarray(pin_error_basis(self.models[0]))
            self.unit = errors.unit_samples(self.basis.shape[1])
        self._vg = {}

    # ------------------------------------------------------------------ evaluation
    @property
    def n(self) -> int:
        return len(self.variables)

    def start(self) -> np.ndarray:
        return np.array([v.to_unconstrained() for v in self.variables])

    def physical(self, z) -> jax.Array:
        return jnp.stack([v.to_physical(z[i]) for i, v in enumerate(self.variables)])

    def designed(self, values, model=None):
        """The model (default the first) with the physical `values` applied."""
        return apply_values(self.models[0] if model is None else model, self.variables, self.edits, values)

    def run(self, model, check: bool = False):
        return solve.simulate(model, check=check, **self.simulate_options)

    def _per_model(self, model, values):
        run = self.run
        if self.errors is None:
            return self.objective(model, run)
        tol = values[self.tol_index] if self.tol_index is not None else self.errors.tolerance

        def sample(xi):
            te = model.meshes.te_const + self.basis @ (tol * xi)
            return self.objective(eqx.tree_at(lambda m: m.meshes.te_const, model, te), run)

        vals = jax.vmap(sample)(self.unit)
        if self.errors.statistic == "mean":
            return jnp.mean(vals)
        return smooth_quantile(vals, self.errors.p)

    def value(self, values):
        """Objective at physical `values` (sequence in variable order); traceable."""
        values = [jnp.asarray(x, dtype=float) for x in values]
        tot = 0.0
        for m in self.models:
            tot = tot + self._per_model(apply_values(m, self.variables, self.edits, values), values)
        return tot / len(self.models)

    def loss(self, z):
        return self.value(list(self.physical(z)))

    def mode(self) -> str:
        return "forward" if self.n <= FORWARD_MODE_MAX else "reverse"

    def value_and_grad(self, mode: str | None = None):
        """jitted z → (objective, ∂objective/∂z): forward mode (``jacfwd``) for ≤
        :data:`FORWARD_MODE_MAX` variables, reverse mode (``grad``) otherwise, unless `mode`."""
        mode = mode or self.mode()
        if mode not in self._vg:
            self._vg[mode] = eqx.filter_jit(_value_and_derivative(self.loss, mode))
        return self._vg[mode]

    def value_grad_hessian(self):
        """jitted z → (objective, gradient, Hessian) in the unconstrained variables: forward over
        reverse mode through the solver (exact to second order with the default periodic-orbit
        rule; for Newton-type methods). Costs about 3 forward runs for two variables (2.7–3.3×
        measured on study (a), benchmarks/RESULTS_optim.md)."""
        if "hessian" not in self._vg:
            self._vg["hessian"] = eqx.filter_jit(_value_grad_hessian(self.loss))
        return self._vg["hessian"]

    def from_fractions(self, u) -> jax.Array:
        """Physical values at fractions `u` ∈ [0, 1]ⁿ of the bounds (:meth:`Variable.from_fraction`)."""
        return jnp.stack([v.from_fraction(u[i]) for i, v in enumerate(self.variables)])

    def fraction_value_grad_hessian(self):
        """jitted u → (objective, gradient, Hessian) in the box coordinates u ∈ [0, 1]ⁿ (fraction of
        each variable's bounds along its scale), forward over reverse mode: for
        :func:`optim.newton.projected_newton`, which holds bounds by projection, not by a sigmoid."""
        if "fraction-hessian" not in self._vg:
            self._vg["fraction-hessian"] = eqx.filter_jit(
                _value_grad_hessian(lambda u: self.value(list(self.from_fractions(u)))))
        return self._vg["fraction-hessian"]

    def physical_value_and_grad(self, values, mode: str | None = None) -> tuple[float, np.ndarray]:
        """(objective, ∂objective/∂value) at physical `values`, through one jitted program per mode
        (compiled once; its value is the plain objective, so finite differences of it check the
        gradient without a second compilation)."""
        mode = mode or self.mode()
        key = ("physical", mode)
        if key not in self._vg:
            self._vg[key] = eqx.filter_jit(_value_and_derivative(lambda xx: self.value(list(xx)), mode))
        val, g = self._vg[key](jnp.asarray(values, dtype=float))
        return float(val), np.asarray(g)

    def physical_gradient(self, values, mode: str | None = None) -> np.ndarray:
        """∂objective/∂value at physical `values` (for checks against finite differences)."""
        return self.physical_value_and_grad(values, mode)[1]

    def resimulate(self, values) -> float:
        """The objective at `values` with plain :func:`gearjax.solve.simulate` calls (no jit of the
        whole objective, no vmap over models), for checking a saved optimum."""
        values = [jnp.asarray(float(x)) for x in values]
        out = []
        for m in self.models:
            md = apply_values(m, self.variables, self.edits, values)
            if self.errors is None:
                out.append(float(self.objective(md, lambda mm: solve.simulate(mm, **self.simulate_options))))
            else:
                out.append(float(self._per_model(md, values)))
        return float(np.mean(out))

    def describe(self) -> dict:
        sim = {k: (v if isinstance(v, (int, float, str, bool, type(None))) else repr(v))
               for k, v in self.simulate_options.items()}
        return {"spec": self.spec, "variables": [v.to_dict() for v in self.variables], "simulate": sim,
                "errors": None if self.errors is None else self.errors.to_dict(), "gradient_mode": self.mode()}
