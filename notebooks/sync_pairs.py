"""Keep each notebook's ``.py`` and ``.ipynb`` in step without ever losing an edit
(``make notebooks``, ``make lab``).

Each notebook is a jupytext pair (``jupytext.toml``): the ``.py`` (committed) holds the
cells, the ``.ipynb`` beside it (git-ignored) the cells and their outputs. ``jupytext --sync``
alone takes the cells of whichever file was saved last, so an edit to the ``.py`` is lost when
JupyterLab autosaves the ``.ipynb`` after it. Here the direction is decided by content
instead: the cells of both files are compared with those recorded at the last sync
(``.sync-state.json`` beside the notebooks, git-ignored), and

- only the ``.py`` changed (or there is no ``.ipynb`` yet): its cells go into the ``.ipynb``,
  whose outputs are kept (``jupytext --update --to ipynb``); the ``.py`` is not rewritten, so
  a fresh clone stays clean;
- only the ``.ipynb`` changed: its cells go into the ``.py`` (``jupytext --to py:percent``);
- neither changed: nothing is written;
- both changed, to different cells (or they differ and no sync was ever recorded): nothing is
  written for that pair, one line names both files, and the exit status is 1. Keep one side
  with ``KEEP=py`` or ``KEEP=ipynb`` (``make notebooks KEEP=py``): the other's cells are then
  replaced, the outputs kept.

A change of outputs alone (running a cell) is not a change of cells.

Usage: ``python notebooks/sync_pairs.py [--keep py|ipynb] NOTEBOOK.py ...``
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
from pathlib import Path

import jupytext
from jupytext.cli import jupytext as jupytext_cli

#: The record of the cells at the last sync, beside the notebooks.
STATE = ".sync-state.json"
EXIT_CONFLICT = 1


def cells_digest(path: Path) -> str:
    """SHA-256 of the cells of a notebook file (type and source of each, in order; outputs
    and metadata left out), read by jupytext from either form."""
    notebook = jupytext.read(path)
    cells = [(cell.cell_type, cell.source.strip()) for cell in notebook.cells]
    return hashlib.sha256(json.dumps(cells).encode("utf-8")).hexdigest()


def read_state(folder: Path) -> dict[str, str]:
    """The recorded digest per notebook stem (empty where there is no readable record)."""
    try:
        data = json.loads((folder / STATE).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}
    return {k: v for k, v in data.items() if isinstance(v, str)} if isinstance(data, dict) else {}


def write_state(folder: Path, state: dict[str, str]) -> None:
    staged = folder / f"{STATE}.tmp"
    staged.write_text(json.dumps(state, indent=1, sort_keys=True) + "\n", encoding="utf-8")
    staged.replace(folder / STATE)


def run_jupytext(*args: str) -> None:
    """Run the jupytext command line in this process (reading ``jupytext.toml``)."""
    code = jupytext_cli(["--quiet", *args])
    if code:
        raise SystemExit(f"notebooks: jupytext {' '.join(args)} failed (exit {code})")


def sync_pair(py: Path, recorded: str | None, keep: str | None) -> tuple[str | None, str]:
    """Bring one pair in step; returns the digest to record (None: nothing recorded, the
    pair refused) and a line saying what was done."""
    ipynb = py.with_suffix(".ipynb")
    py_cells = cells_digest(py)
    if not ipynb.exists():
        run_jupytext("--to", "ipynb", str(py))
        return py_cells, f"{ipynb.name} made from {py.name}"
    nb_cells = cells_digest(ipynb)
    py_changed = py_cells != recorded
    nb_changed = nb_cells != recorded
    if py_cells == nb_cells:
        return py_cells, f"{py.name} and {ipynb.name} in step"
    if keep == "py" or (keep is None and py_changed and not nb_changed):
        run_jupytext("--update", "--to", "ipynb", str(py))
        return py_cells, f"{py.name} -> {ipynb.name} (outputs kept)"
    if keep == "ipynb" or (keep is None and nb_changed and not py_changed):
        run_jupytext("--to", "py:percent", str(ipynb))
        return cells_digest(py), f"{ipynb.name} -> {py.name}"
    since = "since the last sync" if recorded is not None else "and no sync is recorded"
    return None, (
        f"notebooks: {py} and {ipynb} both changed {since}; neither overwritten: keep one "
        "with `make notebooks KEEP=py` or `make notebooks KEEP=ipynb`"
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("notebooks", nargs="+", type=Path, metavar="NOTEBOOK.py")
    parser.add_argument("--keep", choices=("py", "ipynb"), default=None)
    args = parser.parse_args(argv)
    status = 0
    for folder in sorted({p.parent for p in args.notebooks}):
        state = read_state(folder)
        for py in sorted(p for p in args.notebooks if p.parent == folder):
            digest, line = sync_pair(py, state.get(py.stem), args.keep)
            if digest is None:
                print(line, file=sys.stderr)
                status = EXIT_CONFLICT
            else:
                state[py.stem] = digest
                print(f"notebooks: {line}")
        write_state(folder, state)
    return status


if __name__ == "__main__":
    sys.exit(main())
