"""Two-speed helicopter transmission in high gear: the ring's torsional response at four ω_h.

The system of "Research on nonlinear dynamic characteristics of high-speed gear in two-speed
transmission system" (double-planet set, sun → p1 → p2 → ring, carrier → slipping friction clutch
→ output shaft; ``gearjax/presets/two-speed-heli.toml``, built by :func:`gearjax.two_speed.two_speed`;
what is assumed and why is in that file). For each of the paper's Fig. 4 excitation frequencies
ω_h = 2π f_mesh/ω_n = 0.7633, 1.6196, 1.9332, 2.2588 (ω_n = √(K_sp1/m_e), the sun–planet-1 mesh;
the clutch slip sets f_mesh) it integrates from the quasi-static equilibrium for ``--periods`` mesh
periods (the paper: 600), keeps the last ``--window`` and shows the ring–planet-2 mesh deflection
δ_rp (the paper's ring coordinate q2 = X_r1p2/b_c, here in µm): time series, phase portrait and
Poincaré section (once per mesh period), as a 4×3 figure ``two_speed.png``, plus ``two_speed.json``
(inputs, gearjax version, and per ω_h the number of distinct Poincaré points and the motion type).

Motion type (our classification of the Poincaré sequence x_k = (δ/b, δ̇/(b ω_n))): period-n if
max_k |x_{k+n} − x_k| < 1e-4 and there are n distinct points, for the smallest n ≤ 16; "settling
towards period-n" if every n-th subsequence still contracts steadily across the window (a
transient longer than the run: compare `slowest_decay_periods` and `transient_over_slowest_decay`);
otherwise quasi-periodic or chaotic by the 0–1 test for chaos (Gottwald & Melbourne 2009, SIAM J.
Appl. Dyn. Syst. 8:129, correlation method: K ≈ 0 regular, K ≈ 1 chaotic; with few points it is
indicative only).

The slowest mode (the sun–ring torsional mode through the planet pairs, ≈ 1.25 kHz, decay rate
≈ 160 1/s) needs ≈ 40–115 mesh periods per e-fold at these ω_h, so the default 300 periods (and the
paper's 600 at the three higher ω_h) end inside the transient; ``--periods 3000 --window 300``
(≈ 35 s) lets every point settle.

Integration: classical RK4 (``solve.simulate(method="fixed")``) with one fixed step for the four
runs, chosen from the models' fastest linearised rate ρ (ρ h ≤ ``--stability``, default 0.1; the
paper used a variable-step RK4). Run: ``python examples/two_speed.py --out out/two_speed``
(300 periods per point by default, ≈ 15 s; ``--periods 600`` for the paper's interval).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time
from pathlib import Path

import jax.numpy as jnp
import numpy as np

import gearjax
from gearjax import nonlinear, solve, static
from gearjax.two_speed import PAPER, load_two_speed_preset, two_speed

OMEGA_H = (0.7633, 1.6196, 1.9332, 2.2588)
PAPER_CLAIM = {0.7633: "quasi-periodic", 1.6196: "chaotic", 1.9332: "period-2", 2.2588: "period-1"}
N_PER_PERIOD = 32  # dense samples per mesh period (time series, phase portrait)
TOL = 1e-4  # Poincaré points closer than this (in units of b and b ω_n) are one point


# --------------------------------------------------------------------------------------------
# Poincaré-sequence classification
# --------------------------------------------------------------------------------------------
def n_distinct(x: np.ndarray, tol: float = TOL) -> int:
    """Number of clusters of the points x (K, d) at max-norm distance < tol (greedy)."""
    centres: list[np.ndarray] = []
    for p in x:
        if not any(np.max(np.abs(p - c)) < tol for c in centres):
            centres.append(p)
    return len(centres)


def motion_type(x: np.ndarray, tol: float = TOL, n_max: int = 16) -> dict:
    """Classify a Poincaré sequence x (K, d) (module docstring): period-n when the sequence
    repeats after n points to `tol` and has n distinct points; "settling" when every n-th
    subsequence contracts steadily (:func:`gearjax.nonlinear.settling_period`); else the 0–1 test
    (:func:`gearjax.nonlinear.zero_one_test`)."""
    K = len(x)
    nd = n_distinct(x, tol)
    out = {"n_distinct": nd, "n_points": K}
    for n in range(1, min(n_max, K // 4) + 1):
        if nd <= n and np.max(np.abs(x[n:] - x[:-n])) < tol:
            out.update(type=f"period-{n}", period=n)
            return out
    n = nonlinear.settling_period(x)
    if n:
        out.update(type=f"settling towards period-{n} (transient not over)", period=n)
        return out
    kval = float(nonlinear.zero_one_test(x[:, 0]))
    kind = "quasi-periodic" if kval < 0.3 else "chaotic" if kval > 0.7 else "non-periodic (0–1 test undecided)"
    out.update(type=kind, zero_one_K=kval)
    return out


def slowest_decay_rate(model) -> float:
    """Smallest decay rate [1/s] of the non-rigid modes of the mean linear system."""
    M = np.asarray(model.mass)
    K = np.asarray(model.stiffness + model.mean_mesh_stiffness_matrix())
    C = np.asarray(model.damping + model.meshes.mean_damping(model.n_dofs))
    n = M.shape[0]
    mi = np.linalg.inv(M)
    lam = np.linalg.eigvals(np.block([[np.zeros((n, n)), np.eye(n)], [-mi @ K, -mi @ C]]))
    osc = lam[np.abs(lam.imag) > 1e-6 * np.max(np.abs(lam))]
    return float(np.min(-osc.real))


# --------------------------------------------------------------------------------------------
# one excitation frequency
# --------------------------------------------------------------------------------------------
def run_point(params, wh: float, *, periods: int, window: int, steps: int) -> dict:
    model, info = two_speed(params, omega_h=wh)
    tmodel, _ = two_speed(params, omega_h=wh, clutch="torque")  # same dofs; clutch as its sliding torque
    q0 = static.static_equilibrium(tmodel, ts=jnp.zeros(1)).q[0]
    t0 = time.perf_counter()
    res = solve.simulate(model, n_transient=periods - window, n_periods=window, y0=(q0, jnp.zeros_like(q0)),
                         saveat="dense", n_per_period=N_PER_PERIOD, method="fixed", steps_per_period=steps,
                         omega_ref=info.omega_n, length_scale=params.backlash)
    wall = time.perf_counter() - t0
    ni = info.network_info
    j = ni.mesh_index[info.meshes["ring_p2"][0]]
    b, wn = float(params.backlash), float(info.omega_n)
    d = np.asarray(res.mesh_deflection[:, j])
    v = np.asarray(res.qdot) @ np.asarray(model.mesh_rows[j])
    x = np.stack([d[::N_PER_PERIOD] / b, v[::N_PER_PERIOD] / (b * wn)], axis=1)
    mt = motion_type(x)
    idx = ni.dof_index
    slip_dev = np.asarray(res.qdot[:, idx["c1"]["theta"]] - res.qdot[:, idx["c2"]["theta"]])
    all_d = np.asarray(res.mesh_deflection)
    T = 1.0 / float(info.mesh_frequency)
    sig_min = slowest_decay_rate(model)
    return {
        "omega_h": wh,
        "paper_motion": PAPER_CLAIM[wh],
        "mesh_frequency_Hz": float(info.mesh_frequency),
        "mesh_period_s": T,
        "clutch_slip_rad_s": float(info.slip_speed),
        "speeds_rad_s": {k: float(info.speeds[k]) for k in ("sun", "carrier", "ring", "output")},
        "overall_ratio": float(info.ratio),
        "motion": mt,
        "n_distinct_poincare_points": mt["n_distinct"],
        "ring_mesh_deflection_um": {"min": 1e6 * d.min(), "max": 1e6 * d.max(), "static": 1e6 * float(d.mean())},
        "min_deflection_over_backlash_all_meshes": float(all_d.min() / b),
        "contact_lost_fraction": float(np.mean(np.abs(all_d) < b)),
        "max_vibratory_clutch_slip_over_nominal": float(np.max(np.abs(slip_dev)) / float(info.slip_speed)),
        "slowest_decay_periods": 1.0 / (sig_min * T),
        "transient_over_slowest_decay": (periods - window) * T * sig_min,
        "wall_s": wall,
        "_series": {"t": np.asarray(res.ts), "d": d, "v": v, "x": x, "b": b, "wn": wn, "T": T},
    }


# --------------------------------------------------------------------------------------------
# figure
# --------------------------------------------------------------------------------------------
def figure(results: list[dict], path: Path, show_periods: int = 30) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(results), 3, figsize=(14.5, 3.3 * len(results)))
    for row, r in zip(axes, results):
        s = r["_series"]
        t, d, v, b, T = s["t"], s["d"] * 1e6, s["v"] * 1e3, s["b"] * 1e6, s["T"]
        keep = t >= t[-1] - show_periods * T
        ax = row[0]
        ax.plot((t[keep] - t[keep][0]) * 1e3, d[keep], lw=0.8)
        ax.axhline(b, color="k", ls="--", lw=0.8, label="half-gap b (contact lost below)")
        ax.set_xlabel("time in the window [ms]")
        ax.set_ylabel("ring–planet-2 mesh deflection δ [µm]")
        ax.set_title(f"ω_h = {r['omega_h']} (f_mesh = {r['mesh_frequency_Hz'] / 1e3:.2f} kHz): time series",
                     fontsize=9)
        ax.legend(fontsize=7, loc="lower right")
        ax = row[1]
        ax.plot(d, v, lw=0.4)
        ax.axvline(b, color="k", ls="--", lw=0.8)
        ax.set_xlabel("δ [µm]")
        ax.set_ylabel("dδ/dt [mm/s]")
        ax.set_title(f"phase portrait, last {len(s['x'])} mesh periods", fontsize=9)
        ax = row[2]  # Poincaré points in the phase plane (same axes as the portrait)
        px, pv = s["x"][:, 0] * b, s["x"][:, 1] * s["b"] * s["wn"] * 1e3
        ax.plot(d, v, lw=0.3, color="0.8")
        ax.plot(px, pv, ".", ms=4, color="C3")
        ax.set_xlim(row[1].get_xlim())
        ax.set_ylim(row[1].get_ylim())
        ax.set_xlabel("δ [µm]")
        ax.set_ylabel("dδ/dt [mm/s]")
        spread = max(np.ptp(px), 1e-3 * np.ptp(pv))
        ax.text(0.03, 0.04, f"{len(px)} points, spread of δ {spread:.1e} µm", transform=ax.transAxes, fontsize=7)
        kind = r["motion"]["type"].split(" (")[0].replace("settling towards", "settling →")
        ax.set_title(f"Poincaré section: {kind}, {r['n_distinct_poincare_points']} distinct\n"
                     f"(the paper: {r['paper_motion']})", fontsize=9)
        for a in row:
            a.grid(alpha=0.3)
    fig.suptitle("Two-speed transmission, high gear (slipping clutch): ring–planet-2 mesh response", fontsize=11)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("out/two_speed"))
    parser.add_argument("--periods", type=int, default=300, help="mesh periods integrated per ω_h (paper: 600)")
    parser.add_argument("--window", type=int, default=None, help="last periods kept (default: a third)")
    parser.add_argument("--stability", type=float, default=0.1, help="ρ·h bound of the fixed RK4 step")
    args = parser.parse_args(argv)
    window = args.window if args.window is not None else max(args.periods // 3, 8)
    if not 0 < window < args.periods:
        parser.error("need 0 < --window < --periods")
    t_start = time.perf_counter()
    params = load_two_speed_preset()
    # one step for all four runs (one compilation): the finest any of them needs
    steps = max(solve.fixed_step_count(two_speed(params, omega_h=wh)[0], stability=args.stability,
                                       n_per_period=N_PER_PERIOD) for wh in OMEGA_H)
    results = [run_point(params, wh, periods=args.periods, window=window, steps=steps) for wh in OMEGA_H]
    fig = figure(results, args.out / "two_speed.png")
    summary = {
        "paper": PAPER,
        "gearjax_version": gearjax.__version__,
        "inputs": {
            "preset": "two-speed-heli",
            "params_SI": {k: (v if isinstance(v, (int, str)) else float(np.asarray(v)))
                          for k, v in dataclasses.asdict(params).items()},
            "omega_h": list(OMEGA_H),
            "periods": args.periods, "window_periods": window, "transient_periods": args.periods - window,
            "method": "fixed RK4", "steps_per_period": steps, "stability_rho_h": args.stability,
            "n_per_period": N_PER_PERIOD, "poincare_tolerance": TOL,
            "initial_state": "quasi-static equilibrium at t = 0, zero vibratory velocity",
            "response": "ring–planet-2 mesh deflection of pair 1 (the paper's q2 = X_r1p2/b_c, times b_c)",
        },
        "results": [{k: v for k, v in r.items() if k != "_series"} for r in results],
        "figure": str(fig),
        "wall_s": time.perf_counter() - t_start,
    }
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "two_speed.json").write_text(json.dumps(summary, indent=2))
    for r in summary["results"]:
        print(f"ω_h = {r['omega_h']:<7} f_mesh = {r['mesh_frequency_Hz'] / 1e3:6.2f} kHz  "
              f"{r['motion']['type']:<46} ({r['n_distinct_poincare_points']} distinct; paper: {r['paper_motion']}); "
              f"min δ/b = {r['min_deflection_over_backlash_all_meshes']:.3f}")
    print(f"wrote {fig} and {args.out / 'two_speed.json'} in {summary['wall_s']:.0f} s")
    return summary


if __name__ == "__main__":
    main()
