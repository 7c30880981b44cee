"""Potential-energy (analytical) mesh stiffness of spur gear pairs, external and internal. Pure JAX.

Model (Sun et al. eqs 2–6, with its errata fixed; Yang & Lin 1987; Tian 2004; Wu, Zuo & Parey 2008):

    1/k_pair(s) = 1/k_h + Σ_{gear 1,2} (1/k_b + 1/k_s + 1/k_a + 1/k_f)            (Sun et al. eq 5)
    k_mesh(θ)   = Σ_{pairs j in contact} k_pair(s_j(θ))                           (Sun et al. eq 6)

* Hertz: k_h = π E L / (4 (1 − ν²)) (Yang & Lin 1987). Sun et al.'s eq 4 prints 1/k_h = πEL/(4(1+ν²));
  both the inversion and the 1+ν² are typos — the dimensionally correct form is used here.
* Sun et al.'s eq 6 omits the fillet-foundation compliances of eq 5 for double contact; that is a typo
  too — every engaged pair keeps its full compliance chain, foundation included.
* Bending / shear / axial compression: Timoshenko-beam energy of the tooth between the contact
  point and the root (Sun et al. eq 2), 1/k_b = ∫ M²/(E I_x) dx / F², 1/k_s = ∫ 1.2 F_b²/(G A_x) dx / F²,
  1/k_a = ∫ F_a²/(E A_x) dx / F², with I_x = (2h)³L/12, A_x = 2hL, G = E/(2(1+ν)),
  M = F_b·(lever) − F_a·h_c, F_b = F cos α₁, F_a = F sin α₁, α₁ the angle between the contact force
  and the normal to the tooth centre line. For an involute between base circle and contact this
  is exactly Tian's (2004) integrals over α ∈ [−α₁, α₂] (Sun et al. eq 4); we
  integrate the same energy along the actual tooth profile parametrised by the roll angle φ
  (tan of the local pressure angle), which covers the three tooth forms below with one code path
  (a test checks it against Tian's closed integrands):

  - external tooth with r_f ≥ r_b: involute from the root circle to the contact point;
  - external tooth with r_f < r_b (all S1 suns and planets): involute from the base circle plus a
    straight flank parallel to the centre line, half thickness h_r = r_b sin α₂, from the base
    circle down to the root circle at half-angle θ_f = arcsin(h_r/r_f) (Chen & Shao 2011, Eng.
    Fail. Anal. 18:2149 and Ma, Pang, Feng, Zeng, Wen 2014/2015 Eng. Fail. Anal., "root circle
    below base circle" terms; integrated in closed form because h is constant there);
  - internal (ring) tooth: a cantilever whose flanks are the concave involute of the ring's base
    circle, thick at the root (outer circle) and thin at the tip (inner circle), clamped at the
    root circle (Chen & Shao 2013, Mech. Mach. Theory 62:63–74, ring tooth model; Liang, Zuo &
    Pandey 2014, Mech. Mach. Theory 76 use the same cantilever). Half tooth angle
    β(r) = π/z − α₂′ + inv α_r (α₂′ the half space angle at the base circle); load angle
    α₁ = α_c + β_c (external: α₁ = α_c − β_c = φ_c − α₂).

* Fillet foundation: Sainsot, Velex & Duverger 2004 (J. Mech. Des. 126:748, eq. 1 and Table 1):
  1/k_f = cos²α₁/(E L) [L*(u_f/S_f)² + M*(u_f/S_f) + P*(1 + Q* tan²α₁)], S_f = 2 r_f θ_f, u_f the
  distance along the centre line from the load line's intersection to the root (chord at
  r_f cos θ_f), h_f = r_f/r_int. For the ring gear Sainsot's fit (made for external gears with a bore)
  is used with h_f = r_o/r_f (rim outer radius over root radius, the mirror of the external ratio) —
  an approximation; Chen & Shao 2013 model ring-rim bending separately (not implemented here).
  :func:`sainsot_fit_check` warns (Python side) when L*, M*, P*, Q* leave the ranges covered by the fit
  (L* 6.82–6.94, M* 1.08–3.29, P* 2.56–13.47, Q* 0.141–0.62, the ranges quoted with Sainsot's table).

Integration: fixed Gauss–Legendre quadrature, ``N_NODES = 24`` nodes on the involute part by
default (numpy ``leggauss`` constants); tests show 24 vs 48 nodes agree to < 1e-8 relative.

Fourier coefficients of k(θ) for the dynamics: :func:`mesh_stiffness_fourier` integrates them
exactly along the path of contact (no sampling), so they are smooth in the profile shifts and every
other geometric parameter — the route ``jax.grad`` takes from a design variable to the response.

Parametrisation of the contact point for :func:`tooth_compliances`: the contact **radius** r_c on
that gear [m] (r_b < r_c ≤ r_a). Along the line of action: s [m] measured from T1 (geometry.py).
θ: driving-gear rotation [rad]; θ = 0 when a tooth pair enters contact at s_A; mesh period 2π/z₁.
"""

from __future__ import annotations

import dataclasses
import warnings
from functools import partial
from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ._arrays import as_float
from .geometry import Gear, GearPair

N_NODES = 24
N_PATH_NODES = 32
MAX_PAIRS = 4


class Material(eqx.Module):
    """Isotropic elastic material (both gears): E [Pa], ν [-]. Defaults: steel."""

    youngs_modulus: Any = eqx.field(converter=as_float, default=2.06e11)
    poisson: Any = eqx.field(converter=as_float, default=0.3)


class ToothCompliance(eqx.Module):
    bending: Any
    shear: Any
    axial: Any
    foundation: Any

    @property
    def total(self):
        return self.bending + self.shear + self.axial + self.foundation


class PairStiffness(eqx.Module):
    """Stiffnesses [N/m] of one tooth pair at contact positions s (each entry has s's shape)."""

    hertz: Any
    bending1: Any
    shear1: Any
    axial1: Any
    foundation1: Any
    bending2: Any
    shear2: Any
    axial2: Any
    foundation2: Any
    total: Any

    def __getitem__(self, key):  # dict-style access
        return getattr(self, key)


def _leggauss(n: int):
    t, w = np.polynomial.legendre.leggauss(n)
    return jnp.asarray(t), jnp.asarray(w)


# --------------------------------------------------------------------------------------------
# Sainsot et al. 2004 fillet-foundation coefficients
# --------------------------------------------------------------------------------------------
_SAINSOT = np.array([
    # A           B            C            D           E        F
    [-5.574e-5, -1.9986e-3, -2.3015e-4, 4.7702e-3, 0.0271, 6.8045],   # L*
    [60.111e-5, 28.100e-3, -83.431e-4, -9.9256e-3, 0.1624, 0.9086],   # M*
    [-50.952e-5, 185.50e-3, 0.0538e-4, 53.300e-3, 0.2895, 0.9236],    # P*
    [-6.2042e-5, 9.0889e-3, -4.0964e-4, 7.8297e-3, -0.1472, 0.6904],  # Q*
])
_SAINSOT_RANGE = ((6.82, 6.94), (1.08, 3.29), (2.56, 13.47), (0.141, 0.62))


def sainsot_coefficients(h_f, theta_f):
    """(L*, M*, P*, Q*) = A/θ_f² + B h_f² + C h_f/θ_f + D/θ_f + E h_f + F (Sainsot 2004 Table 1)."""
    c = _SAINSOT
    basis = [1.0 / theta_f**2, h_f**2, h_f / theta_f, 1.0 / theta_f, h_f, 1.0]
    return tuple(sum(float(c[i, j]) * basis[j] for j in range(6)) for i in range(4))


# --------------------------------------------------------------------------------------------
# tooth geometry helpers (all jnp)
# --------------------------------------------------------------------------------------------
def _phi_of_r(rb, r):
    """Roll angle φ = tan α_r = √(r² − r_b²)/r_b (0 below the base circle, safe gradient)."""
    d2 = r * r - rb * rb
    pos = d2 > 0
    return jnp.where(pos, jnp.sqrt(jnp.where(pos, d2, 1.0)), 0.0) / rb


def _half_angle(gear: Gear, phi):
    """Half *tooth* angle β at the involute point of roll φ (inv α = φ − arctan φ)."""
    inv = phi - jnp.arctan(phi)
    if gear.internal:
        return jnp.pi / gear.teeth - gear.base_half_angle + inv
    return gear.base_half_angle - inv


def root_geometry(gear: Gear):
    """(θ_f, r_f, h_f, straight-flank flag) of the tooth root used for the foundation term.

    θ_f is Sainsot's root half-angle: half the arc of the root circle occupied by the tooth *with its
    fillets*, for a tooth generated by the basic rack (ISO 53: tool addendum h_f*·m, tip radius
    ρ_f*·m): the tool's flat tip (half-width πm/4 − h_f* m tan α − ρ_f* m (1 − sin α)/cos α) rolls on the
    reference circle, so θ_f = [π/2 + 2 h_f* tan α + 2 ρ_f* (1 − sin α)/cos α]/z (independent of x).
    For the ring the same rack approximation of the pinion cutter is used.
    h_f = r_f/r_int (external), r_o/r_f (internal). The flag says whether an external root circle lies
    inside the base circle (straight flank segment present)."""
    rb, rf = gear.base_radius, gear.root_radius
    a0 = gear.pressure_angle
    th = (0.5 * jnp.pi + 2.0 * gear.dedendum_coef * jnp.tan(a0)
          + 2.0 * gear.root_fillet_coef * (1.0 - jnp.sin(a0)) / jnp.cos(a0)) / gear.teeth
    if gear.internal:
        return th, rf, gear.rim_radius / rf, jnp.asarray(False)
    return th, rf, rf / gear.rim_radius, rf < rb


def sainsot_fit_check(gear: Gear, *, name: str = "gear") -> tuple:
    """Python-side: compute (h_f, θ_f, L*, M*, P*, Q*) and warn if outside Sainsot's fitted ranges."""
    th, _, hf, _ = root_geometry(gear)
    th, hf = float(th), float(hf)
    coefs = sainsot_coefficients(hf, th)
    bad = [f"{n}*={v:.4g} not in [{lo}, {hi}]" for n, v, (lo, hi) in zip("LMPQ", coefs, _SAINSOT_RANGE)
           if not (lo <= v <= hi)]
    if bad:
        warnings.warn(f"{name}: fillet-foundation fit of Sainsot et al. 2004 extrapolated (h_f={hf:.3f}, "
                      f"θ_f={th:.4f} rad): " + "; ".join(bad), stacklevel=2)
    return (hf, th) + tuple(coefs)


def _maybe_check(gear: Gear, name: str):
    try:
        float(gear.module)
        float(gear.profile_shift)
    except Exception:  # traced: no Python-side warning possible
        return
    if np.ndim(np.asarray(gear.profile_shift)) == 0 and np.ndim(np.asarray(gear.module)) == 0:
        try:
            sainsot_fit_check(gear, name=name)
        except jax.errors.ConcretizationTypeError:  # inside a jit trace every jnp result is a tracer
            return


# --------------------------------------------------------------------------------------------
# per-tooth compliances
# --------------------------------------------------------------------------------------------
def tooth_compliances(gear: Gear, contact_radius, material: Material, face_width, *,
                      n_nodes: int = N_NODES) -> ToothCompliance:
    """Bending, shear, axial-compression and fillet-foundation compliances [m/N] of one tooth of
    ``gear`` loaded at the contact radius ``contact_radius`` [m] (any shape; broadcasts).

    See the module docstring for the formulation and sources. ``face_width`` is the loaded width L."""
    E, nu = material.youngs_modulus, material.poisson
    L = face_width
    rc = jnp.asarray(contact_radius, dtype=float)
    rb = gear.base_radius
    phic = _phi_of_r(rb, rc)
    ac = jnp.arctan(phic)
    bc = _half_angle(gear, phic)
    hc, yc = rc * jnp.sin(bc), rc * jnp.cos(bc)
    ext = not gear.internal
    a1 = ac - bc if ext else ac + bc
    ca, sa = jnp.cos(a1), jnp.sin(a1)

    th_f, rf, hf, below = root_geometry(gear)
    # involute part: roll from phi_lo (root end) to phic (contact)
    phi_root = _phi_of_r(rb, rf)  # external r_f<r_b → 0 (base circle)
    t, w = _leggauss(n_nodes)
    shp = (1,) * rc.ndim + (n_nodes,)
    t, w = t.reshape(shp), w.reshape(shp)
    lo, hi = (phi_root, phic[..., None]) if ext else (phic[..., None], phi_root)
    half = 0.5 * (hi - lo)
    phi = 0.5 * (hi + lo) + half * t
    wq = jnp.abs(half) * w
    r = rb * jnp.sqrt(1.0 + phi**2)
    beta = _half_angle(gear, phi)
    h, y = r * jnp.sin(beta), r * jnp.cos(beta)
    drdphi = rb * phi / jnp.sqrt(1.0 + phi**2)
    dbdphi = (phi**2 / (1.0 + phi**2)) * (-1.0 if ext else 1.0)
    dy = jnp.abs(drdphi * jnp.cos(beta) - r * jnp.sin(beta) * dbdphi)
    ca_, sa_ = ca[..., None], sa[..., None]
    dist = (yc[..., None] - y) if ext else (y - yc[..., None])
    lever = ca_ * dist - sa_ * hc[..., None]
    cb = jnp.sum(wq * dy * 3.0 * lever**2 / (2.0 * E * L * h**3), axis=-1)
    cs = jnp.sum(wq * dy * 1.2 * (1.0 + nu) * ca_**2 / (E * L * h), axis=-1)
    cax = jnp.sum(wq * dy * sa_**2 / (2.0 * E * L * h), axis=-1)

    if ext:
        # straight flank between base and root circle (Chen & Shao 2011; Ma et al. 2014), closed form
        a2 = gear.base_half_angle
        hr = rb * jnp.sin(a2)
        yb = rb * jnp.cos(a2)
        th_flank = jnp.arcsin(jnp.clip(hr / rf, -1.0, 1.0))
        yf = rf * jnp.cos(th_flank)
        ls = jnp.where(below, yb - yf, 0.0)
        lev_top = ca * (yc - yb) - sa * hc
        lev_bot = ca * (yc - yb + ls) - sa * hc
        # ∫ lever² dy over the segment = (lev_bot³ − lev_top³)/(3 cos α₁); written without the
        # division for cos α₁ → 0 safety: = ls (lev_bot² + lev_bot lev_top + lev_top²)/3
        i2 = ls * (lev_bot**2 + lev_bot * lev_top + lev_top**2) / 3.0
        cb = cb + 3.0 * i2 / (2.0 * E * L * hr**3)
        cs = cs + 1.2 * (1.0 + nu) * ca**2 * ls / (E * L * hr)
        cax = cax + sa**2 * ls / (2.0 * E * L * hr)
        y_load = yc - hc * jnp.tan(a1)
        uf = y_load - rf * jnp.cos(th_f)
    else:
        y_load = yc + hc * jnp.tan(a1)
        uf = rf * jnp.cos(th_f) - y_load

    Ls, Ms, Ps, Qs = sainsot_coefficients(hf, th_f)
    sf = 2.0 * rf * th_f
    ratio = uf / sf
    cf = ca**2 / (E * L) * (Ls * ratio**2 + Ms * ratio + Ps * (1.0 + Qs * jnp.tan(a1) ** 2))
    return ToothCompliance(bending=cb, shear=cs, axial=cax, foundation=cf)


def hertz_stiffness(material: Material, face_width):
    """k_h = π E L / (4 (1 − ν²)) [N/m] (Yang & Lin 1987; Sun et al. eq 4 corrected)."""
    return jnp.pi * material.youngs_modulus * face_width / (4.0 * (1.0 - material.poisson**2))


def single_pair_stiffness(pair: GearPair, s, material: Material, *, n_nodes: int = N_NODES,
                          foundation: bool = True) -> PairStiffness:
    """Stiffness of one tooth pair in contact at line-of-action position s [m] (from T1), vectorised.

    Returns a :class:`PairStiffness` (dict-style access too) with ``hertz``, ``bending1``, ``shear1``,
    ``axial1``, ``foundation1``, the same for gear 2, and ``total`` — all stiffnesses [N/m]
    (k = 1/compliance), total from Sun et al. eq 5 (series connection). ``foundation=False`` leaves the
    fillet-foundation compliance out of ``total`` (the classic Yang & Lin / Tian model, as many papers
    compare; it is about half of the compliance with the default bore, and for the ring it rests on
    Sainsot's fit used outside its range)."""
    if foundation:
        _maybe_check(pair.gear1, "gear1")
        _maybe_check(pair.gear2, "gear2")
    s = jnp.asarray(s, dtype=float)
    L = pair.face_width
    r1, r2 = pair.contact_radii(s)
    c1 = tooth_compliances(pair.gear1, r1, material, L, n_nodes=n_nodes)
    c2 = tooth_compliances(pair.gear2, r2, material, L, n_nodes=n_nodes)
    kh = hertz_stiffness(material, L) * jnp.ones_like(s)
    cf = 1.0 if foundation else 0.0
    total = 1.0 / (1.0 / kh + c1.total + c2.total - (1.0 - cf) * (c1.foundation + c2.foundation))
    return PairStiffness(hertz=kh, bending1=1 / c1.bending, shear1=1 / c1.shear, axial1=1 / c1.axial,
                         foundation1=1 / c1.foundation, bending2=1 / c2.bending, shear2=1 / c2.shear,
                         axial2=1 / c2.axial, foundation2=1 / c2.foundation, total=total)


def _check_max_pairs(pair: GearPair, max_pairs: int):
    try:
        eps = float(pair.contact_ratio)
    except Exception:
        return
    if eps > max_pairs:
        raise ValueError(f"contact ratio {eps:.3f} exceeds max_pairs={max_pairs}; pass a larger max_pairs")


def mesh_stiffness(pair: GearPair, theta, material: Material, *, max_pairs: int = MAX_PAIRS,
                   n_nodes: int = N_NODES, return_pairs: bool = False, foundation: bool = True):
    """Time-varying mesh stiffness k(θ) [N/m]; θ driving-gear rotation [rad] (any shape).

    θ = 0 when a tooth pair enters contact at s_A; the pair j = 0, 1, … (j pairs ahead) sits at
    s_j = s_A + r_b1 (θ mod 2π/z₁) + j p_b and contributes while s_j ≤ s_E. ``max_pairs`` (static) is an
    upper bound on simultaneously engaged pairs (= ceil(ε_α)); default 4 covers ε_α ≤ 4. With
    ``return_pairs`` also the number of engaged pairs is returned; ``foundation`` as in
    :func:`single_pair_stiffness`."""
    _check_max_pairs(pair, max_pairs)
    if foundation:
        _maybe_check(pair.gear1, "gear1")
        _maybe_check(pair.gear2, "gear2")
    template, teeth = _teeth_apart(pair)
    return _mesh_stiffness_core(template, teeth, jnp.asarray(theta, dtype=float), material, int(max_pairs),
                                int(n_nodes), bool(return_pairs), bool(foundation))


def _teeth_apart(pair: GearPair):
    """(the pair with placeholder tooth numbers, its tooth numbers as a float array): the jitted
    cores below take the tooth numbers as values, so gears that differ only in them (and in the
    other, already traced, fields) share one compiled program."""
    blank = GearPair(dataclasses.replace(pair.gear1, teeth=0), dataclasses.replace(pair.gear2, teeth=0))
    return blank, jnp.asarray([float(pair.gear1.teeth), float(pair.gear2.teeth)])


def _teeth_together(template: GearPair, teeth) -> GearPair:
    """Inverse of :func:`_teeth_apart` inside a core (Gear.teeth then holds a traced float; the
    energy method uses it only in arithmetic)."""
    # Equinox warns when an array fills a static field. Here the gears exist only inside this trace
    # and never cross a jit boundary or get hashed, so the warning (shown to CLI users) is noise.
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="A JAX array is being set as static")
        return GearPair(dataclasses.replace(template.gear1, teeth=teeth[0]),
                        dataclasses.replace(template.gear2, teeth=teeth[1]))


@partial(jax.jit, static_argnums=(4, 5, 6, 7))
def _mesh_stiffness_core(template, teeth, theta, material, max_pairs, n_nodes, return_pairs, foundation):
    # one compiled program per (θ shape, options) instead of hundreds of eager ops
    pair = _teeth_together(template, teeth)
    period = 2.0 * jnp.pi / pair.gear1.teeth
    u = pair.gear1.base_radius * jnp.mod(theta, period)
    j = jnp.arange(max_pairs, dtype=float)
    s = pair.contact_start + u[..., None] + j * pair.base_pitch
    on = s <= pair.contact_end
    s_safe = jnp.where(on, s, pair.contact_start)
    k = single_pair_stiffness(pair, s_safe, material, n_nodes=n_nodes, foundation=foundation).total
    ktot = jnp.sum(jnp.where(on, k, 0.0), axis=-1)
    if return_pairs:
        return ktot, jnp.sum(on, axis=-1)
    return ktot


def mesh_stiffness_curve(pair: GearPair, material: Material, n_samples: int = 256, **kw):
    """(θ, k(θ)) over one mesh period [0, 2π/z₁) with ``n_samples`` equally spaced points."""
    theta = jnp.arange(n_samples) * (2.0 * jnp.pi / pair.gear1.teeth / n_samples)
    return theta, mesh_stiffness(pair, theta, material, **kw)


def mean_mesh_stiffness(pair: GearPair, material: Material, *, n_path_nodes: int = N_PATH_NODES,
                        n_nodes: int = N_NODES, foundation: bool = True):
    """Exact period mean of k(θ): (1/p_b) ∫_{s_A}^{s_E} k_pair(s) ds (Gauss–Legendre over the path).

    Smooth in all design parameters (no sampling of the moving contact limits), hence the quantity to
    differentiate."""
    t, w = _leggauss(n_path_nodes)
    sa, se = pair.contact_start, pair.contact_end
    s = 0.5 * (sa + se) + 0.5 * (se - sa) * t
    k = single_pair_stiffness(pair, s, material, n_nodes=n_nodes, foundation=foundation).total
    return 0.5 * (se - sa) * jnp.sum(w * k) / pair.base_pitch


def _path_nodes(pair: GearPair, n_panels: int, n_per_panel: int):
    """Composite Gauss–Legendre nodes s and weights w on the path of contact [s_A, s_E]."""
    t, w = _leggauss(n_per_panel)
    sa, se = pair.contact_start, pair.contact_end
    width = (se - sa) / n_panels
    left = sa + width * jnp.arange(n_panels, dtype=float)
    s = (left[:, None] + 0.5 * width * (1.0 + t[None, :])).ravel()
    ws = (0.5 * width * jnp.broadcast_to(w, (n_panels, n_per_panel))).ravel()
    return s, ws


def mesh_stiffness_fourier(pair: GearPair, material: Material, n_harmonics: int, *, n_panels: int | None = None,
                           n_per_panel: int = 16, n_nodes: int = N_NODES, foundation: bool = True):
    """Exact Fourier coefficients ``(k0, a, b)`` [N/m] of the energy-method k(p) over the mesh phase
    p = θ z₁/2π [cycles] (p = 0 where a pair enters contact at s_A):
    k(p) = k0 + Σ_r a_r cos 2πrp + b_r sin 2πrp, r = 1..``n_harmonics``.

    Unfolding the sum over engaged pairs (Sun et al. eq 6: pair j at s = s_A + (p + j) p_b while
    s ≤ s_E) gives one integral over the path of contact,

        k0 = (1/p_b) ∫_{s_A}^{s_E} k_pair(s) ds,
        a_r − i b_r = (2/p_b) ∫_{s_A}^{s_E} k_pair(s) exp(−2πi r (s − s_A)/p_b) ds,

    (the Fourier coefficients of the series of the micro-planetary paper's eq 9, projected exactly:
    over one cycle the shifted copies j = 0, 1, … tile the interval [0, ε_α) of u = (s − s_A)/p_b,
    and exp(−2πi r p) is 1-periodic, so the cycle integral of the sum is the path integral of one
    pair). Evaluated by composite Gauss–Legendre quadrature (``n_panels`` panels of
    ``n_per_panel`` nodes; default ``max(4, n_harmonics)`` panels, i.e. at most ε_α/4 ≤ 1 cycle of
    the highest harmonic per panel for ε_α ≤ 4), so the coefficients are smooth functions of every
    geometric parameter: the number of pairs in contact enters only through the moving limits
    s_A, s_E (Leibniz rule), not through a sampled on/off mask. This is what makes the mesh
    stiffness differentiable in the profile shift; the sampled curve
    (:func:`mesh_stiffness_curve`) jumps in x wherever a contact limit crosses a sample."""
    R = int(n_harmonics)
    if R < 0:
        raise ValueError(f"`n_harmonics` must be ≥ 0, got {n_harmonics!r}")
    npan = max(4, R) if n_panels is None else int(n_panels)
    if npan < 1 or n_per_panel < 2:
        raise ValueError(f"`n_panels` must be ≥ 1 and `n_per_panel` ≥ 2 (got {npan}, {n_per_panel})")
    if foundation:
        _maybe_check(pair.gear1, "gear1")
        _maybe_check(pair.gear2, "gear2")
    template, teeth = _teeth_apart(pair)
    return _fourier_core(template, teeth, material, R, npan, int(n_per_panel), int(n_nodes), bool(foundation))


@partial(jax.jit, static_argnums=(3, 4, 5, 6, 7))
def _fourier_core(template, teeth, material, R, npan, n_per_panel, n_nodes, foundation):
    # compiled once per (sizes, internal or external): inside an eager jax.grad of a model builder
    # the energy method is then one call (and one compiled derivative), not hundreds of eager ops
    pair = _teeth_together(template, teeth)
    s, w = _path_nodes(pair, npan, n_per_panel)
    k = single_pair_stiffness(pair, s, material, n_nodes=n_nodes, foundation=foundation).total
    pb = pair.base_pitch
    wk = w * k / pb
    k0 = jnp.sum(wk)
    if R == 0:
        z = jnp.zeros((0,))
        return k0, z, z
    r = jnp.arange(1, R + 1, dtype=float)
    arg = 2.0 * jnp.pi * r[:, None] * ((s - pair.contact_start) / pb)[None, :]
    a = 2.0 * jnp.sum(wk[None, :] * jnp.cos(arg), axis=-1)
    b = 2.0 * jnp.sum(wk[None, :] * jnp.sin(arg), axis=-1)
    return k0, a, b


def mesh_stiffness_stats(pair: GearPair, material: Material, n_samples: int = 256, **kw) -> dict:
    """mean (exact, :func:`mean_mesh_stiffness`), min and max (sampled curve) [N/m], and the
    fluctuation coefficient G_k = (max − min)/2 / mean (Sun et al. eq 8 with k_m the half range; the
    harmonic-form :meth:`~gearjax.mesh_forms.AbstractMeshStiffness.fluctuation_coefficient` takes k_m
    as the first-harmonic amplitude instead, which is smaller for a near-rectangular curve)."""
    _, k = mesh_stiffness_curve(pair, material, n_samples, **kw)
    mean = mean_mesh_stiffness(pair, material, n_nodes=kw.get("n_nodes", N_NODES),
                               foundation=kw.get("foundation", True))
    kmin, kmax = jnp.min(k), jnp.max(k)
    return {"mean": mean, "min": kmin, "max": kmax, "sampled_mean": jnp.mean(k),
            "fluctuation": 0.5 * (kmax - kmin) / mean}


# --------------------------------------------------------------------------------------------
# ISO 6336-1 method B
# --------------------------------------------------------------------------------------------
_ISO_C = (0.04723, 0.15551, 0.25791, -0.00635, -0.11654, -0.00193, -0.24188, 0.00529, 0.00182)


def iso6336_stiffness(pair: GearPair, *, C_M: float = 0.8, C_R: float = 1.0) -> dict:
    """ISO 6336-1:2006 method B single-tooth stiffness c′ and mesh stiffness c_γα (spur, β = 0).

    q′ = C1 + C2/z_n1 + C3/z_n2 + C4 x1 + C5 x1/z_n1 + C6 x2 + C7 x2/z_n2 + C8 x1² + C9 x2²
    [mm·µm/N], z_n2 → ∞ for internal gears; c′_th = 1/q′; c′ = c′_th C_M C_R C_B cos β with
    C_B = [1 + 0.5(1.2 − h_fP/m)][1 − 0.02(20° − α_Pn)] (h_fP/m = dedendum_coef, α in degrees),
    averaged over the two gears; an internal gear's x enters with the ISO 21771 sign (−x here);
    c_γα = c′ (0.75 ε_α + 0.25). 1 N/(mm·µm) = 1e9 N/m² (SI returned). Returns ``c_prime`` and
    ``c_gamma`` [N/m per m of face width = N/m²] and ``c_gamma_times_b`` [N/m] (b = overlap width).
    """
    C = _ISO_C
    g1, g2 = pair.gear1, pair.gear2
    x1, x2 = g1.profile_shift, g2.profile_shift
    if pair.internal:
        # ISO 6336 / ISO 21771 count an internal gear's x positive towards its tip (the axis);
        # gearjax's internal x is positive outwards (KHK convention, see geometry.py), so flip it.
        x2 = -x2
    inv_z1 = 1.0 / g1.teeth
    inv_z2 = 0.0 if pair.internal else 1.0 / g2.teeth
    q = (C[0] + C[1] * inv_z1 + C[2] * inv_z2 + C[3] * x1 + C[4] * x1 * inv_z1 + C[5] * x2
         + C[6] * x2 * inv_z2 + C[7] * x1**2 + C[8] * x2**2)
    c_th = 1.0 / q
    # ISO 6336-1: C_B = 0.5 (C_B1 + C_B2) when the basic racks of the two gears differ
    C_B = 0.5 * sum((1.0 + 0.5 * (1.2 - g.dedendum_coef)) * (1.0 - 0.02 * (20.0 - g.pressure_angle * 180.0 / jnp.pi))
                    for g in (g1, g2))
    c_prime = c_th * C_M * C_R * C_B * 1e9
    c_gamma = c_prime * (0.75 * pair.contact_ratio + 0.25)
    return {"q_prime": q, "c_prime": c_prime, "c_gamma": c_gamma, "c_gamma_times_b": c_gamma * pair.face_width,
            "C_B": C_B}
