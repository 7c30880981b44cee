"""Solver benchmarks: ratios against a baseline run in the same process.

Model: the 24/30/84-tooth single stage of ``examples/single_stage.py`` (translational–torsional,
N = 3, energy-method stiffness with 5 harmonics, 5 % mesh damping). Each case integrates
``--transient`` mesh periods and keeps ``--periods`` (Poincaré samples). Reported:

- JIT compile time of each path (first call minus a warm call);
- wall time per frequency of: a Python loop of adaptive Tsit5 runs (the baseline, the usual
  research script), a Python loop of fixed-step RK4 runs, and one ``jit(vmap)`` fixed-step sweep
  over all frequencies (lanes need equal step counts, so the sweep scales the mesh excitation at a
  fixed steps-per-period);
- ratios baseline / case (> 1 is faster) and the agreement of the Poincaré samples between paths.

Run: ``make bench`` or ``python benchmarks/run.py [--frequencies 16]``; writes
``benchmarks/results.json`` with the inputs, the gearjax version and the machine. It then runs the
frequency-sweep benchmark against the numba and scipy peers (``benchmarks/sweep_bench.py``, results
in ``benchmarks/sweep_results.json`` and ``benchmarks/RESULTS.md``); ``--no-sweep`` skips it,
``--sweep-args "--quick"`` passes arguments to it.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import sys
import time
import warnings
from pathlib import Path

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

import gearjax
from gearjax import builders, solve


def build_model():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return builders.planetary_stage_from_geometry(
            z_sun=24, z_planet=30, z_ring=84, module=3e-3, face_width=0.03, n_planets=3,
            input_speed=3000 * 2 * math.pi / 60, input_torque=200.0, damping_ratio=0.05,
        )


def with_speed_factor(model, s):
    """Scale every excitation frequency (mesh, TE, load) by ``s`` (no gyroscopic terms here)."""
    return eqx.tree_at(lambda m: (m.mesh_frequency, m.te_freq, m.load_freq), model,
                       (model.mesh_frequency * s, model.te_freq * s, model.load_freq * s))


def timed(fn, *args, repeat=1):
    t0 = time.perf_counter()
    out = fn(*args)
    jax.block_until_ready(out)
    first = time.perf_counter() - t0
    best = math.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn(*args)
        jax.block_until_ready(out)
        best = min(best, time.perf_counter() - t0)
    return out, first, best


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frequencies", type=int, default=8)
    ap.add_argument("--transient", type=int, default=100)
    ap.add_argument("--periods", type=int, default=20)
    ap.add_argument("--out", type=Path, default=Path(__file__).with_name("results.json"))
    ap.add_argument("--no-sweep", action="store_true", help="skip the sweep benchmark against numba/scipy")
    ap.add_argument("--sweep-args", default="", help="arguments for benchmarks/sweep_bench.py")
    args = ap.parse_args(argv)
    model, info = build_model()
    factors = np.linspace(0.5, 1.5, args.frequencies)
    base_period = 1.0 / info.mesh_frequency
    common = dict(n_periods=args.periods, n_transient=args.transient, saveat="poincare")
    spp = int(solve.fixed_step_count(model, period=base_period / factors.min()))

    def adaptive(s):
        m = with_speed_factor(model, s)
        return solve.simulate(m, period=base_period / s, method="adaptive", rtol=1e-8, atol=1e-10, **common).q

    def fixed(s):
        m = with_speed_factor(model, s)
        return solve.simulate(m, period=base_period / s, method="fixed", steps_per_period=spp, **common).q

    @jax.jit
    def sweep(ss):
        def lane(s):
            m = with_speed_factor(model, s)
            r = solve.simulate(m, period=base_period / s, method="fixed", steps_per_period=spp,
                               check=False, **common)
            return r.q, r.status
        return jax.vmap(lane)(ss)

    rows = {}
    q_ad, first_ad, _ = timed(adaptive, float(factors[0]))
    t0 = time.perf_counter()
    qs_ad = [np.asarray(adaptive(float(s))) for s in factors]
    rows["adaptive Tsit5, loop"] = {"s_per_frequency": (time.perf_counter() - t0) / len(factors),
                                   "first_call_s": first_ad}
    _, first_fx, _ = timed(fixed, float(factors[0]))
    t0 = time.perf_counter()
    qs_fx = [np.asarray(fixed(float(s))) for s in factors]
    rows["fixed RK4, loop"] = {"s_per_frequency": (time.perf_counter() - t0) / len(factors), "first_call_s": first_fx}
    (q_sw, status), first_sw, best_sw = timed(sweep, jnp.asarray(factors), repeat=1)
    rows["fixed RK4, jit(vmap) sweep"] = {"s_per_frequency": best_sw / len(factors), "first_call_s": first_sw}
    if np.any(np.asarray(status) != 0):
        print(f"failed lanes at speed factors {factors[np.asarray(status) != 0]}", file=sys.stderr)
    base = rows["adaptive Tsit5, loop"]["s_per_frequency"]
    for r in rows.values():
        r["speedup_vs_baseline"] = base / r["s_per_frequency"]
    scale = max(float(np.max(np.abs(q))) for q in qs_ad)
    agree = {
        "fixed_vs_adaptive_max_rel": max(float(np.max(np.abs(a - b))) for a, b in zip(qs_ad, qs_fx)) / scale,
        "sweep_vs_loop_max_rel": float(np.max(np.abs(np.asarray(q_sw) - np.stack(qs_fx)))) / scale,
    }
    print(f"model: {model.n_dofs} dofs, {model.n_meshes} meshes; {len(factors)} frequencies; "
          f"{args.transient} + {args.periods} periods; fixed path {spp} steps/period")
    print(f"{'case':<30}{'s/frequency':>12}{'speed-up':>10}{'first call s':>14}")
    for name, r in rows.items():
        print(f"{name:<30}{r['s_per_frequency']:>12.4f}{r['speedup_vs_baseline']:>10.2f}{r['first_call_s']:>14.2f}")
    print(f"agreement (max |Δq| / max |q|): fixed vs adaptive {agree['fixed_vs_adaptive_max_rel']:.2e}, "
          f"sweep vs loop {agree['sweep_vs_loop_max_rel']:.2e}")
    record = {"gearjax_version": gearjax.__version__, "jax_version": jax.__version__,
              "machine": {"platform": platform.platform(), "cpus": os.cpu_count(),
                          "device": str(jax.devices()[0])},
              "inputs": vars(args) | {"out": str(args.out), "steps_per_period": spp},
              "results": rows, "agreement": agree}
    record["inputs"].pop("sweep_args", None)
    record["inputs"].pop("no_sweep", None)
    args.out.write_text(json.dumps(record, indent=2))
    print(f"wrote {args.out}")
    if not args.no_sweep:
        import shlex

        sys.path.insert(0, str(Path(__file__).parent))
        import sweep_bench

        print("\n--- frequency sweep against numba and scipy (benchmarks/sweep_bench.py) ---", flush=True)
        sweep_bench.main(shlex.split(args.sweep_args))


if __name__ == "__main__":
    main()
