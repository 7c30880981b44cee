"""``gearjax stiffness``: mesh stiffness of a gear pair or of a preset stage."""

from __future__ import annotations

import math

import numpy as np

from .common import UserError, _print_json

# --------------------------------------------------------------------------------------- stiffness
def stiffness_report(pair, material, n_samples: int = 400, *, foundation: bool = True) -> dict:
    """Geometry + energy-method stiffness + ISO 6336 of one pair, as plain numbers (SI)."""
    from .. import energy_method as ts

    theta, k = ts.mesh_stiffness_curve(pair, material, n_samples=n_samples, foundation=foundation)
    theta = np.asarray(theta)
    k = np.asarray(k)
    iso = ts.iso6336_stiffness(pair)
    return {
        "teeth": [pair.gear1.teeth, pair.gear2.teeth],
        "internal": bool(pair.gear2.internal),
        "contact_ratio": float(pair.contact_ratio),
        "centre_distance_m": float(pair.centre_distance),
        "operating_pressure_angle_deg": math.degrees(float(pair.operating_pressure_angle)),
        "face_width_m": float(pair.face_width),
        "foundation_term": foundation,
        "mean_N_per_m": float(np.mean(k)),
        "min_N_per_m": float(np.min(k)),
        "max_N_per_m": float(np.max(k)),
        "iso6336_c_gamma_N_per_m": float(iso["c_gamma_times_b"]),
        "iso6336_c_prime_N_per_m2": float(iso["c_prime"]),
        "samples": {"theta_rad": theta, "k_N_per_m": k},
    }


def _stiffness_pair(args):
    from .. import config

    if args.preset:
        if args.file:
            raise UserError("give either PAIR.toml or --preset, not both")
        if not args.stage or not args.mesh:
            raise UserError("--preset needs --stage NAME and --mesh sun-planet|ring-planet")
        cfg = config.load_preset(args.preset)
        return config.stage_pair(cfg, args.stage, args.mesh)
    if not args.file:
        raise UserError("give a PAIR.toml file or --preset NAME --stage S --mesh M")
    return config.pair_from_config(config.load_toml(args.file))


def cmd_stiffness(args) -> int:
    pair, material = _stiffness_pair(args)
    if args.samples < 8:
        raise UserError(f"`--samples` must be ≥ 8, got {args.samples}")
    rep = stiffness_report(pair, material, n_samples=args.samples, foundation=not args.no_foundation)
    if args.plot:
        from .. import plot

        plot.mesh_stiffness_figure(rep, args.plot)
    if args.json:
        if args.no_samples:
            rep = {k: v for k, v in rep.items() if k != "samples"}
        _print_json(rep)
        return 0
    rows = [
        ("teeth (driving, driven)", f"{rep['teeth'][0]}, {rep['teeth'][1]}" + (" (internal)" if rep["internal"] else "")),
        ("contact ratio", f"{rep['contact_ratio']:.4f}"),
        ("centre distance", f"{rep['centre_distance_m'] * 1e3:.3f} mm"),
        ("operating pressure angle", f"{rep['operating_pressure_angle_deg']:.4f} deg"),
        ("face width (overlap)", f"{rep['face_width_m'] * 1e3:.1f} mm"),
        ("mesh stiffness mean", f"{rep['mean_N_per_m']:.4e} N/m"),
        ("mesh stiffness min", f"{rep['min_N_per_m']:.4e} N/m"),
        ("mesh stiffness max", f"{rep['max_N_per_m']:.4e} N/m"),
        ("ISO 6336 c_gamma * b", f"{rep['iso6336_c_gamma_N_per_m']:.4e} N/m"),
        ("energy / ISO ratio", f"{rep['mean_N_per_m'] / rep['iso6336_c_gamma_N_per_m']:.3f}"),
    ]
    width = max(len(r[0]) for r in rows)
    for name, val in rows:
        print(f"{name:<{width}}  {val}")
    if args.plot:
        print(f"plot written to {args.plot}")
    return 0


