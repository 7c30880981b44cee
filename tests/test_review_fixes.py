"""Regression tests for the review fixes: planet torsional support, gyroscopic stability (flutter,
divergence) and rotating-frame modes, backlash-aware static start, exact fixed-step times,
`gearjax stiffness --json` size, and gradients with respect to speeds and planet angles through
the builders. Every number is checked against a closed form, a hand computation or an independent
NumPy implementation written out here."""

from __future__ import annotations

import json
import math
import warnings
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import gearjax  # noqa: F401  (float64)
from gearjax import builders, cli, modal
from gearjax.builders import Member, load_lumped_stage_preset, planetary_stage
from gearjax.network import Body, Load, Mesh, Network, Support, assemble
from gearjax.solve import simulate
from toml_fixtures import PAIR

PRESETS = Path(builders.__file__).parent / "presets"

# Lin & Parker (1999) Table 1 (the lin-parker-1999 preset)
LP = dict(ms=0.40, mr=2.35, mc=5.43, mp=0.66, Js=0.39, Jr=3.00, Jc=6.29, Jp=0.61,
          kb=1e8, kru=1e9, km=5e8, alpha=math.radians(24.6))


def _lp_members(**planet):
    return dict(
        sun=Member(mass=0.40, inertia_over_r2=0.39, base_radius=0.0387, bearing_stiffness=1e8),
        ring=Member(mass=2.35, inertia_over_r2=3.0, base_radius=0.1375, bearing_stiffness=1e8,
                    torsional_stiffness=1e9),
        carrier=Member(mass=5.43, inertia_over_r2=6.29, base_radius=0.0884, bearing_stiffness=1e8),
        planet=Member(mass=0.66, inertia_over_r2=0.61, base_radius=0.05015, bearing_stiffness=1e8, **planet),
    )


def _lin_parker_mgk(N, omega=0.0, centripetal=True):
    """Lin & Parker (1999) eq. (1) written out for Table 1: M, G, K_b + K_m − K_Ω in the coordinates
    c, r, s (x, y, u) then planets (ζ, η, u); G = 2mΩ J on every translation pair,
    K_Ω = mΩ² on every translation, less the geometric stiffness of the planet-bearing preload
    P = k_b ζ0 = m_p Ω² R k_b / (k_b − m_p Ω²) (steady stretch ζ0) turned through the arm R = r_c:
    N P R on u_c = r_c θ_c (the preload term of gearjax.network's docstring)."""
    p = LP
    n = 9 + 3 * N
    masses = [p["mc"], p["mc"], p["Jc"], p["mr"], p["mr"], p["Jr"], p["ms"], p["ms"], p["Js"]]
    masses += [p["mp"], p["mp"], p["Jp"]] * N
    M = np.diag(masses)
    K = np.diag([p["kb"], p["kb"], 0.0, p["kb"], p["kb"], p["kru"], p["kb"], p["kb"], 0.0] + [0.0] * (3 * N))
    a, km, kb = p["alpha"], p["km"], p["kb"]
    for j in range(N):
        psi, q = 2 * math.pi * j / N, 9 + 3 * j
        for idx, coef, k in (
            ((6, 7, 8, q, q + 1, q + 2), (-math.sin(psi - a), math.cos(psi - a), 1, -math.sin(a), -math.cos(a), 1), km),
            ((3, 4, 5, q, q + 1, q + 2), (-math.sin(psi + a), math.cos(psi + a), 1, math.sin(a), -math.cos(a), -1), km),
            ((0, 1, q), (math.cos(psi), math.sin(psi), -1), kb),
            ((0, 1, 2, q + 1), (-math.sin(psi), math.cos(psi), 1, -1), kb),
        ):
            r = np.zeros(n)
            r[list(idx)] = coef
            K += k * np.outer(r, r)
    G = np.zeros((n, n))
    pairs = [(0, 1), (3, 4), (6, 7)] + [(9 + 3 * j, 10 + 3 * j) for j in range(N)]
    for i, k in pairs:
        G[i, k], G[k, i] = -2 * masses[i] * omega, 2 * masses[i] * omega
        if centripetal:
            K[i, i] -= masses[i] * omega**2
            K[k, k] -= masses[k] * omega**2
    if centripetal:
        mw2 = p["mp"] * omega**2
        K[2, 2] += N * mw2 * (p["kb"] / (p["kb"] - mw2) if p["kb"] > mw2 else 1.0)
    return M, G, K


def _state_eigs(M, G, K):
    n = M.shape[0]
    Minv = np.linalg.inv(M)
    return np.linalg.eigvals(np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ K, -Minv @ G]]))


def _rotor(omega, m=2.0, kx=2e6, ky=8e6, ku=1e7, inertia=1e-3, r=0.05):
    """One planar body on an anisotropic support, written in a frame turning at `omega`
    (the rotating asymmetric shaft): m(ẍ − 2Ωẏ − Ω²x) + k_x x = 0, m(ÿ + 2Ωẋ − Ω²y) + k_y y = 0."""
    net = Network(bodies=(Body("s", kind="sun", mass=m, inertia=inertia, radius=r, dofs="planar"),),
                  supports=(Support("s.b", body="s", k_x=kx, k_y=ky, k_u=ku),),
                  frame_speed=omega, gyroscopic=True)
    return assemble(net)


def _rotor_reference(omega, m=2.0, kx=2e6, ky=8e6):
    """Closed form: λ⁴ + S λ² + P = 0, S = ω_x² + ω_y² + 2Ω², P = (ω_x² − Ω²)(ω_y² − Ω²);
    returns the two roots λ² (complex)."""
    wx2, wy2 = kx / m, ky / m
    S, P = wx2 + wy2 + 2 * omega**2, (wx2 - omega**2) * (wy2 - omega**2)
    d = np.sqrt(complex(S * S - 4 * P))
    return (-S + d) / 2, (-S - d) / 2


# ------------------------------------------------------------------------------------------------
# 1. planet torsional support
# ------------------------------------------------------------------------------------------------
def test_planet_torsional_support_rejected():
    for kw in ({"torsional_stiffness": 1e8}, {"torsional_damping": 50.0}):
        with pytest.raises(ValueError, match=r"planet.*torsional"):
            planetary_stage(**_lp_members(**kw), n_planets=4, sun_mesh_stiffness=5e8, ring_mesh_stiffness=5e8)
    import tomllib

    cfg = tomllib.loads((PRESETS / "lin-parker-1999.toml").read_text())
    assert cfg["planet"].get("torsional_stiffness_N_per_m", 0.0) == 0.0  # the preset carries none
    cfg["planet"]["torsional_stiffness_N_per_m"] = 1e8
    with pytest.raises(ValueError, match=r"planet.*torsional_stiffness_N_per_m"):
        builders.lumped_stage_from_table(cfg)
    with pytest.raises(ValueError, match=r"planet"):
        builders.planetary_stage_from_geometry(z_sun=24, z_planet=24, z_ring=72, module=3e-3, face_width=0.03,
                                               n_planets=4, torsional_stiffness={"planet": 1e8})
    # explicit 0 is accepted and the preset still loads: Lin & Parker 1999 Table 2, N = 4, 1536.6 Hz
    cfg["planet"]["torsional_stiffness_N_per_m"] = 0.0
    model, _ = builders.lumped_stage_from_table(cfg)
    f = np.asarray(modal.natural_modes(model).frequencies)
    assert np.min(np.abs(f - 1536.6)) < 5e-4 * 1536.6


# ------------------------------------------------------------------------------------------------
# 2. flutter / divergence flagged
# ------------------------------------------------------------------------------------------------
def test_gyroscopic_frequencies_growth_rates_closed_form():
    """Rotating asymmetric shaft: divergence for ω_x < Ω < ω_y (1000 < 1500 < 2000 rad/s)."""
    omega = 1500.0
    f, sigma = modal.gyroscopic_frequencies(_rotor(omega), return_growth=True)
    l1, l2 = _rotor_reference(omega)
    assert l1.real > 0  # one λ² > 0: a real pair ±√λ² (divergence)
    w_u = math.sqrt(1e7 / (1e-3 / 0.05**2))
    np.testing.assert_allclose(np.sort(f), np.sort([0.0, math.sqrt(-l2.real) / (2 * math.pi), w_u / (2 * math.pi)]),
                               rtol=1e-10, atol=1e-9)
    i = int(np.argmax(sigma))
    assert f[i] == 0.0
    np.testing.assert_allclose(sigma[i], math.sqrt(l1.real), rtol=1e-10)
    np.testing.assert_allclose(np.delete(sigma, i), 0.0, atol=1e-8 * w_u)
    with pytest.warns(UserWarning, match="unstable"):
        modal.gyroscopic_frequencies(_rotor(omega))


def test_gyroscopic_frequencies_flutter_lin_parker():
    """Lin & Parker preset, N = 4, Ω_c = 1e4 rad/s (flutter sets in near 7.8e3 rad/s, divergence
    near 1.25e4 rad/s): one flutter pair λ = ±σ + iω; growth rates from a written-out model."""
    omega = 1e4
    model, _ = load_lumped_stage_preset("lin-parker-1999", n_planets=4, gyroscopic=True, carrier_speed=omega)
    f, sigma = modal.gyroscopic_frequencies(model, return_growth=True)
    lam = _state_eigs(*_lin_parker_mgk(4, omega))
    ref = lam[(lam.real > 1e-6 * np.abs(lam).max()) & (lam.imag >= 0)]
    flutter = ref[ref.imag > 1.0]
    assert flutter.size == 1  # one flutter pair
    unstable = sigma > 1e-6 * np.abs(lam).max()
    np.testing.assert_allclose(np.sort(sigma[unstable]), np.sort(ref.real), rtol=1e-7)
    j = int(np.argmin(np.abs(sigma - flutter[0].real)))
    np.testing.assert_allclose(f[j], flutter[0].imag / (2 * math.pi), rtol=1e-7)
    # the old result without growth rates stays: one frequency per mode, same values
    with pytest.warns(UserWarning, match="unstable"):
        f_only = modal.gyroscopic_frequencies(model)
    np.testing.assert_allclose(f_only, f)
    # one frequency per ± pair of eigenvalues (a real pair gives 0 Hz)
    w = np.sort(np.abs(lam.imag))[1::2] / (2 * math.pi)
    np.testing.assert_allclose(np.sort(f)[1:], w[1:], rtol=1e-7)  # [0]: the rigid-body mode, ~0 Hz
    assert np.sort(f)[0] < 1e-3 and w[0] < 1e-3


def _gyro_config(tmp_path, omega):
    text = (PRESETS / "lin-parker-1999.toml").read_text()
    text = text.replace("gyroscopic = false", "gyroscopic = true")
    text = text.replace("carrier_speed_rad_s = 0.0", f"carrier_speed_rad_s = {omega}")
    p = tmp_path / "lp_gyro.toml"
    p.write_text(text)
    return p


def test_modes_cli_flags_instability(capsys, tmp_path):
    rc = cli.main(["modes", str(_gyro_config(tmp_path, 1e4)), "--json"])
    cap = capsys.readouterr()
    assert rc == 0, cap.err
    rep = json.loads(cap.out)
    assert rep["stable"] is False
    sigma = np.asarray(rep["growth_rates_per_s"])
    lam = _state_eigs(*_lin_parker_mgk(4, 1e4))
    np.testing.assert_allclose(sigma.max(), lam.real.max(), rtol=1e-7)
    lines = cap.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("gearjax: warning:") and "unstable" in lines[0], cap.err
    # the default (non-rotating) preset: stable, no warning
    rc = cli.main(["modes", "--preset", "lin-parker-1999", "--json"])
    cap = capsys.readouterr()
    assert rc == 0 and cap.err == ""
    assert json.loads(cap.out)["stable"] is True


# ------------------------------------------------------------------------------------------------
# 3. rotating-frame modes through natural_modes
# ------------------------------------------------------------------------------------------------
def test_natural_modes_gyroscopic_closed_form():
    omega = 500.0  # stable: Ω < ω_x
    model = _rotor(omega)
    modes = modal.natural_modes(model, gyroscopic=True)
    l1, l2 = _rotor_reference(omega)
    w_u = math.sqrt(1e7 / (1e-3 / 0.05**2))
    ref = np.sort([math.sqrt(-l1.real), math.sqrt(-l2.real), w_u]) / (2 * math.pi)
    np.testing.assert_allclose(np.asarray(modes.frequencies), ref, rtol=1e-10)
    assert bool(np.all(np.asarray(modes.stable))) and not bool(np.any(np.asarray(modes.rigid)))
    # shapes: (λ² M + λ G + K) φ = 0 with the matrices written out, φᴴ M φ = 1
    M = np.diag([2.0, 2.0, 0.4])
    G = np.array([[0, -4 * omega, 0], [4 * omega, 0, 0], [0, 0, 0]])
    K = np.diag([2e6 - 2 * omega**2, 8e6 - 2 * omega**2, 1e7])
    lam, phi = np.asarray(modes.eigenvalues), np.asarray(modes.shapes)
    for i in range(3):
        r = (lam[i] ** 2 * M + lam[i] * G + K) @ phi[:, i]
        assert np.linalg.norm(r) < 1e-9 * np.linalg.norm(K @ phi[:, i])
        np.testing.assert_allclose(np.real(np.conj(phi[:, i]) @ M @ phi[:, i]), 1.0, rtol=1e-12)
    jitted = jax.jit(lambda m: modal.natural_modes(m, gyroscopic=True).frequencies)
    np.testing.assert_allclose(np.asarray(jitted(model)), ref, rtol=1e-10)
    # unstable speed: growth rates and stability flags
    unst = modal.natural_modes(_rotor(1500.0), gyroscopic=True)
    l1, _ = _rotor_reference(1500.0)
    np.testing.assert_allclose(float(np.max(np.asarray(unst.growth_rates))), math.sqrt(l1.real), rtol=1e-10)
    assert int(np.sum(~np.asarray(unst.stable))) == 1


def test_natural_modes_gyroscopic_lin_parker_and_classification():
    # at zero speed the rotating-frame modes are the ordinary ones (Lin & Parker 1999 structure)
    still, info = load_lumped_stage_preset("lin-parker-1999", n_planets=4, gyroscopic=True, carrier_speed=0.0)
    g0 = modal.natural_modes(still, gyroscopic=True)
    M, G, K = _lin_parker_mgk(4, 0.0)
    Li = np.linalg.inv(np.linalg.cholesky(M))
    f_ref = np.sqrt(np.maximum(np.linalg.eigvalsh(Li @ K @ Li.T), 0)) / (2 * math.pi)
    np.testing.assert_allclose(np.asarray(g0.frequencies)[1:], f_ref[1:], rtol=1e-8)
    c = modal.mode_counts(modal.classify_modes(still, g0, info))
    assert [m for _, m in c["rotational"]] == [1] * 6 and [m for _, m in c["translational"]] == [2] * 6
    assert [m for _, m in c["planet"]] == [1] * 3 and c["mixed"] == []
    # at 300 rad/s (no centripetal softening) the translational pairs split; types persist
    # (Cooley & Parker 2012) and the frequencies follow the written-out gyroscopic model
    spin, info = load_lumped_stage_preset("lin-parker-1999", n_planets=4, gyroscopic=True, carrier_speed=300.0)
    gm = modal.natural_modes(spin, gyroscopic=True, centripetal=False)
    lam = _state_eigs(*_lin_parker_mgk(4, 300.0, centripetal=False))
    w = np.sort(np.abs(lam.imag))[1::2] / (2 * math.pi)
    np.testing.assert_allclose(np.asarray(gm.frequencies)[1:], w[1:], rtol=1e-8)
    assert bool(np.all(np.asarray(gm.stable)))
    groups = modal.classify_modes(spin, gm, info)
    c = modal.mode_counts(groups)
    assert [m for _, m in c["rotational"]] == [1] * 6
    assert [m for _, m in c["translational"]] == [1] * 12
    assert len(c["planet"]) == 3 and c["mixed"] == []
    assert all(g.stable for g in groups)


# ------------------------------------------------------------------------------------------------
# 4. static start honours the backlash
# ------------------------------------------------------------------------------------------------
def _pair_network(b, T, *, supports=None, zeta=0.002):
    """Gear a (I = 1e-3 kg m², r = 0.05 m) meshing gear b (r = 0.08 m); b held at its speed, or both
    on torsional supports k_u [N/m] to ground."""
    bodies = [Body("a", kind="gear", inertia=1e-3, radius=0.05)]
    sup = []
    if supports is None:
        bodies.append(Body("b", kind="gear", radius=0.08, prescribed_speed=True))
    else:
        bodies.append(Body("b", kind="gear", inertia=2e-3, radius=0.08))
        sup = [Support("a.s", body="a", k_u=supports[0]), Support("b.s", body="b", k_u=supports[1])]
    net = Network(bodies=tuple(bodies), supports=tuple(sup),
                  meshes=(Mesh("m", a="a", b="b", stiffness=2e8, frequency=500.0, backlash=b, damping_ratio=zeta),),
                  loads=(Load(body="a", value=T),))
    return assemble(net, backlash_law="deadzone")


@pytest.mark.parametrize("supports", [None, (3e8, 5e8)])
def test_static_start_includes_backlash(supports):
    b, k, r = 1e-5, 2e8, 0.05
    T = 100.0 if supports is None else 400.0  # with the supports F/k_a must exceed b to close the gap
    model = _pair_network(b, T, supports=supports)
    F = T / r
    if supports is None:  # the mesh alone carries the load: δ = F/k + b
        delta = F / k + b
    else:  # u_a + u_b = δ, k_a u_a + k g = F, k_b u_b + k g = 0, g = δ − b
        ka, kb = supports
        g = (F / ka - b) / (1 + k / ka + k / kb)
        delta = g + b
    assert delta > b  # the mesh is in contact
    res = simulate(model, n_periods=20, saveat="dense", n_per_period=8, y0="static", method="fixed")
    d = np.asarray(res.mesh_deflection)[:, 0]
    np.testing.assert_allclose(d[0], delta, rtol=1e-10)
    assert np.max(np.abs(d - delta)) < 1e-12 * delta  # no start-up transient (it had amplitude b)
    np.testing.assert_allclose(np.asarray(res.mesh_force)[:, 0], k * (delta - b), rtol=1e-9)
    # the default adaptive path (rtol 1e-8) stays there too
    d = np.asarray(simulate(model, n_periods=20, saveat="dense", n_per_period=8).mesh_deflection)[:, 0]
    assert np.max(np.abs(d - delta)) < 1e-7 * delta


def test_static_start_traced_and_unbalanced():
    b = 1e-5

    def mean_deflection(T):
        model = _pair_network(b, T)
        res = simulate(model, n_periods=2, saveat="dense", n_per_period=4, method="fixed",
                       steps_per_period=32, check=False)
        return res.mesh_deflection[0, 0]

    np.testing.assert_allclose(float(jax.jit(mean_deflection)(100.0)), 100.0 / 0.05 / 2e8 + b, rtol=1e-10)
    assert np.isfinite(float(jax.grad(mean_deflection)(100.0)))
    # free train, torque on one gear only: no static solution; falls back to the linear start
    net = Network(bodies=(Body("a", kind="gear", inertia=1e-3, radius=0.05),
                          Body("b", kind="gear", inertia=2e-3, radius=0.08)),
                  meshes=(Mesh("m", a="a", b="b", stiffness=2e8, frequency=500.0, backlash=b),),
                  loads=(Load(body="a", value=100.0),))
    model = assemble(net, backlash_law="deadzone")
    with pytest.warns(UserWarning, match="static"):
        simulate(model, n_periods=1, saveat="poincare", method="fixed", steps_per_period=32)


# ------------------------------------------------------------------------------------------------
# 5. fixed-step times from an integer step counter
# ------------------------------------------------------------------------------------------------
def test_fixed_step_sample_times_exact():
    model = _pair_network(0.0, 100.0)
    n_tr, n_per = 20000, 4
    res = simulate(model, n_periods=3, n_transient=n_tr, saveat="dense", n_per_period=n_per,
                   method="fixed", steps_per_period=16)
    T = float(res.period)
    k = np.arange(3 * n_per)
    expected = n_tr * T + k * T / n_per
    np.testing.assert_allclose(np.asarray(res.ts), expected, rtol=2e-15, atol=0)
    np.testing.assert_allclose(float(res.t_end), (n_tr + 3) * T, rtol=2e-15, atol=0)


# ------------------------------------------------------------------------------------------------
# 6. gearjax stiffness --json without samples, readable
# ------------------------------------------------------------------------------------------------


def test_stiffness_json_no_samples_and_readable(capsys, tmp_path):
    from gearjax import config, energy_method

    p = tmp_path / "pair.toml"
    p.write_text(PAIR)
    rc = cli.main(["stiffness", str(p), "--json", "--no-samples"])
    cap = capsys.readouterr()
    assert rc == 0, cap.err
    rep = json.loads(cap.out)
    assert "samples" not in rep and len(cap.out) < 2000
    pair, mat = config.pair_from_config(config.load_toml(p))
    np.testing.assert_allclose(rep["mean_N_per_m"], float(energy_method.mean_mesh_stiffness(pair, mat)), rtol=5e-3)
    rc = cli.main(["stiffness", str(p), "--json"])
    out = capsys.readouterr().out
    assert rc == 0
    lines = out.splitlines()
    assert len(lines) > 10 and max(len(s) for s in lines) <= 120  # indented, numbers wrapped
    full = json.loads(out)
    assert len(full["samples"]["k_N_per_m"]) == 400
    assert full["mean_N_per_m"] == rep["mean_N_per_m"]


# ------------------------------------------------------------------------------------------------
# second task: speeds and planet angles stay JAX leaves through the builders
# ------------------------------------------------------------------------------------------------
def test_grad_mesh_frequency_and_phase_through_builders():
    """f_mesh = Z_s |ω_s − ω_c| / 2π with the ring fixed: ω_c = ω_s Z_s/(Z_s + Z_r), so
    ∂f_mesh/∂ω_s = Z_s Z_r / (2π (Z_s + Z_r))."""
    zs, zp, zr = 24, 24, 72

    def f_geo(w):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            model, _ = builders.planetary_stage_from_geometry(z_sun=zs, z_planet=zp, z_ring=zr, module=3e-3,
                                                              face_width=0.03, n_planets=4, input_speed=w)
        return model.mesh_frequency[0]

    def f_lumped(w):
        mem = _lp_members()
        teeth = {"sun": zs, "ring": zr, "planet": zp}
        mem = {k: Member(**{**v.__dict__, "teeth": teeth.get(k)}) for k, v in mem.items()}
        model, _ = planetary_stage(**mem, n_planets=4, sun_mesh_stiffness=5e8, ring_mesh_stiffness=5e8, input_speed=w)
        return model.mesh_frequency[0]

    ref = zs * zr / (2 * math.pi * (zs + zr))
    for f in (f_lumped, f_geo):
        assert float(jax.grad(f)(150.0)) == pytest.approx(ref, rel=1e-12)
        assert float(f(150.0)) == pytest.approx(ref * 150.0, rel=1e-12)

    # a traced planet angle through the geometry builder: sun-mesh delay γ_s2 = Z_s (ψ_2 − ψ_1)/2π
    # (Parker & Lin 2004, sun turning counter-clockwise relative to the carrier), ∂γ_s2/∂ψ_2 = Z_s/2π
    def phase2(psi2):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            model, _ = builders.planetary_stage_from_geometry(
                z_sun=zs, z_planet=zp, z_ring=zr, module=3e-3, face_width=0.03, n_planets=4, input_speed=150.0,
                planet_angles=jnp.stack([0.0, psi2, jnp.pi, 1.5 * jnp.pi]))
        return model.mesh_phase[1]

    assert float(jax.grad(phase2)(0.5 * math.pi + 0.01)) == pytest.approx(zs / (2 * math.pi), rel=1e-12)


def test_grad_natural_frequency_wrt_speed_and_planet_angle():
    def freq(w, psi2):
        model, _ = planetary_stage(**_lp_members(), n_planets=4, sun_mesh_stiffness=5e8, ring_mesh_stiffness=5e8,
                                   pressure_angle_sun=LP["alpha"], gyroscopic=True, carrier_speed=w,
                                   planet_angles=jnp.stack([0.0, psi2, jnp.pi, 4.6]))
        return modal.natural_modes(model).frequencies[7]  # 1841.5 Hz, a simple mode

    x0 = (2000.0, 1.4)
    g = jax.grad(freq, argnums=(0, 1))(*x0)
    for i, h in ((0, 1.0), (1, 1e-5)):
        xp, xm = list(x0), list(x0)
        xp[i] += h
        xm[i] -= h
        fd = (float(freq(*xp)) - float(freq(*xm))) / (2 * h)
        assert abs(fd) > 1e-6 * float(freq(*x0)) / (x0[i] or 1.0)  # a real dependence
        assert float(g[i]) == pytest.approx(fd, rel=1e-5)
