"""The replication manifest (rwp.replication) and a user's own experiments kept apart:
``rwp run`` of another spec writes to the git-ignored ``runs/``, and the replication's
report is unchanged by it."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from rwp import cli
from rwp.replication import (
    MANIFEST,
    ReplicationError,
    default_out,
    experiment_specs,
    is_replication,
    replication_names,
    replication_specs,
)

REPO = Path(__file__).resolve().parents[1]
EXPERIMENTS = REPO / "experiments"

SPEC = """\
title: "{title}"
setup: {setup}
n_samples: 400
initial_state: {{x1: 0.12, unit: rad}}
controllers:
  - {{label: IOC, law: ioc}}
sweep:
  q21: [10.0e6, 20.0e6]
figure: {{kind: fig2}}
"""


def spec(title: str, setup: str = "as_printed") -> str:
    return SPEC.format(title=title, setup=setup)


def test_the_manifest_lists_every_committed_spec_once():
    listed = replication_names(EXPERIMENTS)
    on_disk = {p.stem for p in experiment_specs(EXPERIMENTS)}
    assert len(listed) == len(set(listed))
    assert set(listed) == on_disk, "add the new spec to experiments/replication.yaml"
    assert MANIFEST not in {p.name for p in experiment_specs(EXPERIMENTS)}


def test_no_replication_spec_is_an_exploration():
    for path in replication_specs(EXPERIMENTS):
        assert "setup: exploration" not in path.read_text(encoding="utf-8"), path


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("replication: [a, a]\n", "'a' listed twice"),
        ("replication: [a]\nextra: 1\n", "extra"),
        ("replication: [nope]\n", "replication.0: no spec nope.yaml"),
        ("replication: [\n", "invalid YAML"),
        ("replication: []\n", "lists no experiment"),
        ("replication: [mine]\n", "setup: exploration"),
    ],
)
def test_malformed_manifest_is_one_line_exit_2(tmp_path, capsys, text, message):
    exp = tmp_path / "experiments"
    exp.mkdir()
    (exp / "a.yaml").write_text(spec("a"))
    (exp / "mine.yaml").write_text(spec("mine", "exploration"))
    (exp / MANIFEST).write_text(text)
    with pytest.raises(ReplicationError, match=re.escape(message)):
        replication_specs(exp)
    out = tmp_path / "results"
    assert cli.main(["reproduce", "--experiments", str(exp), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and message in err and str(exp / MANIFEST) in err
    assert not out.exists()


def test_without_a_manifest_every_spec_is_the_replication(tmp_path):
    (tmp_path / "b.yaml").write_text(spec("b"))
    (tmp_path / "a.yaml").write_text(spec("a"))
    assert replication_names(tmp_path) == ("a", "b")


def test_default_out(tmp_path):
    ours = EXPERIMENTS / "fig2_as_printed.yaml"
    mine = tmp_path / "fig2_as_printed.yaml"  # same name, another file
    mine.write_text(ours.read_text())
    assert is_replication(ours) and not is_replication(mine)
    assert default_out([ours]) == Path("results")
    assert default_out([mine]) == Path("runs")
    assert default_out([ours, mine]) == Path("runs")
    unlisted = tmp_path / "listed" / "other.yaml"
    unlisted.parent.mkdir()
    unlisted.write_text(ours.read_text())
    (unlisted.parent / "fig2_as_printed.yaml").write_text(ours.read_text())
    (unlisted.parent / MANIFEST).write_text("replication: [fig2_as_printed]\n")
    assert not is_replication(unlisted)  # in a replication folder, but not listed
    assert is_replication(unlisted.parent / "fig2_as_printed.yaml")


def test_run_outside_experiments_leaves_git_status_clean(tmp_path):
    """In a checkout, ``rwp run my.yaml`` writes ``runs/my/``, which git ignores."""
    checkout = tmp_path / "checkout"
    checkout.mkdir()
    shutil.copy(REPO / ".gitignore", checkout / ".gitignore")
    (checkout / "experiments").mkdir()
    (checkout / "my.yaml").write_text(spec("mine", "exploration"))
    env = {**os.environ, "GIT_CONFIG_GLOBAL": os.devnull, "GIT_CONFIG_NOSYSTEM": "1"}
    git = ["git", "-c", "user.name=t", "-c", "user.email=t@t", "-c", "init.defaultBranch=main"]
    subprocess.run([*git, "init", "-q"], cwd=checkout, check=True, env=env)
    subprocess.run([*git, "add", "-A"], cwd=checkout, check=True, env=env)
    subprocess.run([*git, "commit", "-qm", "start"], cwd=checkout, check=True, env=env)
    done = subprocess.run(
        [sys.executable, "-m", "rwp", "run", "my.yaml"],
        cwd=checkout,
        capture_output=True,
        text=True,
        timeout=300,
        env={**env, "PYTHONPATH": str(REPO)},
    )
    assert done.returncode == 0, done.stderr
    assert (checkout / "runs" / "my" / "metrics.csv").is_file()
    assert not (checkout / "results").exists()
    assert "writing to runs/" in done.stderr
    status = subprocess.run(
        ["git", "status", "--porcelain"], cwd=checkout, capture_output=True, text=True, env=env
    )
    assert status.stdout == ""
    # the compact metrics table: settling, overshoot, fell, one row per run
    lines = done.stdout.strip().splitlines()
    header = next(line for line in lines if "settling_time_s" in line)
    assert header.split() == ["controller", "q21", "settling_time_s", "overshoot_pct", "fell"]
    assert sum(line.split()[0] == "IOC" for line in lines) == 2


def test_replication_report_unchanged_by_a_user_folder(tmp_path):
    """A folder in results/ that the manifest does not list is not in the report."""
    from rwp.report.render import render_report

    exp = tmp_path / "experiments"
    exp.mkdir()
    (exp / "fig2_a.yaml").write_text(spec("Replication A"))
    (exp / MANIFEST).write_text("replication: [fig2_a]\n")
    user = tmp_path / "fig2_user.yaml"
    user.write_text(spec("A user's own run", "exploration"))
    results = tmp_path / "results"
    assert cli.main(["run", str(exp / "fig2_a.yaml"), "--out", str(results)]) == 0
    md, html = render_report(results, exp)
    before = (md.read_bytes(), html.read_bytes())
    assert cli.main(["run", str(user), "--out", str(results)]) == 0
    assert (results / "fig2_user" / "manifest.json").is_file()
    md, html = render_report(results, exp)
    assert (md.read_bytes(), html.read_bytes()) == before
    assert "fig2_user" not in md.read_text()


def test_single_experiment_report(tmp_path, capsys, monkeypatch):
    """``rwp report SPEC`` writes a small report beside the experiment's folder."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "mine.yaml").write_text(spec("My run", "exploration"))
    assert cli.main(["run", "mine.yaml"]) == 0
    folder = tmp_path / "runs" / "mine"
    listing = sorted(p.name for p in folder.iterdir())
    assert cli.main(["report", "mine.yaml"]) == 0
    assert sorted(p.name for p in folder.iterdir()) == listing  # its folder untouched
    md = (tmp_path / "runs" / "mine-REPORT.md").read_text()
    html = (tmp_path / "runs" / "mine-report.html").read_text()
    assert "My run" in md and "mine/fig2.png" in md
    assert "settling_time_s" in md and "data:image/png;base64," in html
    assert cli.main(["report", str(folder)]) == 0  # the folder works as well
    capsys.readouterr()
    assert cli.main(["report", "nothing.yaml"]) == 2
    assert "no such spec file" in capsys.readouterr().err
    (tmp_path / "notes.txt").write_text("mine\n")
    assert cli.main(["report", "notes.txt"]) == 2  # neither a spec nor a results folder
    err = capsys.readouterr().err
    assert err.strip().count("\n") == 0 and "not a spec (.yaml) nor a results folder" in err
    assert not (tmp_path / "runs" / "notes").exists()


def test_reproduce_runs_the_listed_specs_and_notes_the_rest(tmp_path, capsys):
    exp = tmp_path / "experiments"
    exp.mkdir()
    (exp / "fig2_a.yaml").write_text(spec("A"))
    (exp / "fig2_b.yaml").write_text(spec("B"))
    (exp / MANIFEST).write_text("replication: [fig2_a]\n")
    out = tmp_path / "results"
    (out / "old").mkdir(parents=True)
    (out / "old" / "manifest.json").write_text('{"name": "old", "title": "old", "kind": "x"}')
    assert cli.main(["reproduce", "--experiments", str(exp), "--out", str(out)]) == 0
    err = capsys.readouterr().err
    assert (out / "fig2_a" / "manifest.json").is_file() and not (out / "fig2_b").exists()
    assert f"{exp / 'fig2_b.yaml'}: not listed in {MANIFEST}" in err
    assert f"{out / 'old'}/: not in {MANIFEST}; left out of the report" in err
    report = (out / "REPORT.md").read_text()
    assert "fig2_a" in report and "fig2_b" not in report and "exp-old" not in report
