"""The report shows only what a digest vouches for: the claims check's two tables against
``claims.inputs.json``, the search's identified set against the search's manifest."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from rwp.report.figures.ridge import ridge_figure
from rwp.report.results import ReportInputError, load_claims, source_csv

REPO = Path(__file__).resolve().parents[1]
RESULTS = REPO / "results"


@pytest.fixture
def copy(tmp_path) -> Path:
    """The committed claims tables, their record and the search's folder, copied."""
    out = tmp_path / "results"
    out.mkdir()
    for name in ("claims.csv", "deviations_measured.csv", "claims.inputs.json"):
        shutil.copy2(RESULTS / name, out / name)
    shutil.copytree(RESULTS / "search", out / "search")
    return out


def _edit(path: Path) -> None:
    text = path.read_text(encoding="utf-8")
    path.write_text(text.replace("not reproduced", "reproduced", 1), encoding="utf-8")


def test_the_claims_tables_as_the_check_wrote_them_are_read(copy):
    claims = load_claims(copy)
    assert claims is not None and len(claims) > 0
    assert source_csv(copy, "deviations_measured.csv") is not None


@pytest.mark.parametrize("name", ["claims.csv", "deviations_measured.csv"])
def test_a_claims_table_edited_after_the_check_is_refused_in_one_line(copy, name):
    path = copy / name
    before = path.read_bytes()
    path.write_bytes(before + b"\n")  # one byte more: no longer the file the check wrote
    with pytest.raises(ReportInputError) as err:
        load_claims(copy) if name == "claims.csv" else source_csv(copy, name)
    message = str(err.value)
    assert "\n" not in message and name in message and "claims.inputs.json" in message


def test_an_edited_verdict_is_never_shown(copy):
    _edit(copy / "claims.csv")
    with pytest.raises(ReportInputError, match="not the file the claims check wrote"):
        load_claims(copy)


def test_a_folder_without_the_checks_record_is_read_as_it_is(copy):
    (copy / "claims.inputs.json").unlink()
    _edit(copy / "claims.csv")
    assert load_claims(copy) is not None


def test_the_ridge_figure_refuses_an_edited_identified_set(copy):
    assert ridge_figure(copy) is not None
    cells = copy / "search" / "identified_cells.csv"
    cells.write_bytes(cells.read_bytes() + b"\n")
    with pytest.raises(ReportInputError, match="identified_cells.csv"):
        ridge_figure(copy)
