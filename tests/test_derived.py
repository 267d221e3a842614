"""The files derived from several experiments (rwp.runs.derived): a reproduce with nothing
changed keeps the claims check's and the report's files as they are (same inode, same
modification time: not rewritten) and imports no plotting library; a changed input, an
edited or missing output, an extra file among the report's figures or other formats make
them again."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from rwp import cli
from rwp.runs import derived

SPEC = """\
title: "{title}"
setup: as_printed
n_samples: 1000
initial_state: {{x1: 0.12, unit: rad}}
controllers:
  - {{label: IOC, law: ioc}}
sweep:
  q21: [10.0e6, 20.0e6]
figure: {{kind: fig2}}
"""

CLAIMS = """\
claims:
  - id: fig2_fastest_settling
    where:
      section: "Section 4.1, Fig. 2(a)"
      quote: "the lowest time to stabilize the system is about 400 samples"
    statement: "The fastest settling time over the q21 sweep is about 400 samples (0.4 s)."
    setups: [as_printed]
    source: {{kind: metrics, figure: [fig2]}}
    measure:
      select: {{column: settling_time_s, where: {{law: ioc}}, aggregate: min}}
    compare: {{op: approx, value: {value}, rel: 0.10}}
    unit: s
    tolerance_note: "read off a figure: +-10 %."
"""


@pytest.fixture
def tree(tmp_path: Path) -> tuple[Path, Path]:
    exp = tmp_path / "experiments"
    exp.mkdir()
    (exp / "fig2_a.yaml").write_text(SPEC.format(title="Fig. 2 A"), encoding="utf-8")
    (exp / "claims.yaml").write_text(CLAIMS.format(value=0.4), encoding="utf-8")
    (exp / "replication.yaml").write_text("replication: [fig2_a]\n", encoding="utf-8")
    return exp, tmp_path / "results"


def reproduce(exp: Path, out: Path, capsys: pytest.CaptureFixture[str], *extra: str) -> str:
    args = ["reproduce", "--experiments", str(exp), "--out", str(out), "--jobs", "1", *extra]
    assert cli.main(args) == 0
    return capsys.readouterr().err


def stamps(out: Path, names: tuple[str, ...]) -> dict[str, tuple[int, int]]:
    """Inode and modification time (ns) of each file: a rewrite (a new file renamed into
    place) changes both."""
    return {n: (os.stat(out / n).st_ino, os.stat(out / n).st_mtime_ns) for n in names}


CLAIMS_FILES = ("claims.csv", derived.CLAIMS_RECORD)
REPORT_FILES = ("REPORT.md", "report.html", "claims.md", "provenance.md", derived.REPORT_RECORD)


def report_files(out: Path) -> tuple[str, ...]:
    return REPORT_FILES + tuple(sorted(derived.folder_files(out, "figures")))


def test_nothing_changed_nothing_rewritten(tree, capsys):
    exp, out = tree
    first = reproduce(exp, out, capsys)
    assert "claims checked" in first and "report written" in first
    claims, report = stamps(out, CLAIMS_FILES), stamps(out, report_files(out))
    again = reproduce(exp, out, capsys)
    assert stamps(out, CLAIMS_FILES) == claims
    assert stamps(out, report_files(out)) == report
    assert "claims current (inputs unchanged)" in again
    assert "report current (inputs unchanged)" in again
    record = json.loads((out / derived.REPORT_RECORD).read_text())
    assert "REPORT.md" in record["outputs"] and "figures/fig2_a.md" in record["outputs"]


def test_a_changed_claims_file_makes_claims_and_report_again(tree, capsys):
    exp, out = tree
    reproduce(exp, out, capsys)
    claims, report = stamps(out, CLAIMS_FILES), stamps(out, ("REPORT.md", "report.html"))
    (exp / "claims.yaml").write_text(CLAIMS.format(value=40.0), encoding="utf-8")
    err = reproduce(exp, out, capsys)
    assert "claims checked" in err and "report written" in err
    after = stamps(out, CLAIMS_FILES)
    assert all(after[n] != claims[n] for n in CLAIMS_FILES)
    after = stamps(out, ("REPORT.md", "report.html"))
    assert all(after[n] != report[n] for n in after)
    assert "not reproduced" in (out / "claims.csv").read_text()


def test_a_changed_spec_makes_the_report_again(tree, capsys):
    exp, out = tree
    reproduce(exp, out, capsys)
    report = stamps(out, ("REPORT.md",))
    (exp / "fig2_a.yaml").write_text(SPEC.format(title="Fig. 2 renamed"), encoding="utf-8")
    err = reproduce(exp, out, capsys)
    assert "fig2_a: ran" in err and "report written" in err
    assert stamps(out, ("REPORT.md",)) != report
    assert "Fig. 2 renamed" in (out / "figures" / "fig2_a.md").read_text()


def test_an_edited_missing_or_extra_output_is_made_again(tree, capsys):
    exp, out = tree
    reproduce(exp, out, capsys)
    kept = (out / "REPORT.md").read_bytes()
    (out / "REPORT.md").write_text("edited\n")
    assert "report written" in reproduce(exp, out, capsys)
    assert (out / "REPORT.md").read_bytes() == kept
    (out / "figures" / "fig2_a.md").unlink()
    assert "report written" in reproduce(exp, out, capsys)
    assert (out / "figures" / "fig2_a.md").is_file()
    (out / "figures" / "extra.md").write_text("not the report's\n")
    assert "report written" in reproduce(exp, out, capsys)
    # a page the report did not write is kept (it deletes only what its record lists)
    assert (out / "figures" / "extra.md").read_text() == "not the report's\n"
    assert "report current" in reproduce(exp, out, capsys)
    (out / "claims.csv").write_text("edited\n")
    err = reproduce(exp, out, capsys)
    assert "claims checked" in err and "claims current" not in err
    assert "fig2_fastest_settling" in (out / "claims.csv").read_text()
    assert "report current" in reproduce(exp, out, capsys)


def test_svg_asked_for_makes_the_report_again(tree, capsys):
    exp, out = tree
    reproduce(exp, out, capsys)
    assert "report written" in reproduce(exp, out, capsys, "--svg")
    assert (out / "figures" / "fig2_comparison.svg").is_file()
    assert "report current" in reproduce(exp, out, capsys, "--svg")


def test_a_reproduce_with_nothing_to_do_imports_no_plotting_library(tree, capsys):
    exp, out = tree
    reproduce(exp, out, capsys)
    code = (
        "import sys\n"
        "from rwp import cli\n"
        f"code = cli.main(['reproduce', '--experiments', {str(exp)!r}, '--out', {str(out)!r}])\n"
        "print(code, sorted(m for m in ('matplotlib', 'PIL') if m in sys.modules))\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=300, check=True
    )
    assert done.stdout.split("\n")[-2] == "0 []", done.stderr
    assert "0 experiment(s) run, 1 current and kept" in done.stderr
