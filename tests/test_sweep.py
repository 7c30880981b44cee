"""gearjax.sweep: vmap sweeps (bucketed by fixed step count, chunked) and continuation, checked
against independent references (a Python loop of `simulate` calls, `fixed_step_count` per value)."""

import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

jax.config.update("jax_enable_x64", True)

import gearjax.network as nw  # noqa: E402
from gearjax.mesh_forms import HarmonicStiffness  # noqa: E402
from gearjax.solve import fixed_step_count, simulate  # noqa: E402
from gearjax.sweep import SweepResult, continuation, grid_step_count, sweep  # noqa: E402

K = 2.0e8
R1, R2 = 0.03, 0.05
I1, I2 = 0.5 * R1**2, 0.8 * R2**2
ME = 1.0 / (R1**2 / I1 + R2**2 / I2)
F0 = 0.3 * math.sqrt(K / ME) / (2 * math.pi)  # mesh frequency at 0.3 × the mesh natural frequency


def gear_pair(*, backlash=0.0, law="none", k_var=0.2, load=50.0, f=F0):
    """Two gears on torsional shafts to ground, one mesh (k̄ + k_var k̄ cos), torque on the pinion."""
    bodies = [nw.Body("p", "gear", inertia=I1, radius=R1), nw.Body("g", "gear", inertia=I2, radius=R2)]
    supports = [nw.Support("sp", "p", k_u=4e7), nw.Support("sg", "g", k_u=6e7)]
    mesh = [nw.Mesh("m", "p", "g", stiffness=HarmonicStiffness(K, k_var * K), frequency=f,
                    damping_ratio=0.05, backlash=backlash)]
    return nw.assemble(nw.Network(bodies, supports, mesh, [nw.Load("p", value=load)]), backlash_law=law)


def freq(m):
    return m.mesh_frequency


COMMON = dict(n_transient=3, n_periods=4, y0="zero")


@pytest.fixture(scope="module")
def pair():
    return gear_pair()


def test_sweep_equals_loop_buckets_and_chunks(pair):
    vals = np.array([4.0, 1.0, 5.0]) * F0  # fixed_step_count: 16, 49, 16 → two buckets
    res = sweep(pair, freq, vals, progress=False, step_grid=None, **COMMON)
    assert isinstance(res, SweepResult) and res.failed.size == 0 and np.all(np.asarray(res.status) == 0)
    assert res.q.shape == (3, 4, 2) and res.poincare("mesh_force").shape == (3, 4)
    expect_spp = []
    for i, f in enumerate(vals):
        mi = eqx.tree_at(freq, pair, jnp.array([f]))
        expect_spp.append(fixed_step_count(mi))
        ri = simulate(mi, method="fixed", **COMMON)
        assert ri.steps_per_period == expect_spp[-1]
        for name in ("ts", "q", "qdot", "mesh_force", "mesh_deflection", "q_end"):
            a, b = np.asarray(getattr(res, name)[i]), np.asarray(getattr(ri, name))
            assert np.max(np.abs(a - b)) <= 1e-12 * np.max(np.abs(b)), name
        assert int(res.num_steps[i]) == int(ri.num_steps)
    # bucketing: every lane ran at its own count, and there really were two different counts
    assert np.asarray(res.steps_per_period).tolist() == expect_spp
    assert len(set(expect_spp)) == 2
    np.testing.assert_allclose(np.asarray(res.dt), 1.0 / vals / np.array(expect_spp), rtol=1e-14)
    # poincare accessor = the once-per-period samples of the dense/poincare window
    np.testing.assert_array_equal(np.asarray(res.poincare("q", "p.u")), np.asarray(res.q[:, :, 0]))
    # chunking (one lane per call) gives the same results: integers exactly, floats to rounding
    # (XLA vectorises a batch of 1 and of 2 differently: ≤ 1 ulp seen)
    res1 = sweep(pair, freq, vals, chunk_size=1, progress=False, step_grid=None, **COMMON)
    for name in ("status", "num_steps", "steps_per_period"):
        np.testing.assert_array_equal(np.asarray(getattr(res1, name)), np.asarray(getattr(res, name)))
    for name in ("q", "qdot", "mesh_force", "q_end"):
        a, b = np.asarray(getattr(res1, name)), np.asarray(getattr(res, name))
        assert np.max(np.abs(a - b)) <= 1e-13 * np.max(np.abs(b)), name


def test_failed_lane_reported(pair, capsys):
    kk = np.array([1.0, 400.0, 1.2]) * K  # forced 24 steps/period: ρh ≈ 20 for the stiff lane
    with pytest.warns(RuntimeWarning, match="1 of 3 sweep values failed"):
        res = sweep(pair, lambda m: m.meshes.k_mean, kk, steps_per_period=24, chunk_size=2, **COMMON)
    assert np.asarray(res.status).tolist() == [0, 2, 0]
    np.testing.assert_array_equal(np.asarray(res.failed), kk[1:2])
    assert np.asarray(res.failed_index).tolist() == [1]
    ok = np.asarray(res.mesh_force)[[0, 2]]
    assert np.all(np.isfinite(ok)) and np.all(ok > 0)
    err = capsys.readouterr().err
    assert "chunk 1/2" in err and "chunk 2/2" in err and "1 failed" in err


def test_bad_input(pair):
    with pytest.raises(ValueError, match="non-empty"):
        sweep(pair, freq, [], **COMMON)
    with pytest.raises(ValueError, match="non-finite"):
        sweep(pair, freq, [F0, float("nan")], **COMMON)
    with pytest.raises(ValueError, match="array leaves"):
        sweep(pair, lambda m: m.mesh_frequency * 2, [F0], **COMMON)
    with pytest.raises(ValueError, match="array leaves"):
        sweep(pair, lambda m: m.stiffness_law, [F0], **COMMON)
    with pytest.raises(ValueError, match=r"\(S,\) or \(S, 2\)"):
        sweep(pair, lambda m: (m.mesh_frequency, m.mesh_k_mean), np.ones((2, 3)), **COMMON)
    with pytest.raises(ValueError, match="shape"):
        sweep(pair, freq, np.ones((2, 3)), **COMMON)
    with pytest.raises(ValueError, match="n_periods"):
        sweep(pair, freq, [F0], n_transient=2)
    with pytest.raises(ValueError, match="method"):
        sweep(pair, freq, [F0], method="euler", **COMMON)
    with pytest.raises(ValueError, match="chunk_size"):
        sweep(pair, freq, [F0], chunk_size=0, **COMMON)
    with pytest.raises(ValueError, match="direction"):
        continuation(pair, freq, [F0], direction="sideways", **COMMON)


def _cont(model, vals, direction, spp, n_tr=40):
    return continuation(model, freq, vals, direction=direction, steps_per_period=spp,
                        n_transient=n_tr, n_periods=4)


def test_continuation_linear_has_no_hysteresis(pair):
    vals = np.linspace(2.0, 4.0, 5) * F0  # through the parametric region of the mesh mode
    spp = fixed_step_count(eqx.tree_at(freq, pair, jnp.array([vals[0]])))
    up, down = _cont(pair, vals, "up", spp, 300), _cont(pair, vals, "down", spp, 300)
    assert np.all(np.asarray(up.status) == 0) and np.all(np.asarray(down.status) == 0)
    a, b = np.asarray(up.poincare("mesh_force")), np.asarray(down.poincare("mesh_force"))
    assert np.max(np.abs(a - b)) <= 1e-9 * np.max(np.abs(a))


def test_continuation_deadzone_runs(pair):
    """Dead-zone backlash near primary resonance, light load: up and down both run; whether the
    branches differ (jump) is recorded, not asserted (see the report)."""
    model = gear_pair(backlash=2e-6, law="deadzone", k_var=0.3, load=5.0)
    vals = np.linspace(2.6, 4.0, 6) * F0
    spp = fixed_step_count(eqx.tree_at(freq, model, jnp.array([vals[0]])))
    up, down = _cont(model, vals, "up", spp), _cont(model, vals, "down", spp)
    assert np.all(np.asarray(up.status) == 0) and np.all(np.asarray(down.status) == 0)
    a = np.ptp(np.asarray(up.mesh_deflection)[:, :, 0], axis=1)
    b = np.ptp(np.asarray(down.mesh_deflection)[:, :, 0], axis=1)
    assert np.all(np.isfinite(a)) and np.all(np.isfinite(b))


def test_adaptive_sweep_of_two_leaves_matches_loop(pair):
    """Tuple `where`, (S, 2) values, method='adaptive' (one vmap, common max_steps). The loop's
    concrete runs fuse transient and window into one solve, the traced lanes do not: agreement to
    the tolerance, not to the last bit."""
    vals = np.array([[F0, K], [2.0 * F0, 1.2 * K]])
    where = lambda m: (m.mesh_frequency, m.meshes.k_mean)  # noqa: E731
    kw = dict(n_transient=3, n_periods=4, rtol=1e-10, atol=1e-12)
    res = sweep(pair, where, vals, method="adaptive", progress=False, **kw)
    assert np.all(np.asarray(res.status) == 0) and np.all(np.asarray(res.steps_per_period) == 0)
    for i, (f, k) in enumerate(vals):
        ri = simulate(eqx.tree_at(where, pair, (jnp.array([f]), jnp.array([k]))), **kw)
        np.testing.assert_allclose(np.asarray(res.ts[i]), np.asarray(ri.ts), rtol=1e-14)
        assert np.max(np.abs(np.asarray(res.q[i]) - np.asarray(ri.q))) <= 1e-9 * np.max(np.abs(np.asarray(ri.q)))


def test_step_grid_rounds_up_and_merges_buckets(pair):
    """The default grid (4 points per doubling) rounds each stability count up to ⌈2^(k/4)⌉:
    fewer buckets, every lane at ≥ its own count, and each lane equal to `simulate` at the
    rounded count."""
    assert [grid_step_count(s, 4) for s in (16, 17, 18, 20, 21, 25, 27, 28, 33, 64)] == \
        [16, 20, 20, 20, 23, 27, 27, 32, 39, 64]
    assert grid_step_count(25, 4, n_per_period=4) == 28 and grid_step_count(25, None, 4) == 28
    for s in range(1, 400):  # closed form: smallest ⌈2^(k/4)⌉ ≥ s, and below 2^(1/4)·s + 1
        g = grid_step_count(s, 4)
        assert s <= g < 2 ** 0.25 * s + 1 and any(math.ceil(2 ** (k / 4) - 1e-9) == g for k in range(40))
    with pytest.raises(ValueError, match="step_grid"):
        grid_step_count(20, 0)
    vals = np.array([1.3, 1.25, 1.2]) * F0  # exact counts 38, 39, 41 → grid 39, 39, 46
    exact = [fixed_step_count(eqx.tree_at(freq, pair, jnp.array([f]))) for f in vals]
    assert exact == [38, 39, 41]
    res = sweep(pair, freq, vals, progress=False, **COMMON)
    assert np.asarray(res.steps_per_period).tolist() == [39, 39, 46]
    for i, f in enumerate(vals):
        ri = simulate(eqx.tree_at(freq, pair, jnp.array([f])), method="fixed",
                      steps_per_period=int(res.steps_per_period[i]), **COMMON)
        b = np.asarray(ri.q)
        assert np.max(np.abs(np.asarray(res.q[i]) - b)) <= 1e-12 * np.max(np.abs(b))


def test_per_leaf_tuple_values(pair):
    """`values` as a tuple of per-leaf arrays (S, *leaf.shape) equals the (S, k) column form."""
    where = lambda m: (m.mesh_frequency, m.meshes.k_mean)  # noqa: E731
    vals = np.array([[F0, K], [F0, 1.1 * K]])  # one bucket: one compilation shared by both calls
    a = sweep(pair, where, vals, progress=False, **COMMON)
    b = sweep(pair, where, (vals[:, :1], vals[:, 1]), progress=False, **COMMON)
    np.testing.assert_array_equal(np.asarray(a.q), np.asarray(b.q))
    assert isinstance(b.values, tuple) and b.values[0].shape == (2, 1)
    with pytest.raises(ValueError, match="one array per selected leaf"):
        sweep(pair, where, (vals[:, 0],), **COMMON)
    with pytest.raises(ValueError, match=r"values\[1\]"):
        sweep(pair, where, (vals[:, 0], vals[:1, 1]), **COMMON)
