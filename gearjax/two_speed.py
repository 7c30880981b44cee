r"""The two-speed helicopter transmission in high gear (a double-planet set with a friction clutch).

Source: the paper "Research on nonlinear dynamic characteristics of high-speed gear in two-speed
transmission system" (its Fig. 2 model, eqs 1–7 and Table 1; values and assumptions in
``presets/two-speed-heli.toml``).

Train and power flow in high gear
=================================
Sun s → first planets p1 → second planets p2 (a planet–planet mesh) → ring r1, N planet pairs on
one carrier c (a positive-ratio, "double-planet" set); carrier → shaft K_c1 → friction-clutch input
end c1 ⇄ (slipping plates) ⇄ output end c2 → shaft K_c2 → output shaft O. Purely torsional.

The paper (its "High-gear in-gear dynamics model"): in high gear the friction clutch is engaged,
the overrunning clutch overruns, the carrier turns freely, and power goes sun → p1 → p2 → ring
(the output); its eq 6 clutch torque is "the friction torque of the inner gear ring and the
planetary frame", i.e. the clutch joins the carrier to the output. Its eq 5 gives the clutch
halves their own coordinates and loads them only by the constant dynamic-friction torque T_cl
(eq 6 with the *dynamic* μ, constant P_1, P_2 in eq 7): **the clutch slides**. A locked clutch
would turn the whole set as one body (ratio 1), with no relative motion in the meshes and hence no
mesh-frequency excitation; so the operating state this module builds is the one the paper's
equations describe: high gear with the clutch engaged and slipping at a steady slip speed
σ = ω_O − ω_c > 0 (a frozen instant of the engagement; σ → 0 is the locked high gear, σ = ω_s/i0
the carrier at rest, i.e. low gear, where the overrunning clutch takes over).

Kinematics (Willis for the double planet; i0 = Z_r/Z_s = 2 here):

    ω_s − ω_c = +i0 (ω_r − ω_c),  ω_p1 − ω_c = −(Z_s/Z_p1)(ω_s − ω_c),  ω_p2 − ω_c = +(Z_s/Z_p2)(ω_s − ω_c),

with the input (sun) speed ω_s given and the clutch output end and the output shaft turning with
the ring (ω_c2 = ω_O = ω_r; they are one output in the machine), the clutch input end with the
carrier (ω_c1 = ω_c). Then ω_r − ω_c = σ, ω_c = ω_s − i0 σ, ω_r = ω_s − (i0 − 1) σ, and every mesh
has the frequency (in the carrier frame)

    f_m = Z_s |ω_s − ω_c| / 2π = Z_r σ / 2π        [Hz];

the overall speed ratio is ω_s/ω_r (1 when locked, i0 at the carrier standstill).

Static torques (lossless meshes; carrier-frame power balance T_s(ω_s − ω_c) + T_r(ω_r − ω_c) = 0):
sun T_s (input), ring T_r = −i0 T_s (the output's reaction), carrier T_c = (i0 − 1) T_s — **in the
same sense as the sun's**. The carrier's torque therefore has to come *from* the clutch: the
faster output half c2 drags the slower input half c1 forward with the friction torque
T_cl = T_c, and O must deliver T_c into c2 (in the machine, from the output that the ring drives).
Power: in T_s ω_s + T_c ω_O, out i0 T_s ω_r (ring), clutch loss T_cl σ: the power that the
clutch passes to the carrier recirculates through the gear set, and the net output torque
(ring + O) is −T_s: a slipping clutch transmits torque one to one. (Read as "the carrier drives
the clutch", the torque flow is the other way round: the carrier is on the clutch's input end c1,
but it receives torque.) In steady slip the dynamic friction torque must equal T_c, so either the
load comes from the sun force F_s (Table 1; default, ``load_from="sun_force"``) and the clutch
clamp force F_n is the one that makes the slipping torque equal T_c, or the clamp force is given
(Table 1's F_cl, ``load_from="clutch"``) and the torques follow from the clutch.

The friction coefficient therefore acts on the dynamics only with ``load_from="clutch"``: with
``"sun_force"`` the clamp force is solved as F_n = T_c / (torque per newton at μ), so a change of μ
is undone by F_n and every load, the slipping torque and the stick–slip law's slope (e T_s/v with
μ_s/μ_d fixed) stay the same — a design study of μ must fix the clamp force. With
``load_from="clutch"`` the slipping torque T_cl = (2/3) μ_d n F_n (R_o³ − R_i³)/(R_o² − R_i²)
(eq 6) sets T_c = T_cl, T_s = T_c/(i0 − 1), T_r = −i0 T_s: every load is proportional to μ_d
(``optim.variables``' ``clutch.mu`` scales μ and the loads together on an assembled model).

Dimensionless excitation frequency (the paper's ω_h): ω_h = 2π f_m / ω_n with the reference
natural frequency of the sun–planet-1 mesh, ω_n = √(K_sp1/m_e), m_e = 1/(r_bs²/J_s + r_bp1²/J_p1)
(the paper's "ω_n" / time scale of eq 7). Given ω_h, the slip follows: σ = ω_h ω_n / Z_r.

Meshes, flanks, phasing
=======================
Rectangular-wave mesh stiffness from the contact ratio with R = 5 harmonics (the paper's eqs 1–4:
mean K = k_tp ε, so one tooth pair has k_tp = K/ε; :class:`~gearjax.mesh_forms.RectangularWaveStiffness`),
dead-zone backlash of half-gap b on every mesh (the paper's abstract and conclusion include backlash;
its printed eq 7 is linear), viscous mesh damping acting in contact. Loaded flanks (the network's
convention for a positively driven sun): sun → p1 ``flank=+1``, p1 → p2 ``flank=−1``, ring–p2
``flank=−1`` (checked by a static solve: every mesh compressed).

Geometry: standard (unshifted) spur gears of one module m and pressure angle α; base radii
r_b = m Z cos α / 2, pair centres at the standard centre distances (p1 at R1 = m(Z_s + Z_p1)/2,
p2 at R2 = m(Z_r − Z_p2)/2, |C1 C2| = m(Z_p1 + Z_p2)/2; p2 lies the angle Δ counter-clockwise of
its p1, cos Δ = (R1² + R2² − |C1C2|²)/(2 R1 R2)), so every line of action is tangent to both base
circles and a rigid rotation of the train deforms no mesh.

Mesh phases (delays γ [cycles] of p = f t − γ; our derivation, in the manner of Parker & Lin
2004, J. Mech. Des. 126:365). Pair to pair, as for a simple stage, γ_s,n = σ Z_s (ψ_n − ψ_1)/2π and
γ_r,n = σ Z_r (ψ_n − ψ_1)/2π (the ring turns *with* the sun relative to the carrier), which agree
with the chain below only if (Z_r − Z_s)(ψ_n − ψ_1)/2π is an integer: the assembly condition of a
double-planet set ((Z_r − Z_s)/N integer for equal spacing; checked). Within a pair, p1 (relative
spin sign ς1 = −σ) is driven at the sun mesh and drives at the p1–p2 mesh, so its two loaded
flanks are opposite flanks; the pitch point of a mesh lies at the planet angle φ (from the planet
centre towards the pitch point), and with standard teeth (half a pitch thick on the pitch circle)

    γ_12 − γ_s = ς1 Z_p1 (φ_12 − φ_s)/2π − ½ − (p_P,12 − p_P,s)     (mod 1),

likewise γ_r − γ_12 = ς2 Z_p2 (φ_r − φ_21)/2π − ½ − (p_P,r − p_P,12) on p2 (ς2 = +σ), where
p_P = (s_P − s_A)/p_b is the mesh phase at which a pair passes the pitch point (phase 0 = a new pair
enters contact), from the standard tooth geometry (:class:`~gearjax.geometry.GearPair`). For the
simple planet the same rule gives Z_p/2 − ½ (:mod:`gearjax.phasing`). ``mesh_phasing=False``
gives every mesh phase 0, as the paper's eq 1 does.

Everything physical is a JAX leaf (no ``float()`` on parameters): ``jax.grad``/``vmap`` through
:func:`two_speed` work; tooth numbers and N are static. Units SI.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from collections.abc import Mapping
from functools import partial
from pathlib import Path
from typing import Any

import jax.numpy as jnp
import numpy as np

from ._arrays import is_concrete
from .friction import clutch_friction_torque, clutch_torque_capacity
from .geometry import Gear, GearPair
from .mesh_forms import RectangularWaveStiffness
from .model import GearTrainModel
from .network import Body, Clutch, Load, Mesh, Network, NetworkInfo, Support, assemble_with_info

__all__ = [
    "TwoSpeedParams",
    "TwoSpeedInfo",
    "load_two_speed_preset",
    "two_speed_kinematics",
    "reference_natural_frequency",
    "double_planet_mesh_phases",
    "planet_phase_offset",
    "pair_layout",
    "base_radii",
    "two_speed_network",
    "two_speed",
    "PAPER",
]

#: The paper this module follows (for user-facing text).
PAPER = "Research on nonlinear dynamic characteristics of high-speed gear in two-speed transmission system"

_LOADS_FROM = ("sun_force", "clutch")
_CLUTCH_MODELS = ("friction", "torque")


@dataclasses.dataclass(frozen=True)
class TwoSpeedParams:
    """Parameters of the two-speed transmission (SI; ``presets/two-speed-heli.toml`` says which
    are the paper's Table 1 values and which are assumed).

    Gears: `z_sun`, `z_planet1`, `z_planet2`, `z_ring` (static ints), `n_pairs` N (static int),
    `module` m [m], `pressure_angle` α [rad], contact ratios `eps_sun_p1`, `eps_p1_p2`,
    `eps_ring_p2` [-]. Inertias [kg m²]: `j_sun`, `j_planet1`, `j_planet2`, `j_ring`, `j_carrier`,
    `j_clutch_in` (c1), `j_clutch_out` (c2), `j_output` (O); planet masses `m_planet1`,
    `m_planet2` [kg] (their m R² adds to the carrier). Meshes: mean stiffness `k_sun_p1`,
    `k_p1_p2`, `k_ring_p2` [N/m], damping `c_sun_p1`, `c_p1_p2`, `c_ring_p2` [N s/m], half-backlash
    `backlash` b [m], `n_harmonics` R (static int). Shafts: `k_shaft_in` (carrier–c1), `k_shaft_out`
    (c2–O) [N m/rad], `c_shaft_in`, `c_shaft_out` [N m s/rad]; `r_output_shaft` [m] (Table 1 R_o,
    the paper's x_o = R_o θ_o; reporting only). Clutch (eq 6): `mu_static`, `mu_dynamic` [-],
    `n_faces` [-], `r_plate_outer`, `r_plate_inner` [m], `slip_scale_ratio` [-] (regularisation
    speed v = ratio × σ of the stick–slip law), `clutch_normal_force` [N] (used with
    ``load_from="clutch"``). Load: `load_from` ("sun_force" | "clutch"), `sun_force` F_s [N]
    (T_s = F_s r_bs); paper values kept for comparison only: `ring_force_paper`,
    `load_force_paper` [N]. Operating point: `input_speed` ω_s [rad/s], `omega_h` (default ω_h).
    `te_amplitude` ê [m]: a static transmission error ê sin 2π p_j on every mesh (the paper's eq 5
    has one of unstated amplitude; 0 by default).
    """

    z_sun: int
    z_planet1: int
    z_planet2: int
    z_ring: int
    n_pairs: int
    module: Any
    pressure_angle: Any
    eps_sun_p1: Any
    eps_p1_p2: Any
    eps_ring_p2: Any
    j_sun: Any
    j_planet1: Any
    j_planet2: Any
    j_ring: Any
    j_carrier: Any
    j_clutch_in: Any
    j_clutch_out: Any
    j_output: Any
    m_planet1: Any
    m_planet2: Any
    k_sun_p1: Any
    k_p1_p2: Any
    k_ring_p2: Any
    c_sun_p1: Any
    c_p1_p2: Any
    c_ring_p2: Any
    backlash: Any
    k_shaft_in: Any
    k_shaft_out: Any
    c_shaft_in: Any
    c_shaft_out: Any
    r_output_shaft: Any
    mu_static: Any
    mu_dynamic: Any
    n_faces: Any
    r_plate_outer: Any
    r_plate_inner: Any
    slip_scale_ratio: Any
    clutch_normal_force: Any
    sun_force: Any
    ring_force_paper: Any
    load_force_paper: Any
    input_speed: Any
    omega_h: Any
    load_from: str = "sun_force"
    n_harmonics: int = 5
    te_amplitude: Any = 0.0

    def replace(self, **changes) -> "TwoSpeedParams":
        """A copy with `changes` (e.g. a tracer for one parameter)."""
        return dataclasses.replace(self, **changes)


@dataclasses.dataclass(frozen=True)
class TwoSpeedInfo:
    """What :func:`two_speed` knows besides the model's arrays (values are JAX scalars, SI).

    - `bodies`: role → body name ("sun", "ring", "carrier", "clutch_in", "clutch_out", "output")
      and "planet1"/"planet2" → tuples of names; `members`: every body name.
    - `meshes`: "sun_p1", "p1_p2", "ring_p2" → tuples of mesh names (pair 1 first).
    - `speeds`: body → nominal absolute speed [rad/s]; `relative_speeds`: body → speed relative to
      the carrier [rad/s].
    - `torques`: body → static external torque [N m] on it (sun input, ring output reaction,
      clutch friction on c1/c2, the torque O delivers; planets 0); `carrier_torque`: the torque the
      shaft K_c1 applies to the carrier [N m]; `mesh_force`: mesh name → static tooth force [N].
    - `willis_ratio` i0 = Z_r/Z_s; `ratio`: overall ω_s/ω_r; `slip_speed` σ = ω_O − ω_c [rad/s].
    - `mesh_frequency` f_m [Hz]; `omega_n` ω_n [rad/s]; `omega_h` = 2π f_m/ω_n.
    - `clutch_capacity_static`, `clutch_capacity_dynamic`: eq 6 with μ_s / μ_d [N m];
      `clutch_torque`: transmitted (slipping) torque T_cl [N m]; `clutch_normal_force` F_n [N];
      `clutch_slip_scale` v [rad/s].
    - `power_in`, `power_out`, `clutch_loss` [W].
    - `mesh_phase`: mesh name → γ [cycles]; `planet_angles`: (ψ_n of p1, ψ_n + Δ of p2) [rad].
    - `notes`: the paper's values that the consistent torque balance does not use, with the
      values it implies; `network_info`: the assembled :class:`~gearjax.network.NetworkInfo`.
    """

    bodies: Mapping[str, Any]
    members: tuple[str, ...]
    meshes: Mapping[str, tuple[str, ...]]
    speeds: Mapping[str, Any]
    relative_speeds: Mapping[str, Any]
    torques: Mapping[str, Any]
    carrier_torque: Any
    mesh_force: Mapping[str, Any]
    willis_ratio: float
    ratio: Any
    slip_speed: Any
    mesh_frequency: Any
    omega_n: Any
    omega_h: Any
    clutch_capacity_static: Any
    clutch_capacity_dynamic: Any
    clutch_torque: Any
    clutch_normal_force: Any
    clutch_slip_scale: Any
    power_in: Any
    power_out: Any
    clutch_loss: Any
    mesh_phase: Mapping[str, Any]
    planet_angles: tuple[Any, Any]
    base_radii: Mapping[str, Any]
    notes: Mapping[str, Any]
    network_info: NetworkInfo | None = None


# --------------------------------------------------------------------------------------------
# preset
# --------------------------------------------------------------------------------------------
def _table_number(cfg: Mapping, section: str, key: str):
    tbl = cfg.get(section)
    if not isinstance(tbl, Mapping) or key not in tbl:
        raise ValueError(f"Two-speed preset: missing key `{section}.{key}`.")
    v = tbl[key]
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ValueError(f"Two-speed preset: `{section}.{key}` must be a finite number, got {v!r}.")
    return v


def _table_int(cfg: Mapping, section: str, key: str) -> int:
    v = _table_number(cfg, section, key)
    if int(v) != v or v < 1:
        raise ValueError(f"Two-speed preset: `{section}.{key}` must be a positive integer, got {v!r}.")
    return int(v)


def load_two_speed_preset(path_or_name: str | Path = "two-speed-heli") -> TwoSpeedParams:
    """Read a two-speed preset (``gearjax/presets/two-speed-heli.toml`` by default, or a path)
    into :class:`TwoSpeedParams` (SI: mm → m, deg → rad, rpm → rad/s). ValueError names a
    missing or bad key."""
    from .config import load_preset_or_file

    cfg = load_preset_or_file(path_or_name)
    n = lambda sec, key: _table_number(cfg, sec, key)  # noqa: E731
    load_from = cfg.get("load", {}).get("load_from", "sun_force")
    if load_from not in _LOADS_FROM:
        raise ValueError(f"Two-speed preset: `load.load_from` must be one of {_LOADS_FROM}, got {load_from!r}.")
    params = TwoSpeedParams(
        z_sun=_table_int(cfg, "gears", "teeth_sun"),
        z_planet1=_table_int(cfg, "gears", "teeth_planet1"),
        z_planet2=_table_int(cfg, "gears", "teeth_planet2"),
        z_ring=_table_int(cfg, "gears", "teeth_ring"),
        n_pairs=_table_int(cfg, "gears", "n_planet_pairs"),
        module=1e-3 * n("gears", "module_mm"),
        pressure_angle=math.radians(n("gears", "pressure_angle_deg")),
        eps_sun_p1=n("gears", "contact_ratio_sun_p1"),
        eps_p1_p2=n("gears", "contact_ratio_p1_p2"),
        eps_ring_p2=n("gears", "contact_ratio_p2_ring"),
        j_sun=n("inertia", "sun_kg_m2"),
        j_planet1=n("inertia", "planet1_kg_m2"),
        j_planet2=n("inertia", "planet2_kg_m2"),
        j_ring=n("inertia", "ring_kg_m2"),
        j_carrier=n("inertia", "carrier_kg_m2"),
        j_clutch_in=n("inertia", "clutch_input_kg_m2"),
        j_clutch_out=n("inertia", "clutch_output_kg_m2"),
        j_output=n("inertia", "output_shaft_kg_m2"),
        m_planet1=n("inertia", "planet1_mass_kg"),
        m_planet2=n("inertia", "planet2_mass_kg"),
        k_sun_p1=n("mesh", "stiffness_sun_p1_N_per_m"),
        k_p1_p2=n("mesh", "stiffness_p1_p2_N_per_m"),
        k_ring_p2=n("mesh", "stiffness_p2_ring_N_per_m"),
        c_sun_p1=n("mesh", "damping_sun_p1_N_s_per_m"),
        c_p1_p2=n("mesh", "damping_p1_p2_N_s_per_m"),
        c_ring_p2=n("mesh", "damping_p2_ring_N_s_per_m"),
        backlash=1e-6 * n("mesh", "half_backlash_um"),
        n_harmonics=_table_int(cfg, "mesh", "n_harmonics"),
        k_shaft_in=n("shafts", "stiffness_carrier_clutch_N_m_per_rad"),
        k_shaft_out=n("shafts", "stiffness_clutch_output_N_m_per_rad"),
        c_shaft_in=n("shafts", "damping_carrier_clutch_N_m_s_per_rad"),
        c_shaft_out=n("shafts", "damping_clutch_output_N_m_s_per_rad"),
        r_output_shaft=n("shafts", "output_shaft_radius_m"),
        mu_static=n("clutch", "mu_static"),
        mu_dynamic=n("clutch", "mu_dynamic"),
        n_faces=n("clutch", "n_faces"),
        r_plate_outer=1e-3 * n("clutch", "plate_outer_radius_mm"),
        r_plate_inner=1e-3 * n("clutch", "plate_inner_radius_mm"),
        slip_scale_ratio=n("clutch", "slip_scale_ratio"),
        clutch_normal_force=n("clutch", "normal_force_N"),
        load_from=load_from,
        sun_force=n("load", "sun_force_N"),
        ring_force_paper=n("load", "ring_force_paper_N"),
        load_force_paper=n("load", "load_force_paper_N"),
        input_speed=n("operating", "input_speed_rpm") * 2.0 * math.pi / 60.0,
        omega_h=n("operating", "omega_h"),
        te_amplitude=1e-6 * n("mesh", "transmission_error_amplitude_um"),
    )
    _warn_contact_ratios(params)
    return params


#: a file's contact ratio further than this (relative) from standard full-depth geometry is warned
CONTACT_RATIO_TOLERANCE = 0.10


def standard_contact_ratios(p: TwoSpeedParams) -> dict[str, float]:
    """Transverse contact ratios of the three meshes for standard full-depth teeth (addendum 1 m,
    no profile shift) of the tooth numbers, module and pressure angle of `p`, at standard centre
    distances (:attr:`gearjax.geometry.GearPair.contact_ratio`): a plausibility check of the
    file's ε, which the rectangular-wave stiffness uses as given."""
    gear = partial(_standard_gear, p)
    return {"contact_ratio_sun_p1": float(GearPair(gear(p.z_sun), gear(p.z_planet1)).contact_ratio),
            "contact_ratio_p1_p2": float(GearPair(gear(p.z_planet1), gear(p.z_planet2)).contact_ratio),
            "contact_ratio_p2_ring": float(GearPair(gear(p.z_planet2), gear(p.z_ring, True)).contact_ratio)}


def _standard_gear(p: TwoSpeedParams, z: int, internal: bool = False) -> Gear:
    """A standard (unshifted, full-depth) gear of `z` teeth with `p`'s module and pressure angle."""
    return Gear(teeth=z, module=p.module, pressure_angle=p.pressure_angle, profile_shift=0.0, face_width=1.0,
                internal=internal)


def _warn_contact_ratios(p: TwoSpeedParams) -> None:
    given = {"contact_ratio_sun_p1": p.eps_sun_p1, "contact_ratio_p1_p2": p.eps_p1_p2,
             "contact_ratio_p2_ring": p.eps_ring_p2}
    if not all(is_concrete(v) for v in (*given.values(), p.module, p.pressure_angle)):
        return
    try:
        std = standard_contact_ratios(p)
    except ValueError:  # geometry the standard gears cannot make (interference, undercut): nothing to compare
        return
    for key, eps in given.items():
        ref = std[key]
        if abs(float(eps) / ref - 1.0) > CONTACT_RATIO_TOLERANCE:
            warnings.warn(f"Two-speed file: `gears.{key}` = {float(eps):.4g}, while standard full-depth teeth of "
                          f"these tooth numbers and pressure angle give {ref:.4g} ({abs(float(eps) / ref - 1):.0%} "
                          "apart); the mesh-stiffness wave uses the file's value", UserWarning, stacklevel=3)


# --------------------------------------------------------------------------------------------
# kinematics, reference frequency, phasing
# --------------------------------------------------------------------------------------------
def _f(x):
    return jnp.asarray(x, dtype=float)


def base_radii(p: TwoSpeedParams) -> dict[str, Any]:
    """Base radii r_b = m Z cos α / 2 [m] of "sun", "planet1", "planet2", "ring"."""
    c = 0.5 * _f(p.module) * jnp.cos(_f(p.pressure_angle))
    return {"sun": c * p.z_sun, "planet1": c * p.z_planet1, "planet2": c * p.z_planet2, "ring": c * p.z_ring}


def reference_natural_frequency(p: TwoSpeedParams):
    """ω_n = √(K_sp1 (r_bs²/J_s + r_bp1²/J_p1)) [rad/s]: the sun–planet-1 mesh's natural frequency,
    the paper's reference for ω_h (its eq 7 time scale)."""
    r = base_radii(p)
    return jnp.sqrt(_f(p.k_sun_p1) * (r["sun"] ** 2 / _f(p.j_sun) + r["planet1"] ** 2 / _f(p.j_planet1)))


def two_speed_kinematics(p: TwoSpeedParams, slip_speed) -> dict[str, Any]:
    """Nominal absolute speeds [rad/s] for the input speed ``p.input_speed`` and the clutch slip
    σ = ω_O − ω_c (module docstring): "sun", "carrier", "ring", "planet1", "planet2", "clutch_in",
    "clutch_out", "output", plus "mesh_frequency" [Hz]."""
    i0 = p.z_ring / p.z_sun
    ws, sig = _f(p.input_speed), _f(slip_speed)
    wc = ws - i0 * sig
    wr = ws - (i0 - 1.0) * sig
    rel = ws - wc
    return {
        "sun": ws,
        "carrier": wc,
        "ring": wr,
        "planet1": wc - (p.z_sun / p.z_planet1) * rel,
        "planet2": wc + (p.z_sun / p.z_planet2) * rel,
        "clutch_in": wc,
        "clutch_out": wr,
        "output": wr,
        "mesh_frequency": p.z_sun * jnp.abs(rel) / (2.0 * jnp.pi),
    }


def _pitch_phase(g1: Gear, g2: Gear):
    """p_P = (s_P − s_A)/p_b mod 1: mesh phase at which a pair passes the pitch point."""
    pair = GearPair(g1, g2)
    s_p = g1.base_radius * jnp.tan(pair.operating_pressure_angle)
    return jnp.mod((s_p - pair.contact_start) / pair.base_pitch, 1.0)


def planet_phase_offset(z_planet: int, phi_in, phi_out, spin, pitch_phase_in, pitch_phase_out):
    """γ_out − γ_in [cycles, mod 1]: delay of the mesh a planet drives relative to the mesh that
    drives it (module docstring). `phi_in`, `phi_out` [rad]: directions from the planet centre to
    the two pitch points; `spin` ±1: sign of the planet's speed relative to the carrier;
    `pitch_phase_in`, `pitch_phase_out`: p_P of the two meshes. Standard teeth (half a pitch thick
    on the pitch circle); for a simple planet (φ_out − φ_in = −π) it equals
    :func:`gearjax.phasing.sun_ring_phase_from_gears`."""
    g = spin * z_planet * (_f(phi_out) - _f(phi_in)) / (2.0 * jnp.pi) - 0.5 - (_f(pitch_phase_out) - _f(pitch_phase_in))
    return jnp.mod(g, 1.0)


def pair_layout(p: TwoSpeedParams):
    """(R1, R2, Δ): planet-1 and planet-2 centre radii [m] and the angle Δ [rad] by which p2 lies
    counter-clockwise of its p1 (standard centre distances)."""
    m = _f(p.module)
    R1 = 0.5 * m * (p.z_sun + p.z_planet1)
    R2 = 0.5 * m * (p.z_ring - p.z_planet2)
    d12 = 0.5 * m * (p.z_planet1 + p.z_planet2)
    cosd = (R1**2 + R2**2 - d12**2) / (2.0 * R1 * R2)
    if is_concrete(cosd) and not (-1.0 < float(np.asarray(cosd)) < 1.0):
        raise ValueError("Planet-pair geometry impossible: no triangle with sides R1, R2, |C1C2| "
                         f"(R1 = {float(R1):.4g} m, R2 = {float(R2):.4g} m, |C1C2| = {float(d12):.4g} m).")
    return R1, R2, jnp.arccos(cosd)


def double_planet_mesh_phases(p: TwoSpeedParams, psi, delta, *, sigma: int = 1):
    """Mesh delays (γ_sun_p1, γ_p1_p2, γ_ring_p2), each (N,) [cycles in [0, 1)], relative to the
    sun–p1 mesh of pair 1 (module docstring). `psi` (N,) p1 angles [rad]; `delta` Δ [rad];
    `sigma` = sign(ω_s − ω_c). Checks the double-planet assembly condition (ValueError)."""
    if sigma not in (1, -1):
        raise ValueError(f"`sigma` must be +1 or −1, got {sigma!r}.")
    psi = jnp.asarray(psi, dtype=float)
    dpsi = psi - psi[0]
    turns = (p.z_ring - p.z_sun) * dpsi / (2.0 * jnp.pi)
    if is_concrete(turns):
        t = np.asarray(turns)
        if np.any(np.abs(t - np.round(t)) > 1e-6):
            raise ValueError(
                "Double-planet assembly condition violated: (Z_r − Z_s)(ψ_n − ψ_1)/2π must be an integer "
                f"(Z_r − Z_s = {p.z_ring - p.z_sun}, N = {psi.shape[0]}"
                + (f"; equal spacing needs (Z_r − Z_s)/N integer, got {(p.z_ring - p.z_sun) / psi.shape[0]:.4g})."
                   if psi.shape[0] > 1 else ")."))
    R1, R2, _ = pair_layout(p)
    c1 = jnp.stack([R1 * jnp.cos(psi), R1 * jnp.sin(psi)])
    c2 = jnp.stack([R2 * jnp.cos(psi + delta), R2 * jnp.sin(psi + delta)])
    beta12 = jnp.arctan2(c2[1] - c1[1], c2[0] - c1[0])  # direction C1 → C2
    gear = partial(_standard_gear, p)
    pp_s = _pitch_phase(gear(p.z_sun), gear(p.z_planet1))
    pp_12 = _pitch_phase(gear(p.z_planet1), gear(p.z_planet2))
    pp_r = _pitch_phase(gear(p.z_planet2), gear(p.z_ring, True))
    g_s = sigma * p.z_sun * dpsi / (2.0 * jnp.pi)
    s1, s2 = -sigma, sigma  # spin senses of p1 and p2 relative to the carrier
    phi_s, phi_12 = psi + jnp.pi, beta12  # on p1: towards the sun pitch point, towards p2
    phi_21, phi_r = beta12 + jnp.pi, psi + delta  # on p2: towards p1, towards the ring pitch point
    g_12 = g_s + planet_phase_offset(p.z_planet1, phi_s, phi_12, s1, pp_s, pp_12)
    g_r = g_12 + planet_phase_offset(p.z_planet2, phi_21, phi_r, s2, pp_12, pp_r)

    def wrap(g):
        g = jnp.mod(g, 1.0)
        return jnp.where(g > 1.0 - 1e-12, 0.0, g)

    return wrap(g_s), wrap(g_12), wrap(g_r)


# --------------------------------------------------------------------------------------------
# the network
# --------------------------------------------------------------------------------------------
def _slip_from(p: TwoSpeedParams, omega_h, slip_speed):
    if omega_h is not None and slip_speed is not None:
        raise ValueError("Give `omega_h` or `slip_speed`, not both.")
    if slip_speed is not None:
        sig = _f(slip_speed)
    else:
        wh = _f(p.omega_h if omega_h is None else omega_h)
        sig = wh * reference_natural_frequency(p) / p.z_ring
    if is_concrete(sig, p.input_speed):
        s, ws = float(np.asarray(sig)), float(np.asarray(p.input_speed))
        smax = ws * p.z_sun / p.z_ring
        if not s > 0:
            raise ValueError(
                f"The clutch slip must be > 0 rad/s (got {s:g}): a locked clutch turns the gear set as one "
                "body, so its meshes have no relative motion and no mesh excitation. Give `omega_h` > 0.")
        if s > smax * (1 + 1e-12):
            wh_max = smax * p.z_ring / float(np.asarray(reference_natural_frequency(p)))
            raise ValueError(
                f"Slip {s:.6g} rad/s exceeds ω_s Z_s/Z_r = {smax:.6g} rad/s: the carrier would turn backwards, "
                f"where the overrunning clutch locks it (low gear). With `input_speed` = {ws:.6g} rad/s the "
                f"largest ω_h is {wh_max:.6g}; raise `input_speed` for higher ω_h.")
    return sig


def two_speed_network(params: TwoSpeedParams | Mapping | None = None, *, omega_h=None, slip_speed=None,
                      clutch: str = "friction", mesh_phasing: bool = True) -> tuple[Network, TwoSpeedInfo]:
    """The two-speed transmission in high gear as a :class:`~gearjax.network.Network` (module docstring).

    **Arguments:**

    - `params`: :class:`TwoSpeedParams` (or a mapping of its fields); None → the shipped preset.
    - `omega_h`: dimensionless excitation frequency 2π f_m/ω_n (default ``params.omega_h``), or
      `slip_speed` σ [rad/s] directly; ValueError for σ ≤ 0 (locked clutch) or a carrier that
      would run backwards (beyond ω_h,max = Z_s ω_s/ω_n).
    - `clutch`: "friction" (a :class:`~gearjax.network.Clutch`, the smooth stick–slip law slipping
      at its nominal slip −σ) or "torque" (the same sliding torque as two constant loads on c1, c2:
      identical dynamics while the clutch keeps slipping; what the quasi-static solve needs, since
      it checks the balance of the constant loads alone).
    - `mesh_phasing`: the double-planet phasing (True) or every mesh phase 0 (the paper's eq 1).
    """
    p = _params(params)
    if clutch not in _CLUTCH_MODELS:
        raise ValueError(f"`clutch` must be one of {_CLUTCH_MODELS}, got {clutch!r}.")
    if p.load_from not in _LOADS_FROM:
        raise ValueError(f"`load_from` must be one of {_LOADS_FROM}, got {p.load_from!r}.")
    N = int(p.n_pairs)
    if N < 1 or N != p.n_pairs:
        raise ValueError(f"`n_pairs` must be a positive integer, got {p.n_pairs!r}.")
    for nm in ("z_sun", "z_planet1", "z_planet2", "z_ring"):
        z = getattr(p, nm)
        if int(z) != z or z < 5:
            raise ValueError(f"`{nm}` must be an integer tooth number ≥ 5, got {z!r}.")
    i0 = p.z_ring / p.z_sun
    if not i0 > 1:
        raise ValueError(f"A double-planet two-speed set needs Z_r > Z_s (got {p.z_ring}, {p.z_sun}).")

    sig = _slip_from(p, omega_h, slip_speed)
    w = two_speed_kinematics(p, sig)
    f_m = w.pop("mesh_frequency")
    w_n = reference_natural_frequency(p)
    rb = base_radii(p)
    R1, R2, delta = pair_layout(p)
    psi = 2.0 * jnp.pi * jnp.arange(N) / N

    # ---- torques (module docstring) and the clutch ----
    v = _f(p.slip_scale_ratio) * sig  # regularisation speed of the stick–slip law [rad/s]
    per_newton_s = clutch_torque_capacity(p.mu_static, p.n_faces, 1.0, p.r_plate_outer, p.r_plate_inner)
    per_newton_d = clutch_torque_capacity(p.mu_dynamic, p.n_faces, 1.0, p.r_plate_outer, p.r_plate_inner)
    # slipping torque per newton of clamp force at the nominal slip, on c1 (slip c1 − c2 = −σ)
    per_newton = clutch_friction_torque(-sig, per_newton_s, per_newton_d, v)
    if p.load_from == "sun_force":
        t_s = _f(p.sun_force) * rb["sun"]
        t_c = (i0 - 1.0) * t_s
        f_n = t_c / per_newton
    else:
        f_n = _f(p.clutch_normal_force)
        t_c = per_newton * f_n
        t_s = t_c / (i0 - 1.0)
    t_r = -i0 * t_s

    # ---- bodies ----
    p1 = tuple(f"p1_{n + 1}" for n in range(N))
    p2 = tuple(f"p2_{n + 1}" for n in range(N))
    bodies = [
        Body("sun", "sun", inertia=p.j_sun, radius=rb["sun"], speed=w["sun"]),
        Body("ring", "ring", inertia=p.j_ring, radius=rb["ring"], speed=w["ring"]),
        Body("carrier", "carrier", inertia=p.j_carrier, speed=w["carrier"]),
    ]
    for n in range(N):
        bodies.append(Body(p1[n], "planet", mass=p.m_planet1, inertia=p.j_planet1, radius=rb["planet1"],
                           speed=w["planet1"], orbit_radius=R1, angle=psi[n], carrier="carrier", planet_index=n))
        bodies.append(Body(p2[n], "planet", mass=p.m_planet2, inertia=p.j_planet2, radius=rb["planet2"],
                           speed=w["planet2"], orbit_radius=R2, angle=psi[n] + delta, carrier="carrier",
                           planet_index=n))
    bodies += [
        Body("c1", "clutch", inertia=p.j_clutch_in, speed=w["clutch_in"]),
        Body("c2", "clutch", inertia=p.j_clutch_out, speed=w["clutch_out"]),
        Body("output", "shaft", inertia=p.j_output, speed=w["output"]),
    ]
    supports = [
        Support("shaft_in", body="c1", other="carrier", k_theta=p.k_shaft_in, c_theta=p.c_shaft_in),
        Support("shaft_out", body="output", other="c2", k_theta=p.k_shaft_out, c_theta=p.c_shaft_out),
    ]

    # ---- meshes ----
    if mesh_phasing:
        g_s, g_12, g_r = double_planet_mesh_phases(p, psi, delta, sigma=1)
    else:
        g_s = g_12 = g_r = jnp.zeros((N,))
    forms = {
        "sun_p1": RectangularWaveStiffness.from_pair_stiffness(_f(p.k_sun_p1) / _f(p.eps_sun_p1), p.eps_sun_p1),
        "p1_p2": RectangularWaveStiffness.from_pair_stiffness(_f(p.k_p1_p2) / _f(p.eps_p1_p2), p.eps_p1_p2),
        "ring_p2": RectangularWaveStiffness.from_pair_stiffness(_f(p.k_ring_p2) / _f(p.eps_ring_p2), p.eps_ring_p2),
    }
    names = {"sun_p1": tuple(f"sun-{a}" for a in p1), "p1_p2": tuple(f"{a}-{b}" for a, b in zip(p1, p2)),
             "ring_p2": tuple(f"ring-{b}" for b in p2)}
    spec = {  # kind: (a, b, flank, damping, phases)
        "sun_p1": (("sun",) * N, p1, 1, p.c_sun_p1, g_s),
        "p1_p2": (p1, p2, -1, p.c_p1_p2, g_12),
        "ring_p2": (("ring",) * N, p2, -1, p.c_ring_p2, g_r),
    }
    te = p.te_amplitude
    with_te = not (is_concrete(te) and float(np.asarray(te)) == 0.0)
    meshes, phase = [], {}
    for kind, (aa, bb, flank, c, g) in spec.items():
        for n in range(N):
            nm = names[kind][n]
            te_kw = dict(te_amp=(te,), te_freq=(f_m,), te_phase=(-2.0 * jnp.pi * g[n],)) if with_te else {}
            meshes.append(Mesh(nm, aa[n], bb[n], stiffness=forms[kind], pressure_angle=p.pressure_angle,
                               flank=flank, damping=c, backlash=p.backlash, frequency=f_m, phase=g[n], **te_kw))
            phase[nm] = g[n]

    # ---- loads, clutch ----
    loads = [Load("sun", value=t_s), Load("ring", value=t_r), Load("output", value=t_c)]
    clutches = []
    if clutch == "friction":
        clutches.append(Clutch("clutch", a="c1", b="c2", mu_static=p.mu_static, mu_dynamic=p.mu_dynamic,
                               normal_force=f_n, r_outer=p.r_plate_outer, r_inner=p.r_plate_inner,
                               n_faces=p.n_faces, slip_scale=v, nominal_slip=w["clutch_in"] - w["clutch_out"]))
    else:
        loads += [Load("c1", value=t_c), Load("c2", value=-t_c)]
    net = Network(bodies=tuple(bodies), supports=tuple(supports), meshes=tuple(meshes), loads=tuple(loads),
                  clutches=tuple(clutches), frame_speed=0.0, gyroscopic=False, support_damping_ratio=0.0)

    # ---- bookkeeping ----
    speeds = {"sun": w["sun"], "ring": w["ring"], "carrier": w["carrier"], "c1": w["clutch_in"],
              "c2": w["clutch_out"], "output": w["output"]}
    speeds.update({nm: w["planet1"] for nm in p1})
    speeds.update({nm: w["planet2"] for nm in p2})
    torques = {"sun": t_s, "ring": t_r, "carrier": jnp.zeros(()), "c1": t_c, "c2": -t_c, "output": t_c}
    torques.update({nm: jnp.zeros(()) for nm in p1 + p2})
    f_mesh = t_s / (N * rb["sun"])  # every mesh carries the same force in the torsional model
    power_in = t_s * w["sun"] + t_c * w["output"]
    power_out = -t_r * w["ring"]
    notes = {
        "ring_force_paper_N": _f(p.ring_force_paper),
        "ring_force_implied_N": -t_r / rb["ring"],
        "load_force_paper_N": _f(p.load_force_paper),
        "output_torque_implied_N_m": t_s,
        "output_torque_paper_N_m": _f(p.load_force_paper) * _f(p.r_output_shaft),
        "sun_force_implied_N": t_s / rb["sun"],
        "clutch_normal_force_paper_N": _f(p.clutch_normal_force),
        "clutch_normal_force_used_N": f_n,
        "omega_h_max": p.z_sun * _f(p.input_speed) / w_n,
    }
    info = TwoSpeedInfo(
        bodies={"sun": "sun", "ring": "ring", "carrier": "carrier", "planet1": p1, "planet2": p2,
                "clutch_in": "c1", "clutch_out": "c2", "output": "output"},
        members=tuple(b.name for b in bodies),
        meshes=names,
        speeds=speeds,
        relative_speeds={k: s - w["carrier"] for k, s in speeds.items()},
        torques=torques,
        carrier_torque=t_c,
        mesh_force={m.name: f_mesh for m in meshes},
        willis_ratio=i0,
        ratio=w["sun"] / w["ring"],
        slip_speed=sig,
        mesh_frequency=f_m,
        omega_n=w_n,
        omega_h=2.0 * jnp.pi * f_m / w_n,
        clutch_capacity_static=per_newton_s * f_n,
        clutch_capacity_dynamic=per_newton_d * f_n,
        clutch_torque=t_c,
        clutch_normal_force=f_n,
        clutch_slip_scale=v,
        power_in=power_in,
        power_out=power_out,
        clutch_loss=t_c * sig,
        mesh_phase=phase,
        planet_angles=(psi, psi + delta),
        base_radii=rb,
        notes=notes,
    )
    return net, info


def two_speed(params: TwoSpeedParams | Mapping | None = None, *, omega_h=None, slip_speed=None,
              clutch: str = "friction", mesh_phasing: bool = True, backlash_law: str = "deadzone",
              stiffness_law: str = "fourier") -> tuple[GearTrainModel, TwoSpeedInfo]:
    """Assemble the two-speed transmission in high gear → (model, :class:`TwoSpeedInfo`).

    Arguments as :func:`two_speed_network`; `backlash_law` ("deadzone" by default: the exact dead
    zone on every mesh; "smooth" or "none") and `stiffness_law` ("fourier": the R-harmonic series
    of the paper's eq 1; "rectangular": the exact wave) go to :func:`~gearjax.network.assemble_with_info`.
    """
    p = _params(params)
    net, info = two_speed_network(p, omega_h=omega_h, slip_speed=slip_speed, clutch=clutch,
                                  mesh_phasing=mesh_phasing)
    model, ninfo = assemble_with_info(net, n_harmonics=int(p.n_harmonics), backlash_law=backlash_law,
                                      stiffness_law=stiffness_law)
    return model, dataclasses.replace(info, network_info=ninfo)


def _params(params) -> TwoSpeedParams:
    if params is None:
        return load_two_speed_preset()
    if isinstance(params, TwoSpeedParams):
        return params
    if isinstance(params, Mapping):
        return TwoSpeedParams(**params)
    raise TypeError(f"`params` must be TwoSpeedParams, a mapping of its fields or None; got {type(params).__name__}.")
