r"""Multi-stage planetary trains: 2K-H stages joined in series by torsional shafts.

:func:`series_train` joins stage networks (:func:`gearjax.builders.planetary_stage_network`, or a
stage built from tooth geometry, :func:`stage_network_from_geometry`) into one
:class:`~gearjax.network.Network`: stage i's output member (carrier by default) drives stage i+1's
input member (sun by default) through a torsional coupling shaft, and the whole train is assembled
into one :class:`~gearjax.model.GearTrainModel`. :func:`ngw3_from_config` builds the three-stage
NGW sugar-mill press reducer of Sun, Wu, Yan & Zhao, "Dynamic Analysis of Load Distribution
Optimization in Low-Speed Heavy-Duty Multi-Stage Planetary Gear System" (Table 1 geometry, preset
``ngw3-sugar-mill``); :func:`train_load_sharing` gives the quasi-static load-sharing coefficient of
every stage.

Kinematics (Willis). Each stage has its fixed member (ring by default) at rest and

    (ω_s − ω_c) / (ω_r − ω_c) = −Z_r / Z_s,      so with the ring held  ω_s / ω_c = 1 + Z_r/Z_s;

the input speed of stage i+1 is the output speed of stage i (a shaft turns its two ends at one
nominal speed), so the speeds are chained through the train from the first stage's input speed.
Every stage's mesh frequency Z_s |ω_s − ω_c| / 2π and its planet mesh phases follow from its own
speeds (the stage builder does this), and its translations are written in its own carrier frame,
turning at its own carrier speed (``Network.frame_speed`` per stage). The couplings are purely
torsional (a translational link between frames that turn at different speeds would be
time-varying; :mod:`gearjax.network` refuses it).

Static torques (lossless train). The input torque T_in acts on the first stage's input member and
the output torque on the last stage's output member is balanced,

    T_out = −T_in · ω_in / ω_out        (Σ T ω = 0: power balance),

so that the load is self-equilibrated on the train's rigid-body (drive) motion; intermediate stages
carry no external torque. The torque that stage i's input member receives from its shaft is then
T_in,i = T_in ω_in / ω_in,i, its output member receives T_out,i = −T_in,i ω_in,i / ω_out,i and its
fixed member the ground reaction −(T_in,i + T_out,i). A series train is statically determinate in
torque: these values hold whatever the stiffnesses, and the quasi-static mesh forces of one stage
depend only on that stage (its stiffnesses, errors and mesh phase), not on the others.

Sign conventions are those of :mod:`gearjax.network` (positive rotation counter-clockwise about +z
for every body; a positive torque on the sun compresses its meshes).
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from . import builders
from ._arrays import is_concrete
from .builders import StageNetwork
from .model import GearTrainModel
from .network import Network, NetworkInfo, Support, assemble_with_info, combine

__all__ = [
    "Coupling",
    "TrainInfo",
    "ASSUMED_PIN_ERROR",
    "COUPLING_STIFFNESS",
    "FIXED_CARRIER_STIFFNESS",
    "series_train",
    "stage_network_from_geometry",
    "ngw3_from_config",
    "assumed_pin_errors",
    "train_load_sharing",
    "power_balance",
]

_ROMAN = ("I", "II", "III", "IV", "V", "VI", "VII", "VIII", "IX", "X")
_CENTRAL = ("sun", "ring", "carrier")

#: Assumed pin-hole position error [m]: 20 µm tangential on planet 1 of each stage. The sugar-mill
#: paper (Sun, Wu, Yan & Zhao) does not state the errors it used; this value is an assumption.
ASSUMED_PIN_ERROR = 20e-6

#: Radial support stiffness [N/m] of a "fixed" (non-floating) carrier in :func:`ngw3_from_config`:
#: an assumption (the paper gives none), stiffer than every mesh of the reducer (3–10 GN/m).
FIXED_CARRIER_STIFFNESS = 1e10

#: Torsional stiffness k_θ [N m/rad] of the shafts I→II and II→III of the sugar-mill reducer: an
#: assumption (the paper gives none), of the order of solid steel shafts (G ≈ 79 GPa) 0.5 m long
#: and 0.2 m / 0.3 m in diameter (k_θ = G π d⁴ / 32 L). Quasi-static results do not depend on them.
COUPLING_STIFFNESS = (2.5e7, 1.25e8)


@dataclasses.dataclass(frozen=True)
class Coupling:
    """A torsional coupling shaft between two stages.

    - `stiffness`: k_θ [N m/rad] (> 0).
    - `damping`: c_θ [N m s/rad]; None → viscous damping of ratio `damping_ratio`
      (c = 2 ζ √(k_θ I_e), I_e the reduced inertia of the two ends; None → the network's
      `support_damping_ratio`).
    """

    stiffness: Any
    damping: Any = None
    damping_ratio: Any = None


@dataclasses.dataclass(frozen=True)
class TrainInfo:
    """Bookkeeping of an assembled series train (labels "I.sun", "II.carrier", … ; stage names
    "I", "II", … unless given).

    - `names`: stage names in train order; `stage_index`: name → stage index of the network.
    - `bodies`: label ("I.sun", "I.ring", "I.carrier") → body name; "I.planets" → tuple of names.
    - `speeds`: label → nominal absolute speed [rad/s] of "X.sun", "X.ring", "X.carrier" and
      "X.planet" (planet spin; all planets of a stage turn alike).
    - `torques`: label → static torque [N m] applied to each central member from outside its stage
      (input torque or coupling shaft on the input member, next shaft or output load on the output
      member, ground reaction on the fixed member); "X.planet" is not listed (no external torque).
    - `external_torques`: label → the applied loads [N m] (first input member, last output member).
    - `roles`: name → {"input", "output", "fixed"} → member.
    - `mesh_groups`: (name, kind) → mesh indices of the assembled model ordered by planet, kind
      "sun-planet" | "ring-planet".
    - `mesh_frequency`: name → Hz; `carrier_speed`: name → frame speed Ω_c [rad/s].
    - `ratio`: overall ω_in / ω_out; `stage_ratios`: name → ω_in,i / ω_out,i.
    - `n_planets`: name → N; `stages`: name → the stage's :class:`~gearjax.builders.StageNetwork`
      (its `sun_meshes`/`ring_meshes` are indices *within the stage*: use `mesh_groups`).
    - `network`: the joined :class:`~gearjax.network.Network`; `network_info`: its
      :class:`~gearjax.network.NetworkInfo`.
    - `notes`: free-form record of the inputs and assumptions (what a report should state).
    """

    names: tuple[str, ...]
    stage_index: Mapping[str, int]
    bodies: Mapping[str, Any]
    speeds: Mapping[str, float]
    torques: Mapping[str, float]
    external_torques: Mapping[str, float]
    roles: Mapping[str, Mapping[str, str]]
    mesh_groups: Mapping[tuple[str, str], tuple[int, ...]]
    mesh_frequency: Mapping[str, float]
    carrier_speed: Mapping[str, float]
    ratio: float
    stage_ratios: Mapping[str, float]
    n_planets: Mapping[str, int]
    stages: Mapping[str, StageNetwork]
    network: Network
    network_info: NetworkInfo
    notes: Mapping[str, Any] = dataclasses.field(default_factory=dict)

    @property
    def input_speed(self) -> float:
        return self.speeds[f"{self.names[0]}.{self.roles[self.names[0]]['input']}"]

    @property
    def output_speed(self) -> float:
        return self.speeds[f"{self.names[-1]}.{self.roles[self.names[-1]]['output']}"]

    def mesh_period(self, name: str) -> float:
        """One mesh period [s] of stage `name`."""
        return 1.0 / self.mesh_frequency[name]


def _per_stage(value, n: int, what: str) -> list:
    if isinstance(value, str) or value is None:
        return [value] * n
    vals = list(value)
    if len(vals) != n:
        raise ValueError(f"`{what}` needs one entry per stage ({n}), got {len(vals)}.")
    return vals


def _coupling(c, where: str) -> Coupling:
    if isinstance(c, Coupling):
        return c
    if isinstance(c, Mapping):
        return Coupling(**c)
    if isinstance(c, (int, float)) or hasattr(c, "shape"):
        return Coupling(stiffness=c)
    raise TypeError(f"{where}: a coupling is a `Coupling`, a mapping of its fields or a stiffness [N m/rad]; got {c!r}.")


def series_train(
    stages: Sequence[Mapping[str, Any] | Callable[..., StageNetwork]],
    couplings: Sequence[Coupling | float | Mapping[str, Any]],
    *,
    input_torque: Any,
    input_speed: float,
    names: Sequence[str] | None = None,
    inputs: str | Sequence[str] = "sun",
    outputs: str | Sequence[str] = "carrier",
    n_harmonics: int = 5,
    stiffness_law: str = "fourier",
    backlash_law: str = "none",
    backlash_sharpness: float | None = None,
    support_damping_ratio: Any = None,
    notes: Mapping[str, Any] | None = None,
) -> tuple[GearTrainModel, TrainInfo]:
    """Join 2K-H stages in series into one model → (model, :class:`TrainInfo`).

    **Arguments:**

    - `stages`: one entry per stage, in power-flow order. A mapping holds keyword arguments of
      :func:`gearjax.builders.planetary_stage_network` (the four ``Member`` records as `sun`,
      `ring`, `carrier`, `planet`, the mesh stiffnesses, …); a callable ``f(**kw) -> StageNetwork``
      builds the stage itself (e.g. ``functools.partial(stage_network_from_geometry, z_sun=…)``).
      Either way the train sets, per stage, `input`, `output` (None for all but the last stage:
      no balancing output load), `input_speed` (chained by Willis), `input_torque` (T_in on the
      first stage, 0 elsewhere), `output_torque` (the balanced T_out on the last stage), `stage`
      (its index) and `prefix` ("<name>.": body names such as "I.sun", "II.p1"). The fixed member
      is the stage's own `fixed` (ring by default).
    - `couplings`: len(stages) − 1 couplings, stage i's output member → stage i+1's input member:
      :class:`Coupling`, a mapping of its fields, or a stiffness k_θ [N m/rad].
    - `input_torque` T_in [N m] on the first stage's input member; `input_speed` ω_in [rad/s] of
      it (> 0 or < 0; not 0: the nominal speeds fix the mesh frequencies).
    - `names`: stage names (default "I", "II", …); `inputs`, `outputs`: input/output member per
      stage (a name for all, or one per stage; default sun in, carrier out).
    - `n_harmonics`, `stiffness_law`, `backlash_law`, `backlash_sharpness`: passed to
      :func:`gearjax.network.assemble_with_info`; `support_damping_ratio`: the joined network's
      default support damping ratio (None → the first stage's).
    - `notes`: copied into ``info.notes``.

    The output torque is T_out = −T_in ω_in/ω_out with Willis speeds (module docstring). The
    assembled model is checked (concrete values) against that balance: if the stage radii and
    pressure angles imply a different rigid-body motion than the tooth numbers (inconsistent lumped
    data), a warning says so and a quasi-static solve will refuse the unbalanced load.
    """
    n = len(stages)
    if n < 1:
        raise ValueError("`stages` must hold at least one stage.")
    couplings = list(couplings)
    if len(couplings) != n - 1:
        raise ValueError(f"{n} stages need {n - 1} couplings, got {len(couplings)}.")
    if names is None:
        names = list(_ROMAN[:n]) if n <= len(_ROMAN) else [f"S{i + 1}" for i in range(n)]
    names = [str(x) for x in names]
    if len(names) != n or len(set(names)) != n:
        raise ValueError(f"`names` must be {n} distinct stage names, got {names!r}.")
    ins = _per_stage(inputs, n, "inputs")
    outs = _per_stage(outputs, n, "outputs")
    for i in range(n):
        for role, v in (("inputs", ins[i]), ("outputs", outs[i])):
            if v not in _CENTRAL:
                raise ValueError(f"`{role}` of stage {names[i]!r} must be one of {_CENTRAL}, got {v!r}.")
    w_in = float(input_speed)
    if not math.isfinite(w_in) or w_in == 0.0:
        raise ValueError(f"`input_speed` must be a finite non-zero speed [rad/s], got {input_speed!r}.")
    cps = [_coupling(c, f"coupling {i + 1}") for i, c in enumerate(couplings)]
    for i, c in enumerate(cps):
        kv = np.asarray(c.stiffness, dtype=float) if is_concrete(c.stiffness) else None
        if kv is not None and not (np.all(np.isfinite(kv)) and np.all(kv > 0)):
            raise ValueError(f"Coupling {names[i]}→{names[i + 1]}: `stiffness` must be > 0 N m/rad, got {c.stiffness!r}.")

    # ---- build the stages, chaining the speeds; the output load is set once the ratio is known ----
    def build(i: int, speed: float, out_torque) -> StageNetwork:
        last = i == n - 1
        kw = dict(
            input=ins[i],
            output=outs[i] if last else None,
            input_speed=speed,
            input_torque=input_torque if i == 0 else 0.0,
            output_torque=out_torque if last else "balance",
            stage=i,
            prefix=f"{names[i]}.",
        )
        spec = stages[i]
        if isinstance(spec, Mapping):
            clash = sorted(set(spec) & (set(kw) | {"carrier_speed"}))
            if clash:
                raise ValueError(f"Stage {names[i]!r}: the train sets {clash}; leave them out of the stage's arguments.")
            sn = builders.planetary_stage_network(**{**spec, **kw})
        elif callable(spec):
            sn = spec(**kw)
        else:
            raise TypeError(f"Stage {names[i]!r}: give a mapping of builder arguments or a callable; got {spec!r}.")
        if not isinstance(sn, StageNetwork):
            raise TypeError(f"Stage {names[i]!r}: the callable must return a StageNetwork, got {type(sn).__name__}.")
        return sn

    # Kinematics first (the builder computes each stage's Willis speeds from its input speed).
    speed = w_in
    built: list[StageNetwork] = []
    for i in range(n):
        sn = build(i, speed, 0.0)
        fixed = sn.roles["fixed"]
        if fixed is None or fixed in (ins[i], outs[i]):
            raise ValueError(f"Stage {names[i]!r}: a series stage needs a fixed member other than its input and output.")
        built.append(sn)
        speed = float(sn.speeds[outs[i]])
        if speed == 0.0:
            raise ValueError(f"Stage {names[i]!r}: its output member {outs[i]!r} does not turn.")
    w_out = speed
    ratio = w_in / w_out
    t_out = -np.asarray(input_torque, dtype=float) * ratio if is_concrete(input_torque) else -input_torque * ratio
    built[-1] = build(n - 1, float(built[-1].speeds[ins[-1]]), t_out)

    # ---- join ----
    supports = []
    for i, c in enumerate(cps):
        a, b = built[i], built[i + 1]
        supports.append(Support(
            name=f"{names[i]}-{names[i + 1]}.shaft",
            body=b.bodies[ins[i + 1]],
            other=a.bodies[outs[i]],
            k_theta=c.stiffness,
            c_theta=c.damping,
            damping_ratio=c.damping_ratio,
        ))
    net = combine(*(sn.network for sn in built), supports=supports, support_damping_ratio=support_damping_ratio)
    asm = dict(n_harmonics=n_harmonics, stiffness_law=stiffness_law, backlash_law=backlash_law)
    if backlash_sharpness is not None:
        asm["backlash_sharpness"] = backlash_sharpness
    model, ninfo = assemble_with_info(net, **asm)

    # ---- bookkeeping ----
    bodies: dict[str, Any] = {}
    speeds: dict[str, float] = {}
    torques: dict[str, float] = {}
    roles, mesh_groups, f_mesh, omega_c, stage_ratios, n_pl = {}, {}, {}, {}, {}, {}
    t_in = float(np.asarray(input_torque)) if is_concrete(input_torque) else float("nan")
    for i, (nm, sn) in enumerate(zip(names, built)):
        for m in _CENTRAL:
            bodies[f"{nm}.{m}"] = sn.bodies[m]
            speeds[f"{nm}.{m}"] = float(sn.speeds[m])
        bodies[f"{nm}.planets"] = tuple(sn.bodies["planets"])
        speeds[f"{nm}.planet"] = float(sn.speeds["planet"])
        fixed = sn.roles["fixed"]
        roles[nm] = {"input": ins[i], "output": outs[i], "fixed": fixed}
        w_i, w_o = speeds[f"{nm}.{ins[i]}"], speeds[f"{nm}.{outs[i]}"]
        stage_ratios[nm] = w_i / w_o
        ti = t_in * w_in / w_i  # power through the stage is T_in ω_in
        to = -ti * w_i / w_o
        torques[f"{nm}.{ins[i]}"] = ti
        torques[f"{nm}.{outs[i]}"] = to
        torques[f"{nm}.{fixed}"] = -(ti + to)
        meshes = sn.network.meshes
        mesh_groups[(nm, "sun-planet")] = tuple(ninfo.mesh_index[meshes[j].name] for j in sn.sun_meshes)
        mesh_groups[(nm, "ring-planet")] = tuple(ninfo.mesh_index[meshes[j].name] for j in sn.ring_meshes)
        f_mesh[nm] = float(sn.mesh_frequency)
        omega_c[nm] = float(sn.carrier_speed)
        n_pl[nm] = sn.n_planets
    external = {f"{names[0]}.{ins[0]}": t_in,
                f"{names[-1]}.{outs[-1]}": float(np.asarray(t_out)) if is_concrete(t_out) else float("nan")}
    info = TrainInfo(
        names=tuple(names), stage_index={nm: i for i, nm in enumerate(names)}, bodies=bodies, speeds=speeds,
        torques=torques, external_torques=external, roles=roles, mesh_groups=mesh_groups,
        mesh_frequency=f_mesh, carrier_speed=omega_c, ratio=ratio, stage_ratios=stage_ratios,
        n_planets=n_pl, stages=dict(zip(names, built)), network=net, network_info=ninfo,
        notes=dict(notes or {}),
    )
    if is_concrete(model) and math.isfinite(t_in) and t_in != 0.0:
        _check_balance(model, info)
    return model, info


def _check_balance(model: GearTrainModel, info: TrainInfo) -> None:
    """Warn if the load has a component on the model's rigid-body modes (kinematically inconsistent
    stage data: the mesh rows imply another speed ratio than the tooth numbers)."""
    from .static import rigid_body_modes

    nmat = np.asarray(rigid_body_modes(model))
    if not nmat.shape[1]:
        return
    f0 = np.asarray(model.load_const)
    unbalanced = float(np.max(np.abs(nmat.T @ f0)))
    if unbalanced > 1e-8 * np.linalg.norm(f0):
        warnings.warn(
            f"the Willis-balanced output torque leaves a load {unbalanced:.3g} on the rigid-body motion of the "
            "assembled train: the stage radii and pressure angles imply another speed ratio than the tooth "
            "numbers; a quasi-static solve will refuse this load", stacklevel=3)


def power_balance(info: TrainInfo) -> float:
    """Σ T ω [W] of the external torques at the nominal speeds (0 for a balanced lossless train)."""
    return float(sum(t * info.speeds[lab] for lab, t in info.external_torques.items()))


# --------------------------------------------------------------------------------------------
# stages from tooth geometry
# --------------------------------------------------------------------------------------------


def stage_network_from_geometry(**kwargs) -> StageNetwork:
    """The :class:`~gearjax.builders.StageNetwork` that
    :func:`gearjax.builders.planetary_stage_from_geometry` (same keyword arguments) would assemble
    (:func:`gearjax.builders.planetary_stage_network_from_geometry`). Assembly options belong to
    :func:`series_train` and are ignored here, except that `n_harmonics` still sets the Fourier fit
    of the mesh stiffness."""
    return builders.planetary_stage_network_from_geometry(**kwargs)


def assumed_pin_errors(cfg: Mapping[str, Any], error: float = ASSUMED_PIN_ERROR) -> dict[str, np.ndarray]:
    """{stage name: (N, 2) (tangential, radial) pin-hole errors [m]}: `error` tangential on planet 1
    of every stage, nothing else (the assumed set of :func:`ngw3_from_config`)."""
    out = {}
    for st in cfg.get("stage", []):
        pins = np.zeros((int(st["n_planets"]), 2))
        pins[0, 0] = error
        out[str(st["name"])] = pins
    return out


def ngw3_from_config(
    cfg: Mapping[str, Any],
    *,
    floating_carrier: bool | None = None,
    speed_rpm: float | None = None,
    model: str = "translational",
    errors: str | Mapping[str, Any] | None = None,
    carrier_support_stiffness: float = FIXED_CARRIER_STIFFNESS,
    coupling_stiffness: Sequence[float] | float | None = None,
    damping_ratio: float | None = 0.05,
    n_harmonics: int = 5,
    stiffness: str = "fourier",
    stiffness_law: str = "fourier",
    backlash_law: str = "none",
    profile_shifts: Mapping[str, Sequence[Any]] | None = None,
    stages: Sequence[str] | None = None,
    **stage_overrides,
) -> tuple[GearTrainModel, TrainInfo]:
    """The whole multi-stage NGW reducer of a geometric system config (e.g.
    ``gearjax.config.load_preset("ngw3-sugar-mill")``, the three-stage sugar-mill reducer of Sun,
    Wu, Yan & Zhao) → (model, :class:`TrainInfo`).

    Every stage is built from its tooth geometry as :func:`gearjax.config.stage_model_from_config`
    builds one stage (gears from ``[[stage]]``, face width the sun–planet overlap, density and
    material from ``[material]``, :func:`gearjax.builders.planetary_stage_from_geometry` for masses
    and energy-method mesh stiffness; its default supports: 1e8 N/m radial bearings, ring held by
    a 1e9 N/m torsional spring k_u on u = r θ), sun in, carrier out, ring fixed, stage i's carrier driving stage
    i+1's sun through a torsional shaft (`coupling_stiffness` [N m/rad], one per shaft or one for
    all; None → :data:`COUPLING_STIFFNESS`, an assumption, for a three-stage system).

    - `floating_carrier`: True → every carrier has zero radial support (floating); False → a stiff
      radial support `carrier_support_stiffness` [N/m] (default :data:`FIXED_CARRIER_STIFFNESS`,
      an assumption). Default True for the translational model; the torsional model has no
      carrier translations, so it must be left None there.
    - `speed_rpm`: input (first sun) speed [rpm], default ``system.input_speed_rpm``; the input
      torque is T_in = P / ω_in from ``system.motor_power_W`` (P = T ω).
    - `model`: "translational" (Lin & Parker 1999, per-stage carrier frame) or "torsional".
    - `errors`: None (no errors), "assumed" (:func:`assumed_pin_errors`: 20 µm tangential on planet
      1 of every stage — the paper does not give its errors), or {stage name: (N, 2) (tangential,
      radial) pin-hole errors [m]}.
    - `damping_ratio`: mesh damping ratio ζ (default 0.05, as the CLI).
    - `n_harmonics`, `stiffness`: mesh-stiffness Fourier fit; `stiffness_law`, `backlash_law`:
      assembly laws.
    - `profile_shifts`: {stage name: (x_sun, x_planet, x_ring)} replacing the file's profile
      shifts of those stages. The values may be JAX tracers: the path shift → involute geometry
      (:mod:`gearjax.geometry`) → energy-method Fourier coefficients
      (:func:`gearjax.energy_method.mesh_stiffness_fourier`) → assembled model is traceable, so
      ``jax.grad`` of a response with respect to the shifts works (tooth numbers stay static;
      the sun–ring mesh phase follows from :func:`gearjax.geometry.sun_ring_mesh_phase`).
      With traced shifts the Python-side geometry checks are skipped: check the design afterwards
      with :func:`gearjax.geometry.check_planetary_stage`.
    - `stages`: build only these consecutive stages (names in train order; default all). The
      first built stage turns at the train's input speed chained through the stages left out
      (Willis, ring held) and carries the input power at that speed, as it would in the whole
      train (e.g. ``stages=["I"]`` is stage I alone with its carrier output balanced).
    - `stage_overrides`: further keyword arguments of the geometry builder for every stage (e.g.
      `bearing_stiffness`, `backlash`, `gyroscopic`); the train's own keys are refused.
    """
    from . import config

    if model not in ("translational", "torsional"):
        raise ValueError(f"`model` must be 'translational' or 'torsional', got {model!r}.")
    if model == "torsional" and floating_carrier is not None:
        raise ValueError("`floating_carrier` needs model='translational' (a torsional model has no carrier translations).")
    floating = (floating_carrier is None or bool(floating_carrier)) and model == "translational"
    stages_cfg = cfg.get("stage")
    if not isinstance(stages_cfg, list) or not stages_cfg:
        raise config.ConfigError("config has no `[[stage]]` list (a geometric multi-stage system is needed)")
    all_names = [str(s.get("name")) for s in stages_cfg]
    if stages is None:
        names = list(all_names)
    else:
        names = [str(x) for x in stages]
        bad = [x for x in names if x not in all_names]
        if bad or not names or len(set(names)) != len(names):
            raise ValueError(f"`stages` must be distinct stage names among {all_names}; got {list(stages)!r}.")
        idx = [all_names.index(x) for x in names]
        if idx != list(range(idx[0], idx[0] + len(idx))):
            raise ValueError(f"`stages` must be consecutive stages in train order; got {names}.")
    n = len(names)
    shifts_over = {str(k): tuple(v) for k, v in (profile_shifts or {}).items()}
    bad = sorted(set(shifts_over) - set(names))
    if bad:
        raise ValueError(f"`profile_shifts` names unknown stages {bad}; stages are {names}.")
    for k, v in shifts_over.items():
        if len(v) != 3:
            raise ValueError(f"`profile_shifts[{k!r}]` must be (x_sun, x_planet, x_ring), got {len(v)} values.")

    system = cfg.get("system", {})
    rpm = speed_rpm if speed_rpm is not None else system.get("input_speed_rpm")
    if rpm is None:
        raise config.ConfigError("no speed: give `speed_rpm` or `system.input_speed_rpm`")
    rpm = float(rpm)
    if not (math.isfinite(rpm) and rpm > 0):
        raise config.ConfigError(f"`speed_rpm` must be > 0, got {rpm}")
    power = float(system.get("motor_power_W", 0.0))
    omega = rpm * 2.0 * math.pi / 60.0
    for nm in all_names[: all_names.index(names[0])]:  # chain the speed through the stages left out
        teeth = config.stage_table(cfg, nm).get("teeth", {})
        omega = omega / (1.0 + float(teeth["ring"]) / float(teeth["sun"]))  # Willis, ring held
    torque = power / omega

    if errors is None:
        pins = {}
    elif isinstance(errors, str):
        if errors != "assumed":
            raise ValueError(f"`errors` must be None, 'assumed' or a mapping stage → (N, 2) errors; got {errors!r}.")
        pins = {k: v for k, v in assumed_pin_errors(cfg).items() if k in names}
    else:
        pins = {str(k): np.asarray(v, dtype=float) for k, v in errors.items()}
        unknown = sorted(set(pins) - set(names))
        if unknown:
            raise ValueError(f"`errors` names unknown stages {unknown}; stages are {names}.")

    if coupling_stiffness is None:
        if n == 1:
            coupling_stiffness = ()
        elif n == len(COUPLING_STIFFNESS) + 1:
            coupling_stiffness = COUPLING_STIFFNESS
        else:
            raise ValueError(f"{n} stages: give `coupling_stiffness` [N m/rad] (one per shaft, or one for all); "
                             f"the default is for the three-stage reducer.")
    if isinstance(coupling_stiffness, (int, float)):
        ks = [float(coupling_stiffness)] * (n - 1)
    else:
        ks = [float(k) for k in coupling_stiffness]
        if len(ks) != n - 1:
            raise ValueError(f"`coupling_stiffness` needs {n - 1} values (one per shaft), got {len(ks)}.")

    reserved = {"input", "output", "input_speed", "input_torque", "output_torque", "stage", "prefix", "floating",
                "pin_errors", "model", "carrier_speed"}
    clash = sorted(set(stage_overrides) & reserved)
    if clash:
        raise ValueError(f"`ngw3_from_config` sets {clash} itself; use its own arguments.")
    user_bearings = dict(stage_overrides.pop("bearing_stiffness", None) or {})

    density = config.density_from_config(cfg)
    material = config.material_from_config(cfg)
    specs = []
    geometry = {}
    for nm in names:
        g = config.stage_gears(cfg, nm)
        width = min(float(g["sun"].face_width), float(g["planet"].face_width))
        bearings = dict(user_bearings)
        if model == "translational":
            bearings["carrier"] = 0.0 if floating else carrier_support_stiffness
        if nm in shifts_over:
            shift = shifts_over[nm]
        else:
            shift = (float(g["sun"].profile_shift), float(g["planet"].profile_shift),
                     float(g["ring"].profile_shift))
        geo_kw = dict(
            z_sun=g["sun"].teeth, z_planet=g["planet"].teeth, z_ring=g["ring"].teeth,
            module=g["module"], pressure_angle=g["pressure_angle"], face_width=width,
            n_planets=g["n_planets"],
            profile_shift=shift,
            density=density, material=material, model=model, n_harmonics=n_harmonics, stiffness=stiffness,
            damping_ratio=damping_ratio, **stage_overrides,
        )
        if bearings:
            geo_kw["bearing_stiffness"] = bearings
        if floating:
            geo_kw["floating"] = ("carrier",)
        if nm in pins:
            geo_kw["pin_errors"] = pins[nm]
        if nm in shifts_over:
            if "sun_ring_phase" not in stage_overrides:
                # the builder's default γ_rs (gearjax.phasing) works on concrete numbers; this is
                # the same relation in jnp, so the ring-mesh phase follows (traced) shifts
                geo_kw["sun_ring_phase"] = _traced_sun_ring_phase(g, shift)
            if "carrier_mass" not in stage_overrides and "carrier_inertia" not in stage_overrides:
                # the carrier is not redesigned with the shifts: the builder's solid disc
                # (radius planet-centre radius + planet reference radius, thickness b/2) of the
                # file's geometry, so its mass does not follow a′(x)
                geo_kw["carrier_mass"], geo_kw["carrier_inertia"] = _file_carrier(g, width, density)
        geometry[nm] = {k: geo_kw[k] for k in ("z_sun", "z_planet", "z_ring", "module", "pressure_angle",
                                                "face_width", "n_planets")}
        geometry[nm]["profile_shift"] = ([float(np.asarray(v)) for v in shift] if is_concrete(shift)
                                         else "traced")

        def spec(_kw=geo_kw, **train_kw):
            return stage_network_from_geometry(**_kw, **train_kw)

        specs.append(spec)

    notes = {
        "model": model,
        "floating_carrier": floating if model == "translational" else None,
        "carrier_support_stiffness_N_per_m": (0.0 if floating else carrier_support_stiffness)
        if model == "translational" else None,
        "coupling_stiffness_N_m_per_rad": ks,
        "input_speed_rpm": rpm,
        "input_power_W": power,
        "input_torque_N_m": torque,
        "mesh_damping_ratio": damping_ratio,
        "pin_errors_m": {k: np.asarray(v).tolist() for k, v in pins.items()},
        "errors": errors if isinstance(errors, str) or errors is None else "given",
        "geometry": geometry,
        "stage_overrides": {k: repr(v) for k, v in stage_overrides.items()},
    }
    if user_bearings:
        notes["bearing_stiffness_N_per_m"] = user_bearings
    return series_train(
        specs, [Coupling(k) for k in ks], input_torque=torque, input_speed=omega, names=names,
        n_harmonics=n_harmonics, stiffness_law=stiffness_law, backlash_law=backlash_law, notes=notes,
    )


def _file_carrier(gears: Mapping[str, Any], width: float, density: float) -> tuple[float, float]:
    """(mass [kg], inertia [kg m²]) of the carrier of a stage's file geometry, as
    :func:`gearjax.builders.planetary_stage_from_geometry` assumes it: a solid disc of radius
    a′_sp + r_p and thickness `width`/2."""
    from . import geometry as geo

    def gear(member):
        g0 = gears[member]
        return geo.Gear(g0.teeth, gears["module"], gears["pressure_angle"], g0.profile_shift, width)

    planet = gear("planet")
    radius = float(geo.GearPair(gear("sun"), planet).centre_distance) + float(planet.reference_radius)
    mass = density * math.pi * radius**2 * 0.5 * width
    return mass, 0.5 * mass * radius**2


def _traced_sun_ring_phase(gears: Mapping[str, Any], shift) -> Any:
    """γ_rs of a stage (:func:`gearjax.geometry.sun_ring_mesh_phase`) for profile shifts `shift`."""
    from . import geometry as geo

    def gear(member, x):  # as gearjax.builders.planetary_stage_from_geometry builds them
        g0 = gears[member]
        return geo.Gear(g0.teeth, gears["module"], gears["pressure_angle"], x, g0.face_width,
                        internal=member == "ring")

    xs, xp, xr = shift
    sun, planet, ring = gear("sun", xs), gear("planet", xp), gear("ring", xr)
    return geo.sun_ring_mesh_phase(geo.GearPair(sun, planet), geo.GearPair(planet, ring))


# --------------------------------------------------------------------------------------------
# load sharing per stage
# --------------------------------------------------------------------------------------------
def train_load_sharing(
    model: GearTrainModel,
    info: TrainInfo,
    *,
    kind: str = "sun-planet",
    n_points: int = 24,
    definition: str = "peak",
    stages: Sequence[str] | None = None,
    **kwargs,
) -> dict[str, tuple[Any, Any]]:
    """Quasi-static load sharing of every stage → {name: (StaticResult, LoadSharing)}.

    Stage i is solved (:func:`gearjax.static.static_equilibrium`, `kwargs` forwarded: `law`,
    `tol`, …) at `n_points` instants over **its own** mesh period, and its `kind` planet meshes
    give the coefficient of `definition` (:func:`gearjax.analysis.load_sharing`; what
    :func:`gearjax.static.static_load_sharing` does with ``stage=i``, with the definition stated
    explicitly). Default "peak": each planet's peak load over the mean peak, 1 for identical
    planets whatever their mesh phasing; "instantaneous" is the sugar-mill paper's
    max_n F_n / ((1/N) Σ F_n), which also reads the out-of-phase mesh-stiffness ripple of a perfect
    train as unequal sharing.

    Why each stage's own period: in a series train coupled by torsional shafts the torque each
    stage carries is statically determinate, so a stage's quasi-static mesh forces depend only on
    its own mesh phase; sampling the slowest (last) stage's long period would only alias the fast
    stages. Use a multiple of N samples per period so that sequentially phased planets see the
    same instants. A warning is issued if a mesh carries tension (the linear mesh law cannot lose
    contact; use a backlash and ``law="deadzone"``).
    """
    from .analysis import load_sharing
    from .static import static_equilibrium

    out = {}
    for nm in (info.names if stages is None else stages):
        period = info.mesh_period(nm)
        ts = period * np.arange(int(n_points)) / int(n_points)
        res = static_equilibrium(model, ts, **kwargs)
        ls = load_sharing(model, res.mesh_force, kind=kind, stage=info.stage_index[nm], definition=definition)
        if is_concrete(ls.forces) and bool(np.any(np.asarray(ls.forces) < 0)):
            warnings.warn(
                f"stage {nm}: a {kind} mesh carries tension (min force {float(np.min(np.asarray(ls.forces))):.4g} N); "
                "the linear mesh law cannot lose contact: give the meshes a backlash and law='deadzone'",
                stacklevel=2)
        out[nm] = (res, ls)
    return out
