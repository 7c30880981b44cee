"""``gearjax presets``: list the shipped preset systems; ``--show NAME`` prints one as a template."""

from __future__ import annotations

from .common import _print_json, add_output_args, prepare_out_dir, write_json

EPILOG = """examples:
  gearjax presets                                  one line per preset: kind, stages, description, file
  gearjax presets --show ngw3-sugar-mill > my.toml a starting template (edit it, then `gearjax validate my.toml`)
  gearjax presets --show micro3 --out templates    writes templates/micro3.toml
"""


def preset_summary(name: str) -> dict:
    """Name, kind, stages, description and file of one preset (the file is schema-checked)."""
    from .. import config, schema

    path = config.preset_path(name)
    cfg = config.load_toml(path)
    kind = schema.file_kind(cfg).name
    system = cfg.get("system", {})
    st = cfg.get("stage")
    if isinstance(st, list):
        stages = f"{len(st)} stages: " + ", ".join(f"{s['name']} (N={s['n_planets']})" for s in st)
    elif isinstance(st, dict):
        stages = f"1 lumped stage (N={st.get('n_planets', 3)})"
    elif kind == "two-speed":
        g = cfg["gears"]
        stages = f"double-planet stage (N={g['n_planet_pairs']} pairs) + clutch"
    elif kind == "ravigneaux":
        stages = f"Ravigneaux set ({system.get('n_sets', 3)} planet sets)"
    elif kind == "pair":
        stages = "gear pair"
    else:
        stages = "1-dof gear pair"
    return {"name": name, "kind": kind, "stages": stages, "description": str(system.get("description", "")),
            "file": str(path)}


def cmd_presets(args) -> int:
    from .. import config

    out = prepare_out_dir(args.out) if args.out else None
    if args.show:
        path = config.preset_path(args.show)
        config.load_toml(path)  # a shipped preset passes the schema (tests/test_schema.py)
        text = path.read_text(encoding="utf-8")
        if out is not None:
            dest = out / f"{args.show}.toml"
            dest.write_text(text, encoding="utf-8")
            if not args.quiet:
                print(f"template written to {dest}")
        elif args.json:
            _print_json({"name": args.show, "file": str(path), "text": text})
        else:
            print(text, end="" if text.endswith("\n") else "\n")
        return 0
    rows = [preset_summary(n) for n in config.list_presets()]
    if out is not None:
        write_json(out / "presets.json", rows)
    if args.json:
        _print_json(rows)
        return 0
    if args.quiet:
        return 0
    wn = max(len(r["name"]) for r in rows)
    wk = max(len(r["kind"]) for r in rows)
    for r in rows:
        print(f"{r['name']:<{wn}}  {r['kind']:<{wk}}  {r['stages']}. {r['description']}  [{r['file']}]")
    return 0


def add_subcommands(sub) -> None:
    import argparse

    p = sub.add_parser("presets", help="list the shipped presets (--show NAME prints one as a template)",
                       description="List the shipped preset systems, or print one as a starting template.",
                       epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--show", metavar="NAME", help="print preset NAME (with its comments) as a template")
    add_output_args(p, plot=False)
    p.set_defaults(func=cmd_presets)
