"""Declarative design variables: a path into the train, bounds, and the leaf edit they make.

A variable is named by a path ``[STAGE.]MEMBER.QUANTITY`` into an assembled
:class:`~gearjax.model.GearTrainModel` (labels as the model's ``dof_labels`` and mesh kinds):

==============================  ======================================================  ==========
path                            what it sets                                           scale
==============================  ======================================================  ==========
``sun.radial_stiffness``        radial (x, y) support stiffness to ground [N/m] of a    log
                                central member (``ring``, ``carrier``, ``s1``, ``s2``,
                                ``I.sun`` … any body with ``.x``/``.y`` dofs), added to
                                K_s on its two translations (the member is built
                                floating, so this *is* its support), with viscous
                                damping 2ζ√(k m), ζ = 0.02
``sun-planet.damping``          viscous damping [N s/m] of every mesh of a kind         log
                                (``sun-planet``, ``ring-planet``, ``all``; a stage
                                prefix ``I.`` / ``0.`` selects one stage)
``clutch.mu``                   dynamic friction coefficient μ_d of the clutch family   sigmoid
                                (μ_s scaled with it, ratio kept); the constant loads
                                are scaled by μ/μ₀ too — the clutch's slipping torque
                                sets the load when the clamp force is given (two-speed
                                train, ``load_from="clutch"``)
``pin_error.tolerance``         the tolerance [m] that scales sampled pin-hole errors    log
                                of a robust objective (:mod:`optim.objectives`)
==============================  ======================================================  ==========

Bounds are enforced by a smooth reparameterisation of an unconstrained z: for "sigmoid" scale
value = lower + (upper − lower)·σ(z); for "log" scale the same on log(value), so every iterate
lies inside its bounds and stiffnesses that span decades move by relative steps.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from gearjax.forces.clutches import ClutchFamily

__all__ = ["Variable", "OptimisationInputError", "QUANTITIES", "resolve", "apply_values"]

QUANTITIES = ("radial_stiffness", "damping", "mu", "tolerance")
_DEFAULT_SCALE = {"radial_stiffness": "log", "damping": "log", "mu": "sigmoid", "tolerance": "log"}
_MESH_KINDS = ("sun-planet", "ring-planet", "all")

#: Damping ratio ζ of a radial support set by a variable: c = 2ζ√(k m) on each translation
#: (m the member's mass), the network's default support damping ratio.
SUPPORT_DAMPING_RATIO = 0.02


class OptimisationInputError(ValueError):
    """Bad optimisation input (unknown variable path, reversed bounds, start outside bounds,
    non-finite objective or gradient); the message names the offending item."""


@dataclasses.dataclass(frozen=True)
class Variable:
    """One design variable: `path` (module docstring), `lower` < `upper` bounds in its own units,
    `start` (default: the geometric or arithmetic middle of the bounds, by `scale`), `scale`
    "log" | "sigmoid" (default by quantity)."""

    path: str
    lower: float
    upper: float
    start: float | None = None
    scale: str | None = None

    def __post_init__(self):
        q = self.quantity
        if q not in QUANTITIES:
            raise OptimisationInputError(
                f"variable {self.path!r}: unknown quantity {q!r}; valid quantities: {QUANTITIES} "
                "(path form [STAGE.]MEMBER.QUANTITY, e.g. 'sun.radial_stiffness')")
        lo, hi = float(self.lower), float(self.upper)
        if not (math.isfinite(lo) and math.isfinite(hi)):
            raise OptimisationInputError(f"variable {self.path!r}: bounds must be finite, got ({lo}, {hi})")
        if not lo < hi:
            raise OptimisationInputError(
                f"variable {self.path!r}: bounds reversed or empty: lower {lo:g} must be < upper {hi:g}")
        if self.scale_ not in ("log", "sigmoid"):
            raise OptimisationInputError(f"variable {self.path!r}: `scale` must be 'log' or 'sigmoid', got {self.scale!r}")
        if self.scale_ == "log" and lo <= 0:
            raise OptimisationInputError(f"variable {self.path!r}: a log-scaled variable needs lower > 0, got {lo:g}")
        s = self.start_
        if not (math.isfinite(s) and lo < s < hi):
            raise OptimisationInputError(
                f"variable {self.path!r}: start {s:g} must lie strictly inside its bounds ({lo:g}, {hi:g})")

    @property
    def quantity(self) -> str:
        return self.path.rsplit(".", 1)[-1]

    @property
    def target(self) -> str:
        return self.path.rsplit(".", 1)[0] if "." in self.path else ""

    @property
    def scale_(self) -> str:
        return self.scale or _DEFAULT_SCALE.get(self.quantity, "sigmoid")

    @property
    def start_(self) -> float:
        if self.start is not None:
            return float(self.start)
        if self.scale_ == "log":
            return math.sqrt(float(self.lower) * float(self.upper))
        return 0.5 * (float(self.lower) + float(self.upper))

    def _ends(self):
        lo, hi = float(self.lower), float(self.upper)
        return (math.log(lo), math.log(hi)) if self.scale_ == "log" else (lo, hi)

    @staticmethod
    def fraction(z):
        """Position of unconstrained `z` inside the bounds, in (0, 1) along the variable's scale
        (log or linear): 0 at the lower bound, 1 at the upper, reached only as z → ∓∞."""
        return jax.nn.sigmoid(z)

    def to_physical(self, z):
        return self.from_fraction(self.fraction(z))

    def from_fraction(self, u):
        """Value at fraction `u` ∈ [0, 1] of the bounds along the variable's scale (traceable):
        the box-constrained coordinates of :mod:`optim.newton`, which reach the bounds exactly."""
        a, b = self._ends()
        x = a + (b - a) * u
        return jnp.exp(x) if self.scale_ == "log" else x

    def to_fraction(self, value: float | None = None) -> float:
        """Inverse of :meth:`from_fraction`; `value` (default the start) must lie in the closed bounds."""
        v = self.start_ if value is None else float(value)
        if not (float(self.lower) <= v <= float(self.upper)):
            raise OptimisationInputError(
                f"variable {self.path!r}: value {v:g} must lie inside its bounds "
                f"[{float(self.lower):g}, {float(self.upper):g}]")
        a, b = self._ends()
        x = math.log(v) if self.scale_ == "log" else v
        return min(1.0, max(0.0, (x - a) / (b - a)))

    def to_unconstrained(self, value: float | None = None) -> float:
        v = self.start_ if value is None else float(value)
        if not (float(self.lower) < v < float(self.upper)):
            raise OptimisationInputError(
                f"variable {self.path!r}: value {v:g} must lie strictly inside its bounds "
                f"({float(self.lower):g}, {float(self.upper):g})")
        a, b = self._ends()
        x = math.log(v) if self.scale_ == "log" else v
        s = (x - a) / (b - a)
        return math.log(s / (1.0 - s))

    def to_dict(self) -> dict:
        return {"path": self.path, "lower": float(self.lower), "upper": float(self.upper),
                "start": self.start_, "scale": self.scale_}

    @staticmethod
    def parse(text: str) -> "Variable":
        """``PATH=START:LOWER:UPPER`` or ``PATH=LOWER:UPPER`` (the command line's form)."""
        if "=" not in text:
            raise OptimisationInputError(f"variable {text!r}: expected PATH=START:LOWER:UPPER or PATH=LOWER:UPPER")
        path, rng = text.split("=", 1)
        try:
            nums = [float(x) for x in rng.split(":")]
        except ValueError:
            raise OptimisationInputError(f"variable {text!r}: bounds must be numbers") from None
        if len(nums) == 3:
            return Variable(path.strip(), nums[1], nums[2], start=nums[0])
        if len(nums) == 2:
            return Variable(path.strip(), nums[0], nums[1])
        raise OptimisationInputError(f"variable {text!r}: expected START:LOWER:UPPER or LOWER:UPPER")


# --------------------------------------------------------------------------------------------
# resolution against a model and the leaf edits
# --------------------------------------------------------------------------------------------


def _members(model) -> list[str]:
    out = []
    for lab in model.dof_labels:
        if lab.endswith(".x"):
            out.append(lab[:-2])
    return out


def _mesh_indices(model, target: str, path: str) -> tuple[int, ...]:
    stage = None
    kind = target
    if "." in target:
        st, kind = target.split(".", 1)
        try:
            stage = int(st)
        except ValueError:
            stage = None
            prefixes = sorted({lab.split(".", 1)[0] for lab in model.mesh_labels if "." in lab})
            idx = tuple(j for j, lab in enumerate(model.mesh_labels)
                        if lab.startswith(st + ".") and (kind == "all" or model.mesh_kinds[j] == kind))
            if idx:
                return idx
            raise OptimisationInputError(
                f"variable {path!r}: no {kind!r} meshes in stage {st!r} (stage prefixes: {prefixes})")
    if kind not in _MESH_KINDS:
        raise OptimisationInputError(
            f"variable {path!r}: unknown mesh group {kind!r}; valid: {_MESH_KINDS} with an optional stage prefix")
    idx = tuple(j for j in range(model.n_meshes)
                if (kind == "all" or model.mesh_kinds[j] == kind) and (stage is None or model.mesh_stage[j] == stage))
    if not idx:
        raise OptimisationInputError(f"variable {path!r}: the model has no {kind!r} meshes")
    return idx


def resolve(model, variables: Sequence[Variable]) -> list[tuple]:
    """Check every variable against `model` and return its edit: a tuple (kind, indices…).
    Raises :class:`OptimisationInputError` naming an unknown path, with the valid choices."""
    edits = []
    names = [v.path for v in variables]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise OptimisationInputError(f"variables named twice: {dup}")
    for v in variables:
        q, t = v.quantity, v.target
        if q == "radial_stiffness":
            lab = {l: i for i, l in enumerate(model.dof_labels)}
            if f"{t}.x" not in lab or f"{t}.y" not in lab:
                raise OptimisationInputError(
                    f"variable {v.path!r}: unknown member {t!r} (members with radial dofs: {_members(model)})")
            edits.append(("stiffness", lab[f"{t}.x"], lab[f"{t}.y"]))
        elif q == "damping":
            edits.append(("damping", _mesh_indices(model, t, v.path)))
        elif q == "mu":
            idx = [i for i, el in enumerate(model.elements) if isinstance(el, ClutchFamily)]
            if not idx or t not in ("clutch",) + tuple(model.elements[idx[0]].labels):
                raise OptimisationInputError(
                    f"variable {v.path!r}: unknown clutch {t!r} (the model has "
                    f"{list(model.elements[idx[0]].labels) if idx else 'no clutch'}; use 'clutch.mu')")
            fam = model.elements[idx[0]]
            lane = 0 if t == "clutch" else fam.labels.index(t)
            edits.append(("mu", idx[0], lane))
        elif q == "tolerance":
            if t != "pin_error":
                raise OptimisationInputError(f"variable {v.path!r}: the only tolerance is 'pin_error.tolerance'")
            edits.append(("tolerance",))
    return edits


def apply_values(model, variables: Sequence[Variable], edits, values):
    """`model` with the design `values` (sequence, in the order of `variables`) applied as leaf
    edits (``eqx.tree_at``); differentiable in `values`. ``tolerance`` is not a model edit (the
    robust objective reads it)."""
    for v, e, x in zip(variables, edits, values):
        kind = e[0]
        if kind == "stiffness":
            i, j = e[1], e[2]
            K = model.stiffness.at[i, i].add(x).at[j, j].add(x)
            # the bearing's viscous damping at the network's default support damping ratio
            c = 2.0 * SUPPORT_DAMPING_RATIO * jnp.sqrt(x * model.mass[i, i])
            C = model.damping.at[i, i].add(c).at[j, j].add(c)
            model = eqx.tree_at(lambda m: (m.stiffness, m.damping), model, (K, C))
        elif kind == "damping":
            idx = jnp.asarray(e[1])
            c = model.meshes.damping.at[idx].set(x)
            model = eqx.tree_at(lambda m: m.meshes.damping, model, c)
        elif kind == "mu":
            k, lane = e[1], e[2]
            fam = model.elements[k]
            factor = x / fam.mu_dynamic[lane]
            fam2 = eqx.tree_at(lambda f: (f.mu_dynamic, f.mu_static), fam,
                               (fam.mu_dynamic.at[lane].multiply(factor), fam.mu_static.at[lane].multiply(factor)))
            els = tuple(fam2 if i == k else el for i, el in enumerate(model.elements))
            model = eqx.tree_at(lambda m: (m.elements, m.loads.const), model, (els, model.loads.const * factor))
    return model


def values_dict(variables: Sequence[Variable], values) -> dict[str, float]:
    return {v.path: float(np.asarray(x)) for v, x in zip(variables, values)}
