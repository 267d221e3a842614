"""Every notebook in ``notebooks/`` executes headless, start to end, without an error.

Each ``notebooks/*.py`` (jupytext ``py:percent``) is converted in memory with jupytext and
run by nbclient on a ``python3`` kernel, with the working directory at the notebooks folder
(as when opened there in Jupyter). The kernel is pinned to this interpreter (the project's
virtual environment): a ``python3`` kernelspec naming ``sys.executable`` is written to a
temporary folder put first on ``JUPYTER_PATH``, so a user-level kernelspec of another
Python cannot take its place. The executed notebook is written to a temporary folder, never
into the repository. A cell that raises fails the test.

``make lab``: its command lines (``make -n``) pass ``--allow-root`` only for uid 0, print the
port JupyterLab is told to use, and sync the jupytext pairs (``notebooks/sync_pairs.py``)
instead of regenerating the ``.ipynb``. That sync, run on a copy: leaves the committed
``.py`` byte for byte as they are (a fresh clone stays clean), keeps an edited cell of either
file and the outputs, follows the file whose cells changed whichever was saved last, and
refuses, overwriting nothing, when both files of a pair changed.
"""

from __future__ import annotations

import os
import shutil
import subprocess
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


# ----------------------------------------------------------------------------- make lab

MAKE = shutil.which("make")


def _make_lines(target: str, *args: str) -> list[str]:
    """The command lines ``make`` would run for ``target`` (the venv taken as built)."""
    done = subprocess.run(
        [MAKE, "-n", "-o", ".venv/.installed-stamp", target, *args],
        cwd=ROOT, capture_output=True, text=True, timeout=60, check=True,
    )  # fmt: skip
    return done.stdout.splitlines()


@pytest.mark.skipif(MAKE is None, reason="make not installed")
def test_make_lab_allows_root_only_as_root_and_syncs_instead_of_regenerating() -> None:
    as_root = _make_lines("lab", "LAB_UID=0")
    as_user = _make_lines("lab", "LAB_UID=1000")
    (lab_root,) = [line for line in as_root if " lab " in line and "jupyter" in line]
    (lab_user,) = [line for line in as_user if " lab " in line and "jupyter" in line]
    assert "--allow-root" in lab_root.split() and "--allow-root" not in lab_user.split()
    assert any("URL" in line for line in as_root)
    (sync,) = [line for line in as_root if "sync_pairs.py" in line]
    assert "--to" not in sync.split() and "jupytext" not in sync
    assert _make_lines("lab")  # the uid of this user, whatever it is


@pytest.mark.skipif(MAKE is None, reason="make not installed")
def test_make_lab_names_the_port_it_is_given() -> None:
    (banner,) = [line for line in _make_lines("lab") if "URL" in line]
    assert ":8888/" in banner
    (banner,) = [line for line in _make_lines("lab", "LAB_ARGS=--port=9123 --no-browser")
                 if "URL" in line]  # fmt: skip
    assert ":9123/" in banner and "8888" not in banner
    (banner,) = [line for line in _make_lines("lab", "LAB_ARGS=--ServerApp.port 9124")
                 if "URL" in line]  # fmt: skip
    assert ":9124/" in banner and "8888" not in banner


def _sync_command(folder: Path, *make_args: str) -> list[str]:
    """The Makefile's sync command, on the notebooks of ``folder``, with this interpreter."""
    (line,) = [line for line in _make_lines("notebooks", *make_args) if "sync_pairs.py" in line]
    words = line.split()
    words[0] = sys.executable
    return [w.replace("notebooks/", f"{folder}/") for w in words]


def _sync(folder: Path, *make_args: str, check: bool = True) -> subprocess.CompletedProcess:
    command = _sync_command(folder, *make_args)
    expanded = [*command[:-1], *map(str, sorted(folder.glob(Path(command[-1]).name)))]
    return subprocess.run(expanded, capture_output=True, text=True, timeout=120, check=check)


def _touch_later(path: Path, than: Path) -> None:
    later = than.stat().st_mtime + 10
    os.utime(path, (later, later))


def _fresh_copy(folder: Path, stems: list[str] | None = None) -> None:
    """The notebooks folder as a fresh clone has it: the committed files, no .ipynb."""
    for path in NOTEBOOKS:
        if stems is None or path.stem in stems:
            shutil.copy(path, folder / path.name)
    for name in ("jupytext.toml", "sync_pairs.py"):
        shutil.copy(ROOT / "notebooks" / name, folder / name)


@pytest.mark.skipif(MAKE is None, reason="make not installed")
def test_make_notebooks_on_a_fresh_clone_leaves_the_committed_files_as_they_are(tmp_path) -> None:
    _fresh_copy(tmp_path)
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    _sync(tmp_path)  # the .ipynb made
    _sync(tmp_path)  # and again, all in step
    for name, data in before.items():
        assert (tmp_path / name).read_bytes() == data, f"{name} modified"
    assert sorted(p.stem for p in tmp_path.glob("*.ipynb")) == [p.stem for p in NOTEBOOKS]
    # plain jupytext on these files (another jupytext version included) writes them
    # unchanged too: no version lines (jupytext.toml and the committed headers)
    jupytext_cli = str(Path(sys.executable).with_name("jupytext"))
    for path in NOTEBOOKS:
        ipynb = str(tmp_path / f"{path.stem}.ipynb")
        subprocess.run([jupytext_cli, "--to", "py:percent", ipynb],
                       capture_output=True, timeout=120, check=True)  # fmt: skip
        assert (tmp_path / path.name).read_bytes() == before[path.name], path.name


def _pair(tmp_path: Path) -> tuple[Path, Path]:
    _fresh_copy(tmp_path, ["03_results"])
    py, ipynb = tmp_path / "03_results.py", tmp_path / "03_results.ipynb"
    _sync(tmp_path)  # the first make lab: the .ipynb made from the .py
    return py, ipynb


@pytest.mark.skipif(MAKE is None, reason="make not installed")
def test_an_edit_in_either_file_and_the_outputs_survive_a_second_make_lab(tmp_path: Path) -> None:
    py, ipynb = _pair(tmp_path)
    nb = nbformat.read(ipynb, as_version=4)
    code = next(i for i, c in enumerate(nb.cells) if c.cell_type == "code")
    nb.cells[code].outputs = [nbformat.v4.new_output("stream", text="kept output\n")]
    nb.cells.append(nbformat.v4.new_markdown_cell("An edit made in JupyterLab."))
    nbformat.write(nb, ipynb)
    _touch_later(ipynb, py)
    _sync(tmp_path)  # the .ipynb's cells changed: its edit reaches the .py
    assert "An edit made in JupyterLab." in py.read_text(encoding="utf-8")
    py.write_text(py.read_text(encoding="utf-8") + "\n# %%\nedited_in_the_py = 1\n")
    _touch_later(py, ipynb)
    _sync(tmp_path)  # the .py's cells changed: its edit reaches the .ipynb, outputs kept
    nb = nbformat.read(ipynb, as_version=4)
    assert nb.cells[-1].source == "edited_in_the_py = 1"
    assert nb.cells[code].outputs[0]["text"] == "kept output\n"
    assert any("An edit made in JupyterLab." in c.source for c in nb.cells)


@pytest.mark.skipif(MAKE is None, reason="make not installed")
def test_an_edit_to_the_py_survives_an_autosave_of_the_ipynb_after_it(tmp_path: Path) -> None:
    """JupyterLab autosaves the .ipynb (new outputs, same cells) after the .py was edited:
    the .py is newer in content, older on disk; its edit wins and is not overwritten."""
    py, ipynb = _pair(tmp_path)
    py.write_text(py.read_text(encoding="utf-8") + "\n# %%\nedited_in_the_py = 1\n")
    nb = nbformat.read(ipynb, as_version=4)
    code = next(i for i, c in enumerate(nb.cells) if c.cell_type == "code")
    nb.cells[code].outputs = [nbformat.v4.new_output("stream", text="autosaved\n")]
    nbformat.write(nb, ipynb)
    _touch_later(ipynb, py)
    edited = py.read_bytes()
    _sync(tmp_path)
    assert py.read_bytes() == edited
    nb = nbformat.read(ipynb, as_version=4)
    assert nb.cells[-1].source == "edited_in_the_py = 1"
    assert nb.cells[code].outputs[0]["text"] == "autosaved\n"


@pytest.mark.skipif(MAKE is None, reason="make not installed")
def test_make_notebooks_refuses_when_both_files_of_a_pair_changed(tmp_path: Path) -> None:
    py, ipynb = _pair(tmp_path)
    py.write_text(py.read_text(encoding="utf-8") + "\n# %%\nedited_in_the_py = 1\n")
    nb = nbformat.read(ipynb, as_version=4)
    nb.cells.append(nbformat.v4.new_markdown_cell("An edit made in JupyterLab."))
    nbformat.write(nb, ipynb)
    _touch_later(ipynb, py)
    files = {p: p.read_bytes() for p in (py, ipynb)}
    done = _sync(tmp_path, check=False)
    assert done.returncode == 1
    (line,) = done.stderr.splitlines()
    assert str(py) in line and str(ipynb) in line and "both changed" in line
    assert all(p.read_bytes() == data for p, data in files.items()), "an edit was overwritten"
    assert _sync(tmp_path, check=False).returncode == 1  # still refused the second time
    _sync(tmp_path, "KEEP=py")  # the user keeps the .py: the .ipynb's cells replaced
    assert py.read_bytes() == files[py]
    nb = nbformat.read(ipynb, as_version=4)
    assert nb.cells[-1].source == "edited_in_the_py = 1"
    assert not any("An edit made in JupyterLab." in c.source for c in nb.cells)
    assert _sync(tmp_path).returncode == 0  # in step again
