"""Every notebook in ``notebooks/`` executes headless, start to end, without an error.

Each ``notebooks/*.py`` (jupytext ``py:percent``) is converted in memory with jupytext and
run by nbclient on a ``python3`` kernel, with the working directory at the notebooks folder
(as when opened there in Jupyter). The kernel is pinned to this interpreter (the project's
virtual environment): a ``python3`` kernelspec naming ``sys.executable`` is written to a
temporary folder put first on ``JUPYTER_PATH``, so a user-level kernelspec of another
Python cannot take its place. The executed notebook is written to a temporary folder, never
into the repository. A cell that raises fails the test.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

jupytext = pytest.importorskip("jupytext")
nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")
kernelspec = pytest.importorskip("jupyter_client.kernelspec")
ipykernel_spec = pytest.importorskip("ipykernel.kernelspec")

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = sorted((ROOT / "notebooks").glob("[0-9][0-9]_*.py"))
#: Seconds any one cell may take before the run counts as failed (each notebook is meant to
#: finish in a few seconds; this only catches a hang).
CELL_TIMEOUT = 180
KERNEL = "python3"
PROBE = "import sys; print(sys.executable)"


@pytest.fixture(scope="module", autouse=True)
def venv_kernel(tmp_path_factory: pytest.TempPathFactory):
    """A ``python3`` kernelspec for ``sys.executable``, first on ``JUPYTER_PATH``."""
    data_dir = tmp_path_factory.mktemp("jupyter")
    ipykernel_spec.write_kernel_spec(data_dir / "kernels" / KERNEL)
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("JUPYTER_PATH", str(data_dir))
        mp.delenv("RWP_RESULTS", raising=False)  # the notebooks read the committed results/
        yield data_dir


def test_the_three_notebooks_exist() -> None:
    stems = {p.stem for p in NOTEBOOKS}
    assert {"01_model_and_laws", "02_explore_fig2_fig3", "03_results"} <= stems


def test_python3_kernel_is_this_interpreter() -> None:
    spec = kernelspec.KernelSpecManager().get_kernel_spec(KERNEL)
    assert spec.language == "python"
    assert spec.argv[0] == sys.executable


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
