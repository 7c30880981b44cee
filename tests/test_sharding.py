"""gearjax.sweep over several devices: the sweep sharded with ``jax.shard_map`` over 4 host
devices equals the single-device sweep to 1e-12 (relative), padding included.

The device count is fixed when JAX starts, so the check runs in a subprocess started with
``XLA_FLAGS=--xla_force_host_platform_device_count=4``; it also records that the raw outputs
really were spread over 4 devices (the lane axis split 4 ways), not gathered on one.
"""

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

SCRIPT = textwrap.dedent(r"""
    import json, math
    import jax
    jax.config.update("jax_enable_x64", True)
    import numpy as np
    import gearjax.network as nw
    import gearjax.sweep as sw
    from gearjax.mesh_forms import HarmonicStiffness

    K, R1, R2 = 2.0e8, 0.03, 0.05
    I1, I2 = 0.5 * R1**2, 0.8 * R2**2
    ME = 1.0 / (R1**2 / I1 + R2**2 / I2)
    F0 = 0.3 * math.sqrt(K / ME) / (2 * math.pi)
    bodies = [nw.Body("p", "gear", inertia=I1, radius=R1), nw.Body("g", "gear", inertia=I2, radius=R2)]
    supports = [nw.Support("sp", "p", k_u=4e7), nw.Support("sg", "g", k_u=6e7)]
    mesh = [nw.Mesh("m", "p", "g", stiffness=HarmonicStiffness(K, 0.3 * K), frequency=F0,
                    damping_ratio=0.05, backlash=2e-6)]
    model = nw.assemble(nw.Network(bodies, supports, mesh, [nw.Load("p", value=5.0)]), backlash_law="deadzone")

    spread = []
    to_host = sw._to_host
    def spy(tree):
        spread.append(len(tree.q.sharding.device_set))
        return to_host(tree)
    sw._to_host = spy

    # 5 values, one compiled bucket (a forced step count: the counts are tested in test_sweep.py);
    # on 4 devices the chunk is padded to 8 lanes, 2 per device
    vals = np.array([1.0, 0.8, 0.85, 0.9, 0.95]) * F0
    kw = dict(n_transient=20, n_periods=6, saveat="dense", n_per_period=4, y0="zero", progress=False,
              steps_per_period=32)
    one = sw.sweep(model, lambda m: m.mesh_frequency, vals, **kw)
    spread_one = list(spread)
    spread.clear()
    four = sw.sweep(model, lambda m: m.mesh_frequency, vals, devices="all", **kw)
    out = {"n_devices": len(jax.devices()), "result_devices": four.n_devices,
           "spread_single": spread_one, "spread_sharded": list(spread),
           "spp": np.asarray(four.steps_per_period).tolist(),
           "spp_single": np.asarray(one.steps_per_period).tolist(),
           "status": np.asarray(four.status).tolist()}
    for name in ("q", "qdot", "mesh_force", "mesh_deflection", "q_end", "ts"):
        a, b = np.asarray(getattr(four, name)), np.asarray(getattr(one, name))
        out[name] = float(np.max(np.abs(a - b)) / np.max(np.abs(b)))
    print("RESULT " + json.dumps(out))
""")


@pytest.fixture(scope="module")
def sharded():
    # the suite's own compile flags (conftest) stay on; the device count is added to them
    flags = (os.environ.get("XLA_FLAGS", "") + " --xla_force_host_platform_device_count=4").strip()
    env = dict(os.environ, XLA_FLAGS=flags, JAX_PLATFORMS="cpu")
    root = Path(__file__).resolve().parents[1]
    env["PYTHONPATH"] = str(root) + os.pathsep + env.get("PYTHONPATH", "")
    proc = subprocess.run([sys.executable, "-c", SCRIPT], capture_output=True, text=True, env=env,
                          cwd=root, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    line = [ln for ln in proc.stdout.splitlines() if ln.startswith("RESULT ")][-1]
    return json.loads(line[len("RESULT "):])


def test_sharded_sweep_equals_single_device(sharded):
    r = sharded
    assert r["n_devices"] == 4 and r["result_devices"] == 4
    assert r["spread_single"] == [1] and r["spread_sharded"] == [4]  # the lane axis split 4 ways
    assert r["spp"] == r["spp_single"] == [32] * 5
    assert r["status"] == [0] * 5
    for name in ("q", "qdot", "mesh_force", "mesh_deflection", "q_end", "ts"):
        assert r[name] <= 1e-12, (name, r[name])


def test_bad_devices_argument():
    import gearjax.sweep as sw

    with pytest.raises(ValueError, match="devices"):
        sw.sweep_mesh("gpu-please")
    with pytest.raises(ValueError, match="must lie in 1.."):
        sw.sweep_mesh(10_000)
    assert sw.sweep_mesh(None) is None and sw.sweep_mesh(1) is None
