"""Shared pieces of the studies: output, figures, the before/after load sharing."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np


def write(out: Path, name: str, doc: dict) -> Path:
    out.mkdir(parents=True, exist_ok=True)
    p = out / f"{name}.json"
    p.write_text(json.dumps(doc, indent=2, default=lambda o: np.asarray(o).tolist()))
    return p


def figure(out: Path, name: str, history: list[dict], before: np.ndarray | None, after: np.ndarray | None,
           *, title: str, ylabel: str = "objective", bars_label: str = "planet mesh force / ideal") -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = 2 if before is not None else 1
    fig, axes = plt.subplots(1, n, figsize=(5 * n, 3.6))
    axes = np.atleast_1d(axes)
    if history and "start" in history[0]:  # a multi-start: one line per start, x counts the solver runs
        for k in sorted({h["start"] for h in history}):
            hs = [h for h in history if h["start"] == k]
            axes[0].plot([h["step"] for h in hs], [h["objective"] for h in hs], "o-", ms=3,
                         color="C0" if k == 0 else "C7")
        best = min(history, key=lambda h: h["objective"])
        axes[0].axhline(best["objective"], color="C3", lw=0.7, ls="--", label=f"best {best['objective']:.6f}")
        axes[0].legend(fontsize=8)
        axes[0].set_xlabel("solver run (blue: the study's start; grey: random starts)")
    else:
        axes[0].plot([h["step"] for h in history], [h["objective"] for h in history], "o-")
        axes[0].set_xlabel("optimiser step")
    axes[0].set_ylabel(ylabel)
    axes[0].set_title(title, fontsize=9)
    if before is not None:
        k = np.arange(len(before))
        axes[1].bar(k - 0.2, before, 0.4, label="start")
        axes[1].bar(k + 0.2, after, 0.4, label="optimum")
        axes[1].axhline(1.0, color="k", lw=0.5)
        axes[1].set_xticks(k, [f"planet {i + 1}" for i in k])
        axes[1].set_ylabel(bars_label)
        axes[1].set_ylim(min(0.8, float(np.min(before)) - 0.02), max(1.2, float(np.max(before)) + 0.02))
        axes[1].legend(fontsize=8)
        axes[1].set_title("peak planet load over the window", fontsize=9)
    fig.tight_layout()
    p = out / f"{name}.png"
    fig.savefig(p, dpi=110)
    plt.close(fig)
    return p


def planet_peak_share(problem, values) -> np.ndarray:
    """Peak over the window of each sun–planet mesh force / the mean planet force (the per-planet
    load-sharing coefficient, Sun, Wu, Yan & Zhao eq 1)."""
    import jax.numpy as jnp

    from gearjax import analysis

    md = problem.designed([jnp.asarray(v) for v in values])
    r = problem.run(md, check=True)
    idx = analysis.planet_meshes(md, kind="sun-planet")
    f = np.asarray(r.mesh_force)[:, list(idx)]
    return f.max(axis=0) / f.mean()


def study_main(run, doc: str, *, out: str, steps: int, learning_rate: float, argv=None, extra=None) -> dict:
    """The command line every study shares: ``--out DIR --steps N --learning-rate LR`` (defaults
    given), plus `extra` (callable adding arguments and returning the keywords they give `run`)."""
    ap = argparse.ArgumentParser(description=doc.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path(out), help="output folder")
    ap.add_argument("--steps", type=int, default=steps, help="optimiser steps")
    ap.add_argument("--learning-rate", type=float, default=learning_rate, help="Adam step size")
    more = extra(ap) if extra else None
    a = ap.parse_args(argv)
    return run(a.out, a.steps, a.learning_rate, **(more(a) if more else {}))


def report(out: Path, name: str, doc: dict, history: list[dict], *, title: str, ylabel: str = "objective") -> dict:
    """The end of a study without before/after bars: the objective-versus-step figure into `doc`,
    ``NAME_summary.json`` written, `doc` printed as JSON; returns `doc`."""
    doc["figure"] = str(figure(out, name, history, None, None, title=title, ylabel=ylabel))
    write(out, f"{name}_summary", doc)
    print(json.dumps(doc, indent=1, default=str))
    return doc
