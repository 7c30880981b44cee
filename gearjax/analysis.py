"""Post-processing: load sharing, dynamic factor, dynamic transmission error, spectra.

Load-sharing coefficient. For a stage with N planets and mesh forces F_n(t) of one
mesh kind (sun–planet by default), sampled at T instants (steady state, whole periods), the force
counted as the planet's share is the drive-flank force F⁺_n = max(F_n, 0): a mesh in back-side
contact or separated carries no drive-flank load share, so shares are never negative (forces are
positive on the loaded flank; for a reversed torque pass −F). Three definitions
(``definition=``):

- ``"ideal"`` (Kahraman 1994, "Load sharing characteristics of planetary transmissions",
  Mech. Mach. Theory 29: the dynamic load of a mesh over the ideal static load):

      K_n(t) = F⁺_n(t) / F_ideal,      F_ideal = T_c / (N r_b)  (`ideal_force`, see
      :func:`ideal_planet_force`), default F_ideal = (1/N) · window mean of Σ_m F_m(t) (signed;
      for a steady-state window of whole periods this is T_c / (N r_b) of the transmitted torque).

  The reference is fixed, so contact loss at some instant cannot blow it up, and the time mean per
  planet, `per_planet_mean` = F̄⁺_n / F_ideal, is the mean-load share: 1 for a perfect train
  whatever the mesh phasing, and nearly insensitive to the sampling (whole periods; within
  2·10⁻⁴ at 16 samples per mesh period for the ngw3-sugar-mill preset without errors). Its max over t
  and n (`max`, `mean` of K(t)) also contains the mesh-force ripple: for a perfect train in a
  dynamic run it is the mesh dynamic factor, > 1 (≈ 1.17 max, 1.08 mean for the ngw3-sugar-mill
  preset without errors, sequential phasing) — Kahraman's K_DLS combines unequal sharing and dynamics.
- ``"peak"``: each planet's peak force relative to the mean of the peaks,

      K_n = max_t F⁺_n(t) / ((1/N) Σ_m max_t F⁺_m(t)),     K = max_n K_n.

  It compares the planets only: 1 for a perfect train (identical planets see the same force
  history, shifted in time), ≤ N, insensitive to the common dynamic amplification, and defined
  under contact loss while some planet carries load. K_n does not depend on t: `per_planet` and
  `curve` hold it broadcast over the samples and `max` = `mean` = K. It needs the peaks resolved:
  with sequential phasing use a multiple of N samples per mesh period (each planet then sees the
  same phases). Otherwise the sampled peaks differ between identical planets by a first-order
  sampling error (mesh forces have corners at the tooth-pair changes): for the ngw3-sugar-mill
  preset without errors K = 1.0155 / 1.0078 / 1.0002 with 16 / 32 / 48 samples per mesh period,
  against 1.0027 from a 10 µm pin-hole error.
- ``"instantaneous"`` (default; Sun, Wu, Yan & Zhao, "Dynamic Analysis of Load Distribution
  Optimization in Low-Speed Heavy-Duty Multi-Stage Planetary Gear System", eq 1:
  K = max_n F_n / ((1/N) Σ F_n)) — the definition of the papers whose claims the presets check,
  1 for identical planets in phase:

      K_n(t) = F⁺_n(t) / ((1/N) Σ_m F⁺_m(t)).

  With the clipping it lies in [0, N]. It reads out-of-phase mesh-stiffness variation of a
  perfect train as unequal sharing (the same numbers as "ideal" for that preset: its total
  force is nearly constant), and under contact loss instants of small total load dominate its maximum.

In statics with a torque balance (Σ_n F_n r_b = T_c at every instant) "ideal" and "instantaneous"
coincide unless a force is clipped.

For "ideal" and "instantaneous", K(t) = max_n K_n(t) is the curve and `max`, `mean` its max and
mean over the samples. Where the reference force (denominator) is ≤ 0 — all meshes of the group
unloaded — the coefficient is NaN (and a RuntimeWarning is issued for concrete inputs): it is
undefined there, and NaN propagates to `max`/`mean` rather than returning a number. The
:class:`LoadSharing` result records `definition` and `reference_force`.

Smooth variants (optimisation). The max over planets is replaced by the log-sum-exp smooth maximum

    smax_τ(x) = τ · log Σ_n exp(x_n / τ),     max x ≤ smax_τ(x) ≤ max x + τ log N,

with the temperature τ in the units of K (dimensionless; default 0.01, so the bias is at most
0.011 for N = 3); the time maximum gets the same treatment with its own temperature (for "peak" the
per-planet peaks are smax over time of F⁺_n / F̄ − τ_t log T, F̄ the mean clipped planet force, exact
for steady forces). The clip is smooth there: F⁺ ≈ s · softplus(F / s) = s log(1 + e^{F/s}) with
the force scale s = `clip_scale` [N] (default 10⁻³ × the RMS mesh force): it differs from
max(F, 0) by at most s log 2 (at F = 0) and by s·e^{−F/s} for F > 0. `smooth_abs=ε` (legacy)
replaces F by √(F² + ε²) first, which counts back-side contact as load.
"""

from __future__ import annotations

import warnings

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, ArrayLike, Float

from ._arrays import as_float_or_none, is_concrete
from .model import GearTrainModel

__all__ = [
    "mesh_groups",
    "named_mesh_groups",
    "planet_meshes",
    "smooth_max",
    "LoadSharing",
    "DEFINITIONS",
    "ideal_planet_force",
    "load_sharing",
    "load_sharing_from_forces",
    "smooth_load_sharing",
    "dynamic_factor",
    "rms",
    "rms_dte",
    "spectrum",
    "mesh_order_peaks",
]


def mesh_groups(model: GearTrainModel) -> dict[tuple[int, str], tuple[int, ...]]:
    """Mesh indices grouped by (stage, kind), each group ordered by planet index.

    Uses the model's static `mesh_stage`, `mesh_kinds`, `mesh_planet`. Meshes without a planet
    (planet index −1) are ordered after the planet meshes, in model order.
    """
    groups: dict[tuple[int, str], list[int]] = {}
    for j, (s, kind) in enumerate(zip(model.mesh_stage, model.mesh_kinds)):
        groups.setdefault((int(s), kind), []).append(j)
    out = {}
    for key, idx in groups.items():
        idx.sort(key=lambda j: (model.mesh_planet[j] < 0, model.mesh_planet[j], j))
        out[key] = tuple(idx)
    return out


def named_mesh_groups(model: GearTrainModel) -> dict[str, tuple[int, ...]]:
    """Mesh indices by group name, each ordered by planet index: the user's `Mesh.group` names
    where given (e.g. a Ravigneaux set's "s1-a" and "s2-b" sun–planet families), else
    "<stage>.<kind>" (e.g. "0.sun-planet")."""
    groups: dict[str, list[int]] = {}
    names = model.meshes.groups
    for j, (s, kind) in enumerate(zip(model.mesh_stage, model.mesh_kinds)):
        name = names[j] if names and names[j] else f"{int(s)}.{kind}"
        groups.setdefault(name, []).append(j)
    return {k: tuple(sorted(v, key=lambda j: (model.mesh_planet[j] < 0, model.mesh_planet[j], j)))
            for k, v in groups.items()}


def planet_meshes(model: GearTrainModel, *, kind: str = "sun-planet", stage: int = 0) -> tuple[int, ...]:
    """Indices of the `kind` meshes of `stage` that belong to a planet, ordered by planet index."""
    idx = [
        j
        for j in range(model.n_meshes)
        if model.mesh_kinds[j] == kind and model.mesh_stage[j] == stage and model.mesh_planet[j] >= 0
    ]
    if not idx:
        raise ValueError(
            f"No {kind!r} planet meshes in stage {stage}; available (stage, kind) groups: "
            f"{sorted(mesh_groups(model))}."
        )
    idx.sort(key=lambda j: model.mesh_planet[j])
    return tuple(idx)


def smooth_max(x: ArrayLike, temperature: ArrayLike, axis: int = -1) -> Array:
    """Log-sum-exp smooth maximum τ log Σ exp(x/τ) along `axis` (≥ max, ≤ max + τ log N)."""
    x = jnp.asarray(x)
    t = jnp.asarray(temperature)
    return t * jax.scipy.special.logsumexp(x / t, axis=axis)


DEFINITIONS = ("ideal", "peak", "instantaneous")
DEFAULT_DEFINITION = "instantaneous"
CLIP_WIDTH = 1e-3  # default soft-clip force scale, relative to the RMS mesh force


class LoadSharing(eqx.Module):
    """Load-sharing coefficients of one group of N planet meshes (module docstring for the
    definitions).

    - `per_planet`: (T, N) K_n(t) = F⁺_n(t) / F_ref(t) ("instantaneous", "ideal"), or the
      per-planet peak share K_n broadcast over the T samples ("peak"); `curve`: (T,)
      K(t) = max_n K_n(t).
    - `per_planet_mean`: (N,) time mean of `per_planet` (for "ideal" the mean-load share
      F̄⁺_n / F_ideal; for "peak" K_n).
    - `max`, `mean`: max and mean of K(t) over the samples (equal for "peak"). NaN where the
      reference force is ≤ 0 (all meshes of the group unloaded).
    - `smooth_curve`: (T,) smax_τ over planets; `smooth_mean`: its mean over the samples;
      `smooth_peak`: smax over time (temperature `time_temperature`) of `smooth_curve` ("peak":
      the time maximum is already inside the per-planet peaks, so `smooth_peak` = `smooth_mean`).
      The smooth quantities use the soft clip F⁺ ≈ s·softplus(F/s) with s = `clip_scale`.
    - `forces`: (T, N) the mesh forces used [N], *before* clipping (signed: back-side contact < 0);
      `reference_force`: (T,) F_ref [N] of the hard-clipped quantities (constant over T for "ideal";
      for "peak" the mean of the per-planet peak forces); `clip_scale`: s [N].
    - `definition`: "instantaneous" | "ideal" | "peak" (static); `meshes`: static mesh indices.
    """

    per_planet: Float[Array, "T N"]
    per_planet_mean: Float[Array, " N"]
    curve: Float[Array, " T"]
    max: Float[Array, ""]
    mean: Float[Array, ""]
    smooth_curve: Float[Array, " T"]
    smooth_mean: Float[Array, ""]
    smooth_peak: Float[Array, ""]
    forces: Float[Array, "T N"]
    reference_force: Float[Array, " T"]
    clip_scale: Float[Array, ""]
    meshes: tuple[int, ...] = eqx.field(static=True, default=())
    definition: str = eqx.field(static=True, default=DEFAULT_DEFINITION)


def ideal_planet_force(torque: ArrayLike, base_radius: ArrayLike, n_planets: int) -> Array:
    """Ideal (perfectly equal) static share of one planet mesh, F_ideal = T / (N r_b) [N], from the
    torque T [N m] on the central member and its base radius r_b [m] (Kahraman 1994)."""
    return jnp.asarray(torque, dtype=float) / (n_planets * jnp.asarray(base_radius, dtype=float))


def _safe_ratio(num: Array, den: Array) -> Array:
    """num / den where den > 0, NaN elsewhere (NaN-free gradients on the used branch)."""
    ok = den > 0
    return jnp.where(ok, num / jnp.where(ok, den, 1.0), jnp.nan)


def load_sharing_from_forces(
    forces: ArrayLike,
    *,
    definition: str = DEFAULT_DEFINITION,
    ideal_force: ArrayLike | None = None,
    temperature: float = 0.01,
    time_temperature: float | None = None,
    clip_scale: ArrayLike | None = None,
    smooth_abs: float | None = None,
    meshes: tuple[int, ...] = (),
) -> LoadSharing:
    """:class:`LoadSharing` from planet mesh forces `forces` (T, N) [N] (or (N,) for one instant).

    - `definition`: "instantaneous" (default: F⁺_n(t) over the instant's mean; Sun, Wu, Yan & Zhao
      eq 1), "ideal" (F⁺_n(t) / F_ideal; Kahraman 1994) or "peak" (max_t F⁺_n over the mean of the
      peaks); module docstring.
    - `ideal_force`: F_ideal [N] for "ideal", e.g. :func:`ideal_planet_force` (T / (N r_b)); default
      the window mean of the total mesh force divided by N. Ignored by the other definitions.
    - `temperature`: smooth max over planets (units of K); `time_temperature`: smooth max over time
      (default = `temperature`; for "peak" in units of the mean planet load).
    - `clip_scale`: force scale s [N] of the soft clip of the smooth quantities; default
      1e-3 × the RMS of `forces`.
    - `smooth_abs`: if given, F → √(F² + smooth_abs²) [N] first (legacy; makes back-side contact
      count as load — prefer the default clipping).

    Forces are positive on the loaded (drive) flank; for a train whose torque is reversed pass
    −forces. Where the reference force is ≤ 0 the coefficients are NaN (a RuntimeWarning is
    issued for concrete inputs). A negative force (back-flank contact) counts as no load (F⁺ = 0);
    "instantaneous" and "peak" then take the other planets' shares against their own mean, not
    against the design share, and say so with a RuntimeWarning for concrete inputs ("ideal", whose
    reference is the signed total or `ideal_force` = T/(N r_b), measures the overload against the
    design share).
    """
    if definition not in DEFINITIONS:
        raise ValueError(f"`definition` must be one of {DEFINITIONS}; got {definition!r}.")
    for name, val in (("temperature", temperature), ("time_temperature", time_temperature)):
        if val is not None and is_concrete(val) and not (np.all(np.isfinite(np.asarray(val)))
                                                         and np.all(np.asarray(val) > 0)):
            raise ValueError(f"`{name}` must be finite and > 0 (the smooth max's scale); got {val!r}.")
    f = jnp.atleast_2d(jnp.asarray(forces, dtype=float))
    # ("ideal" takes the signed total or the given design share as its reference: nothing to say)
    fn = np.asarray(f) if definition != "ideal" and is_concrete(f) and f.size else None
    if fn is not None and np.min(fn) < -0.01 * np.sqrt(np.mean(fn**2)):  # beyond 1 % of the RMS force
        warnings.warn(
            f"load sharing ({definition!r}): planet {int(np.argmin(np.min(fn, axis=0))) + 1} of the group has a negative "
            f"mesh force (down to {float(np.min(fn)):.4g} N: back-flank contact, or the damping term as the teeth "
            "separate), counted as no load; the others' shares are then relative to their own mean, not to the "
            "design share (definition 'ideal' with ideal_force = T/(N r_b) measures that)",
            RuntimeWarning, stacklevel=2)
    if smooth_abs is not None:
        f = jnp.sqrt(f**2 + jnp.asarray(smooth_abs) ** 2)
    tt = temperature if time_temperature is None else time_temperature

    # floats as arrays: a Python float would be a static argument, one compilation per value
    out = _load_sharing_core(f, definition, as_float_or_none(ideal_force), as_float_or_none(temperature),
                             as_float_or_none(tt), as_float_or_none(clip_scale), tuple(meshes))
    ref_h = out.reference_force
    if is_concrete(ref_h) and bool(np.any(~(np.asarray(ref_h) > 0))):
        warnings.warn(
            f"load sharing ({definition!r}): reference force ≤ 0 (all planet meshes of the group "
            f"unloaded on the drive flank) at {int(np.sum(~(np.asarray(ref_h) > 0)))} of {ref_h.shape[0]} samples; "
            "the coefficient is NaN there (reversed torque? pass −forces)", RuntimeWarning, stacklevel=2)
    return out


@eqx.filter_jit
def _load_sharing_core(f, definition: str, ideal_force, temperature, tt, clip_scale, meshes) -> LoadSharing:
    # one compiled program per (shape, definition): eager, this was some fifty op compilations
    n_t, n = f.shape[-2], f.shape[-1]

    # clipping: hard for the reported values, soft (softplus, scale s) for the smooth ones
    if clip_scale is None:
        s = CLIP_WIDTH * jnp.sqrt(jnp.mean(f**2))
    else:
        s = clip_scale
    s_safe = jnp.where(s > 0, s, 1.0)
    fh = jnp.maximum(f, 0.0)
    fs = jnp.where(s > 0, s_safe * jax.nn.softplus(f / s_safe), fh)

    if definition == "instantaneous":
        ref_h = jnp.mean(fh, axis=-1)
        ref_s = jnp.mean(fs, axis=-1)
        kn = _safe_ratio(fh, ref_h[:, None])
        kns = _safe_ratio(fs, ref_s[:, None])
    elif definition == "ideal":
        if ideal_force is None:
            ref = jnp.mean(jnp.sum(f, axis=-1)) / n  # window mean of the total, signed
        else:
            ref = ideal_force  # scalar or (T,)
        ref_h = jnp.broadcast_to(ref, (n_t,))
        kn = _safe_ratio(fh, ref_h[:, None])
        kns = _safe_ratio(fs, ref_h[:, None])
    else:  # peak
        peaks = jnp.max(fh, axis=0)  # (N,)
        ref = jnp.mean(peaks)
        ref_h = jnp.broadcast_to(ref, (n_t,))
        kn = jnp.broadcast_to(_safe_ratio(peaks, ref), (n_t, n))
        # smooth: time smooth max of the soft-clipped forces in units of the mean planet load
        m = jnp.mean(fs)
        u = _safe_ratio(fs, m)
        p = smooth_max(u, tt, axis=0) - tt * np.log(n_t)  # (N,); exact for steady forces
        kns = jnp.broadcast_to(_safe_ratio(p, jnp.mean(p)), (n_t, n))

    curve = jnp.max(kn, axis=-1)
    sc = smooth_max(kns, temperature, axis=-1)
    smooth_peak = sc[0] if definition == "peak" else smooth_max(sc, tt, axis=-1)
    return LoadSharing(
        per_planet=kn,
        per_planet_mean=jnp.mean(kn, axis=0),
        curve=curve,
        max=jnp.max(curve),
        mean=jnp.mean(curve),
        smooth_curve=sc,
        smooth_mean=jnp.mean(sc),
        smooth_peak=smooth_peak,
        forces=f,
        reference_force=ref_h,
        clip_scale=s,
        meshes=tuple(meshes),
        definition=definition,
    )


def load_sharing(
    model: GearTrainModel,
    mesh_force: ArrayLike,
    *,
    kind: str = "sun-planet",
    stage: int = 0,
    group: str | None = None,
    definition: str = DEFAULT_DEFINITION,
    ideal_force: ArrayLike | None = None,
    temperature: float = 0.01,
    time_temperature: float | None = None,
    clip_scale: ArrayLike | None = None,
    smooth_abs: float | None = None,
) -> LoadSharing:
    """Load sharing of the `kind` planet meshes of `stage` (or of the named mesh `group`, see
    :func:`named_mesh_groups`) from mesh forces (T, m) [N].

    `mesh_force` is e.g. ``simulate(...).mesh_force`` (steady-state window, whole periods) or
    ``static_equilibrium(...).mesh_force``. `definition` etc.: :func:`load_sharing_from_forces`
    (module docstring).
    """
    if group is not None:
        groups = named_mesh_groups(model)
        if group not in groups:
            raise ValueError(f"Unknown mesh group {group!r}; the model has {sorted(groups)}.")
        idx = groups[group]
    else:
        idx = planet_meshes(model, kind=kind, stage=stage)
    f = jnp.asarray(mesh_force)[..., jnp.asarray(idx)]
    return load_sharing_from_forces(
        f, definition=definition, ideal_force=ideal_force, temperature=temperature,
        time_temperature=time_temperature, clip_scale=clip_scale, smooth_abs=smooth_abs, meshes=idx,
    )


def smooth_load_sharing(model, mesh_force, *, kind="sun-planet", stage=0, temperature=0.01,
                        reduce: str = "mean", time_temperature=None,
                        definition: str = DEFAULT_DEFINITION, ideal_force=None,
                        clip_scale=None) -> Array:
    """Scalar smooth load-sharing objective: the time mean (`reduce="mean"`) or smooth peak
    (`reduce="peak"`) of the smooth-max curve (equal for ``definition="peak"``). Differentiable."""
    if reduce not in ("mean", "peak"):
        raise ValueError(f"`reduce` must be 'mean' or 'peak'; got {reduce!r}.")
    ls = load_sharing(model, mesh_force, kind=kind, stage=stage, definition=definition,
                      ideal_force=ideal_force, temperature=temperature,
                      time_temperature=time_temperature, clip_scale=clip_scale)
    return ls.smooth_mean if reduce == "mean" else ls.smooth_peak


def dynamic_factor(mesh_force: ArrayLike, static_force: ArrayLike, axis: int = 0) -> Array:
    """Dynamic factor per mesh: max_t |F_dyn(t)| / max_t |F_static(t)|.

    `mesh_force` (T, m) [N] dynamic; `static_force` (m,) or (T', m) [N] quasi-static forces of the
    same meshes (e.g. ``static_equilibrium(...).mesh_force``).
    """
    fd = jnp.max(jnp.abs(jnp.asarray(mesh_force)), axis=axis)
    fs = jnp.asarray(static_force)
    fs = jnp.abs(fs) if fs.ndim == fd.ndim else jnp.max(jnp.abs(fs), axis=axis)
    return fd / fs


def rms(x: ArrayLike, axis: int = 0, *, remove_mean: bool = True) -> Array:
    """Root mean square along `axis`, of the fluctuation about the mean by default."""
    x = jnp.asarray(x)
    if remove_mean:
        x = x - jnp.mean(x, axis=axis, keepdims=True)
    return jnp.sqrt(jnp.mean(x**2, axis=axis))


def rms_dte(mesh_deflection: ArrayLike, axis: int = 0) -> Array:
    """RMS dynamic transmission error per mesh [m]: RMS of δ_j(t) − mean δ_j over the samples.

    `mesh_deflection` (T, m): the dynamic mesh deflection V q + e (``SimulationResult``), sampled
    uniformly over whole periods.
    """
    return rms(mesh_deflection, axis=axis, remove_mean=True)


def spectrum(
    signal: ArrayLike,
    dt: float | None = None,
    *,
    ts: ArrayLike | None = None,
    axis: int = 0,
    window: str | None = None,
    remove_mean: bool = False,
) -> tuple[np.ndarray | Array, Array]:
    """Single-sided FFT amplitude spectrum of a uniformly sampled steady-state signal.

    Returns (freqs [Hz], amplitude), scaled so that A sin(2π f t) gives a peak A at f (and the mean
    gives its value at 0 Hz). Sample a whole number of periods (``saveat="dense"``) and leave
    `window=None`: then a periodic signal has no leakage. `window="hann"` applies a Hann window
    with amplitude correction (for non-periodic windows). Give `dt` [s] or `ts` (uniform).
    """
    x = jnp.asarray(signal, dtype=float)
    x = jnp.moveaxis(x, axis, 0)
    n = x.shape[0]
    if dt is None:
        if ts is None:
            raise ValueError("Give `dt` [s] or `ts` [s].")
        tsn = np.asarray(ts, dtype=float)
        dt = float(tsn[1] - tsn[0])
    if not (dt > 0):
        raise ValueError(f"`dt` must be > 0; got {dt}.")
    if remove_mean:
        x = x - jnp.mean(x, axis=0, keepdims=True)
    if window is None:
        w = jnp.ones(n)
    elif window == "hann":
        w = 0.5 - 0.5 * jnp.cos(2 * jnp.pi * jnp.arange(n) / n)
    else:
        raise ValueError(f"`window` must be None or 'hann'; got {window!r}.")
    xw = x * w.reshape((n,) + (1,) * (x.ndim - 1))
    spec = jnp.fft.rfft(xw, axis=0)
    amp = jnp.abs(spec) / jnp.sum(w)
    scale = np.full(amp.shape[0], 2.0)
    scale[0] = 1.0
    if n % 2 == 0:
        scale[-1] = 1.0
    amp = amp * jnp.asarray(scale).reshape((-1,) + (1,) * (x.ndim - 1))
    freqs = np.fft.rfftfreq(n, dt)
    return freqs, jnp.moveaxis(amp, 0, axis)


def mesh_order_peaks(freqs: ArrayLike, amplitude: ArrayLike, mesh_frequency: float, *, n_peaks: int = 8,
                     max_denominator: int = 8, rel_floor: float = 1e-3, tol: float = 1e-3,
                     window: str | None = None, leak_ratio: float = 0.05) -> list[dict]:
    """The largest peaks of a single-sided spectrum (from :func:`spectrum`), each labelled with its
    order of the mesh frequency f_m [Hz]: the order f/f_m as the nearest fraction p/q with
    q ≤ `max_denominator` when within `tol` (relative to the order), so harmonics read "2", a
    period-2 response's subharmonic "1/2", a carrier-order line of a planetary set e.g. "3/25";
    otherwise None (incommensurate, e.g. a quasi-periodic line).

    Peaks are local maxima (0 Hz left out) above `rel_floor` × the largest one, largest first, at
    most `n_peaks`. Each is {"frequency_Hz", "amplitude", "order" (float), "label" ("p/q" or
    None), "leaked" (bool)}. With a whole number of mesh periods sampled (``saveat="dense"``) a
    line at a whole-period frequency falls on one bin (:func:`spectrum`); the order resolution is
    then 1/(periods sampled), and every bin's order is itself a fraction k/periods. A peak is
    therefore labelled only when it is a line on its bin: with `window` None (as given to
    :func:`spectrum`) its neighbours are below `leak_ratio` × its height; with ``"hann"`` (an
    on-bin line has both neighbours at exactly half its height) they differ by less than
    `leak_ratio` × its height. Otherwise it is a leaked line (a frequency between bins: a transient
    or an incommensurate component), flagged ``leaked`` and unlabelled, which a few sampled periods
    would otherwise read as a subharmonic "k/periods".
    """
    from fractions import Fraction

    f = np.asarray(freqs, dtype=float)
    a = np.asarray(amplitude, dtype=float)
    if a.ndim != 1 or f.shape != a.shape:
        raise ValueError(f"`freqs` and `amplitude` must be 1-D of one length; got {f.shape} and {a.shape}")
    if not (np.isfinite(mesh_frequency) and mesh_frequency > 0):
        raise ValueError(f"`mesh_frequency` must be a finite frequency > 0 [Hz]; got {mesh_frequency}")
    if not (isinstance(max_denominator, int) and max_denominator >= 1):
        raise ValueError(f"`max_denominator` must be an integer ≥ 1; got {max_denominator!r}")
    if window not in (None, "hann"):
        raise ValueError(f"`window` must be None or 'hann' (as given to spectrum); got {window!r}")
    if not (0.0 < leak_ratio < 0.5):
        raise ValueError(f"`leak_ratio` must be in (0, 0.5); got {leak_ratio!r}")
    inner = np.arange(1, len(a))
    left = a[inner - 1]
    right = np.append(a[2:], -np.inf)[: len(inner)]
    cand = inner[(a[inner] >= left) & (a[inner] > right)]
    if cand.size == 0:
        return []
    cand = cand[a[cand] >= rel_floor * a[cand].max()]
    cand = cand[np.argsort(-a[cand])][:n_peaks]
    out = []
    for i in cand:
        order = f[i] / mesh_frequency
        nb_left = a[i - 1] if i > 1 else 0.0  # bin 0 is the mean, not a neighbour of the line
        nb_right = a[i + 1] if i + 1 < len(a) else 0.0
        if window is None:
            leaked = max(nb_left, nb_right) > leak_ratio * a[i]
        else:
            leaked = abs(nb_left - nb_right) > leak_ratio * a[i]
        frac = Fraction(order).limit_denominator(max_denominator)
        close = abs(float(frac) - order) <= tol * max(order, 1e-300) and frac > 0 and not leaked
        label = (f"{frac.numerator}" if frac.denominator == 1 else f"{frac.numerator}/{frac.denominator}") if close else None
        out.append({"frequency_Hz": float(f[i]), "amplitude": float(a[i]), "order": float(order), "label": label,
                    "leaked": bool(leaked)})
    return out
