"""The example notebooks (examples/*.ipynb) run, at reduced size, as part of the suite.

Each notebook is read as JSON (nbformat v4) and its code cells are executed in order in one
namespace — no Jupyter kernel — with ``GEARJAX_NOTEBOOK_SMALL=1`` (every notebook's first code
cell shrinks its work when it is set), the Agg backend, and a temporary working directory for the
figures it writes. The notebooks carry their own numerical checks (``assert`` cells against closed
forms and balances: the face-width scaling of the energy-method stiffness, Σ load shares = N, the
Parker & Lin excitation rule, ...), so a notebook whose physics drifts fails here, not only one
that raises.
"""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pytest  # noqa: E402

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
NOTEBOOKS = sorted(EXAMPLES.glob("*.ipynb"))
EXPECTED = {"mesh_stiffness", "single_stage_dynamics", "frequency_sweep", "optimisation"}


def code_cells(path: Path) -> list[str]:
    nb = json.loads(path.read_text(encoding="utf-8"))
    assert nb.get("nbformat") == 4, f"{path.name}: not an nbformat 4 notebook"
    cells = []
    for i, cell in enumerate(nb["cells"]):
        if cell["cell_type"] != "code":
            continue
        assert not cell.get("outputs"), f"{path.name}: cell {i} has committed outputs (clear them)"
        src = cell["source"]
        cells.append("".join(src) if isinstance(src, list) else src)
    return cells


def test_every_workflow_has_a_notebook():
    assert EXPECTED <= {p.stem for p in NOTEBOOKS}


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_runs(path, tmp_path, monkeypatch):
    cells = code_cells(path)
    assert cells, f"{path.name}: no code cells"
    assert "GEARJAX_NOTEBOOK_SMALL" in cells[0], f"{path.name}: the first code cell must read the size switch"
    monkeypatch.setenv("GEARJAX_NOTEBOOK_SMALL", "1")
    monkeypatch.setenv("MPLBACKEND", "Agg")
    monkeypatch.chdir(tmp_path)
    plt.close("all")
    namespace: dict = {"__name__": "__main__"}
    try:
        for i, src in enumerate(cells):
            try:
                exec(compile(src, f"{path.name}[cell {i}]", "exec"), namespace)
            except Exception as exc:  # name the cell, keep the original traceback
                raise AssertionError(f"{path.name}: code cell {i} raised {type(exc).__name__}: {exc}") from exc
        assert namespace.get("SMALL") is True, f"{path.name}: SMALL not set from GEARJAX_NOTEBOOK_SMALL"
        assert plt.get_fignums(), f"{path.name}: no figure was drawn"
        pngs = sorted(tmp_path.glob("*.png"))
        assert pngs and all(p.stat().st_size > 5000 for p in pngs), f"{path.name}: no figure file written"
    finally:
        plt.close("all")
