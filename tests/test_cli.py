"""CLI: exit code 2 and one line on bad specs with nothing written, schema, version, run,
spec discovery for ``reproduce``, the claims summary."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from rwp import __version__, cli

GOOD = """\
title: "cli test"
setup: as_printed
n_samples: 30
initial_state: {x1: 0.12, unit: rad}
controllers:
  - {label: IOC, law: ioc}
outputs: {trajectories: false}
"""


def write(folder: Path, name: str, text: str) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / name
    path.write_text(text, encoding="utf-8")
    return path


@pytest.mark.parametrize(
    ("text", "field"),
    [
        (GOOD.replace("n_samples: 30", "n_samples: -3"), "n_samples"),
        (GOOD.replace("law: ioc", "law: ioc, params: {q21: .nan}"), "controllers[0].params.q21"),
        (GOOD + "extra_key: 1\n", "extra_key"),
        (GOOD + "x: !!python/object/apply:os.system ['true']\n", "line 8"),
        (GOOD.replace("title:", "title: [", 1), "invalid YAML"),
    ],
)
def test_bad_spec_exit_2_one_line_nothing_written(tmp_path, capsys, text, field):
    good = write(tmp_path / "exp", "good.yaml", GOOD)
    bad = write(tmp_path / "exp", "bad.yaml", text)
    out = tmp_path / "results"
    code = cli.main(["run", str(good), str(bad), "--out", str(out)])
    captured = capsys.readouterr()
    assert code == 2
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"{bad}: ") and field in lines[0]
    assert "Traceback" not in captured.err
    assert not out.exists()  # not even the good spec ran


def test_bad_spec_as_a_process(tmp_path):
    bad = write(tmp_path, "bad.yaml", GOOD.replace("unit: rad", "unit: furlong"))
    out = tmp_path / "results"
    done = subprocess.run(
        [sys.executable, "-m", "rwp", "run", str(bad), "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 2
    assert done.stderr.count("\n") == 1 and "initial_state.unit" in done.stderr
    assert "Traceback" not in done.stderr and not out.exists()


def test_bad_claims_file_as_a_process(tmp_path):
    """In a fresh process the error of a module imported only on the way (here the claims
    package) is still bad input: exit 2, one line."""
    folder = tmp_path / "exp"
    write(folder, "tiny.yaml", GOOD)
    write(folder, "claims.yaml", "claims:\n  - {id: x}\n")
    done = subprocess.run(
        [sys.executable, "-m", "rwp", "reproduce", "--experiments", str(folder),
         "--out", str(tmp_path / "results")],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert done.returncode == 2, done.stderr
    assert done.stderr.count("\n") == 1 and "claims.yaml" in done.stderr
    assert "Traceback" not in done.stderr and not (tmp_path / "results").exists()


def test_run_writes_and_then_keeps(tmp_path, capsys):
    spec = write(tmp_path / "exp", "tiny.yaml", GOOD)
    out = tmp_path / "results"
    assert cli.main(["run", str(spec), "--out", str(out)]) == 0
    assert "tiny: ran" in capsys.readouterr().err
    metrics = pd.read_csv(out / "tiny" / "metrics.csv")
    assert len(metrics) == 1 and metrics["law"][0] == "ioc"
    assert cli.main(["run", str(spec), "--out", str(out)]) == 0
    assert "tiny: cached" in capsys.readouterr().err


def test_missing_spec_file(tmp_path, capsys):
    assert cli.main(["run", str(tmp_path / "nope.yaml"), "--out", str(tmp_path / "r")]) == 2
    assert "nope.yaml: file not found" in capsys.readouterr().err


def test_schema_and_version(capsys):
    assert cli.main(["schema"]) == 0
    schema = json.loads(capsys.readouterr().out)
    assert "SimulationSpec" in schema["$defs"] and "AnalysisSpec" in schema["$defs"]
    assert cli.main(["version"]) == 0
    assert capsys.readouterr().out.strip() == __version__


def test_experiment_specs_leave_out_claims_and_deviations(tmp_path):
    folder = tmp_path / "exp"
    write(folder, "a.yaml", GOOD)
    write(folder, "claims.yaml", "claims: []\n")
    write(folder, "deviations.yaml", "- {id: x}\n")
    write(folder, "more_claims.yaml", "claims: []\n")
    write(folder, "broken.yaml", "title: [\n")
    names = [p.name for p in cli.experiment_specs(folder)]
    assert names == ["a.yaml", "broken.yaml"]


def test_reproduce_without_claims_runs_specs_and_reports(tmp_path, capsys, monkeypatch):
    folder = tmp_path / "exp"
    write(folder, "tiny.yaml", GOOD)
    out = tmp_path / "results"
    code = cli.main(["reproduce", "--out", str(out), "--experiments", str(folder)])
    err = capsys.readouterr().err
    assert code == 0
    assert (out / "tiny" / "metrics.csv").is_file()
    assert "claims check skipped" in err


def test_reproduce_refuses_a_bad_spec_before_running_any(tmp_path, capsys):
    folder = tmp_path / "exp"
    write(folder, "a_good.yaml", GOOD)
    write(folder, "b_bad.yaml", GOOD.replace("setup: as_printed", "setup: maybe"))
    out = tmp_path / "results"
    assert cli.main(["reproduce", "--out", str(out), "--experiments", str(folder)]) == 2
    assert "b_bad.yaml: setup" in capsys.readouterr().err
    assert not out.exists()


def test_claims_summary_counts_verdicts():
    table = pd.DataFrame(
        {
            "setup": ["as_printed", "as_printed", "reading"],
            "verdict": ["reproduced", "not reproduced", "reproduced"],
        }
    )
    text = cli.claims_summary(table)
    assert "as_printed: 1 not reproduced, 1 reproduced" in text
    assert "reading: 1 reproduced" in text
    assert "total: 2 reproduced, 1 not reproduced" in text
