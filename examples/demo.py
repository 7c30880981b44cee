"""`make demo`: the main job on the embedded default system.

Runs the mesh-stiffness study of the sugar-mill reducer (Sun, Wu, Yan & Zhao), the single-stage dynamics
example and a small gradient-based support-stiffness optimisation, writes figures and ``summary.json`` (with inputs and the gearjax version) under --out,
and prints where they are.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import sys
from pathlib import Path

import gearjax

HERE = Path(__file__).resolve().parent


def _load(name):
    spec = importlib.util.spec_from_file_location(name, HERE / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("out/demo"))
    args = parser.parse_args(argv)
    out = args.out
    out.mkdir(parents=True, exist_ok=True)
    from gearjax.cli.common import enable_compilation_cache

    cache = enable_compilation_cache()  # a second `make demo` reuses the compiled programs
    summary = {"gearjax_version": gearjax.__version__, "python": sys.version.split()[0], "parts": {}}

    print("== mesh stiffness of the ngw3-sugar-mill reducer (Sun et al., Figs 9-12) ==")
    ms = _load("mesh_stiffness").run(out / "mesh_stiffness")
    summary["parts"]["mesh_stiffness"] = {"meshes": ms["meshes"], "figures": ms["figures"]}

    if (HERE / "single_stage.py").exists():
        print("\n== single-stage dynamics: modes, response, load sharing ==")
        ss = _load("single_stage").run(out / "single_stage")
        summary["parts"]["single_stage"] = ss

    if (HERE / "optimise_support.py").exists():
        print("\n== design optimisation: sun support stiffness for even load sharing ==")
        summary["parts"]["optimise_support"] = _load("optimise_support").run(out / "optimise_support", steps=15)

    path = out / "summary.json"
    path.write_text(json.dumps(summary, indent=2, default=str))
    figs = sorted(str(p) for p in out.rglob("*.png"))
    print(f"\nwrote {len(figs)} figures under {out}/ and the summary to {path}")
    if cache:
        print(f"compiled programs cached in {cache} (GEARJAX_CACHE_DIR=off to turn off)")


if __name__ == "__main__":
    main()
