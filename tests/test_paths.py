"""The checkout root is found from any folder inside it."""

from pathlib import Path

import pytest

from rwp.paths import repo_root

REPO = Path(__file__).resolve().parents[1]


def test_root_found_from_a_subfolder():
    assert repo_root(REPO / "notebooks") == REPO
    assert repo_root(REPO) == REPO


def test_no_root_outside_a_checkout(tmp_path):
    with pytest.raises(FileNotFoundError, match="pyproject.toml"):
        repo_root(tmp_path)
