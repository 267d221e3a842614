"""The claims gate (``rwp check``, rwp.claims.gate): exit codes, one line per failing row,
stale and missing experiments, the JUnit report, and the replication manifest's scope.

A small replication is built in a temporary folder laid out like the repository
(``experiments/`` with specs, ``claims.yaml`` and ``replication.yaml``; the expected file in
``tests/golden/``), run with ``rwp run``, and its expected file written with
``rwp check --update-expected``; each test then changes one thing.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from rwp import cli
from rwp.claims import read_claims_csv
from rwp.claims.gate import EXIT_BAD_INPUT, EXIT_FAILED, EXIT_OK, junit_xml, run_gate

REPO = Path(__file__).resolve().parents[1]

SPEC = """\
title: "gate test {name}"
setup: {setup}
{reading}n_samples: 1000
initial_state: {{x1: {x1}, unit: rad}}
controllers:
  - {{label: IOC, law: ioc}}
sweep:
  q21: [5.0e6, 10.0e6, 20.0e6]
figure: {{kind: fig2}}
"""

CLAIMS = """\
claims:
  - id: fastest
    where: {section: "Section 4.1", quote: "about 400 ms"}
    statement: "The fastest settling time over the q21 sweep is about 0.4 s."
    source: {kind: metrics, figure: [fig2]}
    measure:
      select: {column: settling_time_s, where: {law: ioc}, aggregate: min}
    compare: {op: approx, value: 0.4, rel: 0.10}
    unit: s
    setups: [as_printed, reading]
    tolerance_note: "+-10 %"
  - id: no_overshoot
    where: {section: "Section 4.1", quote: "first-order"}
    statement: "No run overshoots by more than 1 %."
    source: {kind: metrics, figure: [fig2]}
    measure:
      select: {column: overshoot_pct, where: {law: ioc}, aggregate: max}
    compare: {op: le, value: 1.0}
    unit: "%"
    setups: [as_printed, reading]
    tolerance_note: "1 % of |x1(0)|"
"""


def spec_text(name: str, setup: str = "reading", x1: float = 0.12) -> str:
    reading = 'reading: "x1(0) as in ref. [8]"\n' if setup == "reading" else ""
    return SPEC.format(name=name, setup=setup, reading=reading, x1=x1)


#: A replication experiment that no claim reads (no figure: the claims select fig2).
UNCLAIMED = """\
title: "gate test, no claim reads it"
setup: reading
reading: "x1(0) = 0.05 rad"
n_samples: 200
initial_state: {x1: 0.05, unit: rad}
controllers:
  - {label: IOC, law: ioc}
"""


def tree_files(root: Path) -> dict[str, tuple[bytes, int]]:
    """Every file under ``root``: its bytes and modification time."""
    return {
        str(p.relative_to(root)): (p.read_bytes(), p.stat().st_mtime_ns)
        for p in sorted(root.rglob("*"))
        if p.is_file()
    }


@pytest.fixture(scope="module")
def built(tmp_path_factory) -> Path:
    """A passing replication (three experiments, one read by no claim; two claims) with its
    expected file."""
    root = tmp_path_factory.mktemp("gate")
    exp = root / "experiments"
    exp.mkdir()
    (exp / "claims.yaml").write_text(CLAIMS)
    (exp / "replication.yaml").write_text("replication: [fig2_a, fig2_b, quiet]\n")
    (exp / "fig2_a.yaml").write_text(spec_text("a", "as_printed", 0.12))
    (exp / "fig2_b.yaml").write_text(spec_text("b", "reading", 0.10))
    (exp / "quiet.yaml").write_text(UNCLAIMED)
    results = root / "results"
    specs = [str(exp / "fig2_a.yaml"), str(exp / "fig2_b.yaml"), str(exp / "quiet.yaml")]
    assert cli.main(["run", *specs, "--out", str(results), "--jobs", "1"]) == 0
    code = cli.main(
        ["check", "--out", str(results), "--experiments", str(exp), "--update-expected"]
    )
    assert code == EXIT_OK
    assert (root / "tests" / "golden" / "claims_golden.csv").is_file()
    return root


@pytest.fixture
def tree(built: Path, tmp_path: Path) -> Path:
    """A fresh copy of the built tree for one test to change."""
    copy = tmp_path / "tree"
    shutil.copytree(built, copy)
    return copy


def check(tree: Path, capsys, *extra: str) -> tuple[int, list[str], str]:
    where = ["--out", str(tree / "results"), "--experiments", str(tree / "experiments")]
    code = cli.main(["check", *where, *extra])
    out = capsys.readouterr()
    return code, out.out.strip().splitlines(), out.err


def test_passing_tree_exits_0_and_prints_the_summary_last(tree, capsys):
    code, lines, _ = check(tree, capsys)
    assert code == EXIT_OK
    assert lines[-1].startswith("rwp check passed: 4 of 4 claim x setup cases")
    assert "3 current, 0 stale, 0 missing" in lines[-1]


def test_the_summary_explains_its_counts_and_the_junit_files(tree, capsys, tmp_path):
    """Cases (claim x setup), the rows they cover (claim x experiment) and the JUnit test
    cases (cases plus experiments) are three counts; the summary line names each and the
    JUnit file holds the sum it prints."""
    junit = tmp_path / "junit.xml"
    code, lines, _ = check(tree, capsys, "--junit-xml", str(junit))
    assert code == EXIT_OK
    table = read_claims_csv(tree / "tests" / "golden" / "claims_golden.csv")  # as measured
    cases = table.groupby(["claim_id", "setup"]).ngroups
    suite = ET.parse(junit).getroot().find("testsuite")
    tests = len(suite.findall("testcase"))
    assert tests == int(suite.get("tests")) == cases + 3
    assert f"covering {len(table)} claim x experiment rows" in lines[-1]
    assert lines[-1].endswith(f"; {cases} + 3 = {tests} JUnit test cases")


def test_flipped_verdict_exits_1_naming_the_row(tree, capsys):
    expected = tree / "tests" / "golden" / "claims_golden.csv"
    golden = read_claims_csv(expected)
    row = golden.index[golden.claim_id == "no_overshoot"][0]
    flipped = "not reproduced" if golden.loc[row, "verdict"] == "reproduced" else "reproduced"
    golden.loc[row, "verdict"] = flipped
    golden.to_csv(expected, index=False)
    code, lines, _ = check(tree, capsys)
    assert code == EXIT_FAILED
    failing = [line for line in lines if line.startswith("no_overshoot [")]
    assert len(failing) == 1 and f"expected {flipped!r}" in failing[0]
    assert lines[-1].startswith("rwp check FAILED: 3 of 4")


def test_value_outside_tolerance_fails_inside_passes(tree, capsys):
    expected = tree / "tests" / "golden" / "claims_golden.csv"
    golden = read_claims_csv(expected)
    row = golden.index[(golden.claim_id == "fastest") & (golden.experiment == "fig2_b")][0]
    value = golden.loc[row, "measured"]
    assert isinstance(value, float) and 0 < value < float("inf")
    golden.loc[row, "measured"] = value * (1 + 1e-8)  # inside 1e-6: rounding
    golden.to_csv(expected, index=False)
    assert check(tree, capsys)[0] == EXIT_OK
    golden.loc[row, "measured"] = value * 1.001  # one sample of ~0.4 s: a real change
    golden.to_csv(expected, index=False)
    code, lines, _ = check(tree, capsys)
    assert code == EXIT_FAILED
    assert any(line.startswith("fastest [reading] fig2_b: measured") for line in lines)


def test_changed_published_value_exits_1_naming_the_claim(tree, capsys):
    claims = tree / "experiments" / "claims.yaml"
    claims.write_text(claims.read_text().replace("value: 1.0}", "value: 2.0}"))
    code, lines, _ = check(tree, capsys)
    assert code == EXIT_FAILED
    assert any(line.startswith("no_overshoot [") and "published" in line for line in lines)
    assert not any(line.startswith("fastest [") for line in lines)


def test_spec_edited_without_rerun_is_stale(tree, capsys):
    spec = tree / "experiments" / "fig2_b.yaml"
    spec.write_text(spec.read_text().replace("20.0e6]", "25.0e6]"))
    code, lines, _ = check(tree, capsys)
    assert code == EXIT_FAILED
    assert "experiment fig2_b: stale: spec changed since its results were computed" in lines[0]
    assert any(line.startswith("fastest [reading] fig2_b: results stale") for line in lines)
    assert not any("fig2_a" in line for line in lines[:-1])


def test_code_changed_is_stale(tree):
    from rwp.claims.gate import experiment_states
    from rwp.replication import replication_specs

    specs = replication_specs(tree / "experiments")
    states = experiment_states(specs, tree / "results", code="0" * 64)
    assert [s.state for s in states] == ["stale", "stale", "stale"]
    assert all(s.reason.startswith("code changed") for s in states)


def test_missing_experiment_fails(tree, capsys):
    shutil.rmtree(tree / "results" / "fig2_a")
    code, lines, _ = check(tree, capsys)
    assert code == EXIT_FAILED
    assert lines[0].startswith("experiment fig2_a: missing: no results in")
    assert "2 current, 0 stale, 1 missing" in lines[-1]


def test_out_not_found_exits_2_and_creates_nothing(tree, tmp_path, capsys):
    missing = tmp_path / "nowhere"
    junit = tmp_path / "junit.xml"
    code = cli.main(
        ["check", "--out", str(missing), "--experiments", str(tree / "experiments"),
         "--junit-xml", str(junit)]  # fmt: skip
    )
    err = capsys.readouterr().err
    assert code == EXIT_BAD_INPUT
    assert not missing.exists() and not junit.exists()
    assert err.strip().count("\n") == 0 and "results folder not found" in err


def test_out_a_file_exits_2_and_leaves_it(tree, tmp_path, capsys):
    a_file = tmp_path / "notes.txt"
    a_file.write_text("mine\n")
    code = cli.main(["check", "--out", str(a_file), "--experiments", str(tree / "experiments")])
    err = capsys.readouterr().err
    assert code == EXIT_BAD_INPUT
    assert a_file.read_text() == "mine\n"
    assert err.strip().count("\n") == 0 and "is a file, not a folder" in err


def test_no_expected_file_exits_2(tree, capsys):
    (tree / "tests" / "golden" / "claims_golden.csv").unlink()
    code, _, err = check(tree, capsys)
    assert code == EXIT_BAD_INPUT and "--update-expected" in err


def test_leftover_folder_is_not_checked(tree, capsys):
    """A results folder of a spec no longer in the replication is not in the gate."""
    shutil.copytree(tree / "results" / "fig2_b", tree / "results" / "fig2_old")
    (tree / "experiments" / "fig2_old.yaml").write_text(spec_text("old", "reading", 0.11))
    code, lines, _ = check(tree, capsys)
    assert code == EXIT_OK
    outcome = run_gate(tree / "results", tree / "experiments")
    assert "fig2_old" not in set(outcome.table["experiment"])


def test_update_expected_refused_on_stale_results(tree, capsys):
    expected = tree / "tests" / "golden" / "claims_golden.csv"
    before = expected.read_bytes()
    spec = tree / "experiments" / "fig2_a.yaml"
    spec.write_text(spec.read_text().replace("0.12", "0.13"))
    code, _, err = check(tree, capsys, "--update-expected")
    assert code == EXIT_FAILED and "NOT written" in err
    assert expected.read_bytes() == before


def test_junit_one_case_per_claim_and_setup_with_reasons(tree, capsys):
    expected = tree / "tests" / "golden" / "claims_golden.csv"
    golden = read_claims_csv(expected)
    golden.loc[golden.claim_id == "fastest", "verdict"] = "flipped"
    golden.to_csv(expected, index=False)
    junit = tree / "junit.xml"
    code, _, _ = check(tree, capsys, "--junit-xml", str(junit))
    assert code == EXIT_FAILED
    suite = ET.parse(junit).getroot().find("testsuite")
    cases = suite.findall("testcase")
    claim_cases = [c for c in cases if not c.get("classname").endswith(".experiments")]
    names = sorted(c.get("name") for c in claim_cases)
    assert names == sorted(
        f"{claim}[{setup}]" for claim in ("fastest", "no_overshoot")
        for setup in ("as_printed", "reading")
    )  # fmt: skip
    failed = {c.get("name"): c.find("failure") for c in claim_cases}
    failed = {name: f for name, f in failed.items() if f is not None}
    assert set(failed) == {"fastest[as_printed]", "fastest[reading]"}
    assert "expected 'flipped'" in failed["fastest[reading]"].text
    assert suite.get("failures") == "2" and suite.get("tests") == str(len(cases))


def test_junit_of_an_outcome_is_valid_xml(tree):
    outcome = run_gate(tree / "results", tree / "experiments")
    root = ET.fromstring(junit_xml(outcome))
    assert root.find("testsuite").get("failures") == "0"


def test_help_documents_the_exit_codes():
    done = subprocess.run(
        [sys.executable, "-m", "rwp", "check", "--help"],
        capture_output=True,
        text=True,
        timeout=60,
        cwd=REPO,
    )
    assert done.returncode == 0
    for code in ("0  every claim", "1  a verdict flipped", "2  the check could not run"):
        assert code in done.stdout
    for option in ("--update-expected", "--junit-xml", "--expected"):
        assert option in done.stdout


def test_readme_documents_the_exit_codes():
    text = (REPO / "README.md").read_text(encoding="utf-8")
    assert "rwp check" in text and "--junit-xml" in text
    for code in ("`0`", "`1`", "`2`"):
        assert code in text


def test_committed_results_pass_the_gate(capsys):
    """``rwp check`` exits 0 on the committed results: every replication experiment current
    (regenerate with ``make reproduce`` after a change of code or spec) and every claim as
    in the expected file."""
    if not (REPO / "results" / "claims.csv").is_file():
        pytest.skip("no committed results/: run `make reproduce`, then `make golden`")
    outcome = run_gate(REPO / "results", REPO / "experiments", write=False)
    assert outcome.passed, "\n".join(outcome.lines()[:20])


# ---------------------------------------------------------------- a gate without blind spots


def test_check_writes_nothing_in_the_tree(tree, capsys):
    """``rwp check``, passing or failing, leaves every file of the tree as it was (no
    results/claims.csv written: the table is compared in memory)."""
    before = tree_files(tree)
    assert check(tree, capsys)[0] == EXIT_OK
    assert tree_files(tree) == before
    expected = tree / "tests" / "golden" / "claims_golden.csv"
    golden = read_claims_csv(expected)
    golden.loc[golden.index[0], "verdict"] = "not reproduced"
    golden.to_csv(expected, index=False)
    before = tree_files(tree)
    assert check(tree, capsys)[0] == EXIT_FAILED
    assert tree_files(tree) == before
    assert not (tree / "results" / "claims.csv").exists()


def test_stale_experiment_that_no_claim_reads_fails(tree, capsys):
    spec = tree / "experiments" / "quiet.yaml"
    spec.write_text(spec.read_text().replace("n_samples: 200", "n_samples: 300"))
    code, lines, _ = check(tree, capsys)
    assert code == EXIT_FAILED
    assert lines[0].startswith("experiment quiet: stale: spec changed")
    assert "2 current, 1 stale, 0 missing" in lines[-1]


def test_missing_experiment_that_no_claim_reads_fails(tree, capsys):
    shutil.rmtree(tree / "results" / "quiet")
    code, lines, _ = check(tree, capsys)
    assert code == EXIT_FAILED
    assert lines[0].startswith("experiment quiet: missing")


def test_claim_deleted_from_claims_yaml_fails(tree, capsys):
    claims = tree / "experiments" / "claims.yaml"
    text = claims.read_text()
    claims.write_text(text[: text.index("  - id: no_overshoot")])
    code, lines, _ = check(tree, capsys)
    assert code == EXIT_FAILED
    gone = [line for line in lines if line.startswith("no_overshoot [")]
    assert len(gone) == 2 and all("in the expected file, missing now" in x for x in gone)


def test_setup_deleted_from_claims_yaml_fails(tree, capsys):
    claims = tree / "experiments" / "claims.yaml"
    text = claims.read_text()
    at = text.index("  - id: no_overshoot")
    claims.write_text(text[:at] + text[at:].replace("[as_printed, reading]", "[reading]", 1))
    code, lines, _ = check(tree, capsys)
    assert code == EXIT_FAILED
    gone = "no_overshoot [as_printed] fig2_a: in the expected"
    assert any(line.startswith(gone) for line in lines)
    assert not any(line.startswith("no_overshoot [reading]") for line in lines)


def test_inf_against_a_finite_time_fails_with_the_same_verdict(tree, capsys):
    """'Did not settle' (inf) is not a time: it differs from any finite value, although the
    verdict is the same."""
    expected = tree / "tests" / "golden" / "claims_golden.csv"
    golden = read_claims_csv(expected)
    row = golden.index[(golden.claim_id == "fastest") & (golden.experiment == "fig2_b")][0]
    golden.loc[row, "measured"] = float("inf")
    golden.to_csv(expected, index=False)
    code, lines, _ = check(tree, capsys)
    assert code == EXIT_FAILED
    assert any("fastest [reading] fig2_b: measured" in line and "inf" in line for line in lines)
    from rwp.claims import golden_differences

    now = read_claims_csv(expected)
    back = now.copy()
    back.loc[row, "measured"] = 0.361
    assert len(golden_differences(now, back)) == 1  # inf now, finite expected
    assert golden_differences(now, now) == []


def test_margin_of_the_wrong_size_fails(tree, capsys):
    expected = tree / "tests" / "golden" / "claims_golden.csv"
    golden = read_claims_csv(expected)
    row = golden.index[(golden.claim_id == "fastest") & (golden.experiment == "fig2_b")][0]
    value = golden.loc[row, "margin"]
    assert 0 < value < 1
    golden.loc[row, "margin"] = value * (1 + 1e-9)  # rounding: passes
    golden.to_csv(expected, index=False)
    assert check(tree, capsys)[0] == EXIT_OK
    golden.loc[row, "margin"] = 2 * value
    golden.to_csv(expected, index=False)
    code, lines, _ = check(tree, capsys)
    assert code == EXIT_FAILED
    assert any(line.startswith("fastest [reading] fig2_b: margin") for line in lines)
    golden.loc[row, "margin"] = float("nan")  # a margin where none is expected, or back
    golden.to_csv(expected, index=False)
    assert check(tree, capsys)[0] == EXIT_FAILED


@pytest.mark.parametrize(
    ("column", "value"),
    [("robustness", "fragile"), ("flipped_by", "band_halved"), ("printed_ts_sensitive", "True"),
     ("beyond_paper", "True")],
)  # fmt: skip
def test_robustness_and_group_marks_are_compared(tree, capsys, column, value):
    expected = tree / "tests" / "golden" / "claims_golden.csv"
    golden = read_claims_csv(expected)
    row = golden.index[(golden.claim_id == "fastest") & (golden.experiment == "fig2_b")][0]
    golden[column] = golden[column].astype(object)
    golden.loc[row, column] = value
    golden.to_csv(expected, index=False)
    code, lines, _ = check(tree, capsys)
    assert code == EXIT_FAILED
    assert any(line.startswith(f"fastest [reading] fig2_b: {column}") for line in lines)


def test_gate_output_says_expected_never_golden(tree, capsys):
    expected = tree / "tests" / "golden" / "claims_golden.csv"
    golden = read_claims_csv(expected)
    golden.loc[golden.index[0], "verdict"] = "not reproduced"
    golden.loc[golden.index[1], "measured"] = 9.0
    golden.to_csv(expected.parent / "other.csv", index=False)
    expected.unlink()
    code, lines, err = check(tree, capsys, "--expected", str(expected.parent / "other.csv"))
    assert code == EXIT_FAILED
    failing = [line for line in lines if line.startswith(("fastest [", "no_overshoot ["))]
    assert failing and all("expected" in line for line in failing)
    assert "golden" not in "\n".join(failing + [err]).replace("tests/golden", "")
