"""The ``gearjax`` command line.

Subcommands: ``stiffness`` (mesh stiffness of a pair or of a preset stage), ``modes`` (natural
frequencies), ``simulate`` (steady-state dynamics and load sharing), ``presets`` (list presets).
User errors (missing key, bad value, bad geometry) print one line on stderr and exit with 2.
"""

from __future__ import annotations

import argparse
import sys
import warnings

from .. import __version__
from .common import UserError, _json_default, _json_text, _print_json  # noqa: F401  (public helpers)
from .presets import cmd_presets
from .stiffness import cmd_stiffness, stiffness_report  # noqa: F401  (stiffness_report is used by examples)



def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="gearjax", description="Differentiable planetary gear dynamics (JAX).",
    )
    parser.add_argument("--version", action="version", version=f"gearjax {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    p = sub.add_parser("stiffness", help="time-varying mesh stiffness of a gear pair (energy method + ISO 6336)")
    p.add_argument("file", nargs="?", help="PAIR.toml (see gearjax.config)")
    p.add_argument("--preset", help="preset system name (see `gearjax presets`)")
    p.add_argument("--stage", help="stage name of the preset, e.g. I")
    p.add_argument("--mesh", choices=["sun-planet", "ring-planet"], help="which mesh of the stage")
    p.add_argument("--samples", type=int, default=400, help="samples over one mesh period (default 400)")
    p.add_argument("--no-foundation", action="store_true",
                   help="leave out the fillet-foundation compliance (Yang & Lin / Tian model, for comparisons)")
    p.add_argument("--json", action="store_true", help="print one JSON object (indented)")
    p.add_argument("--no-samples", action="store_true",
                   help="with --json, leave the sampled curve k(theta) out (statistics still use --samples points)")
    p.add_argument("--plot", metavar="FILE.png", help="draw k(theta) to FILE.png")
    p.set_defaults(func=cmd_stiffness)

    p = sub.add_parser("presets", help="list the shipped preset systems")
    p.set_defaults(func=cmd_presets)

    from . import dynamics as cli_dynamics

    cli_dynamics.add_subcommands(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "command", None):
        parser.print_help()
        return 0
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            rc = int(args.func(args) or 0)
        except BrokenPipeError:  # output piped into `head` and the like
            sys.stderr.close()
            return 0
        except (UserError, ValueError, FileNotFoundError) as exc:
            msg = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
            print(f"gearjax: error: {msg}", file=sys.stderr)
            return 2
    seen = set()
    for w in caught:  # one line per distinct model warning (e.g. a fit used out of its range)
        text = str(w.message).strip().splitlines()[0]
        if text not in seen and issubclass(w.category, UserWarning):
            seen.add(text)
            print(f"gearjax: warning: {text}", file=sys.stderr)
    return rc


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
