"""gearjax.fast_fixed: the batched fixed-step RK4 kernel equals simulate(method="fixed") lane by lane
(the same equations, step rule and sample times), on every code path of its specialisation."""

import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

jax.config.update("jax_enable_x64", True)

import gearjax.network as nw  # noqa: E402
from gearjax.fast_fixed import batch_models, fixed_sweep  # noqa: E402
from gearjax.mesh_forms import HarmonicStiffness, RectangularWaveStiffness  # noqa: E402
from gearjax.solve import simulate  # noqa: E402

K = 2.0e8
R1, R2 = 0.03, 0.05
I1, I2 = 0.5 * R1**2, 0.8 * R2**2
ME = 1.0 / (R1**2 / I1 + R2**2 / I2)
F0 = 0.3 * math.sqrt(K / ME) / (2 * math.pi)
COMMON = dict(n_transient=3, n_periods=4, y0="zero")


def pair(*, law="deadzone", planar=False, te_freq=None, load_amp=0.0, rect=False):
    """Two gears, one mesh (backlash 1 µm), torque on the pinion; optional planar dofs (the back
    flank is then not the mirror of the drive row), transmission-error and load harmonics."""
    dofs = "planar" if planar else "torsional"
    bodies = [nw.Body("p", "gear", mass=0.4, inertia=I1, radius=R1, dofs=dofs),
              nw.Body("g", "gear", mass=1.2, inertia=I2, radius=R2, dofs=dofs, orbit_radius=R1 + R2 + 0.01)]
    kxy = dict(k_x=3e8, k_y=3e8) if planar else {}
    supports = [nw.Support("sp", "p", k_u=4e7, **kxy), nw.Support("sg", "g", k_u=6e7, **kxy)]
    stiff = RectangularWaveStiffness(0.8 * K, 0.4 * K, 1.6) if rect else HarmonicStiffness(K, 0.2 * K)
    te = dict(te_amp=[0.3e-6], te_freq=[te_freq], te_phase=[0.4]) if te_freq else {}
    mesh = [nw.Mesh("m", "p", "g", stiffness=stiff, frequency=F0, damping_ratio=0.05, backlash=1e-6,
                    te_const=0.1e-6, **te)]
    loads = [nw.Load("p", value=20.0, amplitude=load_amp, frequency=F0)]
    kw = dict(backlash_sharpness=20.0) if law == "smooth" else {}
    return nw.assemble(nw.Network(bodies, supports, mesh, loads), backlash_law=law, **kw)


def freq(m):
    return m.mesh_frequency


VALS = np.array([1.0, 2.5]) * F0  # fixed_step_count 25 and 16: the second lane is masked in its chunk


def _rel(a, b):
    a, b = np.asarray(a), np.asarray(b)
    return np.max(np.abs(a - b)) / np.max(np.abs(b))


def _check_against_simulate(model, vals, lanes, tol=1e-12, **kw):
    res = fixed_sweep(model, freq, vals, chunk_size=4, **COMMON, **kw)
    assert np.all(np.asarray(res.status) == 0)
    for i in lanes:
        f = vals[i]
        mi = eqx.tree_at(freq, model, jnp.array([f]))
        ri = simulate(mi, method="fixed", saveat="poincare", **COMMON)
        assert int(res.steps_per_period[i]) == ri.steps_per_period
        np.testing.assert_allclose(np.asarray(res.ts[i]), np.asarray(ri.ts), rtol=1e-14)
        for name in ("q", "qdot", "mesh_deflection", "q_end", "qdot_end"):
            assert _rel(getattr(res, name)[i], getattr(ri, name)) <= tol, name
    return res


@pytest.mark.parametrize(
    "kw, lanes",
    [
        (dict(law="deadzone", te_freq=2 * F0, load_amp=5.0), (0, 1)),  # tabulated k, e, ė, load harmonic
        (dict(law="smooth", te_freq=0.37 * F0), (1,)),  # incommensurate TE: evaluated in the loop
        (dict(law="deadzone", planar=True, rect=True), (1,)),  # two separate flanks (back row ≠ −V)
    ],
    ids=["tabulated", "in-loop", "two-flank"],
)
def test_equals_simulate_fixed(kw, lanes):
    _check_against_simulate(pair(**kw), VALS, lanes)


def test_chunks_and_models_list_and_float32():
    model = pair(te_freq=2 * F0)
    a = fixed_sweep(model, freq, VALS, chunk_size=4, **COMMON)
    # one lane per chunk and a list of models: the same numbers (rounding only)
    b = fixed_sweep(batch_models(model, freq, VALS), chunk_size=1, **COMMON)
    assert _rel(b.q, a.q) <= 1e-13 and np.asarray(b.values).shape == (2, 0)
    np.testing.assert_array_equal(np.asarray(b.steps_per_period), np.asarray(a.steps_per_period))
    # float32 kernel: single-precision rounding over ~170 steps
    c = fixed_sweep(model, freq, VALS, chunk_size=4, dtype=jnp.float32, **COMMON)
    assert 1e-9 < _rel(c.q, a.q) <= 1e-4
    # a forced step count per lane is honoured
    d = fixed_sweep(model, freq, VALS, chunk_size=4, steps_per_period=[40, 32], **COMMON)
    np.testing.assert_allclose(np.asarray(d.dt), 1.0 / VALS / np.array([40, 32]), rtol=1e-14)


def test_bad_input():
    model = pair()
    with pytest.raises(ValueError, match="n_periods"):
        fixed_sweep(model, freq, VALS, n_periods=0)
    with pytest.raises(ValueError, match="chunk_size"):
        fixed_sweep(model, freq, VALS, n_periods=2, chunk_size=0)
    with pytest.raises(ValueError, match="non-empty"):
        fixed_sweep(model, freq, [], n_periods=2)
    with pytest.raises(ValueError, match="dtype"):
        fixed_sweep(model, freq, VALS, n_periods=2, dtype=jnp.int32)
    with pytest.raises(ValueError, match="y0"):
        fixed_sweep(model, freq, VALS, n_periods=2, y0="rest")
    with pytest.raises(ValueError, match="period"):
        fixed_sweep(model, freq, VALS, n_periods=2, period=-1.0)
    net = nw.Network([nw.Body("p", "gear", inertia=I1, radius=R1), nw.Body("g", "gear", inertia=I2, radius=R2)],
                     [nw.Support("sp", "p", k_u=4e7), nw.Support("sg", "g", k_u=6e7)],
                     [nw.Mesh("m", "p", "g", stiffness=K, frequency=F0)],
                     clutches=[nw.Clutch("c", "p", "g", mu_static=0.1, normal_force=100.0, r_outer=0.04)])
    with pytest.raises(ValueError, match="meshes and loads only"):
        fixed_sweep(nw.assemble(net), n_periods=2)


def test_sweep_method_fast_equals_fixed_path_at_exact_counts():
    """gearjax.sweep(method="fast") is the fixed path (exact step counts) through the batch kernel:
    the same Poincaré samples, mesh forces and step counts; bad options name themselves."""
    from gearjax.sweep import sweep

    model = pair(te_freq=2 * F0)
    kw = dict(n_transient=3, n_periods=4, y0="zero", progress=False, steps_per_period=24)  # one compilation each
    a = sweep(model, freq, VALS, method="fast", **kw)
    b = sweep(model, freq, VALS, method="fixed", step_grid=None, **kw)
    np.testing.assert_array_equal(np.asarray(a.steps_per_period), np.asarray(b.steps_per_period))
    for name in ("ts", "q", "qdot", "mesh_deflection", "mesh_force", "q_end", "t_end", "num_steps"):
        assert _rel(getattr(a, name), getattr(b, name)) <= 1e-12, name
    with pytest.raises(ValueError, match="rtol"):
        sweep(model, freq, VALS, method="fast", n_periods=2, rtol=1e-6, progress=False)
    with pytest.raises(ValueError, match="poincare"):
        sweep(model, freq, VALS, method="fast", n_periods=2, saveat="dense", progress=False)
