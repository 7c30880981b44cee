"""Sugar-mill reducer, stage I: dynamic load sharing versus the mesh-stiffness fluctuation G_k,
with the parametric stability of each case, and the sun–planet against the ring–planet mesh force.

Sun, Wu, Yan & Zhao, "Dynamic Analysis of Load Distribution Optimization in Low-Speed Heavy-Duty
Multi-Stage Planetary Gear System", claim (their Fig. 13, eqs 7–8) that the load-sharing
coefficient of the floating-carrier train rises with the fluctuation coefficient
G_k = k_m / k_n of k_t = k_n + k_m cos(Ωτ + φ), and that the rise slows for G_k ≈ 0.5–1; and
(their §4, Figs 16–17, an ADAMS run at 1200 rpm input) that the sun–planet mesh force fluctuates
less than the ring–planet force.

What is computed (preset ``ngw3-sugar-mill``, stage I, 3 planets, floating carrier):

- Each mesh gets the stiffness of eq 7: k_n the energy-method mean of that mesh, k_m = G_k·k_n,
  φ the phase of the energy-method first harmonic (the Parker–Lin mesh phasing is kept), for G_k
  from 0 to 0.9 (`gearjax.sweep.sweep` over the stiffness harmonics, one lane per G_k).
- Steady state: 100 mesh periods of transient, then two shooting iterations on the period map
  (``SteadyWindow(shooting=2)``: exact for meshes that stay in contact), then 20 periods saved at
  24 points each. The load-sharing coefficient is the paper's eq 1, max_n F_n / mean_n F_n of the
  sun–planet forces at every instant (shares of separated teeth count as 0); "fluctuates around"
  is read as its mean over the window, and its maximum is reported too. Instants at which every
  sun–planet mesh is unloaded have no coefficient; they are counted.
- Parametric stability of every case: the largest Floquet growth rate of the elastic modes of
  the linear time-varying system (teeth in contact, `gearjax.floquet.floquet`): negative means
  no parametric instability. The period n of the Poincaré samples says whether the motion
  itself settled to a periodic one (0: not period-n up to 16, e.g. after contact loss).
- At the energy-method stiffness, the RMS of the fluctuating part of each mesh force and its
  spectrum at 1200 rpm (`gearjax.analysis.spectrum`), and the load sharing with the carrier fixed
  instead (on the reducer builder's assumed 1e10 N/m radial support; the paper's Fig. 5 compares
  the two).

Assumed (the paper gives none of these): a 20 µm tangential pin-hole error on planet 1 (as in
``examples/ngw3_load_sharing.py``), mesh damping ratio 0.05, a 100 µm half-backlash (exact dead
zone; it acts only where teeth separate), and two sets of radial bearing stiffness for sun, ring
and planets: the geometry builder's default 1e8 N/m and a stiffer 1e9 N/m. Input speeds 500, 850
and 1200 rpm span the paper's range. Nothing is tuned to the paper's figure.

Run: ``python examples/ngw3_stiffness_fluctuation.py --out out/ngw3_stiffness_fluctuation``
(about 6 min on 2 CPU cores; ``--quick`` runs 1200 rpm only with 7 values of G_k).
"""

from __future__ import annotations

import argparse
import json
import time
import warnings
from pathlib import Path

import equinox as eqx
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import gearjax  # noqa: E402
from gearjax import analysis, config, floquet, multistage, nonlinear, solve, sweep  # noqa: E402

PRESET = "ngw3-sugar-mill"
STAGE = "I"
PAPER = "Sun, Wu, Yan & Zhao"
PIN_ERROR = 20e-6  # m, tangential, planet 1 (assumed)
DAMPING_RATIO = 0.05  # mesh damping ratio (assumed)
HALF_BACKLASH = 100e-6  # m (assumed)
BEARINGS = {"1e8 N/m bearings (builder default)": 1e8, "1e9 N/m bearings": 1e9}
SPEEDS_RPM = (500.0, 850.0, 1200.0)
G_K = np.round(np.arange(0.0, 0.91, 0.05), 10)
N_TRANSIENT, N_PERIODS, N_POINTS, SHOOTING = 100, 20, 24, 2
N_ORDERS = 6  # mesh orders shown in the force spectra


def build(cfg, speed_rpm: float, bearing: float, floating: bool = True):
    """Stage I with the assumed error, damping and backlash; the carrier floating, or (`floating`
    False) on the reducer builder's stiff radial support of a fixed carrier."""
    pins = np.zeros((3, 2))
    pins[0, 0] = PIN_ERROR
    supports = {"sun": bearing, "ring": bearing, "planet": bearing}
    if not floating:
        supports["carrier"] = multistage.FIXED_CARRIER_STIFFNESS
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # fillet-foundation fit extrapolated (documented by the builder)
        return config.stage_model_from_config(
            cfg, stage=STAGE, speed_rpm=speed_rpm, floating=("carrier",) if floating else (), pin_errors=pins,
            damping_ratio=DAMPING_RATIO, backlash=HALF_BACKLASH, backlash_law="deadzone",
            bearing_stiffness=supports)


def harmonic_leaves(model, g_k):
    """(k_cos, k_sin) per value of G_k: eq 7 with k_n the energy-method mean and φ its first
    harmonic's phase; higher harmonics zero."""
    mf = model.meshes
    k0 = np.asarray(mf.k_mean)
    a, b = np.asarray(mf.k_cos), np.asarray(mf.k_sin)
    amp = np.hypot(a[:, 0], b[:, 0])
    c, s = a[:, 0] / amp, b[:, 0] / amp
    A = np.zeros((len(g_k),) + a.shape)
    B = np.zeros_like(A)
    A[:, :, 0] = np.asarray(g_k)[:, None] * k0 * c
    B[:, :, 0] = np.asarray(g_k)[:, None] * k0 * s
    return A, B


def window_stats(model, force) -> dict:
    f = np.asarray(force)
    sun = list(analysis.planet_meshes(model, kind="sun-planet"))
    ring = list(analysis.planet_meshes(model, kind="ring-planet"))
    fs = f[:, sun]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # instants with every sun mesh unloaded: counted below
        ls = analysis.load_sharing(model, f, definition="instantaneous")  # eq 1, shares clipped at 0
    curve = np.asarray(ls.curve)
    loaded = np.isfinite(curve)
    return {
        "lsc_mean": float(curve[loaded].mean()), "lsc_max": float(curve[loaded].max()),
        "unloaded_instants": int(np.sum(~loaded)),
        "min_force_N": float(f.min()),
        "sun_rms_N": float(np.std(f[:, sun], axis=0).mean()),
        "ring_rms_N": float(np.std(f[:, ring], axis=0).mean()),
        "mean_sun_force_N": float(fs.mean()),
    }


def run_case(cfg, speed, bearing, g_k, tag):
    t0 = time.time()
    model, info = build(cfg, speed, bearing)
    period = float(solve.mesh_period(model))
    A, B = harmonic_leaves(model, g_k)
    res = sweep.sweep(model, lambda m: (m.meshes.k_cos, m.meshes.k_sin), (A, B),
                      n_periods=N_PERIODS, n_transient=N_TRANSIENT, shooting=SHOOTING, saveat="dense",
                      n_per_period=N_POINTS, period=period, progress=True)
    rows = []
    linear = floquet.contacts_closed(model)
    for i, g in enumerate(g_k):
        st = window_stats(model, res.mesh_force[i])
        # parametric stability of the linear time-varying system (teeth in contact: no dead zone)
        m_i = eqx.tree_at(lambda m: (m.meshes.k_cos, m.meshes.k_sin), linear, (A[i], B[i]))
        fq = floquet.floquet(m_i, period=period)
        pts = np.asarray(res.poincare("mesh_force", "sun-p1"))[i]
        rows.append({"G_k": float(g), **st, "status": int(res.status[i]),
                     "period_n": int(nonlinear.period_n(pts)),
                     "floquet_max_growth_rate_per_s": fq.max_growth_rate,
                     "contact_loss": bool(st["min_force_N"] <= 0.0)})
    # the energy-method stiffness itself (5 harmonics), for the sun/ring force comparison
    sim = solve.simulate(model, n_periods=64, n_transient=N_TRANSIENT, shooting=SHOOTING, saveat="dense", method="fixed",
                         n_per_period=32, period=period)
    energy = window_stats(model, sim.mesh_force)
    g_first = np.hypot(np.asarray(model.meshes.k_cos)[:, 0], np.asarray(model.meshes.k_sin)[:, 0]) \
        / np.asarray(model.meshes.k_mean)
    for kind in ("sun-planet", "ring-planet"):
        energy[f"G_k_{kind}"] = float(g_first[analysis.planet_meshes(model, kind=kind)[0]])
    # the same run with a fixed (supported) carrier: the paper's Fig. 5 comparison
    fixed, _ = build(cfg, speed, bearing, floating=False)
    sim_fixed = solve.simulate(fixed, n_periods=64, n_transient=N_TRANSIENT, shooting=SHOOTING, saveat="dense",
                               method="fixed", n_per_period=32, period=period)
    fx = window_stats(fixed, sim_fixed.mesh_force)
    energy["fixed_carrier_lsc_mean"], energy["fixed_carrier_lsc_max"] = fx["lsc_mean"], fx["lsc_max"]
    # amplitudes at the mesh orders 1..6 (64 whole periods sampled: every order falls on a bin)
    freqs, amp = analysis.spectrum(np.asarray(sim.mesh_force), ts=np.asarray(sim.ts), remove_mean=True)
    bins = [int(np.argmin(np.abs(np.asarray(freqs) - r / period))) for r in range(1, N_ORDERS + 1)]
    energy["order_amplitudes_N"] = {lab: np.asarray(amp)[bins, j].tolist()
                                    for j, lab in enumerate(model.meshes.labels)}
    print(f"  {tag}: {time.time() - t0:.0f} s; LSC {rows[0]['lsc_mean']:.4f} → {rows[-1]['lsc_mean']:.4f}, "
          f"max Floquet σ {max(r['floquet_max_growth_rate_per_s'] for r in rows):.3g} 1/s", flush=True)
    return {"speed_rpm": speed, "bearing_N_per_m": bearing, "mesh_frequency_Hz": 1.0 / period,
            "natural_frequencies_Hz": (np.asarray(gearjax.dynamics.natural_frequencies(model)) / (2 * np.pi)).tolist(),
            "rows": rows, "energy_method": energy}


def figure(results, path: Path):
    fig, axes = plt.subplots(1, 3, figsize=(16, 4.8))
    styles = {1e8: "-", 1e9: "--"}
    colours = dict(zip(SPEEDS_RPM, ("tab:blue", "tab:orange", "tab:red")))
    for r in results:
        g = [row["G_k"] for row in r["rows"]]
        lab = f"{r['speed_rpm']:.0f} rpm, {r['bearing_N_per_m']:.0e} N/m"
        axes[0].plot(g, [row["lsc_mean"] for row in r["rows"]], styles[r["bearing_N_per_m"]],
                     color=colours.get(r["speed_rpm"], "k"), marker="o", ms=3, label=lab)
        loss = [row["G_k"] for row in r["rows"] if row["contact_loss"]]
        if loss:
            axes[0].plot(loss, [row["lsc_mean"] for row in r["rows"] if row["contact_loss"]], "x",
                         color=colours.get(r["speed_rpm"], "k"), ms=8)
        axes[1].plot(g, [row["floquet_max_growth_rate_per_s"] for row in r["rows"]], styles[r["bearing_N_per_m"]],
                     color=colours.get(r["speed_rpm"], "k"), marker="o", ms=3, label=lab)
    axes[0].set_xlabel("fluctuation coefficient G_k = k_m / k_n")
    axes[0].set_ylabel("load-sharing coefficient, window mean of eq 1")
    axes[0].set_title("(a) dynamic load sharing, floating carrier (x: teeth separate)")
    axes[0].legend(fontsize=7)
    axes[1].axhline(0.0, color="k", lw=0.6)
    axes[1].set_xlabel("fluctuation coefficient G_k")
    axes[1].set_ylabel("largest Floquet growth rate [1/s]")
    axes[1].set_title("(b) parametric stability (< 0: stable)")
    last = [r for r in results if r["speed_rpm"] == max(rr["speed_rpm"] for rr in results)
            and r["bearing_N_per_m"] == min(rr["bearing_N_per_m"] for rr in results)][0]
    orders = np.arange(1, N_ORDERS + 1)
    amps = last["energy_method"]["order_amplitudes_N"]
    for k, (name, colour) in enumerate((("sun-p1", "tab:blue"), ("ring-p1", "tab:red"))):
        axes[2].bar(orders + (k - 0.5) * 0.38, amps[name], width=0.38, color=colour, label=name)
    axes[2].set_yscale("log")
    axes[2].set_xticks(orders)
    axes[2].set_xlabel("mesh order")
    axes[2].set_ylabel("mesh-force amplitude [N]")
    axes[2].set_title(f"(c) mesh forces, energy-method k(t), {last['speed_rpm']:.0f} rpm, "
                      f"{last['bearing_N_per_m']:.0e} N/m", fontsize=10)
    axes[2].legend(fontsize=8)
    fig.suptitle(f"Sugar-mill reducer stage I ({PAPER}): assumed 20 µm pin-hole error, ζ = 0.05, "
                 "b = 100 µm", fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("out/ngw3_stiffness_fluctuation"))
    ap.add_argument("--figures", type=Path, default=None, help="also write the figure and json here")
    ap.add_argument("--quick", action="store_true", help="1200 rpm only, G_k = 0, 0.15, …, 0.9")
    args = ap.parse_args(argv)
    t0 = time.time()
    cfg = config.load_preset(PRESET)
    speeds = SPEEDS_RPM[-1:] if args.quick else SPEEDS_RPM
    g_k = np.round(np.arange(0.0, 0.91, 0.15), 10) if args.quick else G_K
    results = []
    for bearing in BEARINGS.values():
        for speed in speeds:
            results.append(run_case(cfg, speed, bearing, g_k, f"{speed:.0f} rpm, bearings {bearing:.0e} N/m"))
    print(f"\n{'case':<28}{'G_k':>6}{'LSC mean':>10}{'LSC max':>9}{'σ_F [1/s]':>11}{'F_min [N]':>11}{'period':>7}"
          f"{'status':>7}")
    for r in results:
        for row in r["rows"]:
            print(f"{r['speed_rpm']:.0f} rpm, {r['bearing_N_per_m']:.0e} N/m".ljust(28)
                  + f"{row['G_k']:>6.2f}{row['lsc_mean']:>10.4f}{row['lsc_max']:>9.4f}"
                  f"{row['floquet_max_growth_rate_per_s']:>11.3g}{row['min_force_N']:>11.0f}{row['period_n']:>7d}"
                  f"{row['status']:>7d}")
    print(f"\n{'energy-method k(t)':<28}{'f_mesh [Hz]':>12}{'LSC mean':>10}{'fixed c.':>10}{'sun RMS [N]':>13}"
          f"{'ring RMS [N]':>14}{'ring/sun':>10}")
    for r in results:
        e = r["energy_method"]
        print(f"{r['speed_rpm']:.0f} rpm, {r['bearing_N_per_m']:.0e} N/m".ljust(28)
              + f"{r['mesh_frequency_Hz']:>12.1f}{e['lsc_mean']:>10.4f}{e['fixed_carrier_lsc_mean']:>10.4f}"
              f"{e['sun_rms_N']:>13.1f}{e['ring_rms_N']:>14.1f}"
              f"{e['ring_rms_N'] / max(e['sun_rms_N'], 1e-300):>10.3f}")
    args.out.mkdir(parents=True, exist_ok=True)
    fig = figure(results, args.out / "ngw3_stiffness_fluctuation.png")
    summary = {
        "gearjax_version": gearjax.__version__,
        "inputs": {"preset": PRESET, "stage": STAGE, "config": cfg, "floating": ["carrier"],
                   "assumptions": {"pin_error_m": PIN_ERROR, "pin_error_planet": 1, "mesh_damping_ratio": DAMPING_RATIO,
                                   "half_backlash_m": HALF_BACKLASH, "backlash_law": "deadzone",
                                   "bearing_stiffness_N_per_m": list(BEARINGS.values()),
                                   "fixed_carrier_radial_stiffness_N_per_m": multistage.FIXED_CARRIER_STIFFNESS},
                   "speeds_rpm": list(speeds), "G_k": np.asarray(g_k).tolist(),
                   "n_transient": N_TRANSIENT, "shooting": SHOOTING, "n_periods": N_PERIODS,
                   "samples_per_period": N_POINTS,
                   "load_sharing": "paper's eq 1, max_n F_n / mean_n F_n of the sun-planet forces, per instant"},
        "paper_claims": {"fig13": "LSC rises with G_k, the rise slows for G_k ≈ 0.5–1 (floating carrier)",
                         "section4": "sun-planet mesh force fluctuates less than ring-planet (1200 rpm)"},
        "results": results, "figure": str(fig), "runtime_s": time.time() - t0,
    }
    text = json.dumps(summary, indent=1, default=lambda o: np.asarray(o).tolist())
    (args.out / "ngw3_stiffness_fluctuation.json").write_text(text)
    if args.figures is not None:
        args.figures.mkdir(parents=True, exist_ok=True)
        figure(results, args.figures / "ngw3_stiffness_fluctuation.png")
        (args.figures / "ngw3_stiffness_fluctuation.json").write_text(text)
    print(f"wrote {fig} and {args.out / 'ngw3_stiffness_fluctuation.json'} ({time.time() - t0:.0f} s)")


if __name__ == "__main__":
    main()
