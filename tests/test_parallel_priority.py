"""rwp.runs.parallel: the queue puts the longest chain first, from the last run's times."""

from __future__ import annotations

from pathlib import Path

import pytest

from rwp.replication import replication_specs
from rwp.runs.parallel import _priority, expected_seconds, previous_seconds
from rwp.runs.plan import plan

EXPERIMENTS = Path(__file__).resolve().parents[1] / "experiments"


@pytest.fixture(scope="module")
def planned():
    return plan(replication_specs(EXPERIMENTS))


def test_the_chain_to_the_longest_experiment_goes_first(planned):
    cost = {item.name: 0.5 for item in planned} | {"limits": 40.0, "search": 7.0, "roa": 4.0}
    order = [item.name for item in _priority(planned, cost)]
    # search (7 s) -> fig*_reconstructed -> limits (40 s) is the longest chain; roa next.
    assert order[:2] == ["search", "roa"]
    deps = set(next(i for i in planned if i.name == "limits").dependencies())
    ahead = order[: order.index("limits")]
    assert deps <= set(ahead)
    first_other = min(order.index(n) for n in order if n not in deps | {"search", "limits"})
    assert all(
        order.index(d) < first_other for d in deps - {"fig2_reconstructed", "fig3_reconstructed"}
    )


def test_another_cost_reorders_the_queue(planned):
    cost = {item.name: 0.5 for item in planned} | {"verdict_robustness": 100.0}
    order = [item.name for item in _priority(planned, cost)]
    by_name = {i.name: i for i in planned}
    deps, todo = set(), ["verdict_robustness"]
    while todo:  # everything it waits for, directly or not
        for d in by_name[todo.pop()].dependencies():
            if d not in deps:
                deps.add(d)
                todo.append(d)
    assert "search" in deps  # through the reconstructed setups
    assert set(order[: len(deps)]) == deps


def test_previous_seconds_reads_the_last_total_of_a_regular_run_log(tmp_path, planned):
    log = tmp_path / "limits" / "run.log"
    log.parent.mkdir()
    log.write_text("spec: x\ntotal: 12.5 s\nagain\ntotal: 31.250 s\n")
    assert previous_seconds(tmp_path, "limits") == 31.25
    limits = next(i for i in planned if i.name == "limits")
    assert expected_seconds(limits, tmp_path) == 31.25
    assert expected_seconds(limits, tmp_path / "none") == 40.0  # the analysis's typical_s
    sim = next(i for i in planned if i.name == "fig2_as_printed")
    assert expected_seconds(sim, tmp_path) == 0.5


def test_previous_seconds_ignores_links_and_names_outside(tmp_path):
    real = tmp_path / "elsewhere.log"
    real.write_text("total: 9.0 s\n")
    (tmp_path / "x").mkdir()
    (tmp_path / "x" / "run.log").symlink_to(real)
    assert previous_seconds(tmp_path, "x") is None
    (tmp_path / "real").mkdir()
    (tmp_path / "real" / "run.log").write_text("total: 9.0 s\n")
    (tmp_path / "linked").symlink_to(tmp_path / "real")
    assert previous_seconds(tmp_path, "real") == 9.0
    assert previous_seconds(tmp_path, "linked") is None  # a folder that is a link
    assert previous_seconds(tmp_path, "../elsewhere") is None
    assert previous_seconds(tmp_path, "missing") is None
