"""``gearjax sweep`` and ``gearjax bifurcation``: the numbers the commands print and save are
checked against a reference built independently — the builder run at every value (no power-law
prediction of the swept leaves), :func:`gearjax.sweep.sweep` over those leaves, and the metrics
recomputed with numpy (RMS about the mean; the "ideal" load-sharing coefficient written out).

Cost: one compilation (three speeds in one step-count bucket; the reference and the bifurcation
command reuse it because they run the same configuration in the same process) and nine model
builds of a small geometric stage.
"""

import json

import jax
import numpy as np
import pytest

jax.config.update("jax_enable_x64", True)

from gearjax import config  # noqa: E402
from gearjax.cli import main  # noqa: E402
from gearjax.cli import sweep as cs  # noqa: E402

SPEEDS = (1000.0, 1020.0, 1040.0)
RANGE = "1000:1040:3"
BASE = ["--preset", "ngw3-sugar-mill", "--stage", "I", "--speed-rpm", RANGE, "--periods", "6",
        "--transient", "600", "--samples", "4", "--stability", "1", "--quiet"]


def _build(v):
    return config.stage_model_from_config(config.load_preset("ngw3-sugar-mill"), stage="I", speed_rpm=v,
                                          damping_ratio=0.05)[0]


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    import contextlib
    import io

    out = tmp_path_factory.mktemp("cli_sweep")
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        rc = main(["sweep", *BASE, "--body", "sun.u", "--json", "--plot", "--out", str(out / "s")])
    assert rc == 0
    summary = json.loads(buf.getvalue())
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        rc = main(["bifurcation", *BASE, "--json", "--plot", "--out", str(out / "b")])
    assert rc == 0
    bif = json.loads(buf.getvalue())
    # reference: the builder at every value, the swept leaves found here by comparing two builds
    import gearjax.sweep as sw

    models = [_build(v) for v in SPEEDS]
    la, lb = jax.tree_util.tree_leaves(models[0]), jax.tree_util.tree_leaves(models[-1])
    idx = tuple(j for j, (a, b) in enumerate(zip(la, lb)) if not np.array_equal(np.asarray(a), np.asarray(b)))
    cols = tuple(np.stack([np.asarray(jax.tree_util.tree_leaves(m)[j]) for m in models]) for j in idx)
    period = np.array([1.0 / float(np.max(np.asarray(m.mesh_frequency))) for m in models])
    ref = sw.sweep(models[0], cs._where(idx), cols, period=period, n_periods=6, n_transient=600, saveat="dense",
                   n_per_period=4, stability=1.0, chunk_size=None, devices=None, progress=False)
    return out, summary, bif, ref, models[0]


# The middle speed's leaves come from the command's power-law prediction, the reference's from
# the builder: they agree to round-off, and 600 lightly damped periods amplify that in the RMS of
# the fluctuation about its mean to ~1e-9 (measured 1.07e-9 at the middle speed, which moves with
# compiler rounding; the end speeds are built the same way on both sides).
RTOL = 1e-8


def test_sweep_numbers_match_independent_reference(runs):
    out, summary, _, ref, model = runs
    assert summary["values"] == list(SPEEDS) and summary["compiled_buckets"] == 1 and summary["failed_values"] == []
    rec = json.loads((out / "s" / "sweep.json").read_text())
    assert rec["sweep"]["leaf_values"] == "power law" and "meshes.frequency" in rec["sweep"]["swept_leaves"]
    assert rec["gearjax_version"] and rec["inputs"]["config"]["system"]["name"]
    d = np.asarray(ref.mesh_deflection)  # (S, T, m)
    rms = np.sqrt(np.mean((d - d.mean(axis=1, keepdims=True)) ** 2, axis=1))
    assert np.all(rms > 1e-9)  # a real response (the stage is loaded, the stiffness varies)
    for j, lab in enumerate(model.mesh_labels):
        np.testing.assert_allclose(summary["rms_dte_m"][lab], rms[:, j], rtol=RTOL)
    # load sharing (Sun, Wu, Yan & Zhao eq 1, the default definition): max over the window of
    # max_n F⁺_n(t) / mean_n F⁺_n(t), F⁺ = max(F, 0)
    f = np.asarray(ref.mesh_force)
    assert rec["summary"]["load_sharing_definition"] == "instantaneous"
    from gearjax.analysis import named_mesh_groups

    groups = named_mesh_groups(model)
    assert set(groups) == {"0.sun-planet", "0.ring-planet"} == set(summary["load_sharing_max"])
    for g, ix in groups.items():
        fg = f[:, :, list(ix)]
        fp = np.maximum(fg, 0.0)
        want = np.max(np.max(fp, axis=2) / np.mean(fp, axis=2), axis=1)
        np.testing.assert_allclose(summary["load_sharing_max"][g], want, rtol=RTOL)
        assert all(1.0 <= m < 2.0 for m in summary["load_sharing_max"][g])
    q = np.asarray(ref.q)[:, :, model.dof_labels.index("sun.u")]
    np.testing.assert_allclose(summary["body_amplitude"], 0.5 * np.ptp(q, axis=1), rtol=RTOL)
    z = np.load(out / "s" / "sweep.npz")
    np.testing.assert_array_equal(z["values"], SPEEDS)
    assert z["rms_dte_m"].shape == (3, model.n_meshes) and (out / "s" / "sweep.png").stat().st_size > 10_000


def test_bifurcation_points_and_motion(runs):
    out, _, bif, ref, model = runs
    pts = np.asarray(ref.mesh_deflection)[:, ::4, 0]  # default output: the first mesh's deflection
    z = np.load(out / "b" / "bifurcation.npz")
    np.testing.assert_allclose(z["poincare"], pts, rtol=1e-12)
    assert bif["output"] == model.mesh_labels[0]
    # damped, forced at one frequency: period-1 after the transient, i.e. the points repeat
    spread = np.ptp(pts, axis=1) / np.max(np.abs(pts))
    assert np.all(spread < 1e-7)
    assert [m["type"] for m in bif["motion"]] == ["period-1"] * 3
    assert bif["intervals"] == [{"from": 1000.0, "to": 1040.0, "type": "period-1", "n_values": 3}]
    assert (out / "b" / "bifurcation.png").stat().st_size > 10_000


@pytest.mark.parametrize("extra, message", [
    (["--speed-rpm", "3000:1000:5"], "FROM must be < TO"),
    (["--speed-rpm", f"1:2:{cs.MAX_VALUES + 1}"], "N must lie in 2.."),
    (["--speed-rpm", "0:1000:3"], "must be > 0"),
    (["--speed-rpm", "10:20"], "FROM:TO:N"),
    (["--omega-h", "0.5:1:3"], "two-speed train only"),
    (["--damping-ratio", "0.5:1.5:3"], "[0, 1)"),
    ([], "exactly one swept quantity"),
])
def test_bad_input_one_line_error(tmp_path, capsys, extra, message):
    argv = ["sweep", "--preset", "ngw3-sugar-mill", "--stage", "I", "--out", str(tmp_path / "o"), *extra]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("gearjax: error:") and message in err[0], err


def test_range_parser():
    np.testing.assert_allclose(cs.parse_range("1:2:5", "--x"), [1.0, 1.25, 1.5, 1.75, 2.0], rtol=0, atol=0)
