"""The claims gate (:mod:`rwp.claims.gate`) piece by piece, on small tables built here.

The comparison (:func:`~rwp.claims.gate.compare`), the outcome (passed, exit status, lines,
summary), the JUnit report and the stale reasons are checked on claims tables of a few rows
written in the test, with the numbers each must give worked out by hand. No simulation is
run: where results are needed (:func:`~rwp.claims.gate.experiment_states`,
:func:`~rwp.claims.gate.run_gate`), the committed results of the small ``appendix``
experiment are copied into a temporary replication of one experiment, and the code that
made them is taken to be the code of now (its hash read from their provenance).
"""

from __future__ import annotations

import dataclasses
import json
import math
import shutil
import xml.etree.ElementTree as ET
from pathlib import Path

import pandas as pd
import pytest

from rwp.claims import gate
from rwp.claims.gate import (
    ExperimentState,
    GateError,
    GateOutcome,
    compare,
    default_expected,
    experiment_states,
    junit_xml,
    row_failures,
    run_gate,
)
from rwp.claims.tolerances import CHAOTIC_RTOL, FRESH_RTOL
from rwp.claims.types import COLUMNS

REPO = Path(__file__).resolve().parents[1]
RESULTS = REPO / "results"
EXPERIMENTS = REPO / "experiments"
CHAOTIC = sorted(CHAOTIC_RTOL)[0]


def row(claim_id: str, setup: str, experiment: str, **values) -> dict:
    """One row of a claims table: reproduced, measured 1.0, margin 0.5, robust."""
    base = {
        "claim_id": claim_id, "setup": setup, "experiment": experiment, "published": "≤ 2",
        "measured": 1.0, "verdict": "reproduced", "reason": "inside", "margin": 0.5,
        "robustness": "robust", "flipped_by": "", "printed_ts_sensitive": "False",
        "beyond_paper": "False", "discriminating": "True",
    }  # fmt: skip
    base.update(values)
    return base


def table(*rows: dict) -> pd.DataFrame:
    return pd.DataFrame(list(rows), columns=COLUMNS)


#: Three cases: a on s1 (two experiments), a on s2 (an analysis row), b on s1.
ROWS = (
    row("a", "s1", "e1"),
    row("a", "s1", "e2", measured=2.0),
    row("a", "s2", "ana:label"),
    row("b", "s1", "e1", measured=3.0),
)


def cases_of(now: pd.DataFrame, then: pd.DataFrame, states=()) -> dict:
    return {(c.claim_id, c.setup): c for c in compare(now, then, states)}


# ----------------------------------------------------------------------------- compare


def test_identical_tables_pass_every_case_in_the_tables_order_with_their_row_counts():
    cases = compare(table(*ROWS), table(*ROWS))
    assert [(c.claim_id, c.setup, c.rows, c.failures) for c in cases] == [
        ("a", "s1", 2, ()), ("a", "s2", 1, ()), ("b", "s1", 1, ()),
    ]  # fmt: skip
    assert all(c.passed for c in cases)


def test_cases_only_in_the_expected_file_come_after_the_tables_and_fail():
    now = table(ROWS[3], ROWS[0])
    cases = compare(now, table(*ROWS))
    assert [(c.claim_id, c.setup) for c in cases] == [("b", "s1"), ("a", "s1"), ("a", "s2")]
    by = {(c.claim_id, c.setup): c for c in cases}
    assert by[("b", "s1")].passed
    assert by[("a", "s1")].failures == ("a [s1] e2: in the expected file, missing now",)
    assert by[("a", "s2")].failures == ("a [s2] ana:label: in the expected file, missing now",)
    # a case whose rows are all gone still counts the expected rows it covers
    assert by[("a", "s2")].rows == 1 and by[("a", "s1")].rows == 2


def test_a_row_gone_counts_the_rows_of_the_larger_side():
    now = table(ROWS[0])
    then = table(ROWS[0], ROWS[1])
    assert cases_of(now, then)[("a", "s1")].rows == 2
    assert cases_of(then, now)[("a", "s1")].rows == 2


def test_a_new_row_fails_its_case_naming_it():
    extra = row("a", "s1", "e3")
    cases = cases_of(table(*ROWS, extra), table(*ROWS))
    assert cases[("a", "s1")].failures == ("a [s1] e3: new row, not in the expected file",)
    assert cases[("a", "s2")].passed and cases[("b", "s1")].passed


def test_a_row_without_experiment_is_named_so():
    summary = row("c", "s1", None)
    cases = cases_of(table(summary), table(row("c", "s1", None, verdict="not reproduced")))
    assert cases[("c", "s1")].failures == (
        "c [s1] (no experiment): verdict 'reproduced', expected 'not reproduced'",
    )


@pytest.mark.parametrize(
    ("column", "value", "line"),
    [
        ("verdict", "not reproduced", "a [s1] e2: verdict 'reproduced', expected 'not reproduced'"),
        ("measured", 2.5, "a [s1] e2: measured 2.0, expected 2.5"),
        ("margin", 0.75, "a [s1] e2: margin 0.5, expected 0.75"),
        ("robustness", "fragile", "a [s1] e2: robustness 'robust', expected 'fragile'"),
        ("published", "≤ 3", "a [s1] e2: published '≤ 2', expected '≤ 3'"),
    ],
)
def test_each_difference_is_one_line_in_the_case_it_is_in(column, value, line):
    then = table(*ROWS)
    then.loc[1, column] = value
    cases = cases_of(table(*ROWS), then)
    assert cases[("a", "s1")].failures == (line,)
    assert [k for k, c in cases.items() if not c.passed] == [("a", "s1")]


def test_the_published_value_is_compared_as_text():
    then = table(*ROWS)
    then["published"] = then["published"].astype(object)
    now = then.copy()
    now.loc[0, "published"] = 2  # the same text as "2"
    then.loc[0, "published"] = "2"
    assert cases_of(now, then)[("a", "s1")].passed


def test_a_chaotic_claim_is_compared_at_its_tolerance_looked_up_by_claim():
    rtol = CHAOTIC_RTOL[CHAOTIC]
    now = table(row(CHAOTIC, "s1", "e1", measured=1.0), row("smooth", "s1", "e1", measured=1.0))
    inside = table(
        row(CHAOTIC, "s1", "e1", measured=1.0 + rtol / 2),
        row("smooth", "s1", "e1", measured=1.0 + FRESH_RTOL / 2),
    )
    assert all(c.passed for c in compare(now, inside))
    outside = table(
        row(CHAOTIC, "s1", "e1", measured=1.0 + 2 * rtol),
        row("smooth", "s1", "e1", measured=1.0 + rtol / 2),
    )
    failed = {k: c.failures for k, c in cases_of(now, outside).items()}
    assert len(failed[(CHAOTIC, "s1")]) == 1 and "measured" in failed[(CHAOTIC, "s1")][0]
    assert len(failed[("smooth", "s1")]) == 1 and "measured" in failed[("smooth", "s1")][0]


def test_stale_or_missing_results_fail_the_rows_reading_them_analysis_rows_by_stem():
    states = [
        ExperimentState("e1", "stale", "code changed"),
        ExperimentState("ana", "missing", "no results in r/ana/"),
        ExperimentState("e2", "current"),
    ]
    cases = cases_of(table(*ROWS), table(*ROWS), states)
    assert cases[("a", "s1")].failures == ("a [s1] e1: results stale (code changed)",)
    assert cases[("a", "s2")].failures == (
        "a [s2] ana:label: results missing (no results in r/ana/)",
    )
    assert cases[("b", "s1")].failures == ("b [s1] e1: results stale (code changed)",)
    current = [ExperimentState(n, "current") for n in ("e1", "e2", "ana")]
    assert all(c.passed for c in compare(table(*ROWS), table(*ROWS), current))


def test_a_row_gone_on_stale_results_is_reported_once_as_gone():
    states = [ExperimentState("e2", "stale", "spec changed")]
    cases = cases_of(table(ROWS[0]), table(ROWS[0], ROWS[1]), states)
    assert cases[("a", "s1")].failures == ("a [s1] e2: in the expected file, missing now",)


def test_row_failures_of_one_case():
    then = table(ROWS[0], row("a", "s1", "e2", measured=2.0, verdict="not reproduced"))
    problems = {"e1": ExperimentState("e1", "stale", "inputs changed")}
    assert row_failures(table(ROWS[0], ROWS[1]), then, problems) == [
        "a [s1] e1: results stale (inputs changed)",
        "a [s1] e2: verdict 'reproduced', expected 'not reproduced'",
    ]


def test_rows_with_a_missing_claim_or_setup_are_in_no_case():
    """A record whose claim or setup is NaN (equal to nothing) joins no case: its own
    (claim, setup) case holds no row."""
    odd = pd.DataFrame(
        [row("a", "s1", "e1"), row(math.nan, "s1", "e9"), row("a", math.nan, "e8")],
        columns=COLUMNS,
    ).astype({"claim_id": object, "setup": object})
    cases = compare(odd, table(ROWS[0]))
    assert [(c.claim_id, c.setup, c.rows, c.passed) for c in cases] == [
        ("a", "s1", 1, True), ("nan", "s1", 0, True), ("a", "nan", 0, True),
    ]  # fmt: skip


# ----------------------------------------------------------------------------- the outcome


def outcome(now=ROWS, then=ROWS, states=()) -> GateOutcome:
    states = tuple(states)
    return GateOutcome(table(*now), states, tuple(compare(table(*now), table(*then), states)))


def test_a_passing_outcome_exits_0_and_has_no_line():
    o = outcome(states=[ExperimentState("e1", "current")])
    assert o.passed and o.exit_code == 0 and o.problems() == [] and o.lines() == []
    assert o.summary() == (
        "rwp check passed: 3 of 3 claim x setup cases as expected, 0 failed (covering 4 "
        "claim x experiment rows); experiments: 1 current, 0 stale, 0 missing; "
        "3 + 1 = 4 JUnit test cases"
    )
    assert o.updated is False


def test_a_failing_case_fails_the_outcome():
    then = list(ROWS)
    then[3] = row("b", "s1", "e1", measured=3.0, verdict="not reproduced")
    o = outcome(then=then, states=[ExperimentState("e1", "current")])
    assert not o.passed and o.exit_code == 1
    assert o.lines() == ["b [s1] e1: verdict 'reproduced', expected 'not reproduced'"]
    assert o.summary().startswith(
        "rwp check FAILED: 2 of 3 claim x setup cases as expected, 1 failed (covering 4 "
    )


def test_a_stale_experiment_no_row_reads_fails_the_outcome():
    states = [ExperimentState("e1", "current"), ExperimentState("quiet", "stale", "spec changed")]
    o = outcome(states=states)
    assert all(c.passed for c in o.cases)
    assert not o.passed and o.exit_code == 1
    assert o.problems() == [states[1]]
    assert o.lines() == ["experiment quiet: stale: spec changed"]
    assert "experiments: 1 current, 1 stale, 0 missing; 3 + 2 = 5 JUnit" in o.summary()


def test_the_lines_are_the_experiments_first_then_the_rows():
    states = [ExperimentState("gone", "missing", "no results in r/gone/"),
              ExperimentState("e2", "stale", "code changed")]  # fmt: skip
    o = outcome(states=states)
    assert o.lines() == [
        "experiment gone: missing: no results in r/gone/",
        "experiment e2: stale: code changed",
        "a [s1] e2: results stale (code changed)",
    ]


def test_the_gates_records_are_values_that_cannot_be_changed():
    """An experiment state, a case and an outcome are frozen: what the gate found cannot
    be edited afterwards (and states and cases can be put in sets)."""
    o = outcome(states=[ExperimentState("e1", "current")])
    for thing, field in ((o.experiments[0], "state"), (o.cases[0], "failures"), (o, "cases")):
        with pytest.raises(dataclasses.FrozenInstanceError):
            setattr(thing, field, ())
    assert len({*o.experiments, *o.cases}) == 4


def test_the_exit_codes_are_the_documented_ones():
    """0 every case as expected, 1 one fails, 2 the gate cannot run (as ``rwp check``
    returns them)."""
    from rwp import commands

    assert (gate.EXIT_OK, gate.EXIT_FAILED, gate.EXIT_BAD_INPUT) == (0, 1, 2)
    assert (gate.EXIT_OK, gate.EXIT_FAILED, gate.EXIT_BAD_INPUT) == (
        commands.EXIT_OK, commands.EXIT_FAILED, commands.EXIT_BAD_INPUT,
    )  # fmt: skip


def test_the_expected_file_lies_beside_the_experiments_folder(tmp_path):
    exp = tmp_path / "x" / "experiments"
    assert default_expected(exp) == tmp_path / "x" / "tests" / "golden" / "claims_golden.csv"
    assert default_expected(str(exp)) == default_expected(exp)


# ----------------------------------------------------------------------------- JUnit


def test_junit_counts_cases_and_experiments_and_their_failures():
    then = list(ROWS)
    then[1] = row("a", "s1", "e2", measured=2.0, verdict="not reproduced", robustness="fragile")
    states = [ExperimentState("e1", "current"), ExperimentState("quiet", "stale", "spec changed"),
              ExperimentState("ana", "missing", "no results")]  # fmt: skip
    o = outcome(then=then, states=states)
    data = junit_xml(o)
    assert data.startswith(b"<?xml version='1.0' encoding='utf-8'?>\n") and data.endswith(b"\n")
    suite = ET.fromstring(data).find("testsuite")
    assert suite.get("name") == "rwp.claims"
    assert suite.get("tests") == str(3 + 3)
    # failing cases: a[s1] (verdict, mark) and a[s2] (ana missing); experiments: 2
    assert suite.get("failures") == str(2 + 2)
    tests = suite.findall("testcase")
    experiments = [t for t in tests if t.get("classname") == "rwp.claims.experiments"]
    assert [(t.get("name"), t.find("failure") is not None) for t in experiments] == [
        ("e1", False), ("quiet", True), ("ana", True),
    ]  # fmt: skip
    stale = experiments[1].find("failure")
    assert stale.get("type") == "stale"
    assert stale.get("message") == stale.text == "experiment quiet: stale: spec changed"
    claims = {t.get("name"): t for t in tests if t not in experiments}
    assert list(claims) == ["a[s1]", "a[s2]", "b[s1]"]
    assert claims["a[s1]"].get("classname") == "rwp.claims.s1"
    assert claims["b[s1]"].find("failure") is None
    failure = claims["a[s1]"].find("failure")
    reasons = o.cases[0].failures
    assert len(reasons) == 2
    assert failure.get("message") == reasons[0] and failure.get("type") == "claim differs"
    assert failure.text == "\n".join(reasons)
    one = claims["a[s2]"].find("failure")
    assert one.get("message") == one.text == "a [s2] ana:label: results missing (no results)"


def test_junit_of_a_passing_outcome_has_no_failure(tmp_path):
    o = outcome(states=[ExperimentState("e1", "current")])
    path = tmp_path / "junit.xml"
    gate.write_junit(o, path)
    suite = ET.parse(path).getroot().find("testsuite")
    assert (suite.get("tests"), suite.get("failures")) == ("4", "0")
    assert not suite.findall(".//failure")


# ----------------------------------------------------------------------------- stale reasons


def provenance_folder(tmp_path: Path, stored) -> Path:
    folder = tmp_path / "exp"
    folder.mkdir()
    data = stored if isinstance(stored, bytes) else json.dumps(stored).encode()
    (folder / "provenance.json").write_bytes(data)
    return folder


KEYED = {"spec_sha256": "s", "spec": {"a": 1}, "code_hash": "c", "inputs": {},
         "output_formats": ["png"], "packages": {"numpy": "1"}}  # fmt: skip


@pytest.mark.parametrize(
    ("changes", "what"),
    [
        ({"code_hash": "d"}, "code"),
        ({"spec_sha256": "t", "spec": {"a": 2}}, "spec"),
        ({"packages": {"numpy": "2"}, "inputs": {"x": "1"}}, "inputs, package versions"),
        ({"output_formats": ["svg"]}, "output formats"),
        ({}, "its results files"),
    ],
)
def test_a_stale_reason_names_what_changed(tmp_path, changes, what):
    folder = provenance_folder(tmp_path, {**KEYED, **changes, "other": "ignored"})
    assert gate._stale_reason(folder, KEYED) == (
        f"{what} changed since its results were computed; re-run it (rwp reproduce)"
    )


def test_a_stale_reason_of_an_unreadable_provenance(tmp_path):
    folder = provenance_folder(tmp_path, b"{not json")
    assert gate._stale_reason(folder, KEYED) == f"{folder}/provenance.json unreadable; re-run it"
    (folder / "provenance.json").write_text("[1, 2]")
    assert gate._stale_reason(folder, KEYED) == (
        f"{folder}/provenance.json is not an object; re-run it"
    )


# ----------------------------------------------------------------------------- on results


CLAIMS = """\
claims:
  - id: appendix_settles
    where: {section: "Appendix 1", quote: "to regulate state variables"}
    statement: "The appendix script regulates x1."
    source: {kind: metrics, experiments: ["appendix*"]}
    measure:
      select: {column: settled, aggregate: all}
    compare: {op: eq, value: true}
    fallen_runs: ignore
    setups: [as_printed]
    tolerance_note: "Exact."
  - id: appendix_bounded
    where: {section: "Appendix 1", quote: "|u| <= 10"}
    statement: "The input stays within its bound."
    source: {kind: metrics, experiments: ["appendix*"]}
    measure:
      select: {column: peak_abs_u, aggregate: max}
    compare: {op: le, value: 10.0}
    fallen_runs: ignore
    setups: [as_printed]
    tolerance_note: "Exact."
"""

DEVIATIONS = """\
deviations:
  - id: eq1_first_order
    consequence: wording
    where: "Eq. (1) vs eq. (2)"
    paper_says: "Eq. (1): phi' = a sin(phi) - b u."
    other_says: "Eq. (2): x2' = a sin(x1) - b u."
    effect: "A missing second derivative."
    experiment: appendix
"""


@pytest.fixture(scope="module")
def made_code() -> str:
    """The hash of the code that made the committed ``appendix`` results."""
    stored = json.loads((RESULTS / "appendix" / "provenance.json").read_text())
    return stored["code_hash"]


@pytest.fixture(scope="module")
def built(tmp_path_factory) -> Path:
    """A replication of one experiment (``appendix``, its committed results) and two
    claims reading it, laid out like the repository."""
    if not (RESULTS / "appendix" / "manifest.json").is_file():
        pytest.skip("no committed results/appendix: run `make reproduce`")
    root = tmp_path_factory.mktemp("gate_units")
    exp = root / "experiments"
    exp.mkdir()
    shutil.copy(EXPERIMENTS / "appendix.yaml", exp / "appendix.yaml")
    (exp / "claims.yaml").write_text(CLAIMS)
    (exp / "replication.yaml").write_text("replication: [appendix]\n")
    shutil.copytree(RESULTS / "appendix", root / "results" / "appendix")
    return root


@pytest.fixture
def tree(built: Path, tmp_path: Path) -> Path:
    copy = tmp_path / "tree"
    shutil.copytree(built, copy)
    return copy


@pytest.fixture
def now_is_then(monkeypatch, made_code):
    """The code of now is the code that made the committed results."""
    monkeypatch.setattr("rwp.runs.provenance.code_hash", lambda: made_code)


def files(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*"))
            if p.is_file()}  # fmt: skip


def test_states_current_stale_and_missing(tree, made_code):
    specs = [tree / "experiments" / "appendix.yaml"]
    assert experiment_states(specs, tree / "results", code=made_code) == [
        ExperimentState("appendix", "current")
    ]
    assert experiment_states(specs, tree / "results", code="0" * 64) == [
        ExperimentState(
            "appendix", "stale", "code changed since its results were computed; re-run it "
            "(rwp reproduce)",
        )
    ]  # fmt: skip
    spec = specs[0]
    spec.write_text(spec.read_text().replace("n_samples: 1000", "n_samples: 900"))
    [state] = experiment_states(specs, tree / "results", code=made_code)
    assert state.state == "stale" and state.reason.startswith("spec changed since")
    shutil.rmtree(tree / "results" / "appendix")
    assert experiment_states(specs, tree / "results", code=made_code) == [
        ExperimentState("appendix", "missing", f"no results in {tree / 'results' / 'appendix'}/")
    ]


def test_states_use_the_code_hash_of_now_unless_given(tree, monkeypatch, made_code):
    specs = [tree / "experiments" / "appendix.yaml"]
    monkeypatch.setattr("rwp.runs.provenance.code_hash", lambda: "0" * 64)
    assert experiment_states(specs, tree / "results", code=made_code)[0].state == "current"
    assert experiment_states(specs, tree / "results")[0].state == "stale"
    monkeypatch.setattr("rwp.runs.provenance.code_hash", lambda: made_code)
    assert experiment_states(specs, tree / "results")[0].state == "current"


def test_the_states_are_those_of_the_specs_asked_not_of_their_dependencies(tree, made_code):
    """A spec that depends on ``appendix`` (loaded with it, beside it): asked for it alone,
    the gate states it alone."""
    spec = (tree / "experiments" / "appendix.yaml").read_text()
    follower = tree / "experiments" / "follower.yaml"
    follower.write_text(spec + "depends_on: [appendix]\n")
    states = experiment_states([follower], tree / "results", code=made_code)
    assert [(s.name, s.state) for s in states] == [("follower", "missing")]
    both = experiment_states([follower, tree / "experiments" / "appendix.yaml"],
                             tree / "results", code=made_code)  # fmt: skip
    assert [(s.name, s.state) for s in both] == [("appendix", "current"), ("follower", "missing")]


def test_the_replication_table_is_evaluated_and_written_only_when_asked(tree):
    res, exp = tree / "results", tree / "experiments"
    before = files(tree)
    table = gate.evaluate_replication(res, exp)
    assert files(tree) == before
    assert [(r.claim_id, r.setup, r.experiment) for r in table.itertuples()] == [
        ("appendix_settles", "as_printed", "appendix"),
        ("appendix_bounded", "as_printed", "appendix"),
    ]
    assert table["measured"].tolist() == [False, 10.0]
    written = gate.evaluate_replication(res, exp, write=True)
    pd.testing.assert_frame_equal(written, table)
    assert set(files(tree)) - set(before) == {"results/claims.csv"}
    from rwp.claims import read_claims_csv

    assert all(c.passed for c in compare(read_claims_csv(res / "claims.csv"), written))


def test_written_where_every_spec_is_the_replications_the_full_check_writes(tree):
    """Every spec in the replication: ``write`` is the full check (which also writes the
    deviations register's measured values); a spec beyond it: the replication's claims
    table alone, without it."""
    res, exp = tree / "results", tree / "experiments"
    (exp / "deviations.yaml").write_text(DEVIATIONS)
    gate.evaluate_replication(res, exp, write=True)
    assert (res / "claims.csv").is_file() and (res / "deviations_measured.csv").is_file()
    (res / "claims.csv").unlink()
    (res / "deviations_measured.csv").unlink()
    spec = (exp / "appendix.yaml").read_text()
    (exp / "extra.yaml").write_text(spec)
    table = gate.evaluate_replication(res, exp, write=True)
    assert set(table["experiment"]) == {"appendix"}
    assert (res / "claims.csv").is_file() and not (res / "deviations_measured.csv").exists()
    assert set(read_claims_csv_rows(res / "claims.csv")) == {"appendix"}


def read_claims_csv_rows(path: Path) -> list[str]:
    from rwp.claims import read_claims_csv

    return read_claims_csv(path)["experiment"].tolist()


def test_the_gate_refuses_a_results_folder_that_is_missing_or_a_file(tree, tmp_path):
    exp = tree / "experiments"
    with pytest.raises(GateError) as missing:
        run_gate(tmp_path / "nowhere", exp)
    assert str(missing.value) == (
        f"{tmp_path / 'nowhere'}: results folder not found (run `rwp reproduce` first)"
    )
    a_file = tmp_path / "notes.txt"
    a_file.write_text("mine\n")
    with pytest.raises(GateError) as is_file:
        run_gate(a_file, exp)
    assert str(is_file.value) == f"{a_file}: the results folder (--out) is a file, not a folder"
    assert not (tmp_path / "nowhere").exists() and a_file.read_text() == "mine\n"


def test_the_gate_refuses_a_missing_or_unreadable_expected_file(tree, now_is_then):
    res, exp = tree / "results", tree / "experiments"
    expected = gate.default_expected(exp)
    with pytest.raises(GateError) as missing:
        run_gate(res, exp)
    assert str(missing.value) == (
        f"{expected}: expected claims file not found (write it with `rwp check --update-expected`)"
    )
    assert not expected.exists()
    expected.parent.mkdir(parents=True)
    expected.write_text("claim_id,setup\n")
    with pytest.raises(GateError, match="unreadable expected file"):
        run_gate(res, exp)


def test_update_expected_writes_the_file_where_every_experiment_is_current(tree, now_is_then):
    res, exp = tree / "results", tree / "experiments"
    expected = gate.default_expected(exp)
    before = files(res)
    done = run_gate(res, exp, update_expected=True)
    assert done.updated and done.passed and done.exit_code == 0
    assert expected.is_file() and files(res) == before
    assert [(c.claim_id, c.rows) for c in done.cases] == [
        ("appendix_settles", 1), ("appendix_bounded", 1),
    ]  # fmt: skip
    # by default the gate writes nothing: neither the expected file nor claims.csv
    planted = expected.read_text().replace("reproduced", "not reproduced", 1)
    expected.write_text(planted)
    again = run_gate(res, exp)
    assert not again.updated and not again.passed
    assert expected.read_text() == planted and files(res) == before
    assert [c.claim_id for c in again.cases if not c.passed] == ["appendix_settles"]


def test_update_expected_is_refused_where_an_experiment_is_not_current(tree, now_is_then):
    res, exp = tree / "results", tree / "experiments"
    (exp / "quiet.yaml").write_text((exp / "appendix.yaml").read_text())
    (exp / "replication.yaml").write_text("replication: [appendix, quiet]\n")
    with pytest.raises(GateError, match="expected claims file not found"):
        run_gate(res, exp, update_expected=True)
    assert not gate.default_expected(exp).exists()


def test_the_expected_file_given_is_the_one_read_and_written(tree, now_is_then, tmp_path):
    res, exp = tree / "results", tree / "experiments"
    other = tmp_path / "other.csv"
    done = run_gate(res, exp, other, update_expected=True)
    assert done.updated and other.is_file() and not gate.default_expected(exp).exists()
    assert run_gate(res, exp, str(other)).passed


def test_write_also_writes_the_claims_table_in_the_results(tree, now_is_then):
    res, exp = tree / "results", tree / "experiments"
    run_gate(res, exp, update_expected=True)
    done = run_gate(res, exp, write=True)
    assert done.passed and (res / "claims.csv").is_file()
