"""Tests of gearjax.geometry against independent closed forms (computed here with ``math``)."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import gearjax  # noqa: F401  (float64)
from gearjax.geometry import (Gear, GearPair, check_gear, check_pair, check_planetary_stage, involute,
                              inverse_involute)

A20 = math.radians(20.0)

# Sun, Wu, Yan & Zhao Table 1 (the three-stage sugar-mill reducer): (z_s, z_p, z_r, m, (b_s, b_p, b_r), (x_s, x_p, x_r))
SUGAR_MILL = {
    "I": (25, 44, 113, 7e-3, (0.145, 0.140, 0.140), (0.3387, 0.1872, 0.6820)),
    "II": (18, 39, 96, 14e-3, (0.200, 0.210, 0.210), (0.3813, 0.0701, 0.5291)),
    "III": (26, 28, 82, 20e-3, (0.390, 0.400, 0.400), (0.2641, 0.2688, 0.8017)),
}


def sugar_mill_stage(key):
    zs, zp, zr, m, b, x = SUGAR_MILL[key]
    sun = Gear(zs, m, A20, x[0], b[0])
    pl = Gear(zp, m, A20, x[1], b[1])
    ring = Gear(zr, m, A20, x[2], b[2], internal=True)
    return zs, zp, zr, GearPair(sun, pl), GearPair(pl, ring)


def inv_m(a):
    return math.tan(a) - a


def test_inverse_involute_accuracy_and_grad():
    a = jnp.linspace(0.1, 1.0, 50)  # 5.7° … 57°: the gear range
    assert float(jnp.abs(inverse_involute(involute(a)) - a).max()) < 1e-14
    # small angles: tan α − α itself loses digits, so check the residual of the equation
    inv = jnp.geomspace(1e-4, 1.0, 40)
    assert float((jnp.abs(involute(inverse_involute(inv)) - inv) / inv).max()) < 1e-12
    g = jax.grad(lambda v: inverse_involute(v))(involute(0.4))
    assert abs(float(g) - 1.0 / math.tan(0.4) ** 2) < 1e-9


def test_standard_pair_contact_ratio_closed_form():
    z1, z2, m = 20, 40, 2e-3
    p = GearPair(Gear(z1, m, A20, 0.0, 0.02), Gear(z2, m, A20, 0.0, 0.02))
    r1, r2 = m * z1 / 2, m * z2 / 2
    ra1, ra2, rb1, rb2 = r1 + m, r2 + m, r1 * math.cos(A20), r2 * math.cos(A20)
    a = r1 + r2
    eps = (math.sqrt(ra1**2 - rb1**2) + math.sqrt(ra2**2 - rb2**2) - a * math.sin(A20)) / (math.pi * m * math.cos(A20))
    assert abs(float(p.contact_ratio) - eps) < 1e-9
    assert abs(float(p.centre_distance) - m * (z1 + z2) / 2) < 1e-15
    assert abs(float(p.operating_pressure_angle) - A20) < 1e-13
    # start/end of contact on the line of action and roll angles
    assert abs(float(p.contact_end) - math.sqrt(ra1**2 - rb1**2)) < 1e-15
    assert abs(float(p.contact_start) - (a * math.sin(A20) - math.sqrt(ra2**2 - rb2**2))) < 1e-15
    q1e, q2e = p.roll_angles_end
    assert abs(float(q1e) - math.tan(math.acos(rb1 / ra1))) < 1e-12
    r1s, r2s = p.contact_radii(p.contact_start)
    assert abs(float(r2s) - ra2) < 1e-12
    assert abs(float(p.base_pitch) - math.pi * m * math.cos(A20)) < 1e-15


def test_shifted_pair_operating_angle_satisfies_involute_equation():
    z1, z2, x1, x2, m = 17, 31, 0.4, 0.15, 3e-3
    p = GearPair(Gear(z1, m, A20, x1, 0.02), Gear(z2, m, A20, x2, 0.02))
    aw = float(p.operating_pressure_angle)
    assert abs(inv_m(aw) - (inv_m(A20) + 2 * math.tan(A20) * (x1 + x2) / (z1 + z2))) < 1e-14
    assert abs(float(p.centre_distance) - m * (z1 + z2) / 2 * math.cos(A20) / math.cos(aw)) < 1e-14
    # zero backlash: tooth thicknesses on the operating pitch circles add up to the operating pitch
    a = float(p.centre_distance)
    rw1, rw2 = a * z1 / (z1 + z2), a * z2 / (z1 + z2)
    s1 = float(p.gear1.thickness_at(rw1))
    s2 = float(p.gear2.thickness_at(rw2))
    assert abs(s1 + s2 - 2 * math.pi * rw1 / z1) < 1e-12


def test_internal_pair_formulas():
    z1, z2, x1, x2, m = 20, 80, 0.2, 0.5, 2e-3
    g1, g2 = Gear(z1, m, A20, x1, 0.02), Gear(z2, m, A20, x2, 0.02, internal=True)
    p = GearPair(g1, g2)
    aw = float(p.operating_pressure_angle)
    assert abs(inv_m(aw) - (inv_m(A20) + 2 * math.tan(A20) * (x2 - x1) / (z2 - z1))) < 1e-14
    a = m * (z2 - z1) / 2 * math.cos(A20) / math.cos(aw)
    assert abs(float(p.centre_distance) - a) < 1e-14
    ra1 = m * z1 / 2 + (1 + x1) * m
    ra2 = m * z2 / 2 - (1 - x2) * m
    rb1, rb2 = m * z1 / 2 * math.cos(A20), m * z2 / 2 * math.cos(A20)
    assert abs(float(g2.tip_radius) - ra2) < 1e-15
    assert abs(float(g2.root_radius) - (m * z2 / 2 + (1.25 + x2) * m)) < 1e-15
    eps = (math.sqrt(ra1**2 - rb1**2) - math.sqrt(ra2**2 - rb2**2) + a * math.sin(aw)) / (math.pi * m * math.cos(A20))
    assert abs(float(p.contact_ratio) - eps) < 1e-9
    # zero backlash for the internal mesh: pinion tooth = ring space on the operating pitch circles
    rw1, rw2 = a * z1 / (z2 - z1), a * z2 / (z2 - z1)
    s1 = float(g1.thickness_at(rw1))
    e2 = 2 * math.pi * rw2 / z2 - float(g2.thickness_at(rw2))
    assert abs(s1 - e2) < 1e-12
    check_pair(p)


@pytest.mark.parametrize("key", ["I", "II", "III"])
def test_sugar_mill_reducer_stages(key):
    zs, zp, zr, sp, rp = sugar_mill_stage(key)
    check_pair(sp, name="sun_planet")
    check_pair(rp, name="ring_planet")
    a_sp, a_rp = float(sp.centre_distance), float(rp.centre_distance)
    assert abs(a_sp - a_rp) / a_sp < 1e-3, (key, a_sp, a_rp)
    info = check_planetary_stage(zs, zp, zr, 3, sp, rp)
    assert info["assembly_quotient"] == (zs + zr) / 3
    assert info["planet_tip_diameter"] < info["planet_spacing"]
    assert float(sp.contact_ratio) > 1.2 and float(rp.contact_ratio) > 1.2
    # the face width of the mesh is the overlap
    assert float(sp.face_width) == min(SUGAR_MILL[key][4][0], SUGAR_MILL[key][4][1])
    # every sun and planet of that reducer has its root circle inside the base circle (straight-flank case)
    assert float(sp.gear1.root_radius) < float(sp.gear1.base_radius)


def test_sugar_mill_centre_distances_round():
    # the paper's shifts give the round operating centre distances 245 / 405 / 550 mm for sun-planet
    expect = {"I": 0.245, "II": 0.405, "III": 0.550}
    for key, a in expect.items():
        _, _, _, sp, rp = sugar_mill_stage(key)
        assert abs(float(sp.centre_distance) - a) < 1e-5  # x given to 4 decimals
        assert abs(float(rp.centre_distance) - a) / a < 1e-3


def test_vmap_and_grad_geometry():
    def eps(x1):
        return GearPair(Gear(20, 2e-3, A20, x1, 0.02), Gear(40, 2e-3, A20, 0.0, 0.02)).contact_ratio
    xs = jnp.linspace(0.0, 0.4, 5)
    v = jax.vmap(eps)(xs)
    assert np.allclose(np.asarray(v), [float(eps(x)) for x in xs], rtol=1e-14)
    g = float(jax.grad(eps)(0.2))
    fd = (float(eps(0.2 + 1e-6)) - float(eps(0.2 - 1e-6))) / 2e-6
    assert abs(g - fd) < 1e-6 * abs(fd) + 1e-9


# ------------------------------------------------------------------------------------------
# bad geometry: each must raise ValueError with a message naming the cause
# ------------------------------------------------------------------------------------------
M = 3e-3


def ext(z, x=0.0, **kw):
    return Gear(z, kw.pop("m", M), kw.pop("alpha", A20), x, kw.pop("b", 0.02), **kw)


BAD_GEARS = [
    ("nan", lambda: ext(20, x=float("nan")), "profile_shift"),
    ("negative module", lambda: ext(20, m=-1e-3), "module"),
    ("zero face width", lambda: ext(20, b=0.0), "face_width"),
    ("too few teeth", lambda: ext(4), "teeth"),
    ("bad pressure angle", lambda: ext(20, alpha=math.radians(50)), "pressure_angle"),
    ("pointed tip", lambda: ext(12, x=1.2), "pointed tip"),
    ("undercut", lambda: ext(12, x=-0.2), "undercut"),
]


@pytest.mark.parametrize("label,make,word", BAD_GEARS, ids=[b[0] for b in BAD_GEARS])
def test_bad_gear(label, make, word):
    with pytest.raises(ValueError, match=word):
        check_gear(make())


def test_stricter_tip_thickness_option():
    g = ext(14, x=0.6)
    check_gear(g)  # s_a > 0
    with pytest.raises(ValueError, match="pointed tip"):
        check_gear(g, min_tip_thickness_coef=0.4)


BAD_PAIRS = [
    ("contact ratio < 1", lambda: GearPair(ext(20, addendum_coef=0.4, dedendum_coef=0.65),
                                           ext(25, addendum_coef=0.4, dedendum_coef=0.65)), "contact_ratio"),
    ("involute interference", lambda: GearPair(ext(14, x=0.25), ext(60, x=0.2, addendum_coef=1.4,
                                                                    dedendum_coef=1.65)), "interference"),
    ("internal too few teeth", lambda: GearPair(ext(30), Gear(28, M, A20, 0.0, 0.02, internal=True)),
     "internal gear teeth"),
    ("internal trochoid interference", lambda: GearPair(ext(40), Gear(46, M, A20, 0.0, 0.02, internal=True)),
     "trochoid"),
    ("module mismatch", lambda: GearPair(ext(20), ext(30, m=2e-3)), "module"),
    ("nan in gear2", lambda: GearPair(ext(20), ext(30, b=float("nan"))), "face_width"),
]


@pytest.mark.parametrize("label,make,word", BAD_PAIRS, ids=[b[0] for b in BAD_PAIRS])
def test_bad_pair(label, make, word):
    with pytest.raises(ValueError, match=word):
        check_pair(make())


def test_internal_trochoid_limit_matches_handbook():
    # SDP-SI handbook: standard 20° internal pair is free of trochoid interference for z2 − z1 > 9
    check_pair(GearPair(ext(40), Gear(50, M, A20, 0.0, 0.02, internal=True)))


def test_bad_planetary_stages():
    zs, zp, zr, sp, rp = sugar_mill_stage("I")
    with pytest.raises(ValueError, match="assembly condition"):
        check_planetary_stage(zs, zp, zr, 4, sp, rp)  # (25+113)/4 not integer
    with pytest.raises(ValueError, match="neighbour condition"):
        # 6 planets of 44 teeth around a 25-tooth sun do not fit ((25+113)/6 = 23 is integer)
        check_planetary_stage(zs, zp, zr, 6, sp, rp)
    # coaxial: change the ring shift so the ring-planet centre distance moves
    ring_bad = Gear(113, 7e-3, A20, 0.2, 0.14, internal=True)
    rp_bad = GearPair(rp.gear1, ring_bad)
    with pytest.raises(ValueError, match="coaxial condition"):
        check_planetary_stage(zs, zp, zr, 3, sp, rp_bad)
    with pytest.raises(ValueError, match="n_planets"):
        check_planetary_stage(zs, zp, zr, 0, sp, rp)


def test_tip_to_root_clearance_is_checked():
    """Large positive shifts without tip shortening bring a tip into the other gear's root at the
    operating centre distance (found in review: 20/20 with x = 0.8 each passed with ε = 1.42 where
    the shortened tips give 1.11). Clearance a′ − r_a1 − r_f2 = −0.0737 mm here, by hand."""
    import math

    from gearjax.geometry import Gear, GearPair, check_pair

    a = math.radians(20.0)
    pair = GearPair(Gear(20, 3e-3, a, 0.8, 0.02), Gear(20, 3e-3, a, 0.8, 0.02))
    c = float(pair.centre_distance) - float(pair.gear1.tip_radius) - float(pair.gear2.root_radius)
    assert c == pytest.approx(-7.3668e-05, rel=1e-4)
    with pytest.raises(ValueError, match=r"tip-to-root clearance -7.3668e-05 m < 0"):
        check_pair(pair)
    check_pair(GearPair(Gear(20, 3e-3, a, 0.3, 0.02), Gear(40, 3e-3, a, 0.2, 0.02)))  # ordinary shifts pass


def test_too_negative_profile_shift_sum_is_named():
    """Found in review: x1 + x2 = −1.8 on 20/20 teeth makes inv α′ = inv α + 2 tan α (x1 + x2)/(z1 + z2)
    negative; the inverse involute clipped α′ to ~0 and the error blamed an interference. The
    limit is x1 + x2 > −(z1 + z2) inv α/(2 tan α) = −0.8190 for α = 20°, z1 + z2 = 40."""
    import warnings

    bad = GearPair(Gear(20, 3e-3, A20, -0.9, 0.02), Gear(20, 3e-3, A20, -0.9, 0.02))
    limit = -40 * float(involute(A20)) / (2 * math.tan(A20))
    assert limit == pytest.approx(-0.8190, abs=1e-4)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the undercut warning
        with pytest.raises(ValueError, match=r"x1 \+ x2 = -1.8 give inv α′ = .* must be > -0.819"):
            check_pair(bad, undercut="warn")
        # internal: the combination is x2 − x1
        ring = GearPair(Gear(15, 3e-3, A20, 0.5, 0.02), Gear(80, 3e-3, A20, -1.0, 0.02, internal=True))
        with pytest.raises(ValueError, match=r"x2 − x1 = -1.5 give inv α′ .* too thick for the ring"):
            check_pair(ring, undercut="warn")
