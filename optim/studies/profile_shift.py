"""Study (b): profile shifts of stage I of the three-stage sugar-mill reducer (Sun, Wu, Yan & Zhao,
Table 1; preset ``ngw3-sugar-mill``) under the constraints of :mod:`optim.profile_shift`.

    python -m optim.studies.profile_shift [--objective load-sharing|fluctuation] [--steps N]
                                          [--learning-rate LR] [--out DIR] [--no-plot] [--json]

Variables: the sun and planet profile-shift coefficients (x_s, x_p), each bounded between its
undercut limit and 1 by a sigmoid reparameterisation; the ring's x_r follows from the coaxial
condition in closed form (:func:`gearjax.geometry.coaxial_ring_profile_shift`), so the sun–planet
and ring–planet operating centre distances are equal by construction. Contact ratio ≥ 1.2, tip
thickness ≥ 0.25 m, interference, trochoid and neighbour conditions enter as a smooth exterior
penalty with a safety margin (:meth:`optim.profile_shift.StageShiftDesign.penalty`).

Objectives:

- ``load-sharing`` (default, 8 steps): the smooth instantaneous load-sharing coefficient K (Sun, Wu, Yan & Zhao eq 1)
  of the sun–planet meshes over the period-1 steady state of :func:`gearjax.solve.simulate` (fixed
  RK4 step; a 20-period transient and one Newton-shooting step onto the periodic orbit, where an
  800-period transient was needed to come below the periodic gradient's warning threshold;
  default gradient options: periodic-orbit sensitivity), the gradient taken through
  the solver, the energy-method stiffness and the involute geometry;
- ``fluctuation`` (40 steps, a second or so each): the RMS mesh-stiffness fluctuation over the mean
  of both meshes, from the exact energy-method Fourier coefficients (Parseval). Lowering it does
  not by itself lower K: the instantaneous K also reads the planets' out-of-phase stiffness and the
  pin-hole error's share, which depend on the mean stiffness too.

Either way the dynamic load sharing of the stage (translational model with the floating carrier
of the preset by default, with the 20 µm pin-hole error on planet 1 that the package assumes for
this reducer — the paper states none) is
simulated at the start and at the optimum and reported; the optimiser is optax Adam (Kingma & Ba
2015). At the end every constraint is re-checked by the geometry module itself
(:func:`gearjax.geometry.check_planetary_stage` through
:meth:`~optim.profile_shift.StageShiftDesign.check`); the result is the best iterate that passes
that check. Writes ``profile_shift.json`` (inputs, gearjax version, history, start and optimum,
checked constraint values, load sharing before/after) and ``profile_shift.png``.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
import warnings
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import optax

import gearjax
from gearjax import analysis, config, solve
from optim.profile_shift import StageShiftDesign, to_physical, to_unconstrained

NAMES = ("x_sun", "x_planet")


def _simulate_share(design: StageShiftDesign, xs, xp, model_kw: dict, sim_kw: dict, steps_per_period: int):
    """(model, result, LoadSharing) of the stage at shifts (xs, xp)."""
    m, _ = design.model(xs, xp, **model_kw)
    r = solve.simulate(m, steps_per_period=steps_per_period, **sim_kw)
    return m, r, analysis.load_sharing(m, r.mesh_force, definition="instantaneous")


def run(*, objective: str = "load-sharing", steps: int | None = None, learning_rate: float = 0.03,
        penalty_weight: float = 1e3, model: str = "translational", errors: str = "assumed", n_harmonics: int = 5,
        n_transient: int = 20, shooting: int = 1, n_periods: int = 4, n_per_period: int = 16,
        out: str | Path | None = None, plot: bool = True, progress: bool = True) -> dict:
    """Run the study; returns the result document (also written to `out` when given)."""
    if objective not in ("fluctuation", "load-sharing"):
        raise ValueError(f"`objective` must be 'fluctuation' or 'load-sharing', got {objective!r}")
    if model not in ("torsional", "translational"):
        raise ValueError(f"`model` must be 'torsional' or 'translational', got {model!r}")
    steps = (40 if objective == "fluctuation" else 8) if steps is None else int(steps)
    if steps < 1:
        raise ValueError(f"`steps` must be ≥ 1, got {steps}")
    if not (math.isfinite(learning_rate) and learning_rate > 0):
        raise ValueError(f"`learning_rate` must be > 0, got {learning_rate}")
    t0 = time.perf_counter()
    cfg = config.load_preset("ngw3-sugar-mill")
    design = StageShiftDesign.from_config(cfg, "I")
    bounds = design.bounds
    x_start = design.file_shifts[:2]
    model_kw = {"errors": errors, "n_harmonics": n_harmonics, "model": model}
    sim_kw = {"method": "fixed", "n_transient": n_transient, "shooting": shooting, "n_periods": n_periods,
              "saveat": "dense", "n_per_period": n_per_period}
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*Sainsot.*")  # fit-range notes of the energy method (documented)
        m0, _ = design.model(*x_start, **model_kw)
    steps_per_period = solve.fixed_step_count(m0, n_per_period=n_per_period)

    def physical(z):
        return tuple(to_physical(z[i], *bounds[n]) for i, n in enumerate(NAMES))

    if objective == "fluctuation":
        def obj(x):
            return design.stiffness_fluctuation(x[0], x[1])
    else:
        def obj(x):
            return _simulate_share(design, x[0], x[1], model_kw, sim_kw, steps_per_period)[2].smooth_mean

    def total(z):
        x = physical(z)
        j = obj(x)
        p = design.penalty(x[0], x[1], penalty_weight)
        return j + p, (j, p)

    vg = jax.jit(jax.value_and_grad(total, has_aux=True))
    z = jnp.asarray([to_unconstrained(v, *bounds[n]) for v, n in zip(x_start, NAMES)])
    opt = optax.adam(learning_rate)
    state = opt.init(z)
    history = []
    for k in range(steps + 1):
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message=".*Sainsot.*")
            (tot, (j, p)), g = vg(z)
        x = tuple(float(v) for v in physical(z))
        gn = float(jnp.linalg.norm(g))
        if not (math.isfinite(float(tot)) and math.isfinite(gn)):
            raise FloatingPointError(f"objective or gradient not finite at step {k}, x = {x}")
        feas = design.feasible(*x)
        history.append({"step": k, "objective": float(j), "penalty": float(p), "total": float(tot),
                        "grad_norm": gn, "x_sun": x[0], "x_planet": x[1],
                        "x_ring": float(design.ring_shift(*x)), "feasible": feas})
        if progress:
            print(f"[profile-shift] step {k:3d}/{steps}  {objective} {float(j):.6f}  penalty {float(p):.2e}  "
                  f"|grad| {gn:.3e}  x_s={x[0]:.4f} x_p={x[1]:.4f} x_r={history[-1]['x_ring']:.4f}"
                  f"{'' if feas else '  (infeasible)'}", flush=True)
        if k == steps:
            break
        upd, state = opt.update(g, state, z)
        z = optax.apply_updates(z, upd)

    feasible = [h for h in history if h["feasible"]]
    if not feasible:
        raise RuntimeError("no iterate passed the geometry checks (the start should); see the history")
    best = min(feasible, key=lambda h: h["objective"])
    x_best = (best["x_sun"], best["x_planet"])
    # the final verification: every constraint through the geometry module itself
    checked_start = design.check(*x_start)
    checked = design.check(*x_best)
    constraints = {k: float(v) for k, v in design.constraints(*x_best).items()}

    # dynamic load sharing before / after (forward runs, concrete models)
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*Sainsot.*")
        shares = {}
        for tag, x in (("start", x_start), ("optimum", x_best)):
            _, r, ls = _simulate_share(design, *x, model_kw, sim_kw, steps_per_period)
            f = np.asarray(ls.forces)
            shares[tag] = {"mean": float(ls.mean), "max": float(ls.max), "smooth_mean": float(ls.smooth_mean),
                           "per_planet_peak_share": (f.max(axis=0) / f.mean()).tolist(),
                           "K_t": np.asarray(ls.curve).tolist(),
                           "t": np.asarray(r.ts).tolist(), "periodicity_error": float(r.periodicity_error),
                           "stiffness_fluctuation": float(design.stiffness_fluctuation(*x))}
    doc = {
        "study": "profile_shift (b)",
        "gearjax_version": gearjax.__version__,
        "inputs": {"preset": "ngw3-sugar-mill", "stage": "I", "objective": objective, "steps": steps,
                   "learning_rate": learning_rate, "optimizer": "optax.adam", "penalty_weight": penalty_weight,
                   "constraint_margin": design.margin, "min_contact_ratio": design.min_contact_ratio,
                   "min_tip_thickness_coef": design.min_tip_thickness_coef, "bounds": bounds,
                   "model": model_kw, "simulate": {**sim_kw, "steps_per_period": steps_per_period},
                   "file_shifts": design.file_shifts},
        "start": {"x": dict(zip(NAMES, x_start)), "x_ring_coaxial": checked_start["x_ring"],
                  "objective": history[0]["objective"]},
        "optimum": {"x": dict(zip(NAMES, x_best)), "x_ring": checked["x_ring"], "objective": best["objective"],
                    "step": best["step"]},
        "constraints_at_optimum": constraints,
        "geometry_check_at_optimum": checked,
        "load_sharing": shares,
        "history": history,
        "seconds": time.perf_counter() - t0,
    }
    print(f"[profile-shift] {objective}: {history[0]['objective']:.6f} → {best['objective']:.6f} "
          f"(x_s {x_start[0]:.4f} → {x_best[0]:.4f}, x_p {x_start[1]:.4f} → {x_best[1]:.4f}, "
          f"x_r {checked_start['x_ring']:.4f} → {checked['x_ring']:.4f})")
    print(f"[profile-shift] load-sharing coefficient K (Sun et al. eq 1), mean over the window: "
          f"{shares['start']['mean']:.5f} → {shares['optimum']['mean']:.5f}; max {shares['start']['max']:.5f} → "
          f"{shares['optimum']['max']:.5f}")
    print(f"[profile-shift] periodicity error of the window start (solve.simulate): start "
          f"{shares['start']['periodicity_error']:.1e}, optimum {shares['optimum']['periodicity_error']:.1e}")
    print(f"[profile-shift] geometry check at the optimum passed: ε_sp = {checked['contact_ratio_sun_planet']:.4f}, "
          f"ε_rp = {checked['contact_ratio_ring_planet']:.4f} (≥ {design.min_contact_ratio}), s_a/m = "
          + ", ".join(f"{k} {v:.3f}" for k, v in checked["tip_thickness_over_module"].items())
          + f" (≥ {design.min_tip_thickness_coef}), coaxial rel. diff {checked['coaxial_rel_diff']:.1e}")
    if out is not None:
        outp = Path(out)
        outp.mkdir(parents=True, exist_ok=True)
        (outp / "profile_shift.json").write_text(json.dumps(doc, indent=2, default=float))
        doc["files"] = [str(outp / "profile_shift.json")]
        if plot:
            doc["files"].append(str(_figure(outp / "profile_shift.png", doc)))
        print(f"[profile-shift] wrote {', '.join(doc['files'])}")
    return doc


def _figure(path: Path, doc: dict) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    hist = doc["history"]
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6))
    ax = axes[0]
    ax.plot([h["step"] for h in hist], [h["objective"] for h in hist], "o-", ms=3, label="objective")
    ax.set_xlabel("Adam step")
    ax.set_ylabel({"fluctuation": "RMS mesh-stiffness fluctuation / mean [-]",
                   "load-sharing": "smooth load-sharing coefficient K [-]"}[doc["inputs"]["objective"]])
    ax.set_title("Stage I profile shifts (sugar-mill reducer, Sun et al. Table 1)", fontsize=9)
    ax = axes[1]
    for tag, style in (("start", "-"), ("optimum", "--")):
        sh = doc["load_sharing"][tag]
        f = np.asarray(sh["per_planet_peak_share"])
        ax.plot(np.arange(1, len(f) + 1), f, "o" + style, label=f"{tag}: K mean {sh['mean']:.4f}")
    ax.axhline(1.0, color="k", lw=0.5)
    ax.set_xticks(np.arange(1, len(f) + 1))
    ax.set_xlabel("planet")
    ax.set_ylabel("peak sun–planet force / mean [-]")
    ax.set_title("Dynamic load sharing before and after (Sun et al. eq 1)", fontsize=9)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.02, 1.0))
    fig.tight_layout()
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return path


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m optim.studies.profile_shift", description=__doc__.split("\n\n")[0])
    ap.add_argument("--objective", choices=("fluctuation", "load-sharing"), default="load-sharing")
    ap.add_argument("--steps", type=int, default=None, help="Adam steps (default 40 fluctuation, 8 load-sharing)")
    ap.add_argument("--learning-rate", type=float, default=0.03)
    ap.add_argument("--model", choices=("torsional", "translational"), default="translational",
                    help="stage model of the dynamic runs (translational: floating carrier, as the paper)")
    ap.add_argument("--out", default="out/studies/profile_shift")
    ap.add_argument("--no-plot", action="store_true")
    ap.add_argument("--json", action="store_true", help="print the start/optimum summary as one JSON object")
    a = ap.parse_args(argv)
    try:
        doc = run(objective=a.objective, steps=a.steps, learning_rate=a.learning_rate, model=a.model, out=a.out,
                  plot=not a.no_plot, progress=not a.json)
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if a.json:
        print(json.dumps({"initial_objective": doc["start"]["objective"], "final_objective": doc["optimum"]["objective"],
                          "start": doc["start"]["x"], "optimum": doc["optimum"]["x"],
                          "load_sharing_mean": {k: v["mean"] for k, v in doc["load_sharing"].items()}}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
