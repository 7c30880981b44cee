r"""The three-stage 2K-H micro-planetary reducer with tooth friction.

Source: the paper "Nonlinear dynamics modelling of multistage micro-planetary gear transmission"
(its Fig. 1 train, Fig. 2 translational–torsional model, eqs 1–28). The paper gives no numbers;
every value of the shipped system (``presets/micro3.toml``) is an assumption stated there.

Train (the paper's Fig. 1): power enters at the sun of stage I and leaves at the carrier of
stage III; the carrier of stage i drives the sun of stage i+1 through a coupling spring/damper
(k_csu, c_csu); the ring of stage i is coupled to the ring of stage i+1 (k_rru, c_rru) and every
ring to the housing. Each stage is built from its tooth geometry by
:func:`gearjax.multistage.stage_network_from_geometry` (masses from the gear dimensions,
energy-method mesh stiffness, Parker & Lin mesh phasing, the Lin & Parker translational–torsional
model in the stage's own carrier frame, or the purely torsional model), and the stages are joined
by :func:`gearjax.multistage.series_train` (Willis speeds, balanced output torque, mesh groups:
see :class:`gearjax.multistage.TrainInfo`).

What is added to the plain series train, through the stage callables of ``series_train`` (each
stage's :class:`~gearjax.network.Network` is extended before the train joins them):

- **Ring–ring couplings**, torsional only: a :class:`~gearjax.network.Support` from ring i+1 to
  ring i with a torsional stiffness k_θ [N m/rad] (the paper's k_rru) and damping ratio. The
  paper's coupling is torsional (its Δ terms act on u only); a translational link between rings of
  two stages could not be written anyway: their translations live in carrier frames turning at
  different speeds, so such a link is time-varying and :mod:`gearjax.network` refuses it.
- **Ring–housing support**: the stage builder's own ring support to ground (radial bearing
  stiffness and the torsional k_u on u = r_b θ).
- **Input motor**: a viscous torsional damper c_m [N m s/rad] from the stage-I sun to ground, the
  speed–torque gradient of a DC micro motor (T = T_nom − c_m (ω − ω_nom)). The balanced output
  torque is the *lossless* one (−T_in ω_in/ω_out); with friction the train loses power, and
  without c_m the whole train would decelerate along its rigid-body (drive) motion. With it the
  input settles at a slightly lower speed, Δω = −P_loss/(c_m ω_in) to first order; the meshes do
  not see that rigid-body drift (it deforms no mesh), but their mesh phases stay at the nominal
  speeds, so keep Δω/ω_in small (it is reported by the example).
- **Tooth friction** (the paper's eqs 11–24) on every sun–planet and ring–planet mesh:
  :class:`~gearjax.network.ToothFriction` entries with the stage's
  :class:`~gearjax.geometry.GearPair` (sun–planet: gear 1 = sun; ring–planet: gear 1 = planet,
  gear 2 = the internal ring), the face width, one law for the whole train
  (:class:`~gearjax.friction.MixedEHLFriction`, the paper's eq 15, or
  :class:`~gearjax.friction.ConstantFriction`) and a smooth-sign width v₀ per stage, a fraction of
  that stage's pitch-line speed relative to its carrier (the sliding speeds scale with it: about
  1.4 m/s in stage I but 0.057 m/s in stage III of the shipped system).

Static torques and power: those of ``series_train`` (lossless train, statically determinate in
the sun and carrier torques). With the ring couplings the torque each ring passes to the housing
is shared between the rings, but their sum is still −(T_in + T_out).

Hook that would make this simpler: ``series_train`` has no argument for extra network entries
(supports between non-consecutive members, tooth friction, loads); here they ride on the stage
callables, which works because ``network.combine`` concatenates every entry of every stage network
and the body names are known in advance ("I.ring", …). A keyword such as
``series_train(..., extra=lambda built, names: dict(supports=..., tooth_friction=...))`` applied
just before ``assemble_with_info`` would avoid that.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from . import geometry as geo
from .friction import ConstantFriction, MixedEHLFriction, reduced_modulus
from .model import GearTrainModel
from .multistage import Coupling, TrainInfo, series_train, stage_network_from_geometry
from .network import Support, ToothFriction
from .energy_method import Material

__all__ = [
    "PAPER",
    "MicroStage",
    "Micro3Params",
    "MicroInfo",
    "load_micro3_preset",
    "micro3",
    "stage_gear_pairs",
    "friction_family",
    "friction_context",
    "friction_energy_per_period",
]

PAPER = "Nonlinear dynamics modelling of multistage micro-planetary gear transmission"

_FRICTION_LAWS = ("ehl", "constant", None)


@dataclasses.dataclass(frozen=True)
class MicroStage:
    """Geometry of one 2K-H stage (SI): tooth numbers, planets, module [m], pressure angle [rad],
    face width [m] (all gears of the stage), profile shifts (sun, planet, ring) [-]."""

    name: str
    n_planets: int
    z_sun: int
    z_planet: int
    z_ring: int
    module: float
    pressure_angle: float
    face_width: float
    profile_shift: tuple[float, float, float] = (0.0, 0.0, 0.0)

    @property
    def ratio(self) -> float:
        """ω_sun / ω_carrier with the ring held: 1 + Z_r/Z_s."""
        return 1.0 + self.z_ring / self.z_sun


@dataclasses.dataclass(frozen=True)
class Micro3Params:
    """Everything :func:`micro3` needs (SI units; :func:`load_micro3_preset` converts the preset).

    - `stages`: the :class:`MicroStage` records in power-flow order.
    - `density` [kg/m³], `youngs_modulus` [Pa], `poisson` [-]: gear material.
    - `input_speed` [rad/s] and `input_torque` [N m] of the stage-I sun; `motor_damping` c_m
      [N m s/rad] (sun I to ground; 0 for none).
    - `bearing_stiffness` {"sun", "planet", "carrier", "ring"} [N/m]: radial supports (central
      members to ground or housing, planets to their carrier).
    - `ring_housing_stiffness` k_u [N/m] on u = r_b θ of each ring (torsional ring–housing link);
      `support_damping_ratio` ζ of every support without a given damper.
    - `carrier_sun_stiffness` (n−1,) k_csu [N m/rad], `carrier_sun_damping_ratio`;
      `ring_ring_stiffness` (n−1,) k_rru [N m/rad], `ring_ring_damping_ratio`.
    - `mesh_damping_ratio` ζ of every mesh; `half_backlash` b [m]; `backlash_law` ("none",
      "deadzone", "smooth"); `n_harmonics` of the mesh-stiffness Fourier fit.
    - Friction: `friction_law` ("ehl", "constant" or "none"), `mu_constant` [-] for the constant
      law, `sliding_scale_fraction` v₀ / (pitch-line speed of the stage relative to its carrier);
      mixed-EHL data `viscosity` η₀ [Pa s], `pressure_viscosity` α [1/Pa], `roughness_1`,
      `roughness_2` σ [m RMS], `boundary_friction` μ_b [-].
    - `source`: where the values came from (preset path).
    """

    stages: tuple[MicroStage, ...]
    density: float
    youngs_modulus: float
    poisson: float
    input_speed: float
    input_torque: float
    motor_damping: float
    bearing_stiffness: Mapping[str, float]
    ring_housing_stiffness: float
    support_damping_ratio: float
    carrier_sun_stiffness: tuple[float, ...]
    carrier_sun_damping_ratio: float
    ring_ring_stiffness: tuple[float, ...]
    ring_ring_damping_ratio: float
    mesh_damping_ratio: float
    half_backlash: float
    backlash_law: str
    n_harmonics: int
    friction_law: str
    mu_constant: float
    sliding_scale_fraction: float
    viscosity: float
    pressure_viscosity: float
    roughness_1: float
    roughness_2: float
    boundary_friction: float
    source: str = ""

    @property
    def overall_ratio(self) -> float:
        """Π (1 + Z_r/Z_s) over the stages (ring held in each)."""
        return float(np.prod([s.ratio for s in self.stages]))


@dataclasses.dataclass(frozen=True)
class MicroInfo(TrainInfo):
    """:class:`~gearjax.multistage.TrainInfo` of the micro reducer plus its friction bookkeeping.

    - `friction`: "ehl", "constant" or None; `friction_law`: the law object (or None).
    - `friction_rows`: (stage, kind) → rows of the friction family
      (:func:`friction_family`; ``ctx["friction_power"]`` is indexed by them), ordered by planet,
      kind "sun-planet" | "ring-planet"; `friction_index`: mesh label → row.
    - `gear_pairs`: stage → {"sun-planet": GearPair, "ring-planet": GearPair}.
    - `sliding_scale`: stage → v₀ [m/s]; `pitch_line_speed`: stage → |ω_s − ω_c| r_bs [m/s].
    - `params`: the :class:`Micro3Params` used; `model_type`: "translational" | "torsional".
    """

    friction: str | None = None
    friction_law: Any = None
    friction_rows: Mapping[tuple[str, str], tuple[int, ...]] = dataclasses.field(default_factory=dict)
    friction_index: Mapping[str, int] = dataclasses.field(default_factory=dict)
    gear_pairs: Mapping[str, Mapping[str, Any]] = dataclasses.field(default_factory=dict)
    sliding_scale: Mapping[str, float] = dataclasses.field(default_factory=dict)
    pitch_line_speed: Mapping[str, float] = dataclasses.field(default_factory=dict)
    params: Micro3Params | None = None
    model_type: str = "translational"


# --------------------------------------------------------------------------------------------
# preset
# --------------------------------------------------------------------------------------------
def _where(section: str, key: str) -> str:
    return f"Micro preset: `{section}.{key}`"


def _number(cfg: Mapping, section: str, key: str, *, positive: bool = False, nonneg: bool = False) -> float:
    tbl = cfg.get(section)
    if not isinstance(tbl, Mapping) or key not in tbl:
        raise ValueError(f"{_where(section, key)} is missing.")
    return _check_value(tbl[key], _where(section, key), positive=positive, nonneg=nonneg)


def _check_value(v, what: str, *, positive: bool = False, nonneg: bool = False) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ValueError(f"{what} must be a finite number, got {v!r}.")
    if positive and not v > 0:
        raise ValueError(f"{what} must be > 0, got {v!r}.")
    if nonneg and v < 0:
        raise ValueError(f"{what} must be ≥ 0, got {v!r}.")
    return float(v)


def _integer(v, what: str) -> int:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or int(v) != v or v < 1:
        raise ValueError(f"{what} must be a positive integer, got {v!r}.")
    return int(v)


def _per_coupling(cfg: Mapping, section: str, key: str, n: int) -> tuple[float, ...]:
    tbl = cfg.get(section, {})
    if key not in tbl:
        raise ValueError(f"{_where(section, key)} is missing.")
    v = tbl[key]
    vals = list(v) if isinstance(v, list) else [v] * n
    if len(vals) != n:
        raise ValueError(f"{_where(section, key)} needs {n} values (one per coupling), got {len(vals)}.")
    return tuple(_check_value(x, _where(section, key), positive=True) for x in vals)


def load_micro3_preset(path_or_name: str | Path = "micro3") -> Micro3Params:
    """Read a micro-planetary preset (``gearjax/presets/micro3.toml`` by default, or a path) into
    :class:`Micro3Params` (SI: mm → m, µm → m, deg → rad, rpm → rad/s, mN m → N m).
    ValueError names a missing or bad key."""
    from .config import load_preset_or_file

    cfg = load_preset_or_file(path_or_name)
    raw = cfg.get("stage")
    if not isinstance(raw, list) or not raw:
        raise ValueError("Micro preset: no `[[stage]]` tables.")
    stages = []
    for i, st in enumerate(raw):
        where = f"Micro preset: stage {i + 1}"
        teeth = st.get("teeth", {})
        shift = st.get("profile_shift", {})
        for k in ("sun", "planet", "ring"):
            if k not in teeth:
                raise ValueError(f"{where}: `teeth.{k}` is missing.")
        stages.append(MicroStage(
            name=str(st.get("name", f"S{i + 1}")),
            n_planets=_integer(st.get("n_planets"), f"{where}: `n_planets`"),
            z_sun=_integer(teeth["sun"], f"{where}: `teeth.sun`"),
            z_planet=_integer(teeth["planet"], f"{where}: `teeth.planet`"),
            z_ring=_integer(teeth["ring"], f"{where}: `teeth.ring`"),
            module=1e-3 * _check_value(st.get("module_mm"), f"{where}: `module_mm`", positive=True),
            pressure_angle=math.radians(_check_value(st.get("pressure_angle_deg"), f"{where}: `pressure_angle_deg`",
                                                     positive=True)),
            face_width=1e-3 * _check_value(st.get("face_width_mm"), f"{where}: `face_width_mm`", positive=True),
            profile_shift=tuple(_check_value(shift.get(k, 0.0), f"{where}: `profile_shift.{k}`")
                                for k in ("sun", "planet", "ring")),
        ))
    n_c = len(stages) - 1
    bear = cfg.get("supports", {}).get("bearing_stiffness_N_per_m", {})
    for k in ("sun", "planet", "carrier", "ring"):
        if k not in bear:
            raise ValueError(f"Micro preset: `supports.bearing_stiffness_N_per_m.{k}` is missing.")
    law = str(cfg.get("friction", {}).get("law", "ehl"))
    if law not in ("ehl", "constant", "none"):
        raise ValueError(f"Micro preset: `friction.law` must be 'ehl', 'constant' or 'none', got {law!r}.")
    bl_law = str(cfg.get("mesh", {}).get("backlash_law", "none"))
    if bl_law not in ("none", "deadzone", "smooth"):
        raise ValueError(f"Micro preset: `mesh.backlash_law` must be 'none', 'deadzone' or 'smooth', got {bl_law!r}.")
    n = lambda sec, key, **kw: _number(cfg, sec, key, **kw)  # noqa: E731
    return Micro3Params(
        stages=tuple(stages),
        density=n("material", "density_kg_per_m3", positive=True),
        youngs_modulus=n("material", "youngs_modulus_Pa", positive=True),
        poisson=n("material", "poisson", nonneg=True),
        input_speed=n("system", "input_speed_rpm", positive=True) * 2.0 * math.pi / 60.0,
        input_torque=1e-3 * n("system", "input_torque_mN_m", positive=True),
        motor_damping=n("system", "motor_damping_N_m_s_per_rad", nonneg=True),
        bearing_stiffness={k: _check_value(bear[k], f"Micro preset: bearing stiffness of {k}", nonneg=True)
                           for k in ("sun", "planet", "carrier", "ring")},
        ring_housing_stiffness=n("supports", "ring_housing_torsional_stiffness_N_per_m", positive=True),
        support_damping_ratio=n("supports", "damping_ratio", nonneg=True),
        carrier_sun_stiffness=_per_coupling(cfg, "couplings", "carrier_sun_stiffness_N_m_per_rad", n_c),
        carrier_sun_damping_ratio=n("couplings", "carrier_sun_damping_ratio", nonneg=True),
        ring_ring_stiffness=_per_coupling(cfg, "couplings", "ring_ring_stiffness_N_m_per_rad", n_c),
        ring_ring_damping_ratio=n("couplings", "ring_ring_damping_ratio", nonneg=True),
        mesh_damping_ratio=n("mesh", "damping_ratio", nonneg=True),
        half_backlash=1e-6 * n("mesh", "half_backlash_um", nonneg=True),
        backlash_law=bl_law,
        n_harmonics=_integer(cfg.get("mesh", {}).get("n_harmonics", 5), "Micro preset: `mesh.n_harmonics`"),
        friction_law=law,
        mu_constant=n("friction", "mu_constant", nonneg=True),
        sliding_scale_fraction=n("friction", "sliding_scale_fraction", positive=True),
        viscosity=n("lubricant", "viscosity_Pa_s", positive=True),
        pressure_viscosity=n("lubricant", "pressure_viscosity_per_Pa", positive=True),
        roughness_1=1e-6 * n("lubricant", "roughness_1_um", positive=True),
        roughness_2=1e-6 * n("lubricant", "roughness_2_um", positive=True),
        boundary_friction=n("lubricant", "boundary_friction", nonneg=True),
        source=str(path_or_name),
    )


# --------------------------------------------------------------------------------------------
# the train
# --------------------------------------------------------------------------------------------
def stage_gear_pairs(st: MicroStage) -> dict[str, geo.GearPair]:
    """{"sun-planet": GearPair(sun, planet), "ring-planet": GearPair(planet, internal ring)} of a
    stage, built exactly as :func:`gearjax.builders.planetary_stage_from_geometry` builds them."""
    xs, xp, xr = st.profile_shift
    sun = geo.Gear(st.z_sun, st.module, st.pressure_angle, xs, st.face_width)
    pl = geo.Gear(st.z_planet, st.module, st.pressure_angle, xp, st.face_width)
    ring = geo.Gear(st.z_ring, st.module, st.pressure_angle, xr, st.face_width, internal=True)
    return {"sun-planet": geo.GearPair(sun, pl), "ring-planet": geo.GearPair(pl, ring)}


def _friction_law(params: Micro3Params, friction: str | None, mu):
    if friction is None:
        if mu is not None:
            raise ValueError("`mu` needs friction='constant'.")
        return None
    if friction == "constant":
        return ConstantFriction(params.mu_constant if mu is None else mu)
    if mu is not None:
        raise ValueError("`mu` is the constant law's coefficient; the mixed-EHL law computes μ "
                         "(use friction='constant').")
    return MixedEHLFriction(
        viscosity=params.viscosity, pressure_viscosity=params.pressure_viscosity,
        reduced_modulus=reduced_modulus(params.youngs_modulus, params.poisson, params.youngs_modulus, params.poisson),
        roughness_1=params.roughness_1, roughness_2=params.roughness_2,
        boundary_friction=params.boundary_friction,
    )


def micro3(
    params: Micro3Params | None = None,
    *,
    friction: str | None = "params",
    mu: Any = None,
    model: str = "translational",
    input_speed: float | None = None,
    input_torque: Any = None,
    sliding_scale_fraction: float | None = None,
    pin_errors: Mapping[str, Any] | None = None,
    gyroscopic: bool = False,
    stiffness: str = "fourier",
    stiffness_law: str = "fourier",
    backlash_law: str | None = None,
) -> tuple[GearTrainModel, MicroInfo]:
    """The three-stage micro-planetary reducer → (model, :class:`MicroInfo`).

    **Arguments:**

    - `params`: :class:`Micro3Params` (None → :func:`load_micro3_preset`, the shipped system).
    - `friction`: "ehl" (mixed-EHL μ, the paper's eq 15), "constant" (μ = `mu`, default
      ``params.mu_constant``) or None (frictionless); default "params": the file's
      ``[friction] law`` (``params.friction_law``: "ehl" in the shipped preset, "none" → None);
      `mu` only with "constant" (a JAX value is fine: the family's μ is a leaf).
    - `model`: "translational" (Lin & Parker per-stage carrier frame: x, y, u of the central
      members, ζ, η, u of the planets) or "torsional" (u only).
    - `input_speed` [rad/s] (> 0), `input_torque` [N m] of the stage-I sun: override the params.
    - `sliding_scale_fraction`: v₀ of the friction direction as a fraction of each stage's
      pitch-line speed (default ``params.sliding_scale_fraction``).
    - `pin_errors`: {stage name: (N, 2) (tangential, radial) pin-hole errors [m]} (default none).
    - `gyroscopic`: rotating-frame terms (small here: m Ω_c² ≪ the bearing stiffnesses).
    - `stiffness` ("fourier" | "mean"), `stiffness_law`, `backlash_law` (default the params'):
      mesh-stiffness fit and assembly laws.

    The input speed must be positive: the friction family needs the contact to travel from the
    root to the tip of the driving flanks (sun driving its planets, planets driving into the ring).
    """
    p = load_micro3_preset() if params is None else params
    if friction == "params":
        friction = None if p.friction_law == "none" else p.friction_law
    if friction not in _FRICTION_LAWS:
        raise ValueError(f"`friction` must be 'ehl', 'constant' or None, got {friction!r}.")
    if model not in ("translational", "torsional"):
        raise ValueError(f"`model` must be 'translational' or 'torsional', got {model!r}.")
    w_in = p.input_speed if input_speed is None else float(input_speed)
    if not (math.isfinite(w_in) and w_in > 0):
        raise ValueError(f"`input_speed` must be > 0 rad/s (the friction law's flank convention), got {w_in!r}.")
    t_in = p.input_torque if input_torque is None else input_torque
    frac = p.sliding_scale_fraction if sliding_scale_fraction is None else float(sliding_scale_fraction)
    if not (math.isfinite(frac) and frac > 0):
        raise ValueError(f"`sliding_scale_fraction` must be > 0, got {frac!r}.")
    law = _friction_law(p, friction, mu)
    names = [s.name for s in p.stages]
    n = len(names)
    if len(p.carrier_sun_stiffness) != n - 1 or len(p.ring_ring_stiffness) != n - 1:
        raise ValueError(f"{n} stages need {n - 1} carrier–sun and ring–ring couplings.")
    pins = {str(k): np.asarray(v, dtype=float) for k, v in (pin_errors or {}).items()}
    unknown = sorted(set(pins) - set(names))
    if unknown:
        raise ValueError(f"`pin_errors` names unknown stages {unknown}; stages are {names}.")

    material = Material(youngs_modulus=p.youngs_modulus, poisson=p.poisson)
    pairs = {st.name: stage_gear_pairs(st) for st in p.stages}
    v_pitch: dict[str, float] = {}
    v0: dict[str, float] = {}
    specs = []
    w = w_in
    for i, st in enumerate(p.stages):
        # pitch-line speed of the sun relative to its carrier (Willis, ring held)
        rel = w * (1.0 - 1.0 / st.ratio)
        v_pitch[st.name] = abs(rel) * float(pairs[st.name]["sun-planet"].gear1.base_radius)
        v0[st.name] = frac * v_pitch[st.name]
        w = w / st.ratio
        geo_kw = dict(
            z_sun=st.z_sun, z_planet=st.z_planet, z_ring=st.z_ring, module=st.module,
            pressure_angle=st.pressure_angle, face_width=st.face_width, n_planets=st.n_planets,
            profile_shift=tuple(st.profile_shift), density=p.density, material=material, model=model,
            n_harmonics=p.n_harmonics, stiffness=stiffness, damping_ratio=p.mesh_damping_ratio,
            backlash=p.half_backlash, gyroscopic=gyroscopic,
            bearing_stiffness=dict(p.bearing_stiffness),
            torsional_stiffness={"sun": 0.0, "ring": p.ring_housing_stiffness, "carrier": 0.0},
        )
        if st.name in pins:
            geo_kw["pin_errors"] = pins[st.name]
        extra: list[Support] = []
        if i == 0 and p.motor_damping > 0:
            extra.append(Support(name=f"{st.name}.motor", body=f"{st.name}.sun", other=None,
                                 c_theta=p.motor_damping))
        if i > 0:
            # ring i+1 → ring i: torsional only (translations of two stages live in frames turning
            # at different speeds; a translational link would be time-varying, see module docstring)
            extra.append(Support(name=f"{names[i - 1]}-{st.name}.ring_coupling", body=f"{st.name}.ring",
                                 other=f"{names[i - 1]}.ring", k_theta=p.ring_ring_stiffness[i - 1],
                                 damping_ratio=p.ring_ring_damping_ratio))

        def spec(_kw=geo_kw, _extra=tuple(extra), _st=st, **train_kw):
            sn = stage_network_from_geometry(**_kw, **train_kw)
            tf = []
            if law is not None:
                meshes = sn.network.meshes
                for kind, idx in (("sun-planet", sn.sun_meshes), ("ring-planet", sn.ring_meshes)):
                    for j in idx:
                        tf.append(ToothFriction(mesh=meshes[j].name, geometry=pairs[_st.name][kind],
                                                face_width=_st.face_width, law=law,
                                                sliding_scale=v0[_st.name]))
            net = dataclasses.replace(sn.network, supports=tuple(sn.network.supports) + _extra,
                                      tooth_friction=tuple(sn.network.tooth_friction) + tuple(tf))
            return dataclasses.replace(sn, network=net)

        specs.append(spec)

    couplings = [Coupling(stiffness=k, damping_ratio=p.carrier_sun_damping_ratio) for k in p.carrier_sun_stiffness]
    notes = {
        "paper": PAPER,
        "model": model,
        "friction": friction,
        "mu": None if friction != "constant" else (float(np.asarray(law.mu)) if not isinstance(law.mu, jax.core.Tracer)
                                                   else "traced"),
        "input_speed_rad_s": w_in,
        "input_torque_N_m": float(np.asarray(t_in)) if not isinstance(t_in, jax.core.Tracer) else "traced",
        "sliding_scale_fraction": frac,
        "preset": p.source,
    }
    with warnings.catch_warnings():
        # the ring's foundation term extrapolates Sainsot's external-gear fit (documented in
        # gearjax.energy_method); it is the same for every micro ring
        warnings.filterwarnings("ignore", message=".*[Ss]ainsot.*")
        mdl, tinfo = series_train(
            specs, couplings, input_torque=t_in, input_speed=w_in, names=names,
            n_harmonics=p.n_harmonics, stiffness_law=stiffness_law,
            backlash_law=p.backlash_law if backlash_law is None else backlash_law,
            support_damping_ratio=p.support_damping_ratio, notes=notes,
        )
    net = tinfo.network
    f_index = {tf.mesh: r for r, tf in enumerate(net.tooth_friction)}
    rows = {}
    if law is not None:
        for nm in names:
            sn = tinfo.stages[nm]
            for kind, idx in (("sun-planet", sn.sun_meshes), ("ring-planet", sn.ring_meshes)):
                rows[(nm, kind)] = tuple(f_index[sn.network.meshes[j].name] for j in idx)
    info = MicroInfo(
        **{f.name: getattr(tinfo, f.name) for f in dataclasses.fields(TrainInfo)},
        friction=friction, friction_law=law, friction_rows=rows, friction_index=f_index, gear_pairs=pairs,
        sliding_scale=v0, pitch_line_speed=v_pitch, params=p, model_type=model,
    )
    return mdl, info


# --------------------------------------------------------------------------------------------
# friction read-outs
# --------------------------------------------------------------------------------------------
def friction_family(model: GearTrainModel):
    """The model's :class:`~gearjax.forces.tooth_friction.ToothFrictionFamily`, or None."""
    from .forces.tooth_friction import ToothFrictionFamily

    for fam in model.families:
        if isinstance(fam, ToothFrictionFamily):
            return fam
    return None


def friction_context(model: GearTrainModel, t, q, qdot) -> dict[str, Any]:
    """The context the force families publish at (t, q, q̇) (``"mesh_force"``, ``"mesh_phase"``,
    and with friction ``"friction_power"`` (m_f,) [W], ``"friction_moment"`` (m_f, 2) [N m],
    ``"tooth_friction"``), as :func:`gearjax.dynamics.generalised_force` evaluates them."""
    ctx: dict[str, Any] = {}
    for fam in model.families:
        fam.force(t, q, qdot, ctx)
    return ctx


def friction_energy_per_period(
    model: GearTrainModel,
    info: MicroInfo,
    stage: str | None = None,
    *,
    n_points: int = 256,
    q: Any = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Energy [J] dissipated by tooth friction over one mesh period of `stage` (default the first)
    at the nominal speeds (q̇ = 0: every body at its nominal speed) → (energy (m_f,) per friction
    row, ts (n_points,), power (n_points, m_f) [W]).

    The state at each time is the quasi-static equilibrium (:func:`gearjax.static.static_equilibrium`,
    frictionless by construction: the friction family's static force is zero), or `q`: (n,) held
    fixed, or (n_points, n), one state per sample time.
    The energy is T · mean(P) over `n_points` uniform samples (the rectangle rule of a periodic
    signal). Only the rows of `stage` (``info.friction_rows[(stage, kind)]``) are periodic with that
    period; the others are evaluated at the same instants.
    """
    from .static import static_equilibrium

    if friction_family(model) is None:
        raise ValueError("The model has no tooth friction (build it with friction='ehl' or 'constant').")
    nm = info.names[0] if stage is None else stage
    T = info.mesh_period(nm)
    ts = T * np.arange(int(n_points)) / int(n_points)
    if q is None:
        qs = static_equilibrium(model, jnp.asarray(ts)).q
    else:
        qs = jnp.asarray(q, dtype=float)
        if qs.shape not in ((model.n_dofs,), (len(ts), model.n_dofs)):
            raise ValueError(f"`q` must have shape ({model.n_dofs},) or ({len(ts)}, {model.n_dofs}); got {qs.shape}.")
        qs = jnp.broadcast_to(qs, (len(ts), model.n_dofs))
    zero = jnp.zeros(model.n_dofs)
    power = jax.vmap(lambda t, qq: friction_context(model, t, qq, zero)["friction_power"])(jnp.asarray(ts), qs)
    power = np.asarray(power)
    return T * power.mean(axis=0), ts, power
