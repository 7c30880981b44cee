"""Mesh stiffness of the three-stage sugar-mill reducer (Sun, Wu, Yan & Zhao, Figs 9–12).

For the sun–planet and ring–planet meshes of stages I–III of preset ``ngw3-sugar-mill`` this draws
the Hertzian stiffness (Fig 9), the fillet-foundation stiffness (Fig 10), the single-pair stiffness
(Fig 11) along the path of contact and the time-varying mesh stiffness k(θ) (Fig 12), and prints a
table of mean/min/max stiffness, ISO 6336 c_γ·b and the contact ratio for each mesh.

Run: ``python examples/mesh_stiffness.py --out out/mesh_stiffness``
"""

from __future__ import annotations

import argparse
import json
import warnings
from pathlib import Path

import numpy as np

import gearjax
from gearjax import config, plot, energy_method
from gearjax.cli import stiffness_report

PRESET = "ngw3-sugar-mill"
MESHES = ("sun-planet", "ring-planet")


def run(out: Path) -> dict:
    """Compute, plot and tabulate; model warnings are collected and reported once each."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = _run(out)
    notes = sorted({str(w.message) for w in caught if issubclass(w.category, UserWarning)})
    if notes:
        print(f"note: {len(notes)} model warning(s), e.g. the Sainsot et al. 2004 foundation fit used "
              f"outside its fitted range (listed in {out / 'mesh_stiffness.json'}):")
        for n in notes:
            print(f"  - {n}")
    result["warnings"] = notes
    (out / "mesh_stiffness.json").write_text(json.dumps(result, indent=2))
    return result


def _run(out: Path) -> dict:
    out.mkdir(parents=True, exist_ok=True)
    cfg = config.load_preset(PRESET)
    stages = [s["name"] for s in cfg["stage"]]
    hertz, foundation, single, mesh = {}, {}, {}, {}
    table = []
    for stage in stages:
        for kind in MESHES:
            pair, material = config.stage_pair(cfg, stage, kind)
            label = f"{stage} {kind}"
            s0, s1 = float(pair.contact_start), float(pair.contact_end)
            s = np.linspace(s0, s1, 200)  # positions on the line of action [m] from T1
            comp = energy_method.single_pair_stiffness(pair, s, material)
            roll = (s - s0) * 1e3
            hertz[label] = (roll, np.asarray(comp["hertz"]) * np.ones_like(roll))
            foundation[label + " (driving)"] = (roll, np.asarray(comp["foundation1"]))
            single[label] = (roll, np.asarray(comp["total"]))
            rep = stiffness_report(pair, material)
            mesh[label] = (np.degrees(rep["samples"]["theta_rad"]) / (360.0 / pair.gear1.teeth),
                           rep["samples"]["k_N_per_m"])
            table.append({
                "stage": stage, "mesh": kind, "teeth": rep["teeth"],
                "contact_ratio": rep["contact_ratio"],
                "mean_N_per_m": rep["mean_N_per_m"], "min_N_per_m": rep["min_N_per_m"],
                "max_N_per_m": rep["max_N_per_m"], "iso6336_c_gamma_N_per_m": rep["iso6336_c_gamma_N_per_m"],
            })
    xlab = "contact position along the path of contact [mm from start]"
    figs = [
        plot.curves_figure(hertz, out / "fig09_hertz_stiffness.png", xlabel=xlab,
                           ylabel="Hertzian stiffness [GN/m]", title="Hertzian contact stiffness (Sun et al. Fig 9)", yscale=1e9),
        plot.curves_figure(foundation, out / "fig10_foundation_stiffness.png", xlabel=xlab,
                           ylabel="fillet-foundation stiffness [GN/m]", title="Foundation stiffness, driving gear (Sun et al. Fig 10)", yscale=1e9),
        plot.curves_figure(single, out / "fig11_single_pair_stiffness.png", xlabel=xlab,
                           ylabel="single-pair stiffness [GN/m]", title="Single tooth-pair stiffness (Sun et al. Fig 11)", yscale=1e9),
        plot.curves_figure(mesh, out / "fig12_mesh_stiffness.png", xlabel="mesh cycles",
                           ylabel="mesh stiffness [GN/m]", title="Time-varying mesh stiffness (Sun et al. Fig 12)", yscale=1e9),
    ]
    header = f"{'stage':<6}{'mesh':<13}{'teeth':<10}{'eps':>7}{'mean':>12}{'min':>12}{'max':>12}{'ISO c_g*b':>12}{'ratio':>7}"
    print(header)
    print("-" * len(header))
    for r in table:
        print(f"{r['stage']:<6}{r['mesh']:<13}{r['teeth'][0]}/{r['teeth'][1]:<7}{r['contact_ratio']:>7.3f}"
              f"{r['mean_N_per_m']:>12.4e}{r['min_N_per_m']:>12.4e}{r['max_N_per_m']:>12.4e}"
              f"{r['iso6336_c_gamma_N_per_m']:>12.4e}{r['mean_N_per_m'] / r['iso6336_c_gamma_N_per_m']:>7.3f}")
    result = {"preset": PRESET, "gearjax_version": gearjax.__version__, "config": cfg, "meshes": table,
              "figures": [str(f) for f in figs]}
    return result


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("out/mesh_stiffness"))
    args = parser.parse_args(argv)
    res = run(args.out)
    print(f"figures: {', '.join(res['figures'])}")


if __name__ == "__main__":
    main()
