"""``rwp run`` of a user's spec named like a replication experiment, into the folder that
holds that experiment's results: refused with one line, exit 2, nothing touched, unless
``--replace-replication`` (``rwp.runs.replication_guard``)."""

from __future__ import annotations

from pathlib import Path

import pytest

from rwp import cli
from tests.spec_helpers import SPEC, write_spec


def _tree(folder: Path) -> dict[str, bytes]:
    return {
        p.relative_to(folder).as_posix(): p.read_bytes() for p in folder.rglob("*") if p.is_file()
    }


@pytest.fixture
def replication(tmp_path, monkeypatch):
    """A checkout with a replication of one experiment ``small``, run into ``results/``."""
    monkeypatch.chdir(tmp_path)
    experiments = Path("experiments")
    write_spec(experiments, "small")
    (experiments / "replication.yaml").write_text("replication: [small]\n")
    assert cli.main(["run", "experiments/small.yaml", "--out", "results", "--jobs", "1"]) == 0
    return tmp_path


@pytest.mark.parametrize(
    "where, text",
    [
        ("mine", SPEC.replace("3.0e+7", "4.0e+7")),  # outside experiments/
        ("mine", SPEC),  # a copy outside experiments/ with setup: exploration (below)
    ],
    ids=["outside", "exploration-copy"],
)
def test_a_users_spec_never_replaces_a_replication_experiment(replication, capsys, where, text):
    if text == SPEC:
        text = SPEC.replace("setup: as_printed", "setup: exploration")
    own = write_spec(replication / where, "small", text)
    before = _tree(replication / "results")
    capsys.readouterr()
    code = cli.main(["run", str(own), "--out", "results", "--force", "--jobs", "1"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert len(err) == 1 and "replication experiment 'small'" in err[0], err
    assert "--replace-replication" in err[0]
    assert _tree(replication / "results") == before  # nothing touched


def test_the_flag_lets_it_replace_and_other_folders_are_free(replication, capsys):
    own = write_spec(replication / "mine", "small", SPEC.replace("3.0e+7", "4.0e+7"))
    before = _tree(replication / "results")
    # into another folder: nothing of the replication's there
    assert cli.main(["run", str(own), "--out", "elsewhere", "--jobs", "1"]) == 0
    # the replication's own spec, forced: its own results, not refused
    argv = ["run", "experiments/small.yaml", "--out", "results", "--force", "--jobs", "1"]
    assert cli.main(argv) == 0
    argv = ["run", str(own), "--out", "results", "--force", "--jobs", "1"]
    assert cli.main([*argv, "--replace-replication"]) == 0
    assert _tree(replication / "results")["small/metrics.csv"] != before["small/metrics.csv"]
    # the folder holds the user's results now, not the replication's: nothing left to protect
    assert cli.main(argv) == 0
