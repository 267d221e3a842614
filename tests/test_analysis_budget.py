"""Every analysis kind declares its cost (samples, memory) before it runs, and the run's
budgets cover it as they cover a simulation (``AnalysisDef.cost``, ``rwp.runs.budget``)."""

from __future__ import annotations

import copy
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from rwp import analyses, cli, sim
from rwp.analyses import roa
from rwp.analyses.registry import AnalysisContext
from rwp.replication import experiment_specs
from rwp.runs import budget
from rwp.runs.plan import plan
from tests.analysis_helpers import IOC, LQR

ROOT = Path(__file__).resolve().parents[1]
EXPERIMENTS = ROOT / "experiments"

#: A region-of-attraction spec of about 6e14 samples: 6 laws x 10 bounds x 2001 x 2001
#: states (half simulated) x 5 runs each x 10^6 samples.
HOSTILE = yaml.safe_load((EXPERIMENTS / "roa.yaml").read_text())
HOSTILE["config"]["u_bounds"] = [10.0, 15.0, 20.0, 30.0, 40.0, 50.0, 60.0, 70.0, 85.0, None]
HOSTILE["config"]["grid"] = {
    "x1": {"min": -3.141592653589793, "max": 3.141592653589793, "num": 2001},
    "x2": {"min": -20.0, "max": 20.0, "num": 2001},
}
HOSTILE["config"]["n_samples"] = 1_000_000


def _write(folder: Path, name: str, data: dict) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{name}.yaml"
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    return path


def test_every_registered_analysis_declares_its_cost():
    missing = [name for name in analyses.names() if analyses.get(name).cost is None]
    assert missing == []


@pytest.mark.parametrize(
    "flags",
    [["--sample-budget", "1000", "--memory-budget", "100000"], []],
    ids=["sample-budget-1000", "default-budgets"],
)
def test_a_hostile_roa_spec_is_refused_up_front(tmp_path, capsys, flags):
    spec = _write(tmp_path / "mine", "huge_roa", HOSTILE)
    (item,) = plan([spec])
    assert 5e14 < budget.sample_estimate(item.spec, item.path) < 7e14
    out = tmp_path / "out"
    start = time.monotonic()
    code = cli.main(["run", str(spec), "--out", str(out), "--jobs", "1", *flags])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert time.monotonic() - start < 30  # refused, not started
    assert len(err) == 1 and "huge_roa.yaml: config: analysis 'roa'" in err[0], err
    if flags:  # the memory budget raised out of the way: the samples refuse it
        assert "above the sample budget of 1e+03" in err[0] and "--sample-budget" in err[0]
    else:  # its memory (6e7 result rows, chunks of 1024 runs of 10^6 samples) comes first
        assert "budget" in err[0]
    assert not (out / "huge_roa").exists()


def test_an_analysis_above_the_memory_budget_is_refused(tmp_path, capsys):
    data = copy.deepcopy(yaml.safe_load((EXPERIMENTS / "roa.yaml").read_text()))
    data["config"]["n_samples"] = 1_000_000
    data["config"]["chunk_size"] = 100_000  # a chunk of 10^5 runs of 10^6 samples held
    spec = _write(tmp_path / "mine", "wide_roa", data)
    code = cli.main(["run", str(spec), "--out", str(tmp_path / "out"), "--memory-budget", "4"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert len(err) == 1 and "memory budget" in err[0] and "analysis 'roa'" in err[0], err
    assert not (tmp_path / "out" / "wide_roa").exists()


def test_the_committed_specs_pass_the_default_budgets():
    specs = experiment_specs(EXPERIMENTS)
    planned = plan(specs)
    own = {n for n in analyses.names() if analyses.get(n).run.__module__.startswith("rwp.")}
    committed = {p.spec.analysis for p in planned if hasattr(p.spec, "analysis")}
    assert committed == own, "an analysis kind of rwp has no committed spec checked here"
    for item in planned:
        samples = budget.sample_estimate(item.spec, item.path)
        memory = budget.memory_estimate(item.spec, item.path)
        assert 0 < samples <= budget.SAMPLE_BUDGET, item.name
        assert memory <= 4 * 2**30, item.name  # within the default on a machine of 8 GiB
    budget.preflight(planned, Path("/nonexistent-results-for-the-budget-test"))


def test_the_roa_cost_counts_the_samples_it_simulates(tmp_path):
    """The declared samples are those the analysis simulates (counted at the simulator)."""
    config = roa.RoaConfig.model_validate(
        {
            "controllers": [IOC, LQR],
            "u_bounds": [10.0, None],
            "grid": {
                "x1": {"min": -1.0, "max": 1.0, "num": 5},
                "x2": {"min": -2.0, "max": 2.0, "num": 3},
            },
            "n_samples": 50,
            "chunk_size": 7,
        }
    )
    counted = []

    def counting(law, x0, n_samples, **kw):
        counted.append(np.atleast_2d(x0).shape[0] * n_samples)
        return sim.simulate(law, x0, n_samples, **kw)

    roa.run(config, AnalysisContext(tmp_path, tmp_path / "roa.yaml"), simulate_fn=counting)
    assert sum(counted) == roa.cost(config, tmp_path / "roa.yaml").samples
