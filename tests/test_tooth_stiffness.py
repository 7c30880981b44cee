"""Tests of gearjax.energy_method (potential-energy mesh stiffness, ISO 6336 cross-check)."""

import math
import warnings

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import gearjax  # noqa: F401  (float64)
from gearjax.geometry import Gear, GearPair, check_pair
from gearjax.energy_method import (Material, hertz_stiffness, iso6336_stiffness, mean_mesh_stiffness,
                                     mesh_stiffness, mesh_stiffness_curve, mesh_stiffness_stats,
                                     single_pair_stiffness, tooth_compliances, _half_angle, _phi_of_r)

A20 = math.radians(20.0)
STEEL = Material()
# the ring foundation is always an extrapolation of Sainsot's external-gear fit (see module doc)
pytestmark = pytest.mark.filterwarnings("ignore:.*Sainsot:UserWarning")


def std_pair(x1=0.0, x2=0.0, m=3e-3, b=0.02):
    return GearPair(Gear(30, m, A20, x1, b), Gear(45, m, A20, x2, b))


def sugar_mill_stage1():
    sun = Gear(25, 7e-3, A20, 0.3387, 0.145)
    pl = Gear(44, 7e-3, A20, 0.1872, 0.140)
    ring = Gear(113, 7e-3, A20, 0.6820, 0.140, internal=True)
    return GearPair(sun, pl), GearPair(pl, ring)


mean_jit = eqx.filter_jit(mean_mesh_stiffness)


@eqx.filter_jit
def curve_jit(pair, mat):
    theta = jnp.arange(400) * (2 * jnp.pi / pair.gear1.teeth / 400)
    return theta, *mesh_stiffness(pair, theta, mat, return_pairs=True)


def test_energy_method_vs_iso6336():
    p = std_pair()
    check_pair(p)
    k_mean = float(mean_jit(p, STEEL))
    iso = iso6336_stiffness(p)
    # independent ISO 6336-1 method B evaluation
    q = 0.04723 + 0.15551 / 30 + 0.25791 / 45
    cg = 1.0 / q * 0.8 * 1.0 * (1 + 0.5 * (1.2 - 1.25)) * (0.75 * float(p.contact_ratio) + 0.25)  # N/(mm µm)
    assert abs(float(iso["c_gamma"]) - cg * 1e9) < 1e-6 * cg * 1e9
    assert abs(float(iso["c_gamma_times_b"]) - cg * 1e9 * 0.02) < 1e-3
    ratio = k_mean / float(iso["c_gamma_times_b"])
    assert 0.65 < ratio < 1.35, f"energy-method mean / ISO c_gamma*b = {ratio:.3f}"
    print(f"energy/ISO ratio = {ratio:.3f}")


def test_single_and_double_zones_match_contact_ratio():
    p = std_pair()
    theta, k, n = curve_jit(p, STEEL)
    n = np.asarray(n)
    eps = float(p.contact_ratio)
    frac2 = np.mean(n == 2)
    assert set(np.unique(n)) == {1, 2}
    assert abs(frac2 - (eps - 1.0)) < 1.5 / len(n), (frac2, eps - 1)
    # double-contact stiffness > single-contact stiffness everywhere
    k = np.asarray(k)
    assert k[n == 2].min() > k[n == 1].max()
    # periodicity and sampled mean vs exact mean
    k_shift = mesh_stiffness(p, theta + 2 * jnp.pi / 30, STEEL)
    assert np.allclose(np.asarray(k_shift), k, rtol=1e-12)
    assert abs(k.mean() / float(mean_jit(p, STEEL)) - 1) < 5e-3


def test_contact_ratio_above_two():
    g1 = Gear(60, 2e-3, A20, 0.0, 0.02, addendum_coef=1.35, dedendum_coef=1.6)
    g2 = Gear(90, 2e-3, A20, 0.0, 0.02, addendum_coef=1.35, dedendum_coef=1.6)
    p = GearPair(g1, g2)
    check_pair(p)
    eps = float(p.contact_ratio)
    assert eps > 2.0
    _, k, n = curve_jit(p, STEEL)
    n = np.asarray(n)
    assert set(np.unique(n)) == {2, 3}
    assert abs(np.mean(n == 3) - (eps - 2.0)) < 1.5 / len(n)
    k = np.asarray(k)
    assert k[n == 3].min() > k[n == 2].max()
    with pytest.raises(ValueError, match="max_pairs"):
        mesh_stiffness(p, 0.0, STEEL, max_pairs=2)


def test_gauss_legendre_convergence():
    sp, rp = sugar_mill_stage1()
    for p in (std_pair(), sp, rp):
        a = float(mean_mesh_stiffness(p, STEEL, n_nodes=24))
        b = float(mean_mesh_stiffness(p, STEEL, n_nodes=48))
        c = float(mean_mesh_stiffness(p, STEEL, n_nodes=24, n_path_nodes=64))
        assert abs(a / b - 1) < 1e-8, (a, b)
        assert abs(a / c - 1) < 1e-8, (a, c)


def test_involute_integral_equals_tian_closed_form():
    # root circle placed exactly on the base circle → the model must reduce to Tian's integrals
    z = 30
    g = Gear(z, 3e-3, A20, 0.0, 0.02, dedendum_coef=z * (1 - math.cos(A20)) / 2)
    r = float(g.reference_radius) * 1.02
    c = tooth_compliances(g, r, STEEL, 0.02)
    a2, rb = float(g.base_half_angle), float(g.base_radius)
    a1 = math.sqrt(r * r - rb * rb) / rb - a2
    t, w = np.polynomial.legendre.leggauss(200)
    al = 0.5 * (a2 - a1) + 0.5 * (a2 + a1) * t
    ww = 0.5 * (a2 + a1) * w
    E, L, nu = 2.06e11, 0.02, 0.3
    den = np.sin(al) + (a2 - al) * np.cos(al)
    kb = np.sum(ww * 3 * (1 + np.cos(a1) * ((a2 - al) * np.sin(al) - np.cos(al))) ** 2 * (a2 - al) * np.cos(al)
                / (2 * E * L * den**3))
    ks = np.sum(ww * 1.2 * (1 + nu) * (a2 - al) * np.cos(al) * np.cos(a1) ** 2 / (E * L * den))
    ka = np.sum(ww * (a2 - al) * np.cos(al) * np.sin(a1) ** 2 / (2 * E * L * den))
    assert abs(float(c.bending) / kb - 1) < 1e-10
    assert abs(float(c.shear) / ks - 1) < 1e-10
    assert abs(float(c.axial) / ka - 1) < 1e-10


def test_straight_flank_below_base_circle_adds_compliance():
    sp, _ = sugar_mill_stage1()
    sun = sp.gear1
    assert float(sun.root_radius) < float(sun.base_radius)
    r = float(sun.reference_radius)
    c = tooth_compliances(sun, r, STEEL, 0.14)
    # same tooth with the root moved up to the base circle: strictly less bending compliance
    hf_b = float((sun.reference_radius - sun.base_radius) / sun.module) + float(sun.profile_shift)
    sun_b = Gear(25, 7e-3, A20, 0.3387, 0.145, dedendum_coef=hf_b)
    c_b = tooth_compliances(sun_b, r, STEEL, 0.14)
    assert float(c.bending) > 1.05 * float(c_b.bending)
    assert float(c.shear) > float(c_b.shear)


@pytest.mark.parametrize("internal", [False, True])
def test_load_angle_matches_vector_geometry(internal):
    # α1 (force vs normal of the centre line) from the formula vs a numerical normal of the flank
    g = (Gear(113, 7e-3, A20, 0.682, 0.14, internal=True) if internal else Gear(25, 7e-3, A20, 0.3387, 0.145))
    rb, r = float(g.base_radius), float(g.reference_radius)

    def P(rr):
        b = float(_half_angle(g, _phi_of_r(rb, rr)))
        return np.array([rr * math.sin(b), rr * math.cos(b)])

    d = 1e-7
    t = (P(r + d) - P(r - d)) / (2 * d)
    t /= np.linalg.norm(t)
    n = np.array([-t[1], t[0]])
    if n[0] > 0:
        n = -n
    p = P(r)
    assert abs(abs(p[0] * n[1] - p[1] * n[0]) / rb - 1) < 1e-8  # normal tangent to the base circle
    ac, bc = math.acos(rb / r), float(_half_angle(g, _phi_of_r(rb, r)))
    a1_vec = math.atan2(n[1], -n[0]) if internal else math.atan2(-n[1], -n[0])
    assert abs(a1_vec - (ac + bc if internal else ac - bc)) < 1e-8


def test_gradients_wrt_profile_shift_match_fd():
    sp, rp = sugar_mill_stage1()

    def f(x1, x2, internal):
        if internal:
            p = GearPair(Gear(44, 7e-3, A20, x1, 0.14), Gear(113, 7e-3, A20, x2, 0.14, internal=True))
        else:
            p = std_pair(x1, x2)
        return mean_mesh_stiffness(p, STEEL)

    for internal, x0 in ((False, (0.1, 0.05)), (True, (0.1872, 0.682))):
        vg = jax.jit(jax.value_and_grad(lambda a, b: f(a, b, internal), argnums=(0, 1)))

        def fj(a, b):
            return vg(a, b)[0]

        g = vg(*x0)[1]
        h = 1e-4
        fd1 = (float(fj(x0[0] + h, x0[1])) - float(fj(x0[0] - h, x0[1]))) / (2 * h)
        fd2 = (float(fj(x0[0], x0[1] + h)) - float(fj(x0[0], x0[1] - h))) / (2 * h)
        assert abs(float(g[0]) - fd1) < 1e-5 * abs(fd1), (internal, float(g[0]), fd1)
        assert abs(float(g[1]) - fd2) < 1e-5 * abs(fd2), (internal, float(g[1]), fd2)


def test_gradients_wrt_module_width_E():
    def f(m, b, E):
        return mean_mesh_stiffness(std_pair(m=m, b=b), Material(youngs_modulus=E))

    m, b, E = 3e-3, 0.02, 2.06e11
    k = float(f(m, b, E))
    gm, gb, gE = jax.jit(jax.grad(f, argnums=(0, 1, 2)))(m, b, E)
    assert all(np.isfinite([float(gm), float(gb), float(gE)]))
    assert abs(float(gb) - k / b) < 1e-9 * k / b  # k ∝ b
    assert abs(float(gE) - k / E) < 1e-9 * k / E  # k ∝ E
    # all lengths scale with m (bore default ∝ r_f too), so the stiffness per width is independent of
    # the module: dk/dm = 0 up to rounding (relative to k/m)
    assert abs(float(gm)) * m / k < 1e-9
    k2 = float(f(2 * m, b, E))
    assert abs(k2 / k - 1) < 1e-12


def test_vmap_over_designs_equals_loop():
    xs = jnp.array([0.0, 0.1, 0.2, 0.35])

    def f(x1):
        return mean_mesh_stiffness(std_pair(x1, 0.1), STEEL)

    v = jax.jit(jax.vmap(f))(xs)
    fj = jax.jit(f)
    loop = [float(fj(x)) for x in xs]
    assert np.allclose(np.asarray(v), loop, rtol=1e-12)
    assert len(set(np.round(loop, 0))) == 4  # the designs differ

    # batched Gear pytree through mesh_stiffness_curve
    batch = jax.vmap(lambda x: std_pair(x, 0.0))(xs)
    curve = jax.jit(lambda p: mesh_stiffness_curve(p, STEEL, n_samples=32)[1])
    ks = jax.jit(jax.vmap(curve))(batch)
    assert ks.shape == (4, 32)
    assert np.allclose(np.asarray(ks[2]), np.asarray(curve(std_pair(0.2))), rtol=1e-12)


def test_hertz_and_scaling_laws():
    p = std_pair()
    sp = single_pair_stiffness(p, jnp.array([float(p.contact_start), float(p.contact_end)]), STEEL)
    kh = math.pi * 2.06e11 * 0.02 / (4 * (1 - 0.3**2))
    assert np.allclose(np.asarray(sp["hertz"]), kh, rtol=1e-14)
    assert abs(float(hertz_stiffness(STEEL, 0.02)) - kh) < 1e-6
    k0 = float(mean_jit(p, STEEL))
    assert abs(float(mean_jit(std_pair(b=0.05), STEEL)) / k0 - 2.5) < 1e-12
    assert abs(float(mean_jit(p, Material(youngs_modulus=1.03e11))) / k0 - 0.5) < 1e-12
    # the overlap width counts: widening one gear only changes nothing
    wide = GearPair(Gear(30, 3e-3, A20, 0.0, 0.03), Gear(45, 3e-3, A20, 0.0, 0.02))
    assert abs(float(mean_jit(wide, STEEL)) / k0 - 1) < 1e-14
    # series chain: total is below every component
    comps = [np.asarray(sp[n]) for n in ("hertz", "bending1", "shear1", "axial1", "foundation1",
                                         "bending2", "shear2", "axial2", "foundation2")]
    tot = 1 / sum(1 / c for c in comps)
    assert np.allclose(np.asarray(sp["total"]), tot, rtol=1e-14)
    assert np.all(np.asarray(sp["total"]) < np.min(np.stack(comps), axis=0))


def test_sugar_mill_stage1_magnitudes_and_internal_mesh():
    sp, rp = sugar_mill_stage1()
    st_sp = mesh_stiffness_stats(sp, STEEL, n_samples=128)
    st_rp = mesh_stiffness_stats(rp, STEEL, n_samples=128)
    for st in (st_sp, st_rp):
        assert 1e9 < float(st["min"]) < float(st["mean"]) < float(st["max"]) < 1e10
    # internal mesh: of order 1e9 N/m per 0.1 m of width and the same order as ISO c_gamma*b
    kb = float(st_rp["mean"]) / (0.14 / 0.1)
    assert 1e9 < kb < 5e9
    iso = float(iso6336_stiffness(rp)["c_gamma_times_b"])
    assert 0.65 < float(st_rp["mean"]) / iso < 1.35, float(st_rp["mean"]) / iso
    # internal (concave-flank, ring) mesh is stiffer than the external mesh of the same planet
    assert float(st_rp["mean"]) > float(st_sp["mean"])


def test_sainsot_range_warning():
    from gearjax.energy_method import sainsot_fit_check

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sainsot_fit_check(Gear(30, 3e-3, A20, 0.0, 0.02))  # default bore: inside the fit
    with pytest.warns(UserWarning, match="Sainsot"):
        sainsot_fit_check(Gear(30, 3e-3, A20, 0.0, 0.02, bore_radius=0.04), name="thin-rim")


def test_foundation_switch_and_iso_internal_sign():
    """Without the foundation term the pair is stiffer (Tian's model); ISO uses −x for a ring."""
    import warnings as _w

    from gearjax.geometry import Gear, GearPair
    from gearjax.energy_method import Material, iso6336_stiffness, mean_mesh_stiffness

    a = np.radians(20.0)
    ext = GearPair(Gear(19, 3.2e-3, a, 0.0, 16e-3), Gear(48, 3.2e-3, a, 0.0, 16e-3))
    mat = Material(2.068e11, 0.3)
    with_f = float(mean_mesh_stiffness(ext, mat))
    without_f = float(mean_mesh_stiffness(ext, mat, foundation=False))
    assert 1.5 < without_f / with_f < 3.0, (with_f, without_f)
    from gearjax.energy_method import mesh_stiffness_stats

    st = mesh_stiffness_stats(ext, mat, n_samples=256, foundation=False)  # exact and sampled means agree
    np.testing.assert_allclose(float(st["mean"]), float(st["sampled_mean"]), rtol=2e-3)
    np.testing.assert_allclose(float(st["mean"]), without_f, rtol=1e-12)
    # ISO q' for an internal pair: C6·x2 with x2_ISO = −x2 (z_n2 → ∞)
    with _w.catch_warnings():
        _w.simplefilter("ignore")
        ring = GearPair(Gear(44, 7e-3, a, 0.1872, 0.14), Gear(113, 7e-3, a, 0.6820, 0.14, internal=True))
        q = float(iso6336_stiffness(ring)["q_prime"])
    c = (0.04723, 0.15551, 0.25791, -0.00635, -0.11654, -0.00193, -0.24188, 0.00529, 0.00182)
    x1, x2 = 0.1872, -0.6820
    expected = c[0] + c[1] / 44 + c[3] * x1 + c[4] * x1 / 44 + c[5] * x2 + c[7] * x1**2 + c[8] * x2**2
    np.testing.assert_allclose(q, expected, rtol=1e-12)


def test_every_foundation_entry_point_warns_outside_sainsots_fit():
    """Found in review: `single_pair_stiffness` and `mean_mesh_stiffness` used Sainsot et al.'s
    (2004) fit outside its ranges without the warning `mesh_stiffness` gives. A thin rim
    (bore 0.9 r_f: h_f = 1.11 < 1.8) is outside it; with ``foundation=False`` nothing warns."""
    from gearjax.energy_method import single_pair_stiffness

    g1 = Gear(30, 3e-3, A20, 0.0, 0.02)
    thin = GearPair(eqx.tree_at(lambda g: g.bore_radius, g1, 0.9 * float(g1.root_radius), is_leaf=lambda x: x is None),
                    Gear(45, 3e-3, A20, 0.0, 0.02))
    s = 0.5 * (float(thin.contact_start) + float(thin.contact_end))
    for call in (lambda **kw: single_pair_stiffness(thin, s, STEEL, **kw),
                 lambda **kw: mean_mesh_stiffness(thin, STEEL, **kw)):
        with pytest.warns(UserWarning, match="gear1: fillet-foundation fit"):
            call()
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            call(foundation=False)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        single_pair_stiffness(std_pair(), s, STEEL)  # the default bore is inside the fit


def test_foundation_check_is_silent_inside_jit():
    """The fit check is Python-side: inside ``jax.jit`` (a traced face width, every jnp result a
    tracer) it is skipped, and the jitted gradient equals the eager one (found when the check was
    added to `single_pair_stiffness`: the mesh-stiffness notebook's jitted dk̄/db failed)."""
    pair = std_pair()

    def mean_k(b):
        wide = eqx.tree_at(lambda p: (p.gear1.face_width, p.gear2.face_width), pair, (b, b))
        return mean_mesh_stiffness(wide, STEEL)

    v, g = jax.jit(jax.value_and_grad(mean_k))(0.02)
    np.testing.assert_allclose(float(g) * 0.02, float(v), rtol=1e-9)  # k̄ ∝ b
    np.testing.assert_allclose(float(v), float(mean_k(0.02)), rtol=1e-12)
