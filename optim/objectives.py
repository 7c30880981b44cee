"""Smooth objectives of a design, evaluated through :func:`gearjax.solve.simulate` (or the
quasi-static solve), and the robust statistics over sampled manufacturing errors.

An objective is a callable ``objective(model, run) -> scalar`` where ``run(model)`` integrates the
model with the problem's options (:class:`optim.problem.Problem`) and returns its
:class:`~gearjax.solve.SimulationResult`; quasi-static objectives ignore `run`. Every one is
differentiable (log-sum-exp smooth maxima, no ``float()``):

- :func:`dynamic_lsc`: the smooth dynamic load-sharing coefficient of a mesh group over the
  steady-state window (Sun, Wu, Yan & Zhao eq 1, instantaneous definition, smooth maximum over the
  planets; :func:`gearjax.analysis.smooth_load_sharing`), one group or a weighted sum of groups.
- :func:`static_lsc`: the same on the quasi-static mesh forces at `n_points` mesh positions
  (:func:`gearjax.static.static_equilibrium`, implicit differentiation).
- :func:`peak_to_peak_force`: smooth max − smooth min over time of the mesh force, mean over the
  group [N]; :func:`dynamic_factor`: smooth max of |F| over the window divided by the quasi-static
  peak (AGMA 2101/ISO 6336-1 dynamic factor K_v as a force ratio).
- :func:`rms_te`: RMS of the dynamic transmission error (mesh deflection about its mean) [m],
  mean over the group.
- :func:`vibration_amplitude`: √2 × RMS about the mean of one coordinate (the amplitude of a
  harmonic signal) [m or rad]; over a band of speeds the problem averages it over its models.

Robust statistics (over Monte Carlo samples of the errors): :func:`smooth_quantile` — a
kernel-smoothed empirical quantile (Nadaraya 1964, "Some new estimates for distribution
functions", Theory Probab. Appl. 9: the empirical CDF smoothed by a logistic kernel of width τ),
solved by bisection and differentiated implicitly: dq/dx_i = w_i/Σw, w_i = K′((q − x_i)/τ).
"""

from __future__ import annotations

from collections.abc import Sequence

import jax
import jax.numpy as jnp

from gearjax import analysis

__all__ = ["dynamic_lsc", "static_lsc", "peak_to_peak_force", "dynamic_factor", "rms_te",
           "vibration_amplitude", "smooth_quantile", "OBJECTIVES", "make_objective"]


def _group_idx(model, kind, stage, group):
    if group is not None:
        groups = analysis.named_mesh_groups(model)
        if group not in groups:
            raise ValueError(f"Unknown mesh group {group!r}; the model has {sorted(groups)}.")
        return jnp.asarray(groups[group])
    return jnp.asarray(analysis.planet_meshes(model, kind=kind, stage=stage))


def dynamic_lsc(kind: str = "sun-planet", stage: int = 0, *, group: str | None = None,
                groups: Sequence[tuple] | None = None, temperature: float = 0.01):
    """Smooth time-mean dynamic load-sharing coefficient of one mesh group, or Σ w·LSC over
    `groups` = [(kind, stage, weight) or (group_name, weight), …]."""
    def one(model, forces, k, s, g):
        return analysis.load_sharing(model, forces, kind=k, stage=s, group=g, temperature=temperature).smooth_mean

    def objective(model, run):
        r = run(model)
        if groups is None:
            return one(model, r.mesh_force, kind, stage, group)
        total = 0.0
        for gspec in groups:
            if len(gspec) == 2:
                total = total + gspec[1] * one(model, r.mesh_force, None, 0, gspec[0])
            else:
                total = total + gspec[2] * one(model, r.mesh_force, gspec[0], gspec[1], None)
        return total

    return objective


def static_lsc(kind: str = "sun-planet", stage: int = 0, *, n_points: int = 8, temperature: float = 0.005):
    """Smooth mean quasi-static load-sharing coefficient over `n_points` mesh positions of one period."""
    from gearjax import static

    def objective(model, run):
        del run
        f = jnp.min(model.mesh_frequency)
        ts = jnp.arange(n_points) / (n_points * f)
        res = static.static_equilibrium(model, ts, check=False)
        return analysis.load_sharing(model, res.mesh_force, kind=kind, stage=stage,
                                     temperature=temperature).smooth_mean

    return objective


def _smooth_range(x, rel_temperature=0.01):
    scale = jnp.maximum(jnp.std(x, axis=0), 1e-30)
    tau = rel_temperature * scale
    hi = analysis.smooth_max(x, tau, axis=0)
    lo = -analysis.smooth_max(-x, tau, axis=0)
    return hi - lo


def peak_to_peak_force(kind: str = "sun-planet", stage: int = 0, *, group: str | None = None):
    """Smooth peak-to-peak of the dynamic mesh force over the window [N], mean over the group."""
    def objective(model, run):
        r = run(model)
        f = r.mesh_force[:, _group_idx(model, kind, stage, group)]
        return jnp.mean(_smooth_range(f))

    return objective


def dynamic_factor(kind: str = "sun-planet", stage: int = 0, *, group: str | None = None,
                   temperature: float = 0.01):
    """Smooth dynamic factor: smooth max_t |F| / max of the quasi-static |F| (at the window's
    times), largest over the group (smooth)."""
    from gearjax import static

    def objective(model, run):
        r = run(model)
        idx = _group_idx(model, kind, stage, group)
        fd = jnp.abs(r.mesh_force[:, idx])
        st = static.static_equilibrium(model, r.ts, check=False)
        fs = jax.lax.stop_gradient(jnp.max(jnp.abs(st.mesh_force[:, idx]), axis=0))
        ratio = analysis.smooth_max(fd, temperature * jnp.max(fd), axis=0) / fs
        return analysis.smooth_max(ratio, temperature)

    return objective


def rms_te(kind: str = "sun-planet", stage: int = 0, *, group: str | None = None):
    """RMS dynamic transmission error [m] (mesh deflection about its mean), mean over the group."""
    def objective(model, run):
        r = run(model)
        return jnp.mean(analysis.rms_dte(r.mesh_deflection[:, _group_idx(model, kind, stage, group)]))

    return objective


def vibration_amplitude(dof: str, *, rate: bool = False):
    """√2 × RMS about the mean of coordinate `dof` (a ``dof_labels`` entry, e.g. "ring.u") over
    the window, or of its rate with `rate`."""
    def objective(model, run):
        if dof not in model.dof_labels:
            raise ValueError(f"vibration_amplitude: unknown dof {dof!r}; the model has {list(model.dof_labels)}")
        r = run(model)
        i = model.dof_labels.index(dof)
        x = (r.qdot if rate else r.q)[:, i]
        return jnp.sqrt(2.0) * analysis.rms(x)

    return objective


def smooth_quantile(x, p: float = 0.9, *, width: float = 0.05):
    """Kernel-smoothed p-quantile of the samples `x` (module docstring): q with
    mean σ((q − x_i)/τ) = p, τ = `width` × std(x) (≥ a tiny floor). Differentiable in x."""
    if not 0.0 < p < 1.0:
        raise ValueError(f"`p` must be in (0, 1), got {p}")
    x = jnp.asarray(x)
    xs = jax.lax.stop_gradient(x)
    tau_x = jnp.maximum(width * jnp.std(x), 1e-12 * (jnp.max(jnp.abs(x)) + 1e-300))
    tau = jax.lax.stop_gradient(tau_x)

    def cdf(q):
        return jnp.mean(jax.nn.sigmoid((q - xs) / tau))

    lo, hi = jnp.min(xs) - 20 * tau, jnp.max(xs) + 20 * tau

    def body(_, ab):
        a, b = ab
        m = 0.5 * (a + b)
        below = cdf(m) < p
        return jnp.where(below, m, a), jnp.where(below, b, m)

    a, b = jax.lax.fori_loop(0, 100, body, (lo, hi))
    q = jax.lax.stop_gradient(0.5 * (a + b))
    # implicit derivative of F(q, x, τ) = mean σ((q − x_i)/τ) − p = 0:
    # dq = Σ w_i dx_i + (Σ w_i u_i) dτ, u_i = (q − x_i)/τ, w_i = σ′(u_i)/Σ σ′
    u = (q - xs) / tau
    s = jax.nn.sigmoid(u)
    w = s * (1.0 - s)
    w = w / jnp.sum(w)
    return q + jnp.sum(w * (x - xs)) + jnp.sum(w * u) * (tau_x - tau)


#: Objective names of the command line and the saved configs → factory.
OBJECTIVES = {
    "dynamic_lsc": dynamic_lsc,
    "static_lsc": static_lsc,
    "peak_to_peak_force": peak_to_peak_force,
    "dynamic_factor": dynamic_factor,
    "rms_te": rms_te,
    "vibration_amplitude": vibration_amplitude,
}


def make_objective(spec):
    """An objective from a name or {"name": …, options…} (the saved-config form)."""
    if isinstance(spec, str):
        spec = {"name": spec}
    spec = dict(spec)
    name = spec.pop("name", None)
    if name not in OBJECTIVES:
        raise ValueError(f"unknown objective {name!r}; valid: {sorted(OBJECTIVES)}")
    return OBJECTIVES[name](**spec)
