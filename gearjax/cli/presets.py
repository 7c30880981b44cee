"""``gearjax presets``: list the shipped preset systems."""

from __future__ import annotations


def cmd_presets(args) -> int:
    from .. import config

    for name in config.list_presets():
        cfg = config.load_preset(name)
        print(f"{name:<20} {cfg.get('system', {}).get('description', '')}")
    return 0


