"""Two-speed helicopter transmission in high gear (gearjax.two_speed) against hand numbers.

The system is the one of "Research on nonlinear dynamic characteristics of high-speed gear in
two-speed transmission system" (presets/two-speed-heli.toml). Every expected value below is
computed here from the tooth numbers and the raw preset numbers, not from gearjax.
"""

import math
import re
import tomllib
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import gearjax  # noqa: F401  (float64)
from gearjax import phasing, static
from gearjax import two_speed as ts
from gearjax.forces.clutches import ClutchFamily
from gearjax.geometry import Gear, GearPair

PRESET = Path(ts.__file__).parent / "presets" / "two-speed-heli.toml"
RAW = tomllib.loads(PRESET.read_text())
ZS, ZP1, ZP2, ZR = 54, 21, 19, 108  # Table 1
OMEGA_H = 1.6196  # one of the paper's Fig. 4 points


def _rb(z):
    """Base radius by hand: m Z cos α / 2 with the preset's module and pressure angle."""
    g = RAW["gears"]
    return 0.5e-3 * g["module_mm"] * z * math.cos(math.radians(g["pressure_angle_deg"]))


def _omega_n():
    """The paper's reference ω_n = √(K_sp1 (r_bs²/J_s + r_bp1²/J_p1)) by hand."""
    i = RAW["inertia"]
    return math.sqrt(RAW["mesh"]["stiffness_sun_p1_N_per_m"]
                     * (_rb(ZS) ** 2 / i["sun_kg_m2"] + _rb(ZP1) ** 2 / i["planet1_kg_m2"]))


@pytest.fixture(scope="module")
def params():
    return ts.load_two_speed_preset()


@pytest.fixture(scope="module")
def built(params):
    return ts.two_speed(params, omega_h=OMEGA_H)


@pytest.fixture(scope="module")
def static_solution(params):
    model, info = ts.two_speed(params, omega_h=OMEGA_H, clutch="torque")
    period = 1.0 / float(info.mesh_frequency)
    st = static.static_equilibrium(model, ts=period * np.arange(8) / 8)
    return model, info, st


def _hand_speeds():
    ws = RAW["operating"]["input_speed_rpm"] * 2 * math.pi / 60
    sigma = OMEGA_H * _omega_n() / ZR  # ω_h = 2π f_m/ω_n and f_m = Z_r σ/2π
    wc = ws - (ZR / ZS) * sigma
    return {"sun": ws, "carrier": wc, "ring": wc + sigma,
            "planet1": wc - ZS / ZP1 * (ws - wc), "planet2": wc + ZS / ZP2 * (ws - wc), "sigma": sigma}


def test_willis_speed_ratios_of_the_double_planet_set(built):
    """Speeds, ratios and the mesh frequency against Willis from the tooth numbers, to 1e-9."""
    _, info = built
    h = _hand_speeds()
    w = {k: float(v) for k, v in info.speeds.items()}
    for member, key in (("sun", "sun"), ("carrier", "carrier"), ("ring", "ring"), ("p1_1", "planet1"),
                        ("p2_3", "planet2"), ("c1", "carrier"), ("c2", "ring"), ("output", "ring")):
        assert w[member] == pytest.approx(h[key], rel=1e-9), member
    rel = {k: w[k] - w["carrier"] for k in ("sun", "ring", "p1_1", "p2_1")}
    assert rel["sun"] / rel["ring"] == pytest.approx(ZR / ZS, rel=1e-9)  # positive-ratio set
    assert rel["p1_1"] / rel["sun"] == pytest.approx(-ZS / ZP1, rel=1e-9)
    assert rel["p2_1"] / rel["sun"] == pytest.approx(ZS / ZP2, rel=1e-9)
    assert float(info.slip_speed) == pytest.approx(h["sigma"], rel=1e-9)
    f_hand = [z * abs(rel[k]) / (2 * math.pi) for z, k in ((ZS, "sun"), (ZP1, "p1_1"), (ZP2, "p2_1"), (ZR, "ring"))]
    for f in f_hand:
        assert float(info.mesh_frequency) == pytest.approx(f, rel=1e-9)
    assert float(info.omega_n) == pytest.approx(_omega_n(), rel=1e-12)
    assert float(info.omega_h) == pytest.approx(OMEGA_H, rel=1e-12)
    assert float(info.ratio) == pytest.approx(h["sun"] / h["ring"], rel=1e-9)


def test_mesh_rows_carry_the_willis_kinematics(built):
    """The assembled mesh rows: the nominal speeds deform no mesh, and with the carrier held the
    rows alone give θ_r/θ_s = Z_s/Z_r, θ_p1/θ_s = −Z_s/Z_p1, θ_p2/θ_s = Z_s/Z_p2."""
    model, info = built
    V = np.asarray(model.mesh_rows)
    idx = info.network_info.dof_index
    radius = {nm: (_rb(ZS) if nm == "sun" else _rb(ZR) if nm == "ring" else _rb(ZP1) if nm.startswith("p1")
                   else _rb(ZP2) if nm.startswith("p2") else 1.0) for nm in idx}
    qdot = np.zeros(model.n_dofs)
    for nm, d in idx.items():
        (key, j), = d.items()
        qdot[j] = float(info.speeds[nm]) * (radius[nm] if key == "u" else 1.0)
    assert np.max(np.abs(V @ qdot)) <= 1e-12 * np.max(np.abs(V) @ np.abs(qdot))
    # carrier held, θ_s = 1: solve V q = 0 for the other gear rotations
    gear_cols = [idx[nm]["u"] for nm in info.members if nm not in ("sun", "carrier", "c1", "c2", "output")]
    rhs = -V[:, idx["sun"]["u"]] * radius["sun"]
    sol, *_ = np.linalg.lstsq(V[:, gear_cols], rhs, rcond=None)
    theta = {nm: s / radius[nm] for nm, s in zip([n for n in info.members if idx[n].get("u") in gear_cols], sol)}
    assert np.max(np.abs(V[:, gear_cols] @ sol - rhs)) < 1e-12 * radius["sun"]
    assert theta["ring"] == pytest.approx(ZS / ZR, rel=1e-9)
    assert theta["p1_2"] == pytest.approx(-ZS / ZP1, rel=1e-9)
    assert theta["p2_2"] == pytest.approx(ZS / ZP2, rel=1e-9)


def test_static_torque_and_power_balance(built, static_solution):
    """Torques from Table 1's F_s by hand; Σ torques = 0, gear-set power = 0 and overall power =
    clutch loss to 1e-9; the static solve's mesh forces and shaft twist carry those torques."""
    _, info = built
    t_s = RAW["load"]["sun_force_N"] * _rb(ZS)
    tq = {k: float(v) for k, v in info.torques.items()}
    assert tq["sun"] == pytest.approx(t_s, rel=1e-12)
    assert tq["ring"] == pytest.approx(-ZR / ZS * t_s, rel=1e-12)
    assert tq["c1"] == pytest.approx((ZR / ZS - 1) * t_s, rel=1e-9)
    assert float(info.carrier_torque) == pytest.approx((ZR / ZS - 1) * t_s, rel=1e-9)
    assert abs(sum(tq.values())) <= 1e-12 * t_s
    h = _hand_speeds()
    gear_set_power = t_s * h["sun"] + tq["ring"] * h["ring"] + float(info.carrier_torque) * h["carrier"]
    assert abs(gear_set_power) <= 1e-9 * t_s * h["sun"]
    p_in, p_out, loss = float(info.power_in), float(info.power_out), float(info.clutch_loss)
    assert loss == pytest.approx((ZR / ZS - 1) * t_s * h["sigma"], rel=1e-9)
    assert abs(p_in - p_out - loss) <= 1e-9 * p_in
    # the static solve (clutch as its sliding torque)
    model, sinfo, st = static_solution
    assert bool(np.all(np.asarray(st.converged)))
    F = np.asarray(st.mesh_force)  # (times, meshes)
    N = RAW["gears"]["n_planet_pairs"]
    mi = sinfo.network_info.mesh_index
    sun_rows = [mi[nm] for nm in sinfo.meshes["sun_p1"]]
    ring_rows = [mi[nm] for nm in sinfo.meshes["ring_p2"]]
    np.testing.assert_allclose(F[:, sun_rows].sum(axis=1) * _rb(ZS), t_s, rtol=1e-9)
    np.testing.assert_allclose(F[:, ring_rows].sum(axis=1) * _rb(ZR), ZR / ZS * t_s, rtol=1e-9)
    np.testing.assert_allclose(F, t_s / (N * _rb(ZS)), rtol=1e-9)  # torsional: every mesh the same force
    idx = sinfo.network_info.dof_index
    twist = np.asarray(st.q)[:, idx["c1"]["theta"]] - np.asarray(st.q)[:, idx["carrier"]["theta"]]
    k_in = RAW["shafts"]["stiffness_carrier_clutch_N_m_per_rad"]
    np.testing.assert_allclose(k_in * twist, (ZR / ZS - 1) * t_s, rtol=1e-9)  # c1 leads: the shaft drives the carrier


def test_every_mesh_compressed_under_the_nominal_load(static_solution):
    """Static solve over one mesh period: every mesh compressed beyond its half-gap, on its loaded
    flank (δ > b > 0), with the flanks sun→p1 +1, p1→p2 −1, ring–p2 −1."""
    model, _, st = static_solution
    b = RAW["mesh"]["half_backlash_um"] * 1e-6
    d = np.asarray(st.mesh_deflection)
    assert d.shape == (8, 3 * RAW["gears"]["n_planet_pairs"])
    assert np.all(d > b) and np.all(np.asarray(st.in_contact))
    assert np.all(np.asarray(st.mesh_force) > 0)


def test_friction_clutch_slides_at_the_balance_torque(built, static_solution):
    """The Clutch element (stick–slip law at nominal slip −σ) gives c1 the carrier torque T_c and c2
    −T_c — the two constant loads of the "torque" variant — and stays at it for vibratory slip
    rates up to ±50 % of σ."""
    model, info = built
    tmodel, _, _ = static_solution
    fam = model.element(ClutchFamily)
    assert fam is not None and fam.n_clutches == 1
    gen = np.asarray(fam.static_force(0.0, jnp.zeros(model.n_dofs), {}))
    np.testing.assert_allclose(gen + np.asarray(model.load_const), np.asarray(tmodel.load_const),
                               rtol=0, atol=1e-9 * float(info.clutch_torque))
    sigma = float(info.slip_speed)
    T = np.asarray(fam.torque(np.array([-0.5, -1.0, -1.5]) * sigma)).ravel()
    np.testing.assert_allclose(T, float(info.clutch_torque), rtol=1e-9)
    assert float(fam.nominal_slip[0]) == pytest.approx(-sigma, rel=1e-12)


@pytest.mark.parametrize("load_from", ["sun_force", "clutch"])
def test_clutch_capacity_is_eq6(params, load_from):
    """(2/3) μ n F_n (R_o³ − R_i³)/(R_o² − R_i²) by hand (the paper's eq 6) equals the model's
    capacity. With load_from="clutch" F_n is Table 1's F_cl and sets every torque."""
    c = RAW["clutch"]
    model, info = ts.two_speed(params.replace(load_from=load_from), omega_h=OMEGA_H)
    fam = model.element(ClutchFamily)
    ro, ri, n = c["plate_outer_radius_mm"] * 1e-3, c["plate_inner_radius_mm"] * 1e-3, c["n_faces"]
    fn = c["normal_force_N"] if load_from == "clutch" else float(info.clutch_normal_force)

    def hand(mu):
        return 2.0 / 3.0 * mu * n * fn * (ro**3 - ri**3) / (ro**2 - ri**2)

    Ts, Td = (float(x[0]) for x in fam.capacity())
    assert Ts == pytest.approx(hand(c["mu_static"]), rel=1e-12)
    assert Td == pytest.approx(hand(c["mu_dynamic"]), rel=1e-12)
    assert float(info.clutch_capacity_static) == pytest.approx(hand(c["mu_static"]), rel=1e-12)
    # in steady slip the transmitted torque is the dynamic capacity, = the carrier torque
    assert float(info.clutch_torque) == pytest.approx(hand(c["mu_dynamic"]), rel=1e-9)
    t_s = float(info.torques["sun"])
    assert float(info.clutch_torque) == pytest.approx((ZR / ZS - 1) * t_s, rel=1e-9)
    if load_from == "clutch":
        assert t_s == pytest.approx(hand(c["mu_dynamic"]) / (ZR / ZS - 1), rel=1e-9)


def test_rectangular_wave_is_the_papers_eqs_1_to_4(built):
    """Mean = Table 1 K (eq 2: k_tp ε), harmonic r amplitude k_tp √(2 − 2cos 2πr(ε−1))/(πr) (eq 3,
    k_tp = K/ε), its phase φ_r with tan φ_r = (1 − cos 2πr(ε−1))/sin 2πr(ε−1) (eq 4), R = 5, and
    the truncated series stays positive."""
    model, info = built
    mi = info.network_info.mesh_index
    for kind, kkey, ekey in (("sun_p1", "stiffness_sun_p1_N_per_m", "contact_ratio_sun_p1"),
                             ("p1_p2", "stiffness_p1_p2_N_per_m", "contact_ratio_p1_p2"),
                             ("ring_p2", "stiffness_p2_ring_N_per_m", "contact_ratio_p2_ring")):
        j = mi[info.meshes[kind][0]]
        K, eps = RAW["mesh"][kkey], RAW["gears"][ekey]
        ktp = K / eps
        a, b = np.asarray(model.mesh_k_cos[j]), np.asarray(model.mesh_k_sin[j])
        assert a.shape == (5,)
        assert float(model.mesh_k_mean[j]) == pytest.approx(K, rel=1e-12)
        r = np.arange(1, 6)
        x = 2 * np.pi * r * (eps - 1)
        np.testing.assert_allclose(np.hypot(a, b), ktp * np.sqrt(2 - 2 * np.cos(x)) / (np.pi * r), rtol=1e-10)
        np.testing.assert_allclose(b * np.sin(x), a * (1 - np.cos(x)), atol=1e-9 * ktp)  # tan φ_r = b/a
        p = np.linspace(0, 1, 2001)
        k = K + (a[None] * np.cos(2 * np.pi * p[:, None] * r) + b[None] * np.sin(2 * np.pi * p[:, None] * r)).sum(1)
        assert k.min() > 0


def test_double_planet_phasing():
    """The per-planet phase rule reproduces gearjax.phasing's simple-planet sun–ring phase (its own
    contact-geometry derivation); N = 3 pairs mesh in phase (Z_s/N, Z_r/N integers); N = 4 breaks
    the double-planet assembly condition (Z_r − Z_s)/N integer."""
    a = math.radians(20)
    for zs, zp, zr in ((24, 30, 84), (54, 21, 96), (30, 19, 68)):
        g = lambda z, i=False: Gear(teeth=z, module=3e-3, pressure_angle=a, profile_shift=0.0,  # noqa: E731
                                    face_width=0.02, internal=i)
        ref = phasing.sun_ring_phase_from_gears(GearPair(g(zs), g(zp)), GearPair(g(zp), g(zr, True)))
        pp_s, pp_r = ts._pitch_phase(g(zs), g(zp)), ts._pitch_phase(g(zp), g(zr, True))
        mine = float(ts.planet_phase_offset(zp, math.pi, 0.0, -1, pp_s, pp_r))  # sun pitch point at ψ+π, ring at ψ
        assert (mine - ref + 0.5) % 1.0 - 0.5 == pytest.approx(0.0, abs=1e-12)
    p = ts.load_two_speed_preset()
    _, info = ts.two_speed_network(p, omega_h=OMEGA_H)
    for kind, names in info.meshes.items():
        g = [float(info.mesh_phase[nm]) for nm in names]
        assert max(g) - min(g) < 1e-12, kind
    with pytest.raises(ValueError, match="assembly condition"):
        ts.two_speed_network(p.replace(n_pairs=4), omega_h=OMEGA_H)


def test_omega_h_limits(params):
    wh_max = ZS * params.input_speed / _omega_n()  # carrier at rest: low gear
    _, info = ts.two_speed_network(params, omega_h=0.5 * wh_max)
    assert float(info.speeds["carrier"]) == pytest.approx(0.5 * params.input_speed, rel=1e-9)
    with pytest.raises(ValueError, match="overrunning clutch"):
        ts.two_speed_network(params, omega_h=1.01 * wh_max)
    with pytest.raises(ValueError, match="locked clutch"):
        ts.two_speed_network(params, omega_h=0.0)
    with pytest.raises(ValueError, match="not both"):
        ts.two_speed_network(params, omega_h=1.0, slip_speed=100.0)


def test_parameters_are_jax_leaves(params):
    """No float() on parameters: derivatives flow through the builder."""
    def sun_force(f):
        model, _ = ts.two_speed(params.replace(sun_force=f), omega_h=OMEGA_H, clutch="torque")
        return model.load_const[0]  # generalised force on u_s = r_bs θ_s: F_s

    assert float(jax.grad(sun_force)(jnp.asarray(params.sun_force))) == pytest.approx(1.0, rel=1e-12)
    k = jnp.asarray(params.k_sun_p1)
    g = jax.grad(lambda kk: ts.reference_natural_frequency(params.replace(k_sun_p1=kk)))(k)
    assert float(g) == pytest.approx(_omega_n() / (2 * float(k)), rel=1e-9)


def test_preset_lists_paper_values_and_marks_assumptions():
    """Every value line is either a Table 1 value (checked here) or commented ASSUMED."""
    table1 = {("gears", "teeth_sun"): 54, ("gears", "teeth_planet1"): 21, ("gears", "teeth_planet2"): 19,
              ("gears", "teeth_ring"): 108, ("gears", "contact_ratio_sun_p1"): 1.6684,
              ("gears", "contact_ratio_p1_p2"): 1.5564, ("gears", "contact_ratio_p2_ring"): 1.8154,
              ("inertia", "sun_kg_m2"): 0.0534, ("inertia", "planet1_kg_m2"): 0.000235,
              ("inertia", "planet2_kg_m2"): 0.000153, ("inertia", "ring_kg_m2"): 0.3793,
              ("inertia", "output_shaft_kg_m2"): 0.19738, ("mesh", "stiffness_sun_p1_N_per_m"): 6.8655e8,
              ("mesh", "stiffness_p1_p2_N_per_m"): 2.2356e8, ("mesh", "stiffness_p2_ring_N_per_m"): 2.6551e8,
              ("mesh", "damping_sun_p1_N_s_per_m"): 2437.9, ("mesh", "damping_p1_p2_N_s_per_m"): 939.31,
              ("mesh", "damping_p2_ring_N_s_per_m"): 1362.8,
              ("shafts", "stiffness_carrier_clutch_N_m_per_rad"): 1.32e5,
              ("shafts", "stiffness_clutch_output_N_m_per_rad"): 1.32e5,
              ("shafts", "damping_carrier_clutch_N_m_s_per_rad"): 50,
              ("shafts", "damping_clutch_output_N_m_s_per_rad"): 50,
              ("shafts", "output_shaft_radius_m"): 0.026, ("clutch", "normal_force_N"): 5936,
              ("load", "sun_force_N"): 36959, ("load", "ring_force_paper_N"): 18480,
              ("load", "load_force_paper_N"): 54881}
    for (sec, key), v in table1.items():
        assert RAW[sec][key] == pytest.approx(v, rel=1e-12), key
    section = None
    for line in PRESET.read_text().splitlines():
        m = re.match(r"\s*\[(\w+)\]", line)
        if m:
            section = m.group(1)
            continue
        m = re.match(r"\s*(\w+)\s*=", line)
        if not m or section in (None, "system") or m.group(1) == "load_from":
            continue
        comment = line.split("#", 1)[1] if "#" in line else ""
        if (section, m.group(1)) in table1:
            assert "Table 1" in comment, line
        else:
            assert "ASSUMED" in comment or "the paper's R" in comment or "default operating point" in comment, line


def test_example_smoke(tmp_path):
    """examples/two_speed.py with a few periods (fixed RK4 from the static state, friction clutch)
    writes the 4×3 figure and the JSON summary; the clutch keeps sliding and, at these four ω_h,
    every mesh stays in contact."""
    import importlib.util
    import json

    path = Path(__file__).parents[1] / "examples" / "two_speed.py"
    spec = importlib.util.spec_from_file_location("two_speed_example", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    summary = mod.main(["--out", str(tmp_path), "--periods", "24", "--window", "8"])
    data = json.loads((tmp_path / "two_speed.json").read_text())
    assert (tmp_path / "two_speed.png").is_file()
    assert data["gearjax_version"] == gearjax.__version__ == summary["gearjax_version"]
    assert [r["omega_h"] for r in data["results"]] == [0.7633, 1.6196, 1.9332, 2.2588]
    for r in data["results"]:
        assert r["n_distinct_poincare_points"] >= 1 and isinstance(r["motion"]["type"], str)
        assert r["max_vibratory_clutch_slip_over_nominal"] < 0.05  # the clutch keeps sliding
        assert r["min_deflection_over_backlash_all_meshes"] > 1.0


def test_bifurcation_example_interval_rules():
    """examples/two_speed_bifurcation.py's interval rules on hand-made sequences: a short run
    between two long runs of one coarse type is absorbed, not otherwise; a settling run counts as
    the period it settles to; the free-mode projection leaves no momentum along the free modes."""
    import importlib.util

    path = Path(__file__).parents[1] / "examples" / "two_speed_bifurcation.py"
    spec = importlib.util.spec_from_file_location("two_speed_bifurcation_example", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    p1, ch = "period-1", "chaotic"
    types = [p1] * 3 + ["quasi-periodic", ch] + [p1, "settling → period-1", p1] + [ch] * 2 + [p1] * 2
    wh = np.arange(len(types), dtype=float)
    got = [(r["type"], r["n_values"], r["absorbed"]) for r in mod.coarse_intervals(wh, types)]
    # the 2-value non-periodic run sits between two 3-value period-1 runs: absorbed; the later
    # 2-value chaotic run has a 2-value neighbour: kept
    assert got == [("period-1", 8, 2), ("non-periodic", 2, 0), ("period-1", 2, 0)]
    assert [r["type"] for r in mod.intervals(wh, types)][:3] == [p1, "quasi-periodic", ch]
    model, _ = ts.two_speed(ts.load_two_speed_preset(), omega_h=0.6)
    v = mod.m_orthogonal_to_free_modes(model, np.random.default_rng(0).standard_normal(model.n_dofs))
    free = np.asarray(static.rigid_body_modes(model))
    assert free.shape[1] == 3
    np.testing.assert_allclose(free.T @ np.asarray(model.mass) @ v, 0.0, atol=1e-12 * np.abs(v).max())


def test_contact_ratio_far_from_standard_geometry_is_warned(tmp_path):
    """The file's contact ratios drive the stiffness wave as given; one more than 10 % from
    standard full-depth teeth of the same numbers is warned, naming the key. The preset's agree
    to 4 digits for sun–p1 and p1–p2 (1.6684, 1.5564) and to 1.6 % for p2–ring (1.8154 against
    1.8452)."""
    import warnings

    from gearjax import two_speed as ts

    p = ts.load_two_speed_preset()
    std = ts.standard_contact_ratios(p)
    assert std["contact_ratio_sun_p1"] == pytest.approx(1.6684, abs=1e-4)
    assert std["contact_ratio_p1_p2"] == pytest.approx(1.5564, abs=1e-4)
    assert std["contact_ratio_p2_ring"] == pytest.approx(1.8452, abs=1e-4)
    text = (Path(ts.__file__).parent / "presets" / "two-speed-heli.toml").read_text()
    path = tmp_path / "ts.toml"
    path.write_text(text.replace("contact_ratio_sun_p1 = 1.6684", "contact_ratio_sun_p1 = 1.2"))
    with pytest.warns(UserWarning, match=r"gears\.contact_ratio_sun_p1` = 1\.2.*1\.668"):
        ts.load_two_speed_preset(path)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        ts.load_two_speed_preset()
