r"""Manufacturing and assembly errors → mesh transmission errors e_j(t) [m].

Follows Peng & Wu (AGMA 14FTM20, Ravigneaux set) eqs. 3–7: each error is a displacement of
a gear's geometric centre, and its effect on mesh j is that displacement's component along the
mesh's line of action; the total e_j(t) is the sum of all components (their eq. 7). The paper's
printed equations are not legible in the available copy did not survive the PDF extraction, so they are rebuilt here on the line-of-action
vectors of :mod:`gearjax.network` (Lin & Parker 1999 projections), whose signs they inherit:
δ_j = n_j·(D_A − D_B) + e_j, positive e = extra compression.

With planet n at ψ_n (carrier frame), sun line n_s = (−sin(ψ_n − α_s), cos(ψ_n − α_s)) and ring line
n_r = (−sin(ψ_n + α_r), cos(ψ_n + α_r)), and e(φ) = (cos φ, sin φ):

- **Pin-hole position error** of planet n (Peng & Wu eqs 3–5), radial e_r and tangential e_t
  (along e_r(ψ_n), e_t(ψ_n); tangential positive counter-clockwise), fixed in the carrier frame:
  the planet centre sits at Δ = e_r e_r + e_t e_t, so (constant in the carrier frame)

      e_sn = −n_s·Δ = −e_r sin α_s − e_t cos α_s,     e_rn = −n_r·Δ = e_r sin α_r − e_t cos α_r.

  A tangential error e on one planet gives −e cos α on both of its meshes (a pin moved ahead in
  the positive sense unloads both the sun and the ring mesh of that planet); exact for the linear
  model (it is a change of origin of the planet coordinates).
- **Eccentricity of a central member** (Peng & Wu eqs 6), magnitude E, angle β at t = 0 in the
  carrier frame, turning with the member at ω_m − ω_c relative to the carrier: centre offset
  ε(t) = E e(β + (ω_m − ω_c) t), so e_sn = n_s·ε = E sin(β + (ω_m − ω_c)t − ψ_n + α_s) for the sun and
  e_rn = E sin(β + (ω_m − ω_c)t − ψ_n − α_r) for the ring.
- **Position error of a central member** (Peng & Wu eq 3, "A_s1"): the same with the offset fixed
  in the ground frame, i.e. turning at −ω_c in the carrier frame.
- **Planet eccentricity**, magnitude E_n, angle β_n measured from e_r(ψ_n), turning with the planet at
  ω_p − ω_c: ε_n(t) = E_n e(ψ_n + β_n + (ω_p − ω_c) t), e_sn = −n_s·ε_n = −E_n sin(β_n + (ω_p−ω_c)t + α_s),
  e_rn = −n_r·ε_n = −E_n sin(β_n + (ω_p−ω_c)t − α_r).

Harmonic terms are written A sin(2π F t + β) with F ≥ 0 [Hz] (a negative relative speed is folded
by sin(−x + c) = sin(x + π − c)), the form of :class:`~gearjax.model.GearTrainModel` ``te_*``.
Mesh order of the stage functions: the N sun–planet meshes, then the N ring–planet meshes.
"""

from __future__ import annotations

from collections.abc import Sequence

import equinox as eqx
import jax.numpy as jnp
from jaxtyping import Array, Float

__all__ = [
    "TransmissionErrors",
    "pin_hole_te",
    "central_offset_te",
    "planet_eccentricity_te",
    "stage_transmission_errors",
]


class TransmissionErrors(eqx.Module):
    """Per-mesh transmission-error terms: e_j(t) = e0_j + Σ_k amp_jk sin(2π freq_jk t + phase_jk).

    `e0` (m,) [m]; `amp`, `freq` [Hz], `phase` [rad]: (m, K)."""

    e0: Float[Array, " m"]
    amp: Float[Array, "m K"]
    freq: Float[Array, "m K"]
    phase: Float[Array, "m K"]

    def __call__(self, t):
        """e(t) (m,) [m]."""
        return self.e0 + jnp.sum(self.amp * jnp.sin(2 * jnp.pi * self.freq * t + self.phase), axis=-1)


def _fold(amp, omega, phase):
    """A sin(ω t + c) → (A, |ω|/2π, c') with non-negative frequency."""
    neg = omega < 0
    return amp, jnp.abs(omega) / (2 * jnp.pi), jnp.where(neg, jnp.pi - phase, phase)


def pin_hole_te(tangential, radial, pressure_angle_sun, pressure_angle_ring):
    """(e_sun (N,), e_ring (N,)) [m] from pin-hole errors (tangential (N,), radial (N,)) [m]."""
    et = jnp.asarray(tangential, dtype=float)
    er = jnp.asarray(radial, dtype=float)
    a_s, a_r = jnp.asarray(pressure_angle_sun, dtype=float), jnp.asarray(pressure_angle_ring, dtype=float)
    return -er * jnp.sin(a_s) - et * jnp.cos(a_s), er * jnp.sin(a_r) - et * jnp.cos(a_r)


def central_offset_te(magnitude, angle, relative_speed, planet_angles, pressure_angle, *, member: str):
    """Harmonic TE (amp (N,), freq (N,) [Hz], phase (N,) [rad]) on the N meshes of a central member
    whose centre is offset by `magnitude` [m] at `angle` β [rad] (t = 0, carrier frame), turning at
    `relative_speed` [rad/s] in the carrier frame (ω_m − ω_c for an eccentricity, −ω_c for a position
    error). `member`: "sun" or "ring"."""
    psi = jnp.asarray(planet_angles, dtype=float)
    a = jnp.asarray(pressure_angle, dtype=float)
    if member == "sun":
        c = angle - psi + a
    elif member == "ring":
        c = angle - psi - a
    else:
        raise ValueError(f"`member` must be 'sun' or 'ring', got {member!r}.")
    amp = jnp.full(psi.shape, magnitude, dtype=float)
    return _fold(amp, jnp.full(psi.shape, relative_speed, dtype=float), c)


def planet_eccentricity_te(magnitudes, angles, planet_relative_speed, pressure_angle_sun, pressure_angle_ring):
    """Harmonic TE from planet eccentricities: ((amp, freq, phase) on the sun meshes,
    (amp, freq, phase) on the ring meshes), each (N,). `magnitudes` E_n [m], `angles` β_n [rad] from
    e_r(ψ_n) at t = 0, `planet_relative_speed` ω_p − ω_c [rad/s]."""
    E = jnp.asarray(magnitudes, dtype=float)
    b = jnp.asarray(angles, dtype=float)
    w = jnp.full(E.shape, planet_relative_speed, dtype=float)
    sun = _fold(-E, w, b + pressure_angle_sun)
    ring = _fold(-E, w, b - pressure_angle_ring)
    return sun, ring


def stage_transmission_errors(
    planet_angles: Sequence[float],
    pressure_angle_sun: float,
    pressure_angle_ring: float,
    *,
    carrier_speed: float = 0.0,
    sun_speed: float = 0.0,
    ring_speed: float = 0.0,
    planet_speed: float = 0.0,
    pin_errors=None,
    sun_eccentricity=None,
    ring_eccentricity=None,
    sun_position_error=None,
    ring_position_error=None,
    planet_eccentricities=None,
) -> TransmissionErrors:
    """All error terms of one simple stage, for its 2N meshes (sun meshes, then ring meshes).

    **Arguments:**

    - `planet_angles` ψ_n [rad]; `pressure_angle_sun`, `pressure_angle_ring` [rad].
    - speeds [rad/s], absolute: `carrier_speed` ω_c, `sun_speed`, `ring_speed`, `planet_speed`
      (the planets' absolute spin ω_p).
    - `pin_errors`: (N, 2) array of (tangential, radial) pin-hole errors [m], or None.
    - `sun_eccentricity`, `ring_eccentricity`, `sun_position_error`, `ring_position_error`:
      (magnitude [m], angle [rad]) or None.
    - `planet_eccentricities`: (N, 2) array of (magnitude [m], angle [rad]) or None.

    Every harmonic source is one column k of the (2N, K) arrays.
    """
    psi = jnp.asarray(planet_angles, dtype=float)
    N = psi.shape[0]
    zeros = jnp.zeros((N,))
    e0s, e0r = zeros, zeros
    if pin_errors is not None:
        pe = jnp.asarray(pin_errors, dtype=float).reshape(N, 2)
        e0s, e0r = pin_hole_te(pe[:, 0], pe[:, 1], pressure_angle_sun, pressure_angle_ring)
    cols = []  # each: (amp (2N,), freq (2N,), phase (2N,))
    for err, member, rel in (
        (sun_eccentricity, "sun", sun_speed - carrier_speed),
        (ring_eccentricity, "ring", ring_speed - carrier_speed),
        (sun_position_error, "sun", -carrier_speed),
        (ring_position_error, "ring", -carrier_speed),
    ):
        if err is None:
            continue
        mag, ang = err
        alpha = pressure_angle_sun if member == "sun" else pressure_angle_ring
        a, f, p = central_offset_te(mag, ang, rel, psi, alpha, member=member)
        if member == "sun":
            cols.append((jnp.concatenate([a, zeros]), jnp.concatenate([f, zeros]), jnp.concatenate([p, zeros])))
        else:
            cols.append((jnp.concatenate([zeros, a]), jnp.concatenate([zeros, f]), jnp.concatenate([zeros, p])))
    if planet_eccentricities is not None:
        pe = jnp.asarray(planet_eccentricities, dtype=float).reshape(N, 2)
        (sa, sf, sp), (ra, rf, rp) = planet_eccentricity_te(
            pe[:, 0], pe[:, 1], planet_speed - carrier_speed, pressure_angle_sun, pressure_angle_ring
        )
        cols.append((jnp.concatenate([sa, ra]), jnp.concatenate([sf, rf]), jnp.concatenate([sp, rp])))
    if not cols:
        cols = [(jnp.zeros((2 * N,)),) * 3]
    amp = jnp.stack([c[0] for c in cols], axis=1)
    freq = jnp.stack([c[1] for c in cols], axis=1)
    phase = jnp.stack([c[2] for c in cols], axis=1)
    return TransmissionErrors(e0=jnp.concatenate([e0s, e0r]), amp=amp, freq=freq, phase=phase)
