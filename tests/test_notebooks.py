"""Every notebook in ``notebooks/`` executes headless, start to end, without an error.

Each ``notebooks/*.py`` (jupytext ``py:percent``) is converted in memory with jupytext and
run by nbclient on the ``python3`` kernel of this interpreter, with the working directory at
the notebooks folder (as when opened there in Jupyter). The executed notebook is written to
a temporary folder, never into the repository. A cell that raises fails the test.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

jupytext = pytest.importorskip("jupytext")
nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")
kernelspec = pytest.importorskip("jupyter_client.kernelspec")

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = sorted((ROOT / "notebooks").glob("[0-9][0-9]_*.py"))
#: Seconds any one cell may take before the run counts as failed (each notebook is meant to
#: finish in a few seconds; this only catches a hang).
CELL_TIMEOUT = 180
KERNEL = "python3"
PROBE = "import sys; print(sys.executable)"


def test_the_three_notebooks_exist() -> None:
    stems = {p.stem for p in NOTEBOOKS}
    assert {"01_model_and_laws", "02_explore_fig2_fig3", "03_results"} <= stems


def test_python3_kernel_is_this_interpreter() -> None:
    """The ``python3`` kernel resolves to a kernel that nbclient can start from this venv."""
    spec = kernelspec.KernelSpecManager().get_kernel_spec(KERNEL)
    assert spec.language == "python"
    assert spec.argv[0] in ("python", "python3", sys.executable)


def _outputs(nb, output_type: str | None = None, mime: str | None = None) -> list:
    found = []
    for cell in nb.cells:
        if cell.cell_type != "code":
            continue
        for out in cell.get("outputs", []):
            if output_type is not None and out.get("output_type") != output_type:
                continue
            if mime is not None and mime not in out.get("data", {}):
                continue
            found.append(out)
    return found


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_executes(path: Path, tmp_path: Path) -> None:
    nb = jupytext.read(path)
    nb.cells.append(nbformat.v4.new_code_cell(PROBE))
    client = nbclient.NotebookClient(
        nb,
        kernel_name=KERNEL,
        timeout=CELL_TIMEOUT,
        resources={"metadata": {"path": str(path.parent)}},
        allow_errors=False,
    )
    try:
        client.execute()
    finally:
        nbformat.write(nb, tmp_path / f"{path.stem}.ipynb")
    assert _outputs(nb, output_type="error") == []
    probe = nb.cells[-1].outputs
    assert probe and probe[0]["text"].strip() == sys.executable, "kernel is not this venv"
    if path.stem == "03_results" and not (ROOT / "results" / "claims.csv").is_file():
        # No committed results in this tree: the notebook must say so instead of failing.
        shown = _outputs(nb, mime="text/markdown")
        notes = [o for o in shown if "note:" in o["data"]["text/markdown"]]
        assert notes, "03_results printed no note about the missing results"
    else:
        assert _outputs(nb, mime="image/png"), f"{path.name} showed no figure"
