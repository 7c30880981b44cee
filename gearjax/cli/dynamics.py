"""``gearjax modes`` and ``gearjax simulate``: the dynamics subcommands of :mod:`gearjax.cli`."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from .. import __version__


def _source(args):
    from .. import config
    from .common import UserError

    if bool(args.config) == bool(args.preset):
        raise UserError("give either CONFIG.toml or --preset NAME (see `gearjax presets`)")
    if args.preset:
        return config.load_preset(args.preset), {"preset": args.preset}
    return config.load_toml(args.config), {"config": str(args.config)}


def _build(args, source=None, **overrides):
    from .. import config

    cfg, src = _source(args) if source is None else source
    model, info = config.stage_model_from_config(
        cfg, stage=getattr(args, "stage", None), n_planets=args.planets,
        speed_rpm=getattr(args, "speed_rpm", None), **overrides,
    )
    return cfg, src, model, info


# ------------------------------------------------------------------------------------------ modes
def _rotating(model) -> bool:
    """True when the model carries rotating-frame terms (gyroscopic G or centripetal K_Ω)."""
    return bool(np.any(np.asarray(model.gyroscopic) != 0) or np.any(np.asarray(model.centripetal) != 0))


def modes_report(model, info) -> dict:
    """Every natural frequency (ascending, repeated ones repeated) with its type and multiplicity.

    A model with rotating-frame terms gets its rotating-frame modes (``natural_modes(...,
    gyroscopic=True)``), whose growth rates [1/s] and stability flags are reported; `stable` is
    False when some mode grows (flutter or divergence), and `instability` then says which."""
    from .. import modal

    gyro = _rotating(model)
    modes = modal.natural_modes(model, gyroscopic=gyro)
    groups = modal.classify_modes(model, modes, info)
    freqs = np.asarray(modes.frequencies)
    if gyro:
        growth = np.asarray(modes.growth_rates)
        stable_modes = np.asarray(modes.stable)
        instability = modal.instability_message(modes)
    else:
        growth = np.zeros_like(freqs)
        stable_modes = (np.asarray(modes.eigenvalues) >= 0) | np.asarray(modes.rigid)
        instability = None if np.all(stable_modes) else (
            f"the model is unstable: {int(np.sum(~stable_modes))} mode(s) diverge (negative stiffness, λ = ω² < 0)")
    types = [""] * freqs.size
    mult = [0] * freqs.size
    rigid = [False] * freqs.size
    for g in groups:
        for i in g.indices:
            types[i] = g.kind  # Lin & Parker count the rigid-body rotation among the rotational modes
            mult[i] = g.multiplicity
            rigid[i] = bool(g.rigid)
    return {
        "n_planets": info.n_planets,
        "model_type": info.model_type,
        "dof_labels": list(model.dof_labels),
        "frequencies_hz": freqs.tolist(),
        "types": types,
        "multiplicities": mult,
        "rigid_body": rigid,
        "gyroscopic": gyro,
        "carrier_speed_rad_s": float(info.carrier_speed),
        "growth_rates_per_s": growth.tolist(),
        "stable_modes": stable_modes.tolist(),
        "stable": bool(np.all(stable_modes)),
        "instability": instability,
        "groups": [
            {"frequency_hz": g.frequency, "type": g.kind, "multiplicity": g.multiplicity, "rigid_body": bool(g.rigid),
             "stable": bool(g.stable), "growth_rate_per_s": float(np.max(growth[list(g.indices)]))}
            for g in groups
        ],
    }


# ------------------------------------------------------------------------------- whole trains
def _whole_train(args, source):
    """(model, TrainSummary) when the source is a whole-train file and no --stage is asked, else None."""
    from .. import trains
    from .common import UserError

    cfg, src = source
    if getattr(args, "stage", None) is not None or trains.train_kind(cfg) is None:
        return None
    for flag, value in (("--planets", getattr(args, "planets", None)), ("--pin-error-um", getattr(args, "pin_error_um", None))):
        if value:
            raise UserError(f"`{flag}` applies to a single stage; use --stage with a whole-train file")
    target = src.get("preset") or src.get("config")
    return trains.load_train(target, speed_rpm=getattr(args, "speed_rpm", None))


def _train_facts(summary) -> dict:
    return {
        "train": summary.name,
        "builder": summary.kind,
        "overall_ratio": summary.ratio,
        "speeds_rad_s": dict(summary.speeds),
        "torques_N_m": dict(summary.torques),
        "mesh_frequency_hz": dict(summary.group_frequency),
    }


def _fmt(x) -> str:
    """A load-sharing number for the text output ("n/a" where undefined)."""
    return "n/a" if x is None else f"{x:.4f}"


def _sharing_numbers(ls) -> dict:
    """max, mean and per-planet time-mean share of a LoadSharing over the instants where the group
    carries load (the coefficient is undefined — NaN — where every mesh of the group is unloaded;
    `unloaded_fraction` says how often that happened)."""
    curve = np.asarray(ls.curve, dtype=float)
    ok = np.isfinite(curve)
    pp = np.asarray(ls.per_planet, dtype=float)[ok]
    return {
        "max": float(np.max(curve[ok])) if ok.any() else None,
        "mean": float(np.mean(curve[ok])) if ok.any() else None,
        "per_planet": (np.mean(pp, axis=0).tolist() if ok.any() else None),
        "unloaded_fraction": float(1.0 - np.mean(ok)),
        "definition": ls.definition,
    }


def train_modes_report(model, summary) -> dict:
    """Natural modes of a whole train (rotating-frame modes when the model has those terms)."""
    from .. import modal

    gyro = _rotating(model)
    modes = modal.natural_modes(model, gyroscopic=gyro)
    groups = modal.classify_modes(model, modes, summary.network_info)
    freqs = np.asarray(modes.frequencies)
    growth = np.asarray(modes.growth_rates) if gyro else np.zeros_like(freqs)
    stable = np.asarray(modes.stable) if gyro else ((np.asarray(modes.eigenvalues) >= 0) | np.asarray(modes.rigid))
    rep = _train_facts(summary)
    rep.update({
        "dof_labels": list(model.dof_labels),
        "frequencies_hz": freqs.tolist(),
        "rigid_body": np.asarray(modes.rigid).tolist(),
        "gyroscopic": gyro,
        "growth_rates_per_s": growth.tolist(),
        "stable": bool(np.all(stable)),
        "instability": (modal.instability_message(modes) if gyro else None) if not np.all(stable) else None,
        "groups": [{"frequency_hz": g.frequency, "type": g.kind, "multiplicity": g.multiplicity,
                    "rigid_body": bool(g.rigid)} for g in groups],
    })
    return rep


def simulate_train(model, summary, *, periods: int, transient: int, n_per_period: int, method: str = "adaptive"):
    """Steady-state run of a whole train over whole periods of its fastest mesh, with the dynamic
    load sharing of every mesh group in that window and each group's quasi-static load sharing over
    its own mesh period."""
    import warnings

    from .. import analysis, solve, static

    fmax = max(summary.group_frequency.values()) if summary.group_frequency else 0.0
    if not fmax > 0:
        raise ValueError("the train has no mesh frequency (zero speed?): cannot simulate")
    period = 1.0 / fmax
    res = solve.simulate(model, n_periods=periods, n_transient=transient, saveat="dense",
                         n_per_period=n_per_period, method=method, period=period)
    force = np.asarray(res.mesh_force)
    dyn, stat = {}, {}
    for g, idx in summary.groups.items():
        with warnings.catch_warnings():  # unloaded instants are reported as `unloaded_fraction`
            warnings.simplefilter("ignore", RuntimeWarning)
            ls = analysis.load_sharing_from_forces(force[:, list(idx)], meshes=tuple(idx))
        dyn[g] = dict(_sharing_numbers(ls), window_mesh_periods=periods * period * summary.group_frequency[g])
        st_res = static.static_equilibrium(model, n_points=n_per_period, period=1.0 / summary.group_frequency[g])
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            sls = analysis.load_sharing_from_forces(np.asarray(st_res.mesh_force)[:, list(idx)], meshes=tuple(idx))
        stat[g] = _sharing_numbers(sls)
    summary_out = _train_facts(summary)
    summary_out.update({
        "period_s": period, "periods": periods, "transient_periods": transient,
        "load_sharing": dyn, "static_load_sharing": stat,
        "rms_dte_m": dict(zip(model.mesh_labels, np.asarray(analysis.rms_dte(res.mesh_deflection)).tolist())),
        "solver_steps": int(res.num_steps),
    })
    return res, summary_out


def cmd_modes(args) -> int:
    import warnings

    from .common import _print_json

    source = _source(args)
    train = _whole_train(args, source)
    if train is not None:
        model, summary = train
        rep = train_modes_report(model, summary)
        rep["source"] = source[1]
        if not rep["stable"]:
            warnings.warn(rep["instability"], stacklevel=1)
        if args.json:
            _print_json(rep)
            return 0
        print(f"{summary.name}: whole train, {model.n_dofs} dofs, overall ratio {summary.ratio:.6g}")
        print(f"{'#':>3}  {'frequency [Hz]':>15}  {'type':<14}{'multiplicity':>12}")
        for i, g in enumerate(rep["groups"]):
            note = "  (rigid-body)" if g["rigid_body"] else ""
            print(f"{i + 1:>3}  {g['frequency_hz']:>15.2f}  {g['type']:<14}{g['multiplicity']:>12}{note}")
        return 0

    overrides = {"gyroscopic": True} if getattr(args, "gyroscopic", False) else {}
    _, src, model, info = _build(args, source, **overrides)
    rep = modes_report(model, info)
    rep["source"] = src
    if not rep["stable"]:  # one line on stderr (gearjax.cli prints warnings), also in --json
        warnings.warn(f"{rep['instability']} (carrier speed {rep['carrier_speed_rad_s']:.6g} rad/s)", stacklevel=1)
    if args.json:
        _print_json(rep)
        return 0
    kind = "rotating-frame (gyroscopic) " if rep["gyroscopic"] else ""
    print(f"{info.model_type} model, N = {info.n_planets} planets, {model.n_dofs} dofs, {kind}modes"
          + (f" at carrier speed {rep['carrier_speed_rad_s']:.6g} rad/s" if rep["gyroscopic"] else ""))
    print(f"{'#':>3}  {'frequency [Hz]':>15}  {'type':<14}{'multiplicity':>12}")
    for i, g in enumerate(rep["groups"]):
        note = "  (rigid-body)" if g["rigid_body"] else ""
        if not g["stable"]:
            note += f"  UNSTABLE: grows at {g['growth_rate_per_s']:.4g} 1/s"
        print(f"{i + 1:>3}  {g['frequency_hz']:>15.2f}  {g['type']:<14}{g['multiplicity']:>12}{note}")
    return 0


# --------------------------------------------------------------------------------------- simulate
def simulate_stage(model, info, *, periods: int, transient: int, n_per_period: int, method: str = "adaptive"):
    """Steady-state run + quasi-static load sharing of a built stage; returns plain arrays/numbers."""
    from .. import analysis, solve, static

    period = 1.0 / float(info.mesh_frequency) if info.mesh_frequency > 0 else None
    if period is None:
        raise ValueError("the model has no mesh frequency (no tooth numbers or zero speed): cannot simulate")
    res = solve.simulate(model, n_periods=periods, n_transient=transient, saveat="dense",
                         n_per_period=n_per_period, method=method, period=period)
    ls = analysis.load_sharing(model, res.mesh_force, kind="sun-planet", stage=0)
    ls_ring = analysis.load_sharing(model, res.mesh_force, kind="ring-planet", stage=0)
    st_res, st_ls = static.static_load_sharing(model, n_points=n_per_period, period=period)
    sun_idx = list(info.sun_meshes)
    static_mean = np.mean(np.asarray(st_res.mesh_force)[:, sun_idx], axis=0)
    dyn = np.asarray(res.mesh_force)[:, sun_idx]
    d, r, st = _sharing_numbers(ls), _sharing_numbers(ls_ring), _sharing_numbers(st_ls)
    return {
        "result": res,
        "load_sharing": ls,
        "load_sharing_ring": ls_ring,
        "static_load_sharing": st_ls,
        "summary": {
            "mesh_frequency_hz": float(info.mesh_frequency),
            "period_s": period,
            "periods": periods,
            "transient_periods": transient,
            "load_sharing_definition": d["definition"],
            "load_sharing_max": d["max"],
            "load_sharing_mean": d["mean"],
            "per_planet_load_share": d["per_planet"],
            "sun_meshes_unloaded_fraction": d["unloaded_fraction"],
            "ring_load_sharing_max": r["max"],
            "static_load_sharing_max": st["max"],
            "static_load_sharing_mean": st["mean"],
            "static_sun_mesh_force_mean_N": static_mean.tolist(),
            "dynamic_factor_sun_meshes": (np.max(np.abs(dyn), axis=0) / np.abs(static_mean)).tolist(),
            "rms_dte_m": np.asarray(analysis.rms_dte(res.mesh_deflection)).tolist(),
            "solver_steps": int(res.num_steps),
        },
    }


def _plots(out: Path, model, info, sim) -> list[str]:
    from .. import analysis, plot

    res = sim["result"]
    ts = np.asarray(res.ts)
    t_cyc = (ts - ts[0]) / sim["summary"]["period_s"]
    f = np.asarray(res.mesh_force)
    figs = []
    curves = {model.mesh_labels[j]: (t_cyc, f[:, j]) for j in range(model.n_meshes)}
    figs.append(plot.curves_figure(curves, out / "mesh_forces.png", xlabel="mesh periods",
                                   ylabel="mesh force [kN]", title="Dynamic mesh forces", yscale=1e3))
    ls = sim["load_sharing"]
    pp = np.asarray(ls.per_planet)
    curves = {f"planet {n + 1}": (t_cyc, pp[:, n]) for n in range(pp.shape[1])}
    curves["K(t) = max"] = (t_cyc, np.asarray(ls.curve))
    figs.append(plot.curves_figure(curves, out / "load_sharing.png", xlabel="mesh periods",
                                   ylabel="load-sharing coefficient", title="Sun–planet load sharing (Sun, Wu, Yan & Zhao, eq 1)"))
    j = info.sun_meshes[0]
    freq, amp = analysis.spectrum(f[:, j], ts[1] - ts[0], remove_mean=True)
    figs.append(plot.curves_figure({model.mesh_labels[j]: (np.asarray(freq) / sim["summary"]["mesh_frequency_hz"], np.asarray(amp))},
                                   out / "spectrum.png", xlabel="frequency / mesh frequency",
                                   ylabel="amplitude [N]", title="Mesh-force spectrum (mean removed)", xlim=(0, 12)))
    return [str(p) for p in figs]


def cmd_simulate(args) -> int:
    from .common import UserError, _json_default, _print_json

    if args.periods < 1 or args.transient < 0 or args.samples < 4:
        raise UserError("`--periods` must be ≥ 1, `--transient` ≥ 0 and `--samples` ≥ 4")
    overrides = {}
    if args.damping_ratio is not None:
        if not (0 <= args.damping_ratio < 1):
            raise UserError(f"`--damping-ratio` must lie in [0, 1), got {args.damping_ratio}")
        overrides["damping_ratio"] = args.damping_ratio
    source = _source(args)
    train = _whole_train(args, source)
    if train is not None:
        return _simulate_whole_train(args, source, *train)
    if args.pin_error_um:
        n = args.planets
        cfg = source[0]
        if n is None:
            st = cfg.get("stage")
            n = int(st["n_planets"] if isinstance(st, dict) else st[0]["n_planets"])
        pins = np.zeros((n, 2))
        for item in args.pin_error_um:
            try:
                planet, value = item.split(":")
                pins[int(planet) - 1, 0] = float(value) * 1e-6
            except (ValueError, IndexError):
                raise UserError(f"`--pin-error-um` takes PLANET:MICRONS with PLANET in 1..{n}, got {item!r}") from None
        overrides["pin_errors"] = pins
    cfg, src, model, info = _build(args, source, **overrides)
    sim = simulate_stage(model, info, periods=args.periods, transient=args.transient,
                         n_per_period=args.samples, method=args.method)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    res = sim["result"]
    np.savez(out / "simulation.npz", ts=np.asarray(res.ts), q=np.asarray(res.q), qdot=np.asarray(res.qdot),
             mesh_force=np.asarray(res.mesh_force), mesh_deflection=np.asarray(res.mesh_deflection),
             load_sharing_per_planet=np.asarray(sim["load_sharing"].per_planet),
             dof_labels=np.array(model.dof_labels), mesh_labels=np.array(model.mesh_labels))
    figs = _plots(out, model, info, sim)
    summary = dict(sim["summary"])
    summary["figures"] = figs
    record = {
        "gearjax_version": __version__,
        "command": ["gearjax", *sys.argv[1:]] if sys.argv and "gearjax" in sys.argv[0] else None,
        "inputs": {"source": src, "config": cfg, "stage": getattr(args, "stage", None), "planets": args.planets,
                   "speed_rpm": args.speed_rpm, "periods": args.periods, "transient": args.transient,
                   "samples_per_period": args.samples, "method": args.method,
                   "damping_ratio": args.damping_ratio, "pin_error_um": args.pin_error_um},
        "summary": summary,
    }
    (out / "simulation.json").write_text(json.dumps(record, indent=2, default=_json_default))
    if args.json:
        _print_json(summary)
    else:
        num = _fmt
        print(f"load-sharing coefficient (sun-planet): max {num(summary['load_sharing_max'])}, "
              f"mean {num(summary['load_sharing_mean'])}; quasi-static max {num(summary['static_load_sharing_max'])}")
        print("per-planet load share: " + ", ".join(num(v) for v in (summary["per_planet_load_share"] or [None])))
        print(f"results: {out / 'simulation.npz'}, {out / 'simulation.json'}; figures: {', '.join(figs)}")
    return 0


def _simulate_whole_train(args, source, model, summary) -> int:
    from .common import _json_default, _print_json

    res, summary_out = simulate_train(model, summary, periods=args.periods, transient=args.transient,
                                      n_per_period=args.samples, method=args.method)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    np.savez(out / "simulation.npz", ts=np.asarray(res.ts), q=np.asarray(res.q), qdot=np.asarray(res.qdot),
             mesh_force=np.asarray(res.mesh_force), mesh_deflection=np.asarray(res.mesh_deflection),
             dof_labels=np.array(model.dof_labels), mesh_labels=np.array(model.mesh_labels))
    record = {
        "gearjax_version": __version__,
        "command": ["gearjax", *sys.argv[1:]] if sys.argv and "gearjax" in sys.argv[0] else None,
        "inputs": {"source": source[1], "config": source[0], "speed_rpm": args.speed_rpm, "periods": args.periods,
                   "transient": args.transient, "samples_per_period": args.samples, "method": args.method},
        "summary": summary_out,
    }
    (out / "simulation.json").write_text(json.dumps(record, indent=2, default=_json_default))
    if args.json:
        _print_json(summary_out)
        return 0
    print(f"{summary.name}: overall ratio {summary.ratio:.6g}; window {args.periods} periods of the "
          f"fastest mesh ({1.0 / summary_out['period_s']:.6g} Hz)")
    num = _fmt
    for g, v in summary_out["load_sharing"].items():
        st = summary_out["static_load_sharing"][g]
        lost = f"   (group unloaded {100 * v['unloaded_fraction']:.0f} % of the window)" if v["unloaded_fraction"] else ""
        print(f"  {g:<18} mesh {summary.group_frequency[g]:10.4g} Hz   load sharing max {num(v['max'])} "
              f"mean {num(v['mean'])}   quasi-static max {num(st['max'])}{lost}")
    print(f"results: {out / 'simulation.npz'}, {out / 'simulation.json'}")
    return 0


def add_subcommands(sub) -> None:
    p = sub.add_parser("modes", help="natural frequencies, mode types and stability of a stage (mean stiffness)")
    p.add_argument("config", nargs="?", help="CONFIG.toml (lumped stage or geometric system)")
    p.add_argument("--preset", help="preset name (see `gearjax presets`)")
    p.add_argument("--stage", help="one stage of a multi-stage system (default: the whole train of a "
                                   "whole-train file, else the first stage)")
    p.add_argument("--planets", type=int, help="number of planets N (overrides the file)")
    p.add_argument("--speed-rpm", type=float, help="input (sun) speed [rpm] (default: the file's speed)")
    p.add_argument("--gyroscopic", action="store_true",
                   help="include the rotating-frame (gyroscopic and centripetal) terms at the carrier speed")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=cmd_modes)

    p = sub.add_parser("simulate", help="steady-state dynamics and load sharing of a stage")
    p.add_argument("config", nargs="?", help="CONFIG.toml (geometric system or lumped stage with teeth)")
    p.add_argument("--preset", help="preset name (see `gearjax presets`)")
    p.add_argument("--stage", help="one stage of a multi-stage system (default: the whole train of a "
                                   "whole-train file, else the first stage)")
    p.add_argument("--planets", type=int, help="number of planets N (overrides the file)")
    p.add_argument("--speed-rpm", type=float, help="input (sun) speed [rpm] of the system")
    p.add_argument("--periods", type=int, default=20, help="steady-state mesh periods kept (default 20)")
    p.add_argument("--transient", type=int, default=200, help="mesh periods discarded first (default 200)")
    p.add_argument("--samples", type=int, default=32, help="samples per mesh period (default 32)")
    p.add_argument("--damping-ratio", type=float, default=0.05, help="mesh damping ratio ζ (default 0.05)")
    p.add_argument("--pin-error-um", action="append", metavar="PLANET:MICRONS",
                   help="tangential pin-hole position error of a planet (repeatable), e.g. 1:20")
    p.add_argument("--method", choices=["adaptive", "implicit", "fixed"], default="adaptive")
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    p.set_defaults(func=cmd_simulate)
