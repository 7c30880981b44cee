"""One entry point from a gear pair to a mesh-stiffness form the dynamics can use.

``mesh_stiffness_form(pair, material, method=...)`` returns an
:class:`~gearjax.mesh_forms.AbstractMeshStiffness` over the mesh phase p [cycles]
(p = θ z₁ / 2π, θ the driving gear's rotation, p = 0 where a tooth pair enters contact):

- ``"energy"`` — the potential-energy k(θ) of :mod:`gearjax.energy_method`, sampled over one
  mesh period and fitted with ``n_harmonics`` Fourier terms (the micro-planetary paper's eq 9);
- ``"rectangular"`` — the rectangular wave (the two-speed transmission paper's eqs 1–4) whose levels are the mean
  energy-method stiffness in the ⌊ε⌋-pair and (⌊ε⌋+1)-pair zones and whose duty is from ε;
- ``"harmonic"`` — k_n + k_m cos(2πp + φ) (Sun, Wu, Yan & Zhao, eq 7) with k_n, k_m, φ from the first harmonic
  of the energy-method curve;
- ``"mean"`` — constant, the exact cycle mean (1/p_b)∫k_pair ds of the energy method;
- ``"iso6336"`` — constant c_γα·b of ISO 6336-1 method B.
"""

from __future__ import annotations

import jax.numpy as jnp

from . import energy_method as ts
from .mesh_forms import (
    AbstractMeshStiffness,
    ConstantStiffness,
    HarmonicStiffness,
    RectangularWaveStiffness,
    fourier_fit,
)

METHODS = ("energy", "rectangular", "harmonic", "mean", "iso6336")


def mesh_stiffness_form(pair, material=None, *, method: str = "energy", n_harmonics: int = 15,
                        n_samples: int = 512) -> AbstractMeshStiffness:
    """Mesh-stiffness form of ``pair`` by ``method`` (see module docstring). Units N/m."""
    if method not in METHODS:
        raise ValueError(f"`method` must be one of {', '.join(METHODS)}, got {method!r}")
    material = ts.Material() if material is None else material
    if method == "iso6336":
        return ConstantStiffness(ts.iso6336_stiffness(pair)["c_gamma_times_b"])
    if method == "mean":
        return ConstantStiffness(ts.mean_mesh_stiffness(pair, material))
    theta, k = ts.mesh_stiffness_curve(pair, material, n_samples=n_samples)
    phase = jnp.asarray(theta) * pair.gear1.teeth / (2 * jnp.pi)
    if method == "energy":
        return fourier_fit(phase, k, n_harmonics)
    if method == "harmonic":
        fit = fourier_fit(phase, k, 1)
        amp = jnp.hypot(fit.cos[0], fit.sin[0])
        return HarmonicStiffness(fit.k_mean, amp, jnp.arctan2(-fit.sin[0], fit.cos[0]))
    eps = pair.contact_ratio
    w = eps - jnp.floor(eps)
    frac = phase - jnp.floor(phase)
    in_more = frac < w
    k = jnp.asarray(k)
    k_more = jnp.sum(jnp.where(in_more, k, 0.0)) / jnp.maximum(jnp.sum(in_more), 1)
    k_less = jnp.sum(jnp.where(in_more, 0.0, k)) / jnp.maximum(jnp.sum(~in_more), 1)
    return RectangularWaveStiffness(k_less, k_more - k_less, eps)
