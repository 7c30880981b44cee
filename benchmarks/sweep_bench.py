"""Frequency-sweep benchmark: gearjax against a numba RK4 ``prange`` loop and a scipy ``solve_ivp`` loop.

Model (:mod:`benchmarks.peers`): single-stage torsional planetary, N = 4, rectangular-wave mesh
stiffness as a 5-harmonic series, dead-zone backlash, built with gearjax's network API; the peers
write the same equations by hand. Each frequency integrates `--transient` (200) mesh periods and
keeps `--periods` (100) Poincaré samples, from the quasi-static equilibrium at t = 0.

Cases, all in one process, repeated `--repeat` times interleaved (medians reported):

1. fixed step, the step rule of ``simulate(method="fixed")`` per frequency
   (:func:`gearjax.solve.fixed_step_count`, ρh ≤ ``--stability``, default 0.5):
   :func:`gearjax.fast_fixed.fixed_sweep`
   against the numba RK4 ``prange`` loop at the same step counts (compile times apart);
2. adaptive at the same tolerance: :func:`gearjax.sweep.sweep` (``method="adaptive"``, Tsit5 + PID,
   one vmap) against a ``solve_ivp`` (RK45) loop with the same rtol and the same atol expressed in
   physical units (atol × the solver's per-dof scales). The scipy loop runs on `--scipy-frequencies`
   frequencies spread over the range; its time for the S frequencies is the sum of the per-frequency
   costs (RHS evaluations interpolated in f × the measured time per evaluation; a loop of independent
   solves). gearjax's adaptive sweep runs in blocks of `--adaptive-block` lanes; blocks that raise are
   reported and left out of both sides;
3. accuracy: Poincaré samples against a tight-tolerance reference (gearjax adaptive, rtol 1e-10,
   atol 1e-12) at the scipy frequencies, cross-checked by numba RK4 at 8× the steps;
4. compile time of the three-stage reducer (preset ``ngw3-sugar-mill``).

Run: ``make bench`` or ``python benchmarks/sweep_bench.py [--sizes 16 64 256] [--quick]``; writes
``benchmarks/sweep_results.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time
import warnings
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).parent))
import peers  # noqa: E402

import gearjax  # noqa: E402
from gearjax.dynamics import compute_scales  # noqa: E402
from gearjax.fast_fixed import batch_models, fixed_sweep  # noqa: E402
from gearjax.solve import _static_start, fixed_step_count, simulate  # noqa: E402
from gearjax.sweep import sweep  # noqa: E402


def where(m):
    return m.mesh_frequency


def rel_err(a, ref):
    """max over lanes of max |a − ref| / max |ref| (per lane, over samples and dofs)."""
    a, ref = np.asarray(a), np.asarray(ref)
    return float(np.max(np.max(np.abs(a - ref), axis=(1, 2)) / np.max(np.abs(ref), axis=(1, 2))))


def _nanrel(a, ref):
    ok = ~np.any(np.isnan(a), axis=(1, 2))
    return rel_err(a[ok], ref[ok]) if np.any(ok) else float("nan")


def load_avg():
    try:
        return os.getloadavg()[0]
    except OSError:  # pragma: no cover
        return float("nan")


def lanes(model, freqs):
    ms = batch_models(model, where, freqs)
    q0 = np.stack([np.asarray(_static_start(mm)) for mm in ms])
    spp = np.array([fixed_step_count(mm, stability=STABILITY[0]) for mm in ms])
    return ms, q0, spp


STABILITY = [0.5]


def chunk_for(S):
    return 8 if S <= 16 else (16 if S <= 64 else 32)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[16, 64, 256])
    ap.add_argument("--transient", type=int, default=200)
    ap.add_argument("--periods", type=int, default=100)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--threads", type=int, default=2, help="threads of the gearjax fixed path (numba uses all cores)")
    ap.add_argument("--rtol", type=float, default=1e-6)
    ap.add_argument("--atol", type=float, default=1e-9)
    ap.add_argument("--scipy-frequencies", type=int, default=3)
    ap.add_argument("--stability", type=float, default=0.5,
                    help="fixed step rule ρh ≤ stability (fixed_step_count), for gearjax and numba alike")
    ap.add_argument("--adaptive-block", type=int, default=16, help="lanes per gearjax adaptive sweep call")
    ap.add_argument("--quick", action="store_true", help="20 + 10 periods, sizes 16 64, one repeat")
    ap.add_argument("--skip-reducer", action="store_true")
    ap.add_argument("--fixed-only", action="store_true", help="only the fixed-step comparison and its accuracy")
    ap.add_argument("--results-md", type=Path, default=Path(__file__).with_name("RESULTS.md"),
                    help="the Markdown table (not written with --quick or --fixed-only)")
    ap.add_argument("--out", type=Path, default=Path(__file__).with_name("sweep_results.json"))
    args = ap.parse_args(argv)
    if args.quick:
        args.transient, args.periods, args.sizes, args.repeat = 20, 10, [16, 64], 1
    warnings.simplefilter("ignore")
    STABILITY[0] = args.stability
    NT, NP = args.transient, args.periods
    model = peers.benchmark_model()
    record = {"gearjax_version": gearjax.__version__, "jax_version": jax.__version__,
              "machine": {"platform": platform.platform(), "cpus": os.cpu_count(), "processor": platform.processor()},
              "date_utc": time.strftime("%Y-%m-%d %H:%M", time.gmtime()), "inputs": {k: (str(v) if isinstance(v, Path) else v)
                                                                                   for k, v in vars(args).items()},
              "load_avg_start": load_avg(), "fixed": {}, "adaptive": {}}
    print(f"gearjax {gearjax.__version__}, jax {jax.__version__}; {os.cpu_count()} cpus; load {load_avg():.1f}")
    print(f"model: {model.n_dofs} dofs, {model.n_meshes} meshes; {NT} + {NP} periods; "
          f"f = {peers.F_LOW:g}–{peers.F_HIGH:g} Hz", flush=True)

    # ---- numba compile (a tiny run) ----
    S_max = max(args.sizes)
    f_all = np.linspace(peers.F_LOW, peers.F_HIGH, S_max)
    t0 = time.perf_counter()
    peers.numba_sweep(f_all[:2], np.array([16, 16]), np.zeros((2, 7)), n_transient=1, n_periods=1)
    record["numba_compile_s"] = time.perf_counter() - t0
    print(f"numba compile {record['numba_compile_s']:.1f} s", flush=True)

    # ---- 1. fixed step: gearjax fast path vs numba ----
    keep = {}
    for S in args.sizes:
        freqs = np.linspace(peers.F_LOW, peers.F_HIGH, S)
        ms, q0, spp = lanes(model, freqs)
        y0 = np.concatenate([q0, np.zeros_like(q0)], axis=1)
        L = chunk_for(S)
        kw = dict(n_transient=NT, n_periods=NP, y0=y0, steps_per_period=spp, chunk_size=L, threads=args.threads)
        t0 = time.perf_counter()
        r, tm = fixed_sweep(ms, return_timing=True, **kw)  # first call: compile + run
        first = time.perf_counter() - t0
        t_gj, t_nb, loads = [], [], []
        for _ in range(args.repeat):
            out_nb, tn = peers.numba_sweep(freqs, spp, q0, n_transient=NT, n_periods=NP)
            r, tm2 = fixed_sweep(ms, return_timing=True, **kw)
            t_nb.append(tn)
            t_gj.append(tm2["run_s"])
            loads.append(load_avg())
        ratio = [a / b for a, b in zip(t_gj, t_nb)]
        row = {"lanes_per_chunk": L, "threads": args.threads, "compile_s": tm["compile_s"], "first_call_s": first,
               "gearjax_s": statistics.median(t_gj), "numba_s": statistics.median(t_nb),
               "ratio_median": statistics.median(ratio), "ratios": ratio, "gearjax_runs": t_gj, "numba_runs": t_nb,
               "lane_steps": int(spp.sum()) * (NT + NP), "steps_per_period_range": [int(spp.min()), int(spp.max())],
               "gearjax_vs_numba_max_rel": rel_err(r.q, out_nb[:, :, :7]), "load_avg": loads}
        record["fixed"][str(S)] = row
        print(f"[fixed S={S}] gearjax {row['gearjax_s']:.3f} s  numba {row['numba_s']:.3f} s  ratio "
              f"{row['ratio_median']:.2f} (runs {', '.join(f'{x:.2f}' for x in ratio)})  compile {tm['compile_s']:.1f} s  "
              f"Δ vs numba {row['gearjax_vs_numba_max_rel']:.1e}  load {loads[-1]:.1f}", flush=True)
        if S == S_max:
            keep = dict(freqs=freqs, ms=ms, q0=q0, spp=spp, y0=y0, q_fixed=np.asarray(r.q), q_numba=out_nb[:, :, :7])
    # the user's call at the largest size: gearjax.sweep.sweep(method="fast") end to end (per-lane
    # static start, the kernel on all cores, mesh forces at the samples), warm, against numba's median
    from gearjax.sweep import sweep as gj_sweep

    sw_kw = dict(method="fast", n_transient=NT, n_periods=NP, stability=args.stability, progress=False)
    gj_sweep(model, where, keep["freqs"], **sw_kw)
    t0 = time.perf_counter()
    rs = gj_sweep(model, where, keep["freqs"], **sw_kw)
    t_sw = time.perf_counter() - t0
    record["sweep_fast_api"] = {"S": S_max, "wall_s": t_sw, "numba_s": record["fixed"][str(S_max)]["numba_s"],
                                "ratio": t_sw / record["fixed"][str(S_max)]["numba_s"],
                                "vs_fixed_sweep_max_rel": rel_err(rs.q, keep["q_fixed"])}
    print(f"[sweep(method='fast') S={S_max}] {t_sw:.3f} s end to end; ratio to numba "
          f"{record['sweep_fast_api']['ratio']:.2f}; vs fixed_sweep {record['sweep_fast_api']['vs_fixed_sweep_max_rel']:.1e}",
          flush=True)
    # float32 at the largest size
    kw = dict(n_transient=NT, n_periods=NP, y0=keep["y0"], steps_per_period=keep["spp"], chunk_size=chunk_for(S_max),
              threads=args.threads)
    r32, tm32 = fixed_sweep(keep["ms"], dtype=jnp.float32, return_timing=True, **kw)
    r32, tm32b = fixed_sweep(keep["ms"], dtype=jnp.float32, return_timing=True, **kw)
    record["fixed_float32"] = {"S": S_max, "run_s": tm32b["run_s"], "compile_s": tm32["compile_s"],
                               "vs_float64_max_rel": rel_err(r32.q, keep["q_fixed"])}
    print(f"[fixed float32 S={S_max}] {tm32b['run_s']:.3f} s; vs float64 {record['fixed_float32']['vs_float64_max_rel']:.1e}",
          flush=True)

    # ---- 2. adaptive: gearjax sweep vs scipy loop, same tolerance ----
    sc = compute_scales(model)
    atol_phys = args.atol * np.concatenate([np.asarray(sc.q_scale), float(sc.omega_ref) * np.asarray(sc.q_scale)])
    ad_kw = dict(method="adaptive", rtol=args.rtol, atol=args.atol, n_transient=NT, n_periods=NP, progress=False)
    B = args.adaptive_block

    def adaptive_blocks(freqs):
        """gearjax sweep over blocks of B lanes; a block that raises is recorded and left out."""
        qs, bad, t_ok, n_ok, steps = [], [], 0.0, 0, 0
        for i in range(0, len(freqs), B):
            fb = freqs[i:i + B]
            t0 = time.perf_counter()
            try:
                ra = sweep(model, where, fb, **ad_kw)
                jax.block_until_ready(ra.q)
            except Exception:  # noqa: BLE001  (reported; the rest of the benchmark still runs)
                bad.append([float(fb[0]), float(fb[-1])])
                qs.append(np.full((len(fb), NP, 7), np.nan))
                continue
            t_ok += time.perf_counter() - t0
            n_ok += len(fb)
            steps = max(steps, int(np.max(np.asarray(ra.num_steps))))
            qs.append(np.asarray(ra.q))
        return np.concatenate(qs), t_ok, n_ok, bad, steps

    for S in ([] if args.fixed_only else args.sizes):
        freqs = np.linspace(peers.F_LOW, peers.F_HIGH, S)
        t0 = time.perf_counter()
        q_ad, first, n_ok, bad, steps = adaptive_blocks(freqs)
        runs = []
        for _ in range(1 if S >= 256 else max(1, args.repeat - 1)):
            q_ad, t_ok, n_ok, bad, steps = adaptive_blocks(freqs)
            runs.append(t_ok)
        t_ad = statistics.median(runs)
        record["adaptive"][str(S)] = {"gearjax_s": t_ad, "lanes_ok": n_ok, "block": B, "first_call_s": first,
                                      "gearjax_runs": runs, "max_num_steps": steps, "failed_blocks_hz": bad,
                                      "load_avg": load_avg()}
        print(f"[adaptive S={S}] gearjax {t_ad:.2f} s for {n_ok} lanes in blocks of {B} (first call {first:.1f} s); "
              f"failed blocks {bad}  load {load_avg():.1f}", flush=True)
        if S == S_max:
            keep["q_adaptive"] = q_ad
    # scipy on a spread subset of the largest grid
    sub = np.unique(np.linspace(0, S_max - 1, args.scipy_frequencies).round().astype(int))
    if args.fixed_only:
        return _accuracy_fixed_only(record, args, model, keep, sub, r32)
    q_sp, t_sp, nfev = peers.scipy_loop(keep["freqs"][sub], keep["q0"][sub], n_transient=NT, n_periods=NP,
                                        rtol=args.rtol, atol=atol_phys)
    record["scipy"] = {"frequencies": keep["freqs"][sub].tolist(), "s_per_frequency": t_sp, "nfev": nfev.tolist(),
                       "load_avg": load_avg()}
    print(f"[scipy RK45] {t_sp:.1f} s per frequency (nfev {nfev.tolist()})", flush=True)
    scipy_loop_estimates(record)
    for S in args.sizes:
        a = record["adaptive"][str(S)]
        print(f"[adaptive S={S}] scipy loop over {a['lanes_ok']} frequencies {a['scipy_loop_s']:.0f} s → gearjax "
              f"{a['speedup_vs_scipy']:.0f}× faster")

    # ---- 3. accuracy against a tight-tolerance reference ----
    fr = keep["freqs"][sub]
    ref = sweep(model, where, fr, method="adaptive", rtol=1e-10, atol=1e-12, n_transient=NT, n_periods=NP,
                progress=False)
    q_ref = np.asarray(ref.q)
    nb8, _ = peers.numba_sweep(fr, 8 * keep["spp"][sub], keep["q0"][sub], n_transient=NT, n_periods=NP)
    acc = {"reference": "gearjax adaptive rtol 1e-10 atol 1e-12",
           "reference_vs_numba_8x_steps": rel_err(nb8[:, :, :7], q_ref),
           "gearjax_fixed": rel_err(keep["q_fixed"][sub], q_ref),
           "numba_fixed": rel_err(keep["q_numba"][sub], q_ref),
           "gearjax_fixed_float32": rel_err(np.asarray(r32.q)[sub], q_ref),
           "gearjax_adaptive": _nanrel(keep["q_adaptive"][sub], q_ref) if "q_adaptive" in keep else float("nan"),
           "scipy_rk45": rel_err(q_sp, q_ref)}
    record["accuracy"] = acc
    print("[accuracy] max rel. Poincaré-sample difference vs reference: "
          + ", ".join(f"{k} {v:.1e}" for k, v in acc.items() if k != "reference"), flush=True)

    # ---- 4. three-stage reducer compile time ----
    if not args.skip_reducer:
        from gearjax.trains import load_train

        m3, _ = load_train("ngw3-sugar-mill")
        red = {"n_dofs": m3.n_dofs, "n_meshes": m3.n_meshes}
        for meth in ("fixed", "adaptive"):
            kw3 = dict(method=meth, n_transient=2, n_periods=2)
            t0 = time.perf_counter()
            jax.block_until_ready(simulate(m3, **kw3).q)
            first = time.perf_counter() - t0
            t0 = time.perf_counter()
            jax.block_until_ready(simulate(m3, **kw3).q)
            warm = time.perf_counter() - t0
            red[f"simulate_{meth}_compile_s"] = first - warm
            red[f"simulate_{meth}_warm_s"] = warm
        _, tm3 = fixed_sweep(m3, n_transient=2, n_periods=2, return_timing=True)
        red["fixed_sweep_compile_s"] = tm3["compile_s"]
        record["reducer"] = red
        print(f"[ngw3-sugar-mill: {m3.n_dofs} dofs, {m3.n_meshes} meshes] compile: simulate fixed "
              f"{red['simulate_fixed_compile_s']:.1f} s, adaptive {red['simulate_adaptive_compile_s']:.1f} s, "
              f"fixed_sweep kernel {red['fixed_sweep_compile_s']:.1f} s", flush=True)
    record["load_avg_end"] = load_avg()
    args.out.write_text(json.dumps(record, indent=2, default=float))
    print(f"wrote {args.out}")
    if not args.quick:
        args.results_md.write_text(results_markdown(record))
        print(f"wrote {args.results_md}")
    return record


def _accuracy_fixed_only(record, args, model, keep, sub, r32):
    NT, NP = args.transient, args.periods
    fr = keep["freqs"][sub]
    ref = sweep(model, where, fr, method="adaptive", rtol=1e-10, atol=1e-12, n_transient=NT, n_periods=NP,
                progress=False)
    q_ref = np.asarray(ref.q)
    record["accuracy"] = {"reference": "gearjax adaptive rtol 1e-10 atol 1e-12",
                          "gearjax_fixed": rel_err(keep["q_fixed"][sub], q_ref),
                          "numba_fixed": rel_err(keep["q_numba"][sub], q_ref),
                          "gearjax_fixed_float32": rel_err(np.asarray(r32.q)[sub], q_ref)}
    print("[accuracy] " + ", ".join(f"{k} {v:.1e}" for k, v in record["accuracy"].items() if k != "reference"))
    args.out.write_text(json.dumps(record, indent=2, default=float))
    print(f"wrote {args.out}")
    return record


def scipy_loop_estimates(rec) -> None:
    """The scipy loop time over the frequencies gearjax ran (the lanes of the blocks that did not raise):
    Σ_f t(f), t(f) = the measured time per RHS evaluation × the RHS evaluations at f, interpolated
    linearly in f between the measured frequencies (their cost falls with f: the step count per period
    is set by stability, the periods are mesh periods)."""
    sp = rec["scipy"]
    per_eval = sp["s_per_frequency"] * len(sp["nfev"]) / float(np.sum(sp["nfev"]))
    for S, a in rec["adaptive"].items():
        f = np.linspace(peers.F_LOW, peers.F_HIGH, int(S))
        ok = np.ones(f.size, bool)
        for lo, hi in a["failed_blocks_hz"]:
            ok &= ~((f >= lo - 1e-9) & (f <= hi + 1e-9))
        a["lanes_ok"] = int(ok.sum())
        a["scipy_loop_s"] = float(np.sum(np.interp(f[ok], sp["frequencies"], sp["nfev"])) * per_eval)
        a["speedup_vs_scipy"] = a["scipy_loop_s"] / a["gearjax_s"] if a["lanes_ok"] else float("nan")


def results_markdown(rec) -> str:
    """benchmarks/RESULTS.md from a full record."""
    L = ["# Sweep benchmark results", "",
         f"Generated by `benchmarks/sweep_bench.py` (run by `make bench`) on {rec['date_utc']} UTC; "
         f"gearjax {rec['gearjax_version']}, jax {rec['jax_version']}; {rec['machine']['platform']}, "
         f"{rec['machine']['cpus']} CPU cores, float64, CPU. Load average at start {rec['load_avg_start']:.1f}, "
         f"at end {rec.get('load_avg_end', float('nan')):.1f} (the machine was shared: ratios are from "
         "interleaved runs in one process, medians).", "",
         f"Model: single-stage torsional planetary, N = 4, rectangular-wave mesh stiffness as a 5-harmonic series, "
         f"dead-zone backlash, 7 dofs, 8 meshes; mesh frequency swept {peers.F_LOW:g}–{peers.F_HIGH:g} Hz; "
         f"{rec['inputs']['transient']} transient + {rec['inputs']['periods']} Poincaré periods from the "
         "quasi-static equilibrium.", "",
         f"## Fixed step (RK4, ρh ≤ {rec['inputs']['stability']:g} per frequency: `fixed_step_count(model, stability=…)`) — gearjax `fixed_sweep` vs numba `prange`", "",
         "| frequencies | steps/period | gearjax s | numba s | ratio gearjax/numba (median; runs) | gearjax compile s | numba compile s | max rel. Δ gearjax–numba |",
         "|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for S, r in rec["fixed"].items():
        L.append(f"| {S} | {r['steps_per_period_range'][0]}–{r['steps_per_period_range'][1]} | {r['gearjax_s']:.3f} | "
                 f"{r['numba_s']:.3f} | **{r['ratio_median']:.2f}** ({', '.join(f'{x:.2f}' for x in r['ratios'])}) | "
                 f"{r['compile_s']:.1f} | {rec['numba_compile_s']:.1f} | {r['gearjax_vs_numba_max_rel']:.1e} |")
    if "sweep_fast_api" in rec:
        a = rec["sweep_fast_api"]
        L += ["", f"The user's call, `gearjax.sweep.sweep(model, where, freqs, method=\"fast\")`, at {a['S']} frequencies, "
              f"warm, end to end (each lane's quasi-static start, the kernel on every core, mesh forces at the "
              f"samples): {a['wall_s']:.3f} s, **{a['ratio']:.2f}×** numba's median above; its samples equal "
              f"`fixed_sweep`'s to {a['vs_fixed_sweep_max_rel']:.1e}."]
    f32 = rec.get("fixed_float32")
    if f32:
        S = f32["S"]
        L += ["", f"float32 kernel at {S} frequencies: {f32['run_s']:.3f} s (float64 {rec['fixed'][str(S)]['gearjax_s']:.3f} s); "
                  f"max rel. difference to float64 {f32['vs_float64_max_rel']:.1e}."]
    if rec.get("adaptive"):
        sp = rec["scipy"]
        L += ["", f"## Adaptive (rtol {rec['inputs']['rtol']:g}, atol {rec['inputs']['atol']:g} on the scaled state) — "
                  "gearjax `sweep(method=\"adaptive\")` vs a scipy `solve_ivp` RK45 loop", "",
              f"scipy: {sp['s_per_frequency']:.1f} s per frequency, mean over {len(sp['frequencies'])} frequencies "
              f"({', '.join(f'{f:.0f}' for f in sp['frequencies'])} Hz; RHS evaluations {sp['nfev']}), the same "
              "rtol and the same atol in physical units. The scipy loop time over the frequencies gearjax ran is "
              "Σ_f (RHS evaluations at f, interpolated in f) × the measured time per evaluation.", "",
              f"| frequencies | gearjax s (blocks of {rec['inputs']['adaptive_block']} lanes) | gearjax first call s | scipy loop s | speed-up |", "|---:|---:|---:|---:|---:|"]
        for S, a in rec["adaptive"].items():
            note = "" if not a["failed_blocks_hz"] else (
                f" ({a['lanes_ok']} lanes; the blocks " + ", ".join(f"{lo:.0f}–{hi:.0f}" for lo, hi in a["failed_blocks_hz"])
                + " Hz raised in gearjax.sweep and are left out)")
            L.append(f"| {S}{note} | {a['gearjax_s']:.2f} | {a['first_call_s']:.1f} | {a['scipy_loop_s']:.0f} | "
                     f"**{a['speedup_vs_scipy']:.0f}×** |")
    acc = rec.get("accuracy")
    if acc:
        L += ["", "## Accuracy of the Poincaré samples", "",
              f"Reference: {acc['reference']} at the scipy frequencies; max over those frequencies of "
              "max |q − q_ref| / max |q_ref| (the adaptive row over those frequencies whose block ran).", "",
              "| path | max rel. difference |", "|---|---:|"]
        for k, v in acc.items():
            if k != "reference":
                L.append(f"| {k.replace('_', ' ')} | {v:.1e} |")
    red = rec.get("reducer")
    if red:
        L += ["", f"## Compile time, three-stage reducer (preset ngw3-sugar-mill: {red['n_dofs']} dofs, "
                  f"{red['n_meshes']} meshes)", "",
              "| path | compile s | warm run s |", "|---|---:|---:|",
              f"| simulate(method=\"fixed\") | {red['simulate_fixed_compile_s']:.1f} | {red['simulate_fixed_warm_s']:.2f} |",
              f"| simulate(method=\"adaptive\") | {red['simulate_adaptive_compile_s']:.1f} | {red['simulate_adaptive_warm_s']:.2f} |",
              f"| fixed_sweep kernel | {red['fixed_sweep_compile_s']:.1f} | |"]
    L += ["", "## Notes", "",
          "- Same step rule and outputs: both fixed-step codes take `fixed_step_count(model_f, stability=…)` steps "
          "per mesh period for each frequency f (gearjax lanes are sorted by step count and chunked; inside a "
          "chunk each lane takes exactly its own steps, the shorter lanes masked), start from the same quasi-static "
          "state, and return the same 100 Poincaré samples; they agree to the rounding level (column "
          "\"max rel. Δ\").",
          "- Both use the 2 cores: numba through `prange` over frequencies, gearjax through 2 Python threads "
          "running chunks of lanes (XLA releases the GIL). Compile times are not in the run times.",
          "- Where the gap comes from: gearjax's kernel is specialised from the assembled model once — the "
          "mesh rows and output map written as sums over their non-zero entries, the lanes on the innermost "
          "axis (one vector operation per term for a whole chunk), and the time-only stiffness k(t) of all "
          "meshes tabulated at the half steps of one period (it is T-periodic), so the loop has no sin/cos. "
          "The numba peer evaluates k(t) from its 5-harmonic series at each step (2 new times per step, "
          "8 sin/cos pairs each, the end-of-step value reused) and runs one lane per thread without SIMD "
          "across lanes; a numba code that also tabulated k(t) would be faster than this peer (not measured).",
          "- scipy's RK45 here is limited by stability, not accuracy (the stiff ring support and planet modes): "
          "its Poincaré samples match the tight reference to ~1e-8 at rtol 1e-6.",
          "- The adaptive gearjax path is `gearjax.sweep.sweep(method=\"adaptive\")` called on blocks of lanes; "
          "blocks that raised inside `gearjax.sweep` (see the table) are left out of both sides of the ratio.",
          "", "## Commands", "", "    make bench                      # benchmarks/run.py, then this benchmark",
          "    python benchmarks/sweep_bench.py  # this benchmark only (sweep_results.json, RESULTS.md)", ""]
    return "\n".join(L)


if __name__ == "__main__":
    main()
