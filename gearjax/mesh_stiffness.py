"""One entry point from a gear pair to a mesh-stiffness form the dynamics can use.

``mesh_stiffness_form(pair, material, method=...)`` returns an
:class:`~gearjax.mesh_forms.AbstractMeshStiffness` over the mesh phase p [cycles]
(p = θ z₁ / 2π, θ the driving gear's rotation, p = 0 where a tooth pair enters contact):

- ``"energy"`` — the potential-energy k(θ) of :mod:`gearjax.energy_method` as its first
  ``n_harmonics`` Fourier terms (the micro-planetary paper's eq 9), the coefficients integrated
  exactly along the path of contact (:func:`gearjax.energy_method.mesh_stiffness_fourier`): smooth
  in every geometric parameter, so ``jax.grad`` through the profile shift matches finite
  differences (the number of pairs in contact enters through the moving contact limits);
- ``"energy-sampled"`` — the same curve sampled at ``n_samples`` points over one mesh period and
  fitted by least squares (the older route; its coefficients jump in the profile shift wherever a
  contact limit crosses a sample, by up to ~Δk/``n_samples``);
- ``"rectangular"`` — the rectangular wave (the two-speed transmission paper's eqs 1–4) whose levels are the mean
  energy-method stiffness in the ⌊ε⌋-pair and (⌊ε⌋+1)-pair zones and whose duty is from ε;
- ``"harmonic"`` — k_n + k_m cos(2πp + φ) (Sun, Wu, Yan & Zhao, eq 7) with k_n, k_m, φ from the exact
  first harmonic of the energy-method curve;
- ``"mean"`` — constant, the exact cycle mean (1/p_b)∫k_pair ds of the energy method;
- ``"iso6336"`` — constant c_γα·b of ISO 6336-1 method B.
"""

from __future__ import annotations

import jax.numpy as jnp

from . import energy_method as ts
from .mesh_forms import (
    AbstractMeshStiffness,
    ConstantStiffness,
    FourierStiffness,
    HarmonicStiffness,
    RectangularWaveStiffness,
    fourier_fit,
)

METHODS = ("energy", "energy-sampled", "rectangular", "harmonic", "mean", "iso6336")


def mesh_stiffness_form(pair, material=None, *, method: str = "energy", n_harmonics: int = 15,
                        n_samples: int = 512) -> AbstractMeshStiffness:
    """Mesh-stiffness form of ``pair`` by ``method`` (see module docstring). Units N/m.

    ``n_samples`` is used by the sampled methods only ("energy-sampled", "rectangular"). The
    "energy", "harmonic" and "mean" forms are traceable (``jit``/``grad``/``vmap`` over the pair's
    array leaves); "rectangular" is differentiable only away from the zone boundaries."""
    if method not in METHODS:
        raise ValueError(f"`method` must be one of {', '.join(METHODS)}, got {method!r}")
    material = ts.Material() if material is None else material
    if method == "iso6336":
        return ConstantStiffness(ts.iso6336_stiffness(pair)["c_gamma_times_b"])
    if method == "mean":
        return ConstantStiffness(ts.mean_mesh_stiffness(pair, material))
    if method == "energy":
        return FourierStiffness(*ts.mesh_stiffness_fourier(pair, material, n_harmonics))
    if method == "harmonic":
        k0, a, b = ts.mesh_stiffness_fourier(pair, material, 1)
        return HarmonicStiffness(k0, jnp.hypot(a[0], b[0]), jnp.arctan2(-b[0], a[0]))
    theta, k = ts.mesh_stiffness_curve(pair, material, n_samples=n_samples)
    phase = jnp.asarray(theta) * pair.gear1.teeth / (2 * jnp.pi)
    if method == "energy-sampled":
        return fourier_fit(phase, k, n_harmonics)
    eps = pair.contact_ratio
    w = eps - jnp.floor(eps)
    frac = phase - jnp.floor(phase)
    in_more = frac < w
    k = jnp.asarray(k)
    k_more = jnp.sum(jnp.where(in_more, k, 0.0)) / jnp.maximum(jnp.sum(in_more), 1)
    k_less = jnp.sum(jnp.where(in_more, 0.0, k)) / jnp.maximum(jnp.sum(~in_more), 1)
    return RectangularWaveStiffness(k_less, k_more - k_less, eps)
