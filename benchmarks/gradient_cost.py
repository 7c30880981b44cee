"""Cost of an exact gradient of a steady-state objective relative to the forward run, in one
process (the targets: ≤ 2.5× for one variable, ≤ 4× for ten).

Model: the small lumped three-planet stage of ``tests/test_gradients.py`` on radial bearings
(sun, ring, carrier), fixed-step RK4, ``--transient`` periods and ``--shooting`` Newton steps onto
the period-1 orbit (default 20 and 1: :class:`optim.problem.Problem`'s default run), then a
2-period dense window;
objective: the smooth dynamic load-sharing coefficient. Parameters (10): the three radial support
stiffnesses, the six mesh dampings and the input-torque scale. Timed (warm, best of `--repeat`):

- forward: ``jit(f)(θ)``;
- one variable, forward mode: ``jit(jvp(f))`` along e_1 (what :class:`optim.problem.Problem`
  uses for ≤ 2 variables);
- ten variables, reverse mode: ``jit(value_and_grad(f))``;
with the default ``transient_gradient="periodic"`` and, for reference, ``"full"``.

Run: ``python benchmarks/gradient_cost.py [--transient 20 --shooting 1]``; appends a table to
``benchmarks/RESULTS_optim.md`` and writes ``benchmarks/gradient_cost.json``.
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from pathlib import Path

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
sys.path.insert(0, str(ROOT))

from gearjax import analysis, solve  # noqa: E402


def build(transient: int, tg: str, shooting: int):
    from test_gradients import small_stage

    base = small_stage()
    lab = base.dof_labels
    dofs = [(lab.index(f"{b}.x"), lab.index(f"{b}.y")) for b in ("sun", "ring", "carrier")]
    theta0 = jnp.array([5e7, 2e8, 1e8] + list(np.asarray(base.meshes.damping)) + [1.0])
    scale = theta0

    def model_of(x):
        th = x * scale
        K = base.stiffness
        for (i, j), k in zip(dofs, th[:3]):
            K = K.at[i, i].add(k).at[j, j].add(k)
        return eqx.tree_at(lambda m: (m.stiffness, m.meshes.damping, m.loads.const), base,
                           (K, th[3:9], base.loads.const * th[9]))

    sp = solve.fixed_step_count(model_of(jnp.ones(10) * 1.5), n_per_period=8)

    def f(x):
        m = model_of(x)
        r = solve.simulate(m, method="fixed", n_transient=transient, n_periods=2, saveat="dense", n_per_period=8,
                           steps_per_period=sp, transient_gradient=tg, shooting=shooting, check=False)
        return analysis.load_sharing(m, r.mesh_force, temperature=0.01).smooth_mean

    return f, jnp.ones(10)


def timeit(fn, x, repeat):
    jax.block_until_ready(fn(x))
    best = np.inf
    for _ in range(repeat):
        t = time.perf_counter()
        jax.block_until_ready(fn(x))
        best = min(best, time.perf_counter() - t)
    return best


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--transient", type=int, default=20)
    ap.add_argument("--shooting", type=int, default=1, help="Newton-shooting steps after the transient (0: none)")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--full", action="store_true", help="also time transient_gradient='full'")
    a = ap.parse_args(argv)
    rows = []
    for tg in ("periodic",) + (("full",) if a.full else ()):
        f, x = build(a.transient, tg, a.shooting if tg != "full" else 0)
        e1 = jnp.zeros(10).at[0].set(1.0)
        fwd = jax.jit(f)
        jvp1 = jax.jit(lambda xx: jax.jvp(f, (xx,), (e1,)))
        rev10 = jax.jit(jax.value_and_grad(f))
        t0 = timeit(fwd, x, a.repeat)
        t1 = timeit(jvp1, x, a.repeat)
        t10 = timeit(rev10, x, a.repeat)
        rows.append({"transient_gradient": tg, "forward_s": t0, "one_var_forward_mode_s": t1,
                     "ten_var_reverse_mode_s": t10, "ratio_one": t1 / t0, "ratio_ten": t10 / t0})
        print(rows[-1], flush=True)
    doc = {"transient_periods": a.transient, "shooting": a.shooting, "window_periods": 2, "machine": platform.processor() or platform.machine(),
           "jax": jax.__version__, "rows": rows}
    (ROOT / "benchmarks" / "gradient_cost.json").write_text(json.dumps(doc, indent=2))
    lines = ["", f"## Gradient cost (`python benchmarks/gradient_cost.py --transient {a.transient} --shooting "
                 f"{a.shooting}`: transient {a.transient} + {a.shooting} shooting step(s) + window 2 periods, "
                 f"{doc['machine']}, CPU)", "",
             "| transient_gradient | forward [s] | 1 var, forward mode [s] | ratio | 10 vars, reverse mode [s] | ratio |",
             "|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['transient_gradient']} | {r['forward_s']:.4f} | {r['one_var_forward_mode_s']:.4f} | "
                     f"{r['ratio_one']:.2f} | {r['ten_var_reverse_mode_s']:.4f} | {r['ratio_ten']:.2f} |")
    if a.full and a.shooting:
        lines += ["", "The \"full\" row runs without the shooting step (simulate refuses shooting with "
                      "transient_gradient='full')."]
    with open(ROOT / "benchmarks" / "RESULTS_optim.md", "a") as fh:
        fh.write("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
