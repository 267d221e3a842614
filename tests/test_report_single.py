"""One experiment's report (``rwp report SPEC_OR_DIR``, :mod:`rwp.report.single`): where
it goes, and that its links lead to the experiment's figures from there."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from rwp import cli
from rwp.runs.runner import run_specs
from tests.spec_helpers import small_spec, write_spec

SPEC = small_spec("single report test").replace("trajectories: false", "trajectories: true")


@pytest.fixture(scope="module")
def ran(tmp_path_factory) -> tuple[Path, Path]:
    """A spec and the results folder it was run into."""
    base = tmp_path_factory.mktemp("single")
    spec = write_spec(base / "exp", "small", SPEC)
    out = base / "results"
    assert [o.status for o in run_specs([spec], out)] == ["ran"]
    return spec, out


def _files(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in folder.rglob("*") if p.is_file()}


def test_a_results_folder_with_out_gets_its_report_there_and_its_root_is_untouched(
    ran, tmp_path
):
    spec, out = ran
    before = _files(out)
    rep = tmp_path / "elsewhere" / "rep"
    assert cli.main(["report", str(out / "small"), "--out", str(rep)]) == 0
    assert _files(out) == before
    markdown = (rep / "small-REPORT.md").read_text(encoding="utf-8")
    assert (rep / "small-report.html").is_file()
    images = re.findall(r"!\[[^]]*\]\(([^)]+)\)", markdown)
    assert images, "the report shows the experiment's figures"
    for link in images:  # each link, read from the report's folder, is the experiment's file
        assert (rep / link).resolve().is_file(), link
        assert (rep / link).resolve().parent == (out / "small").resolve()


def test_without_out_the_report_goes_beside_the_experiments_folder(ran):
    spec, out = ran
    assert cli.main(["report", str(out / "small")]) == 0
    markdown = (out / "small-REPORT.md").read_text(encoding="utf-8")
    for link in re.findall(r"!\[[^]]*\]\(([^)]+)\)", markdown):
        assert link.startswith("small/") and (out / link).is_file()


def test_for_a_spec_out_names_the_folder_it_was_run_into(ran):
    spec, out = ran
    assert cli.main(["report", str(spec), "--out", str(out)]) == 0
    assert (out / "small-report.html").is_file()
