"""The Dask executor on an existing cluster, its reused local cluster, and its serial fallback.

One test starts a ``dask scheduler`` and two ``dask worker`` processes on the loopback
interface, runs a spec through them with ``rwp run --executor dask --scheduler ADDRESS`` (and
once more through ``DASK_SCHEDULER_ADDRESS``), and compares every table byte for byte with the
serial executor's.
"""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from rwp import cli
from rwp.runs import dask_cluster, simulation
from rwp.runs.executors import make_executor

distributed = pytest.importorskip("dask.distributed")
pytestmark = pytest.mark.dask

N_SAMPLES = 100
RUNS_PER_BLOCK = 3
SPEC = f"""\
title: "Dask cluster test"
setup: reading
reading: "a small sweep over the IOC and Lyapunov laws"
n_samples: {N_SAMPLES}
initial_state: {{x1: 0.12, x2: 0.0, unit: rad}}
u_bound: 10.0
controllers:
  - label: IOC
    law: ioc
    params: {{q22: 1.2e+6}}
  - label: Lyapunov
    law: lyapunov
sweep:
  q21: [1.0e+7, 2.0e+7, 3.2e+7]
  u_bound: [10.0, null]
reference: {{enabled: true}}
outputs: {{trajectories: true}}
"""
TABLES = ("metrics.csv", "trajectories.parquet")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    """A scheduler and two single-threaded workers on loopback; yields the address."""
    tmp_path = tmp_path_factory.mktemp("cluster")
    address = f"tcp://127.0.0.1:{_free_port()}"
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[1])}
    common = ["--no-dashboard"]
    procs = [
        subprocess.Popen(
            [sys.executable, "-m", "dask", "scheduler", "--host", "127.0.0.1", "--port",
             address.rsplit(":", 1)[1], *common],
            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        )
    ]  # fmt: skip
    try:
        for i in range(2):
            procs.append(
                subprocess.Popen(
                    [sys.executable, "-m", "dask", "worker", address, "--nthreads", "1",
                     "--no-nanny", "--name", f"w{i}", "--local-directory", str(tmp_path / f"w{i}"),
                     *common],
                    env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                )
            )  # fmt: skip
        deadline = time.monotonic() + 25
        while True:
            try:
                client = dask_cluster.client(address)
                client.wait_for_workers(2, timeout=max(1.0, deadline - time.monotonic()))
                break
            except (OSError, TimeoutError):
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.2)
        yield address
    finally:
        dask_cluster.close_all()
        for proc in reversed(procs):  # workers first; nothing of theirs is kept
            proc.kill()
            proc.wait(timeout=10)


def _run(spec: Path, out: Path, *extra: str) -> Path:
    assert cli.main(["run", str(spec), "--out", str(out), *extra]) == 0
    return out / spec.stem


def test_spec_on_an_existing_cluster_is_byte_identical_to_serial(tmp_path, monkeypatch, cluster):
    spec = tmp_path / "dask_cluster.yaml"
    spec.write_text(SPEC, encoding="utf-8")
    # Blocks of a few runs each: 6 IOC and 2 Lyapunov runs make 3 blocks, 3 tasks.
    monkeypatch.setattr(simulation, "SAMPLES_PER_CHUNK", RUNS_PER_BLOCK * N_SAMPLES)
    serial = _run(spec, tmp_path / "serial")
    client = dask_cluster.client(cluster)
    with distributed.get_task_stream(client) as stream:
        by_flag = _run(spec, tmp_path / "flag", "--executor", "dask", "--scheduler", cluster)
    workers = {task["worker"] for task in stream.data}
    assert len(stream.data) == 3, "every block ran on the cluster"
    assert workers <= set(client.scheduler_info()["workers"])
    monkeypatch.setenv(dask_cluster.ADDRESS_VARIABLE, cluster)
    assert make_executor("dask").describe() == f"scheduler {cluster}"
    by_env = _run(spec, tmp_path / "env", "--executor", "dask")
    for name in TABLES:
        expected = (serial / name).read_bytes()
        assert (by_flag / name).read_bytes() == expected, f"{name} differs (--scheduler)"
        assert (by_env / name).read_bytes() == expected, f"{name} differs ($DASK_SCHEDULER_...)"
    assert "executor: DaskExecutor" in (by_flag / "run.log").read_text(encoding="utf-8")


def test_the_client_is_made_once_per_process(cluster):
    executor = make_executor("dask", cluster)
    first = executor.client()
    assert executor.client() is first
    assert make_executor("dask", cluster).client() is first  # another executor, same client
    assert executor.map(abs, [-1, -2, 3]) == [1, 2, 3]
    assert list(executor.imap(abs, iter([-4, 5, -6, 7, -8]))) == [4, 5, 6, 7, 8]


def test_too_little_work_runs_serially_and_says_so(tmp_path):
    """One block is one task: nothing to share, so no cluster is contacted (the address
    below has no scheduler) and ``run.log`` says the runs ran in this process."""
    spec = tmp_path / "one_block.yaml"
    # (No reference: one batch of several multi-run laws with the reference on trips over
    # rwp.sim.reference.combine_controls, independently of the executor.)
    spec.write_text(SPEC.replace("enabled: true", "enabled: false"), encoding="utf-8")
    folder = _run(spec, tmp_path / "out", "--executor", "dask", "--scheduler", "tcp://127.0.0.1:9")
    log = (folder / "run.log").read_text(encoding="utf-8")
    assert "ran serially in this process" in log
    assert dask_cluster.DaskExecutor(address="tcp://127.0.0.1:9").map(abs, [-3]) == [3]
