"""`rwp run SPEC --executor dask` (a local cluster) writes the same tables as the default.

A small sweep over three laws is run twice through the command line, once with the default
serial executor and once on a two-worker local Dask cluster, into two folders; its runs are
cut into several chunks (a few runs each) so that the cluster really maps chunks of batched
runs over its workers. ``metrics.csv`` and ``trajectories.parquet`` must be byte-identical.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from rwp import cli
from rwp.runs import simulation
from rwp.runs.tables import read_trajectories

pytest.importorskip("dask.distributed")
pytestmark = pytest.mark.dask

N_SAMPLES = 200
RUNS_PER_CHUNK = 3
SPEC = f"""\
title: "Dask executor test"
setup: reading
reading: "a small sweep over the IOC, Lyapunov and LQR laws"
n_samples: {N_SAMPLES}
initial_state: {{x1: 0.12, x2: 0.0, unit: rad}}
u_bound: 10.0
controllers:
  - label: IOC
    law: ioc
    params: {{q22: 1.2e+6}}
  - label: Lyapunov
    law: lyapunov
    options: {{scaling: ref8}}
  - label: LQR
    law: lqr
sweep:
  q21: [1.0e+7, 2.0e+7, 3.2e+7, 5.0e+7]
  u_bound: [10.0, 20.0, null]
reference: {{enabled: true}}
outputs: {{trajectories: true}}
"""


def _chunks(folder: Path) -> tuple[int, int, str]:
    """Runs, chunks and executor recorded in ``run.log``."""
    log = (folder / "run.log").read_text(encoding="utf-8")
    runs, chunks = map(int, re.search(r"runs: (\d+) in (\d+) chunk", log).groups())
    return runs, chunks, re.search(r"executor: (\w+)", log).group(1)


def test_dask_executor_writes_the_same_tables_as_serial(tmp_path, monkeypatch):
    spec = tmp_path / "dask_sweep.yaml"
    spec.write_text(SPEC, encoding="utf-8")
    # Chunks are cut in this process (rwp.runs.simulation.chunk_jobs): a few runs each.
    monkeypatch.setattr(simulation, "SAMPLES_PER_CHUNK", RUNS_PER_CHUNK * N_SAMPLES)
    folders = {}
    for executor in ("serial", "dask"):
        out = tmp_path / executor
        assert cli.main(["run", str(spec), "--out", str(out), "--executor", executor]) == 0
        folders[executor] = out / "dask_sweep"

    serial_runs, serial_chunks, serial_name = _chunks(folders["serial"])
    dask_runs, dask_chunks, dask_name = _chunks(folders["dask"])
    assert (serial_name, dask_name) == ("SerialExecutor", "DaskExecutor")
    # 12 IOC runs (q21 x u_bound), 3 Lyapunov and 3 LQR runs (u_bound only): 4 + 1 + 1 chunks.
    assert serial_runs == dask_runs == 18
    assert serial_chunks == dask_chunks == 6
    for name in ("metrics.csv", "trajectories.parquet"):
        serial = (folders["serial"] / name).read_bytes()
        dask = (folders["dask"] / name).read_bytes()
        assert serial == dask, f"{name} differs between the serial and the Dask executor"
    columns = read_trajectories(folders["dask"]).columns
    assert "x1_ref" in columns  # the continuous reference ran on the workers too
