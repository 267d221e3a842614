"""Locating the project's folders from anywhere inside a checkout."""

from __future__ import annotations

from pathlib import Path


def repo_root(start: Path | None = None) -> Path:
    """The first folder at or above ``start`` (default: the working directory) holding
    ``pyproject.toml``: the root of the checkout, where ``experiments/`` and ``results/`` are."""
    here = (start or Path.cwd()).resolve()
    for folder in (here, *here.parents):
        if (folder / "pyproject.toml").is_file():
            return folder
    raise FileNotFoundError(f"no pyproject.toml at or above {here}")
