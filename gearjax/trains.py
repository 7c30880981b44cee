"""Whole trains from gearbox files: one entry point over the train builders.

A whole-train file names its builder in ``[system] train = "..."``:

- ``"multistage"`` — series NGW stages from tooth geometry (:mod:`gearjax.multistage`; preset
  ``ngw3-sugar-mill``: Sun, Wu, Yan & Zhao's three-stage reducer with floating carriers);
- ``"two-speed"`` — the double-planet set with a friction clutch (:mod:`gearjax.two_speed`;
  preset ``two-speed-heli``);
- ``"ravigneaux"`` — the compound set with two suns (:mod:`gearjax.compound`; preset
  ``ravigneaux-14ftm20``);
- ``"micro3"`` — the three-stage micro-planetary reducer with tooth friction (:mod:`gearjax.micro`;
  preset ``micro3``).

:func:`load_train` returns the assembled model and a :class:`TrainSummary` with the same fields for
every builder: nominal speeds and static torques keyed by member label (``"I.sun"``,
``"III.carrier"``, ``"ring"``, …), named mesh groups (mesh indices, ordered by planet), each
group's mesh frequency, and the overall ratio (input speed / output speed).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from .model import GearTrainModel

__all__ = ["TRAINS", "TrainSummary", "train_kind", "load_train", "summarise"]

TRAINS = ("multistage", "two-speed", "ravigneaux", "micro3")


@dataclasses.dataclass(frozen=True)
class TrainSummary:
    """Builder-independent facts about an assembled train (SI units).

    - `name`: the train's name; `kind`: its builder (one of :data:`TRAINS`).
    - `speeds`, `torques`: member label → nominal absolute speed [rad/s], static external torque
      [N m]; `ratio`: input speed / output speed.
    - `groups`: mesh-group name → mesh indices; `group_frequency`: name → mesh frequency [Hz].
    - `network_info`: the :class:`~gearjax.network.NetworkInfo`; `info`: the builder's own info.
    """

    name: str
    kind: str
    speeds: Mapping[str, float]
    torques: Mapping[str, float]
    ratio: float
    groups: Mapping[str, tuple[int, ...]]
    group_frequency: Mapping[str, float]
    network_info: Any
    info: Any


def train_kind(cfg: Mapping[str, Any]) -> str | None:
    """The ``[system] train`` of a parsed gearbox file, or None for a single stage / pair file."""
    kind = cfg.get("system", {}).get("train") if isinstance(cfg.get("system"), Mapping) else None
    if kind is None:
        return None
    if kind not in TRAINS:
        from .config import ConfigError

        raise ConfigError(f"`system.train` must be one of {', '.join(TRAINS)}; got {kind!r}")
    return kind


def _float(x) -> float:
    return float(np.asarray(x))


def summarise(model: GearTrainModel, info, *, kind: str, name: str) -> TrainSummary:
    """A :class:`TrainSummary` of a builder's (model, info)."""
    from .analysis import named_mesh_groups

    ninfo = info.network_info
    raw = getattr(info, "mesh_groups", None)
    groups: dict[str, tuple[int, ...]] = {}
    if raw:
        for key, idx in raw.items():
            label = ".".join(str(k) for k in key) if isinstance(key, tuple) else str(key)
            groups[label] = tuple(int(j) for j in idx)
    elif isinstance(getattr(info, "meshes", None), Mapping):  # group → mesh names
        for key, names in info.meshes.items():
            groups[str(key)] = tuple(ninfo.mesh_index[nm] for nm in names)
    else:
        groups = dict(named_mesh_groups(model))
    freq = np.asarray(model.mesh_frequency)
    torques = getattr(info, "external_torques", None) or info.torques
    return TrainSummary(
        name=name, kind=kind,
        speeds={str(k): _float(v) for k, v in info.speeds.items() if np.ndim(np.asarray(v)) == 0},
        torques={str(k): _float(v) for k, v in torques.items() if np.ndim(np.asarray(v)) == 0},
        ratio=_float(info.ratio),
        groups=groups,
        group_frequency={g: float(freq[idx[0]]) for g, idx in groups.items() if idx},
        network_info=ninfo, info=info,
    )


def load_train(source: str | Path, *, speed_rpm: float | None = None, **options) -> tuple[GearTrainModel, TrainSummary]:
    """Assemble the whole train of a gearbox file or preset name → (model, :class:`TrainSummary`).

    `speed_rpm` overrides the input speed where the builder takes one; `options` go to the
    builder. Raises :class:`gearjax.config.ConfigError` for a file that is not a whole train.
    """
    from . import config

    path = Path(source) if Path(str(source)).suffix == ".toml" else config.preset_path(str(source))
    cfg = config.load_toml(path)
    kind = train_kind(cfg)
    if kind is None:
        raise config.ConfigError(f"{path.name} describes a single stage, not a whole train "
                                 "(no `system.train`); use --stage or a stage command")
    name = str(cfg.get("system", {}).get("name", path.stem))
    if kind == "multistage":
        from . import multistage

        model, info = multistage.ngw3_from_config(cfg, speed_rpm=speed_rpm, **options)
    elif kind == "two-speed":
        from . import two_speed

        if speed_rpm is not None:
            raise config.ConfigError("`--speed-rpm` does not apply to the two-speed train: its speed "
                                     "follows from the excitation frequency ω_h")
        model, info = two_speed.two_speed(two_speed.load_two_speed_preset(path), **options)
    elif kind == "ravigneaux":
        from . import compound

        model, info = compound.load_ravigneaux_preset(path, speed_rpm=speed_rpm, **options)
    else:
        from . import micro

        if speed_rpm is not None:
            options = {"input_speed": float(speed_rpm) * 2.0 * np.pi / 60.0, **options}
        model, info = micro.micro3(micro.load_micro3_preset(path), **options)
    return model, summarise(model, info, kind=kind, name=name)
