"""Parametric stability of a periodic model: the monodromy matrix and its Floquet multipliers.

A time-varying mesh stiffness k(t) = k̄ + Σ_r (a_r cos 2πr f t + b_r sin 2πr f t) makes the
equations of motion of a gear train periodic in time. By Floquet theory (e.g. Nayfeh & Mook 1979,
*Nonlinear Oscillations*, ch. 5) the variational equation δy' = A(t) δy along a periodic motion has
a fundamental matrix over one period T, the monodromy matrix Φ = ∂y(T)/∂y(0); its eigenvalues are
the Floquet multipliers μ, and a motion is asymptotically stable when every |μ| < 1 (growth rate
σ = ln|μ| / T < 0). Where the stiffness fluctuation is large, or the mesh frequency lies near twice
a natural frequency (or near the sum of two), the multipliers leave the unit circle: the
parametric instability of planetary gears studied by Lin & Parker 2002 ("Planetary gear parametric
instability caused by mesh stiffness variation", J. Sound Vib. 249(1), 129–145).

- :func:`monodromy_matrix`: Φ of the fixed-step RK4 period map (the integrator of
  ``simulate(method="fixed")``) by forward-mode differentiation, ``jax.jacfwd``, in the solver's
  scaled state. Pure JAX: ``jit`` and ``vmap`` over models work.
- :func:`floquet`: the multipliers, their growth rates and a stability verdict
  (:class:`FloquetResult`); rigid-body modes (multiplier 1, a Jordan block) are set apart.

For a model without a backlash law and without further force families (clutches, tooth friction)
the equations are linear, the variational equation does not depend on the motion, and the result
does not depend on `y0`. For a nonlinear model, Φ is that of the motion started at `y0`: the
multipliers are those of a periodic orbit only when `y0` lies on it (e.g. the end state of a
settled ``simulate`` run, or ``SteadyWindow(shooting=...)``).

Accuracy: the RK4 map reproduces exp(λh) to O((|λ|h)⁵) per step; on a lightly damped mode of
frequency ω it adds a numerical damping ratio ≈ (ωh)⁵/144 (so a slower parametric growth would be
masked). The default step count is ρh ≤ 0.1 at the fastest rate ρ
(:func:`gearjax.solve.fixed_step_count`: numerical damping ratio ≤ 7e-8) and at least 128 steps per
period. Measured (``tests/test_floquet.py``): on the Mathieu equation at its principal resonance
(ωT = π) 128 steps give the growth rate to 1.4e-10 ω against 3 200 steps; on Lin & Parker's
stage at constant stiffness every growth rate equals Re λ of the state matrix to 2e-4 relative
(0.005 1/s on a mode at ω = 6.1e4 rad/s, ζ = 5e-4).

Units: SI (s, 1/s).
"""

from __future__ import annotations

import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, ArrayLike

from ._arrays import is_concrete
from .dynamics import make_system, natural_frequencies, to_scaled_state
from .model import GearTrainModel
from .nonlinear import _run

__all__ = ["FloquetResult", "monodromy_matrix", "floquet"]

#: default ρh of the monodromy's RK4 steps (tighter than the simulation default 0.5: RK4 damps a
#: mode of frequency ω numerically by a damping ratio ≈ (ωh)⁵/144, ≤ 7e-8 at ρh = 0.1)
STABILITY_FLOQUET = 0.1
#: default least number of RK4 steps per period (the unstable modes turn by ≈ π per period)
MIN_STEPS = 128


class FloquetResult(eqx.Module):
    """Floquet analysis of one period (see the module docstring).

    - `multipliers` (2n,) complex: eigenvalues μ of the monodromy matrix, by descending |μ|.
    - `growth_rates` (2n,) [1/s]: σ = ln|μ| / T, same order.
    - `neutral` (2n,) bool: the 2·`n_rigid` multipliers nearest 1, set apart as rigid-body motion
      (a free rotation is neutral, not unstable).
    - `period` [s]; `steps_per_period`; `n_rigid` (static): rigid-body modes of the model.
    """

    multipliers: Array
    growth_rates: Array
    neutral: Array
    period: float = eqx.field(static=True)
    steps_per_period: int = eqx.field(static=True)
    n_rigid: int = eqx.field(static=True)

    @property
    def max_growth_rate(self) -> float:
        """The largest σ [1/s] of the elastic (non-neutral) multipliers."""
        g = np.asarray(self.growth_rates)[~np.asarray(self.neutral)]
        return float(np.max(g)) if g.size else float("-inf")

    @property
    def spectral_radius(self) -> float:
        """max |μ| over the elastic multipliers."""
        m = np.abs(np.asarray(self.multipliers))[~np.asarray(self.neutral)]
        return float(np.max(m)) if m.size else 0.0

    @property
    def stable(self) -> bool:
        """True when every elastic multiplier lies inside the unit circle (σ < 0)."""
        return self.max_growth_rate < 0.0


def _check_period(model: GearTrainModel, period: float) -> None:
    """`period` must hold a whole number of cycles of every mesh and load excitation."""
    freqs = [np.asarray(model.meshes.frequency), np.asarray(model.meshes.te_freq).ravel(),
             np.asarray(model.loads.freq)[np.asarray(model.loads.amp) != 0]]
    f = np.concatenate([np.ravel(x) for x in freqs])
    f = f[f > 0]
    cycles = f * period
    bad = np.abs(cycles - np.round(cycles)) > 1e-6 * np.maximum(cycles, 1.0)
    if np.any(bad | (np.round(cycles) < 1)):
        raise ValueError(
            f"`period` = {period:.6g} s is not a common period of the model's excitations (frequencies "
            f"{np.unique(f).round(6).tolist()} Hz hold {cycles[bad | (np.round(cycles) < 1)].round(4).tolist()} cycles); "
            "pass a common period (a whole number of cycles of every mesh and load frequency).")


def monodromy_matrix(model: GearTrainModel, y0: ArrayLike, *, period: ArrayLike, steps_per_period: int) -> Array:
    """Φ = ∂P/∂y (2n, 2n) of the RK4 period map P over one `period` [s] from t = 0 at `y0` = (q, q̇) in
    physical units, with `steps_per_period` constant steps; Φ is returned in the solver's scaled
    state (its eigenvalues are those of the physical Φ: the scaling is a similarity). Pure JAX."""
    sp = int(steps_per_period)
    if sp <= 0:
        raise ValueError(f"`steps_per_period` must be a positive integer; got {steps_per_period!r}.")
    system = make_system(model)
    n = model.n_dofs
    y0 = jnp.asarray(y0, dtype=float)
    if y0.shape != (2 * n,):
        raise ValueError(f"`y0` must have shape (2n,) = ({2 * n},); got {y0.shape}.")
    ys = to_scaled_state(system.scales, y0[:n], y0[n:])
    h = system.scales.omega_ref * jnp.asarray(period, dtype=float) / sp
    return _monodromy(system, ys, h, sp)


@eqx.filter_jit
def _monodromy(system, ys, h, sp: int):
    return jax.jacfwd(lambda y: _run(system, y, 0, sp, h))(ys)


def _rigid_modes(model: GearTrainModel) -> int:
    w = np.asarray(natural_frequencies(model))
    return int(np.sum(w <= 1e-6 * max(float(np.max(w)), 1e-300)))


def floquet(
    model: GearTrainModel,
    *,
    period: float | None = None,
    steps_per_period: int | None = None,
    y0: ArrayLike | str = "static",
    stability: float = STABILITY_FLOQUET,
) -> FloquetResult:
    """Floquet multipliers of `model` over one period (see the module docstring).

    - `period` [s]: a common period of every excitation (default: the slowest mesh's period;
      ValueError when it is not a common period).
    - `steps_per_period`: RK4 steps (default :func:`gearjax.solve.fixed_step_count` at ρh ≤
      `stability`).
    - `y0`: "static" (the quasi-static equilibrium at t = 0, as ``simulate``), "zero", or
      (q, q̇) / an array (2n,) in physical units: the start of the motion linearised about (only
      a nonlinear model depends on it).

    Needs a concrete model (outside ``jit``); for batches use :func:`monodromy_matrix` under
    ``vmap``. Raises ValueError for a non-finite monodromy (a diverging step or a NaN in the model).
    """
    from .solve import _initial_state, fixed_step_count, mesh_period

    if not is_concrete(model):
        raise ValueError("`floquet` needs a concrete model; under jit/vmap use `monodromy_matrix`.")
    T = float(mesh_period(model)) if period is None else float(period)
    if not (math.isfinite(T) and T > 0):
        raise ValueError(f"`period` must be a finite positive time [s]; got {period!r}.")
    _check_period(model, T)
    sp = (fixed_step_count(model, T, stability=stability, min_steps=MIN_STEPS) if steps_per_period is None
          else int(steps_per_period))
    system = make_system(model)
    ys = _initial_state(model, system, None if isinstance(y0, str) and y0 == "static" else y0)
    h = system.scales.omega_ref * T / sp
    phi = np.asarray(_monodromy(system, ys, h, sp))
    if not np.all(np.isfinite(phi)):
        raise ValueError(f"the monodromy matrix is not finite ({sp} RK4 steps per period of {T:.6g} s): "
                         "raise `steps_per_period` or check the model for NaN.")
    mu = np.linalg.eigvals(phi)
    order = np.argsort(-np.abs(mu), kind="stable")
    mu = mu[order]
    with np.errstate(divide="ignore"):
        sigma = np.log(np.abs(mu)) / T
    n_rigid = _rigid_modes(model)
    neutral = np.zeros(mu.shape, bool)
    if n_rigid:
        neutral[np.argsort(np.abs(mu - 1.0), kind="stable")[: 2 * n_rigid]] = True
    return FloquetResult(multipliers=jnp.asarray(mu), growth_rates=jnp.asarray(sigma), neutral=jnp.asarray(neutral),
                         period=T, steps_per_period=int(sp), n_rigid=n_rigid)
