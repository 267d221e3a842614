"""The committed results judged again by today's code, apart from their freshness.

Why a test of its own: every edit of the package changes the code digest, so the gate on
the committed results (``rwp check``, ``test_committed_results_pass_the_gate``) reports
every experiment stale for *any* change, whatever it does. A test that fails for every
change tells nothing about a change of the judge: a slip in :mod:`rwp.claims.evaluate`,
``reduce``, ``marks``, ``tolerances`` or the gate's comparison must be caught by what it
changes in the claims table, not by the digest.

So the two questions are asked apart:

* **Values** (:func:`test_committed_tables_judged_again_give_the_committed_claims`): the
  claims are evaluated again, with the current judging code, from the committed result
  tables (``results/<stem>/metrics.csv``, the analysis tables, ``verdicts.csv`` of the
  robustness analysis), as ``rwp check`` does but without the freshness check. The table
  must equal both ``results/claims.csv`` (what ``rwp reproduce`` wrote) and the expected
  file ``tests/golden/claims_golden.csv``, column by column: verdicts, reasons, marks and
  ``discriminating`` as text exactly, measured values and margins within the tolerances of
  values recomputed from "%.10g" CSVs (:data:`rwp.claims.tolerances.RTOL`). A mutant of the
  judge that changes one verdict, one margin, one mark or one reason fails here, naming
  the row. The gate's own comparison (:func:`rwp.claims.gate.compare`) is run on that
  table too: every case passes, and each kind of difference planted in a copy of the
  expected file (a verdict, a value just outside its claim's tolerance, a margin, a mark,
  a published value) fails exactly the case it is in, with the tolerance of *that claim*
  (a chaotic claim's 5 % relative, a smooth claim's 1e-6).
* **Freshness** (:func:`test_committed_results_are_current`): every replication
  experiment's results were computed by the code, specs, inputs and packages of now. This
  one fails after any change of the code until ``make reproduce`` is run, by design.

What this cannot see: a change in the code that *makes* the result tables (a simulator,
an analysis) leaves the committed tables as they are; those are judged by their own
module tests and by the fresh-run golden test (``test_golden_claims``, slow).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import pandas as pd
import pytest

from rwp.claims import read_claims_csv
from rwp.claims.expected import MARK_COLUMNS
from rwp.claims.gate import (
    Case,
    ExperimentState,
    GateOutcome,
    compare,
    evaluate_replication,
    experiment_states,
    junit_xml,
)
from rwp.claims.tolerances import ATOL, CHAOTIC_RTOL, FRESH_RTOL, RTOL
from rwp.claims.types import COLUMNS
from rwp.replication import replication_specs

REPO = Path(__file__).resolve().parents[1]
RESULTS = REPO / "results"
EXPERIMENTS = REPO / "experiments"
GOLDEN = REPO / "tests" / "golden" / "claims_golden.csv"
#: Compared as text, exactly.
TEXT_COLUMNS = ("published", "verdict", "reason", *MARK_COLUMNS, "discriminating")

pytestmark = pytest.mark.skipif(
    not (RESULTS / "claims.csv").is_file() or not GOLDEN.is_file(),
    reason="no committed results/ or expected file: run `make reproduce`, then `make golden`",
)


@pytest.fixture(scope="module")
def judged() -> pd.DataFrame:
    """The claims of the replication, judged now from the committed result tables."""
    return evaluate_replication(RESULTS, EXPERIMENTS)


def _as_text(value) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return ""
    return str(value)


def _differences(now: pd.DataFrame, then: pd.DataFrame) -> list[str]:
    """Every column of two claims tables, row by row in order (text exactly, numbers at
    the recomputed-CSV tolerance)."""
    out = []
    if len(now) != len(then):
        out.append(f"{len(now)} rows, expected {len(then)}")
    for i, (a, b) in enumerate(zip(now.to_dict("records"), then.to_dict("records"), strict=False)):
        key = f"{b['claim_id']} [{b['setup']}] {b['experiment']}"
        for column in ("claim_id", "setup", "experiment", *TEXT_COLUMNS):
            if _as_text(a[column]) != _as_text(b[column]):
                out.append(f"row {i} {key}: {column} {a[column]!r}, expected {b[column]!r}")
        for column in ("measured", "margin"):
            x, y = a[column], b[column]
            if not _same_number(x, y):
                out.append(f"row {i} {key}: {column} {x!r}, expected {y!r}")
    return out


def _same_number(x, y) -> bool:
    missing = [v is None or (isinstance(v, float) and math.isnan(v)) for v in (x, y)]
    if any(missing):
        return all(missing)
    if isinstance(x, bool) or isinstance(y, bool):
        return isinstance(x, bool) and isinstance(y, bool) and x == y
    x, y = float(x), float(y)
    if math.isinf(x) or math.isinf(y):
        return x == y
    return abs(x - y) <= ATOL + RTOL * abs(y)


def _read_back(table: pd.DataFrame, tmp_path: Path) -> pd.DataFrame:
    """The table as ``rwp reproduce`` writes it and a reader reads it back."""
    from rwp.claims.gate import write_claims

    path = tmp_path / "claims.csv"
    write_claims(table, path)
    return read_claims_csv(path)


def test_committed_tables_judged_again_give_the_committed_claims(judged, tmp_path):
    now = _read_back(judged, tmp_path)
    assert list(now.columns) == COLUMNS
    for name, path in (("results/claims.csv", RESULTS / "claims.csv"), ("expected", GOLDEN)):
        differences = _differences(now, read_claims_csv(path))
        assert not differences, f"judged again, the claims differ from {name}:\n" + "\n".join(
            differences[:30]
        )


def test_the_judged_table_has_every_verdict_kind_and_real_margins(judged):
    """The comparison above is not vacuous: the committed claims hold reproduced, not
    reproduced and not applicable rows, margins of both signs, fragile and robust marks
    and printed-parameter marks."""
    assert set(judged["verdict"]) == {"reproduced", "not reproduced", "not applicable"}
    margins = judged["margin"].dropna()
    assert (margins > 0).any() and (margins < 0).any()
    assert {"fragile", "robust"} <= set(judged["robustness"])
    assert {"True", "False"} <= set(judged["printed_ts_sensitive"])
    reproduced = judged[judged["verdict"] == "reproduced"]
    assert (reproduced["margin"].dropna() >= 0).all()
    failed = judged[judged["verdict"] == "not reproduced"]
    assert (failed["margin"].dropna() <= 0).all()
    na = judged[judged["verdict"] == "not applicable"]
    assert na["margin"].isna().all() and (na["robustness"] == "").all()


def test_committed_results_are_current():
    """Freshness alone: each replication experiment was computed by the code, specs,
    inputs and packages of now (fails after any code change until ``make reproduce``)."""
    states = experiment_states(replication_specs(EXPERIMENTS), RESULTS)
    stale = [s.line() for s in states if s.state != "current"]
    assert not stale, "\n".join(stale[:10])


# ----------------------------------------------------------------------------- the comparison


@pytest.fixture(scope="module")
def expected() -> pd.DataFrame:
    return read_claims_csv(GOLDEN)


def _failed(cases: list[Case]) -> dict[tuple[str, str], tuple[str, ...]]:
    return {(c.claim_id, c.setup): c.failures for c in cases if not c.passed}


def test_the_gate_comparison_of_the_judged_table_passes_every_case(judged, expected):
    cases = compare(judged, expected)
    assert not _failed(cases)
    pairs = list(dict.fromkeys(zip(expected["claim_id"], expected["setup"], strict=True)))
    assert [(c.claim_id, c.setup) for c in cases] == pairs
    sizes = expected.groupby(["claim_id", "setup"], sort=False).size()
    assert [c.rows for c in cases] == [int(sizes[p]) for p in pairs]


def _row_index(table: pd.DataFrame, claim_id: str, predicate) -> int:
    rows = table.index[(table["claim_id"] == claim_id) & table["measured"].map(predicate)]
    assert len(rows), claim_id
    return int(rows[0])


def _finite(v) -> bool:
    return isinstance(v, float) and math.isfinite(v) and v != 0


@pytest.mark.parametrize("claim_id", sorted(CHAOTIC_RTOL))
def test_a_chaotic_claim_is_compared_at_its_own_relative_tolerance(judged, expected, claim_id):
    """Looked up by claim (not by setup), relative (not absolute): 2 % off passes, 10 % off
    fails, on a value below 0.5 (where 5 % read as absolute would pass both)."""
    i = _row_index(expected, claim_id, _finite)
    value = expected.loc[i, "measured"]
    key = (claim_id, expected.loc[i, "setup"])
    for factor, fails in ((1.02, False), (1.10, True), (0.90, True)):
        moved = judged.copy()
        moved.loc[i, "measured"] = value * factor
        failed = _failed(compare(moved, expected))
        assert (key in failed) is fails, (claim_id, factor, failed)
        assert set(failed) <= {key}
    tiny = judged.copy()
    tiny.loc[i, "measured"] = value * (1 + 10 * FRESH_RTOL)
    assert not _failed(compare(tiny, expected))


def test_a_smooth_claim_is_compared_at_the_fresh_tolerance(judged, expected):
    i = _row_index(expected, "fig3_ioc_370ms", _finite)
    value = expected.loc[i, "measured"]
    key = ("fig3_ioc_370ms", expected.loc[i, "setup"])
    for factor, fails in ((1 + 0.1 * FRESH_RTOL, False), (1 + 10 * FRESH_RTOL, True),
                          (1 - 10 * FRESH_RTOL, True), (1.02, True)):  # fmt: skip
        moved = judged.copy()
        moved.loc[i, "measured"] = value * factor
        failed = _failed(compare(moved, expected))
        assert (key in failed) is fails, factor
        if fails:
            assert any("measured" in line for line in failed[key])


@pytest.mark.parametrize(
    ("column", "change"),
    [
        ("verdict", lambda v: "not reproduced" if v == "reproduced" else "reproduced"),
        ("robustness", lambda v: "robust" if v == "fragile" else "fragile"),
        ("flipped_by", lambda v: v + ";n_doubled"),
        ("printed_ts_sensitive", lambda v: "False" if v == "True" else "True"),
        ("published", lambda v: v + " (changed)"),
        ("margin", lambda v: v + 0.01),
    ],
)
def test_each_kind_of_difference_fails_the_case_it_is_in(judged, expected, column, change):
    rows = expected.index[
        (expected["verdict"] == "reproduced")
        & (expected["robustness"] != "")
        & expected["margin"].notna()
    ]
    i = int(rows[-1])
    planted = expected.copy()
    planted.loc[i, column] = change(expected.loc[i, column])
    failed = _failed(compare(judged, planted))
    key = (expected.loc[i, "claim_id"], expected.loc[i, "setup"])
    assert set(failed) == {key}, failed
    assert any(column in line for line in failed[key]), failed[key]


def test_a_row_gone_or_added_fails_its_case(judged, expected):
    gone = expected.drop(index=expected.index[3])
    key = (expected.loc[expected.index[3], "claim_id"], expected.loc[expected.index[3], "setup"])
    assert set(_failed(compare(judged, gone))) == {key}
    assert set(_failed(compare(gone, expected))) == {key}


# ----------------------------------------------------------------------------- stale results


def _analysis_row(expected: pd.DataFrame) -> pd.Series:
    rows = expected[expected["experiment"].str.contains(":", regex=False)]
    assert len(rows)
    return rows.iloc[0]


def test_stale_results_fail_every_case_reading_them_analysis_rows_included(judged, expected):
    """An analysis row's experiment is ``<stem>:<label>``: stale results of ``<stem>`` fail
    its case (the row's values may still equal the expected ones)."""
    row = _analysis_row(expected)
    stem = row["experiment"].split(":", 1)[0]
    stale = [ExperimentState(stem, "stale", "code changed since its results were computed")]
    failed = _failed(compare(judged, expected, stale))
    readers = expected[expected["experiment"].str.split(":").str[0] == stem]
    assert set(failed) == set(zip(readers["claim_id"], readers["setup"], strict=True))
    assert any("results stale" in line for line in failed[(row["claim_id"], row["setup"])])
    sim = expected[~expected["experiment"].str.contains(":", regex=False)
                   & (expected["experiment"] != "")].iloc[0]  # fmt: skip
    missing = [ExperimentState(sim["experiment"], "missing", "no results")]
    failed = _failed(compare(judged, expected, missing))
    assert (sim["claim_id"], sim["setup"]) in failed
    current = [ExperimentState(stem, "current")]
    assert not _failed(compare(judged, expected, current))


def test_the_junit_failure_count_includes_stale_experiments(judged, expected):
    row = _analysis_row(expected)
    stem = row["experiment"].split(":", 1)[0]
    states = (
        ExperimentState(stem, "stale", "code changed"),
        ExperimentState("fig3_x0_ref8", "current"),
        ExperimentState("fig2_as_printed", "missing", "no results"),
    )
    cases = tuple(compare(judged, expected, states))
    outcome = GateOutcome(judged, states, cases)
    failing_cases = sum(not c.passed for c in cases)
    assert failing_cases > 0
    suite = ET.fromstring(junit_xml(outcome)).find("testsuite")
    assert suite.get("failures") == str(failing_cases + 2)
    assert suite.get("tests") == str(len(cases) + 3)
    experiments = [
        c for c in suite.findall("testcase") if c.get("classname").endswith(".experiments")
    ]
    assert [c.get("name") for c in experiments] == [s.name for s in states]
    assert [c.find("failure") is not None for c in experiments] == [True, False, True]
    assert not outcome.passed and outcome.exit_code == 1
    summary = outcome.summary()
    assert "1 current, 1 stale, 1 missing" in summary and "FAILED" in summary
    assert f"{failing_cases} failed" in summary
    lines = outcome.lines()
    assert lines[0].startswith(f"experiment {stem}: stale")
    assert lines[1].startswith("experiment fig2_as_printed: missing")


def test_a_current_outcome_passes_and_counts_no_failure(judged, expected):
    states = (ExperimentState("fig3_x0_ref8", "current"),)
    outcome = GateOutcome(judged, states, tuple(compare(judged, expected, states)))
    assert outcome.passed and outcome.exit_code == 0 and outcome.lines() == []
    suite = ET.fromstring(junit_xml(outcome)).find("testsuite")
    assert suite.get("failures") == "0"
    assert "passed" in outcome.summary() and "0 failed" in outcome.summary()


def test_written_with_specs_beyond_the_replication_the_table_is_the_replications(
    judged, tmp_path
):
    """``evaluate_replication(write=True)`` where the folder holds a spec the replication
    does not list: claims.csv is written, with the replication's rows only."""
    import shutil

    exp, res = tmp_path / "experiments", tmp_path / "results"
    shutil.copytree(EXPERIMENTS, exp)
    shutil.copy(exp / "fig3_x0_ref8.yaml", exp / "extra_fig3.yaml")
    shutil.copytree(RESULTS, res, ignore=shutil.ignore_patterns(".cache", "*.png", "*.html"))
    (res / "claims.csv").unlink()
    table = evaluate_replication(res, exp)
    assert not (res / "claims.csv").exists()
    table = evaluate_replication(res, exp, write=True)
    assert "extra_fig3" not in set(table["experiment"])
    written = read_claims_csv(res / "claims.csv")
    assert not _differences(written, _read_back(judged, tmp_path))


def test_the_states_are_those_of_the_specs_asked_not_of_their_dependencies():
    """``verdict_robustness`` depends on the Fig. 2, Fig. 3 and appendix experiments; asked
    for it alone, the gate states it alone."""
    states = experiment_states([EXPERIMENTS / "verdict_robustness.yaml"], RESULTS)
    assert [s.name for s in states] == ["verdict_robustness"]
    assert states[0].state in ("current", "stale")
