"""Mesh phasing (Parker & Lin 2004) and manufacturing errors → transmission errors."""

import math

import numpy as np
import pytest

import gearjax  # noqa: F401
from gearjax import manufacturing_errors as er
from gearjax import phasing as ph
from gearjax.builders import Member, planetary_stage

A20 = math.radians(20.0)


# ------------------------------------------------------------------------------------------
# phasing
# ------------------------------------------------------------------------------------------
def test_phases_zero_when_sun_teeth_divisible_by_planets():
    psi = ph.equally_spaced_angles(4)
    gs, gr = ph.planet_mesh_phases(20, 60, psi)  # Z_s = 20 = 5·4, Z_r = 60 = 15·4
    np.testing.assert_allclose(gs, 0.0, atol=1e-12)
    np.testing.assert_allclose(gr, 0.0, atol=1e-12)


def test_phases_hand_computed():
    # Z_s = 22, Z_r = 62, N = 3: γ_sn = 22 n/3 mod 1 = (0, 1/3, 2/3); γ_rn = −62 n/3 mod 1 = (0, 1/3, 2/3)
    psi = ph.equally_spaced_angles(3)
    gs, gr = ph.planet_mesh_phases(22, 62, psi)
    np.testing.assert_allclose(gs, [0, 1 / 3, 2 / 3], atol=1e-12)
    np.testing.assert_allclose(gr, [0, 1 / 3, 2 / 3], atol=1e-12)  # (Z_s + Z_r)/N integer → γ_r = γ_s
    gs2, gr2 = ph.planet_mesh_phases(22, 62, psi, sun_relative_direction=-1, sun_ring_phase=0.25)
    np.testing.assert_allclose(gs2, [0, 2 / 3, 1 / 3], atol=1e-12)
    np.testing.assert_allclose(gr2, [0.25, 0.25 + 2 / 3, 0.25 + 1 / 3], atol=1e-12)  # γ_r = γ_rs + Z_r n/3
    # unequal spacing: ψ = (0, 100°, 220°), Z_s = 18 → 18·100/360 = 5 → 0; 18·220/360 = 11 → 0
    gs, _ = ph.planet_mesh_phases(18, 54, np.radians([0.0, 100.0, 220.0]))
    np.testing.assert_allclose(gs, 0.0, atol=1e-12)
    gs, _ = ph.planet_mesh_phases(19, 55, np.radians([0.0, 100.0, 220.0]))
    np.testing.assert_allclose(gs, [0.0, (19 * 100 / 360) % 1, (19 * 220 / 360) % 1], atol=1e-12)


@pytest.mark.parametrize(
    "l,zs,N,kind",
    [(1, 20, 4, "rotational"), (1, 21, 4, "translational"), (1, 22, 4, "planet"), (1, 23, 4, "translational"),
     (2, 22, 4, "rotational"), (1, 22, 5, "planet"), (3, 22, 5, "translational"), (1, 21, 3, "rotational"),
     (1, 22, 3, "translational")],
)
def test_excited_mode_type(l, zs, N, kind):
    assert ph.excited_mode_type(l, zs, N) == kind


@pytest.mark.parametrize("zs,N", [(20, 4), (21, 4), (22, 4), (22, 5), (23, 5), (31, 3)])
def test_excitation_rule_from_phases(zs, N):
    """The rule follows from the phases: Σ_n e^{−2πi l γ_sn} (net torque) and Σ_n e^{−2πi l γ_sn} e^{±iψ_n}
    (net force) vanish unless l Z_s ≡ 0 resp. ∓1 (mod N)."""
    psi = ph.equally_spaced_angles(N)
    gs, _ = ph.planet_mesh_phases(zs, 3 * zs, psi)
    for l in range(1, 2 * N + 1):
        ph_l = np.exp(-2j * np.pi * l * np.asarray(gs))
        torque = abs(np.sum(ph_l))
        force = max(abs(np.sum(ph_l * np.exp(1j * psi))), abs(np.sum(ph_l * np.exp(-1j * psi))))
        kind = ph.excited_mode_type(l, zs, N)
        assert (torque > 1e-9) == (kind == "rotational")
        assert (force > 1e-9) == (kind == "translational")


def test_sun_ring_phase_parity_of_planet_teeth():
    """Pitch-point reference, standard gears: γ_rs = Z_p/2 − 1/2 mod 1 → 0 (odd Z_p), ½ (even Z_p)."""
    inv = math.tan(A20) - A20
    for zp, expect in ((21, 0.0), (19, 0.0), (30, 0.5), (24, 0.5)):
        tb = math.pi / zp + 2 * inv
        g = ph.sun_ring_phase(zp, tb, A20, A20)
        assert min(abs(g - expect), 1 - abs(g - expect)) < 1e-12


def test_sun_ring_phase_from_gears_consistent():
    geo = pytest.importorskip("gearjax.geometry")
    zs, zp, zr, m = 21, 30, 81, 2e-3
    s, p, r = (geo.Gear(zs, m, A20, 0.0, 0.02), geo.Gear(zp, m, A20, 0.0, 0.02),
               geo.Gear(zr, m, A20, 0.0, 0.02, internal=True))
    sp, rp = geo.GearPair(s, p), geo.GearPair(p, r)
    assert ph.sun_ring_phase_from_gears(sp, rp, reference="pitch") == pytest.approx(0.5, abs=1e-9)
    # contact-start reference: each mesh's phase 0 moves earlier by its approach length (contact start
    # → pitch point, in base pitches), so γ_rs(start) = γ_rs(pitch) + approach_s/p_b − approach_r/p_b
    g_cs = ph.sun_ring_phase_from_gears(sp, rp)
    rbp = float(p.base_radius)
    pb = 2 * math.pi * rbp / zp
    appr_s = math.sqrt(float(p.tip_radius) ** 2 - rbp**2) - rbp * math.tan(A20)  # planet tip → pitch
    # ring line: contact starts where the ring tip cuts it, √(r_ar² − r_br²) − a sin α beyond T_p
    start_r = math.sqrt(float(r.tip_radius) ** 2 - float(r.base_radius) ** 2) - float(rp.centre_distance) * math.sin(A20)
    assert start_r == pytest.approx(float(rp.contact_start), rel=1e-12)  # geometry.py's own s_A
    appr_r = rbp * math.tan(A20) - start_r  # ring tip → pitch point
    assert appr_s > 0 and appr_r > 0
    # the two approach lengths plus the recesses make the contact ratios of geometry.py
    recess_r = math.sqrt(float(p.tip_radius) ** 2 - rbp**2) - rbp * math.tan(A20)
    assert (appr_r + recess_r) / pb == pytest.approx(float(rp.contact_ratio), rel=1e-9)
    d = (g_cs - (0.5 + (appr_s - appr_r) / pb)) % 1.0
    assert min(d, 1 - d) < 1e-9


def test_bad_phasing_input():
    with pytest.raises(ValueError, match="z_sun"):
        ph.planet_mesh_phases(20.5, 60, [0.0, 1.0])
    with pytest.raises(ValueError, match="n_planets"):
        ph.excited_mode_type(1, 20, 0)


# ------------------------------------------------------------------------------------------
# errors
# ------------------------------------------------------------------------------------------
def test_tangential_pin_error_projects_on_both_meshes():
    e = 20e-6
    pins = np.zeros((4, 2))
    pins[1, 0] = e  # planet 2 pin moved +e counter-clockwise
    te = er.stage_transmission_errors(ph.equally_spaced_angles(4), A20, math.radians(22.0), pin_errors=pins)
    exp_s = np.zeros(4)
    exp_r = np.zeros(4)
    exp_s[1] = -e * math.cos(A20)
    exp_r[1] = -e * math.cos(math.radians(22.0))
    np.testing.assert_allclose(te.e0, np.concatenate([exp_s, exp_r]), atol=1e-18)
    # radial error: −e sin α_s on the sun mesh, +e sin α_r on the ring mesh
    es, eR = er.pin_hole_te([0.0], [e], A20, A20)
    assert float(es[0]) == pytest.approx(-e * math.sin(A20)) and float(eR[0]) == pytest.approx(e * math.sin(A20))


def _members():
    m = 2e-3
    rb = lambda z: 0.5 * m * z * math.cos(A20)  # noqa: E731
    return dict(
        sun=Member(mass=0.4, inertia=2e-4, base_radius=rb(21), bearing_stiffness=1e8, teeth=21),
        ring=Member(mass=2.0, inertia=3e-2, base_radius=rb(81), bearing_stiffness=1e8, torsional_stiffness=1e9, teeth=81),
        carrier=Member(mass=3.0, inertia=2e-2, base_radius=0.05, bearing_stiffness=1e8, torsional_stiffness=1e7),
        planet=Member(mass=0.3, inertia=1e-4, base_radius=rb(30), bearing_stiffness=1e8, teeth=30),
    )


def _static(model):
    K = np.asarray(model.stiffness + model.mean_mesh_stiffness_matrix())
    V, k = np.asarray(model.mesh_rows), np.asarray(model.mesh_k_mean)
    q = np.linalg.solve(K, np.asarray(model.load_const) - V.T @ (k * np.asarray(model.te_const)))
    return q, k * (V @ q + np.asarray(model.te_const))


@pytest.mark.parametrize("model_type", ["translational", "torsional"])
def test_pin_error_te_equals_displaced_pin(model_type):
    """The TE of a pin-hole error equals physically moving the planet's pin: translational model —
    offset the carrier–planet bearing by Δ (force −Bᵀ k_p Δ); torsional model — the planet centre is
    the pin, so the TE is the whole effect. Also: a pin moved ahead unloads that planet."""
    e = 30e-6
    pins = np.zeros((3, 2))
    pins[0] = (e, 0.4 * e)
    kw = dict(n_planets=3, sun_mesh_stiffness=4e8, ring_mesh_stiffness=5e8, pressure_angle_sun=A20,
              model=model_type, input_torque=50.0)
    with_te, info = planetary_stage(**_members(), pin_errors=pins, **kw)
    plain, _ = planetary_stage(**_members(), **kw)
    _, F_te = _static(with_te)
    _, F0 = _static(plain)
    assert F_te[0] < F0[0] and F_te[3] < F0[3]  # planet 1 (pin ahead) carries less
    if model_type == "translational":
        d = info.dof_index["p1"]
        K = np.asarray(plain.stiffness + plain.mean_mesh_stiffness_matrix())
        f = np.asarray(plain.load_const).copy()
        # bearing offset: energy ½ k_p |B q + Δ|² with B q = carrier-at-pin − planet (planet axes)
        # → generalised force −k_p Bᵀ Δ; B's planet columns are −I, carrier columns from the model
        c = info.dof_index["carrier"]
        B = np.zeros((2, plain.n_dofs))
        B[0, c["x"]], B[0, c["y"]], B[0, d["zeta"]] = 1.0, 0.0, -1.0
        B[1, c["x"]], B[1, c["y"]], B[1, c["u"]], B[1, d["eta"]] = 0.0, 1.0, 1.0, -1.0
        delta = np.array([0.4 * e, e])  # (radial, tangential)
        f -= 1e8 * B.T @ delta
        q = np.linalg.solve(K, f)
        F_pin = np.asarray(plain.mesh_k_mean) * (np.asarray(plain.mesh_rows) @ q)
        np.testing.assert_allclose(F_pin, F_te, rtol=1e-9)


def test_eccentricity_te_matches_line_of_action_projection():
    """Harmonic TE of a sun/ring/planet centre offset equals V·(offset) built from the network rows."""
    mem = _members()
    psi = ph.equally_spaced_angles(3) + 0.1
    w_in = 120.0
    model, info = planetary_stage(**mem, n_planets=3, planet_angles=psi, sun_mesh_stiffness=4e8,
                                  ring_mesh_stiffness=5e8, pressure_angle_sun=A20, input_speed=w_in)
    sp = info.speeds
    E, b = 10e-6, 0.7
    te = er.stage_transmission_errors(
        psi, A20, A20, carrier_speed=sp["carrier"], sun_speed=sp["sun"], ring_speed=sp["ring"],
        planet_speed=sp["planet"], sun_eccentricity=(E, b), ring_position_error=(E, -0.3),
        planet_eccentricities=[(E, 0.2), (0.0, 0.0), (2 * E, 1.0)],
    )
    V = np.asarray(model.mesh_rows)
    d = info.dof_index
    for t in (0.0, 1.3e-3, 7.7e-3):
        q = np.zeros(model.n_dofs)
        ang = b + (sp["sun"] - sp["carrier"]) * t
        q[d["sun"]["x"]], q[d["sun"]["y"]] = E * math.cos(ang), E * math.sin(ang)
        ang = -0.3 - sp["carrier"] * t  # ring bore offset fixed in the ground frame
        q[d["ring"]["x"]], q[d["ring"]["y"]] = E * math.cos(ang), E * math.sin(ang)
        for n, (En, bn) in enumerate([(E, 0.2), (0.0, 0.0), (2 * E, 1.0)]):
            ang = bn + (sp["planet"] - sp["carrier"]) * t  # in the planet's (e_r, e_t) axes
            q[d[f"p{n + 1}"]["zeta"]], q[d[f"p{n + 1}"]["eta"]] = En * math.cos(ang), En * math.sin(ang)
        np.testing.assert_allclose(np.asarray(te(t)), V @ q, atol=1e-18)
    assert np.all(np.asarray(te.freq) >= 0)
