"""rwp.runs.executors: the serial and process executors give the same results in input
order, count progress, pass errors on and leave no process behind."""

from __future__ import annotations

import os
import signal
import time

import pytest

from rwp.runs.executors import ProcessExecutor, SerialExecutor, start_method, usable_cores


def _square_and_pid(x: int) -> tuple[int, int]:
    time.sleep(0.01 * (x % 3))  # finish out of order
    return x * x, os.getpid()


def _fail_on_three(x: int) -> int:
    if x == 3:
        raise ValueError("job 3 failed")
    return x


def _sleep_long(x: int) -> int:
    time.sleep(60)
    return x


def test_process_results_come_in_input_order_and_match_serial():
    items = list(range(12))
    counted: list[int] = []
    got = ProcessExecutor(2).map(_square_and_pid, items, counted.append)
    assert [g[0] for g in got] == [r[0] for r in SerialExecutor().map(_square_and_pid, items)]
    assert {g[1] for g in got} - {os.getpid()}, "no job ran in another process"
    assert sum(counted) == len(items)


def test_one_worker_or_one_item_runs_here():
    assert ProcessExecutor(1).map(_square_and_pid, [2, 3])[0] == (4, os.getpid())
    assert ProcessExecutor(2).map(_square_and_pid, [5]) == [(25, os.getpid())]


def test_serial_advances_once_per_item():
    counted: list[int] = []
    assert SerialExecutor().map(abs, [-1, -2, 3], counted.append) == [1, 2, 3]
    assert counted == [1, 1, 1]


def test_a_failing_job_raises_its_own_error():
    with pytest.raises(ValueError, match="job 3 failed"):
        ProcessExecutor(2).map(_fail_on_three, range(6))


def test_an_interruption_stops_the_job_processes(monkeypatch):
    """A KeyboardInterrupt while jobs run (as SIGINT or SIGTERM-as-SIGINT raises it) ends
    their processes at once instead of waiting for them."""
    import concurrent.futures

    seen: list[int] = []
    real_wait = concurrent.futures.as_completed

    def interrupt(futures, *a, **k):
        time.sleep(0.5)  # the processes have started their 60 s jobs
        for process in multiprocessing_children():
            seen.append(process)
        raise KeyboardInterrupt

    monkeypatch.setattr(concurrent.futures, "as_completed", interrupt)
    t0 = time.perf_counter()
    with pytest.raises(KeyboardInterrupt):
        ProcessExecutor(2).map(_sleep_long, range(4))
    monkeypatch.setattr(concurrent.futures, "as_completed", real_wait)
    assert time.perf_counter() - t0 < 20
    assert seen, "no job process was started"
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline and any(_alive(pid) for pid in seen):
        time.sleep(0.05)
    assert not any(_alive(pid) for pid in seen)


def multiprocessing_children() -> list[int]:
    import multiprocessing

    return [p.pid for p in multiprocessing.active_children() if p.pid is not None]


def _alive(pid: int) -> bool:
    try:
        waited, _ = os.waitpid(pid, os.WNOHANG)
    except ChildProcessError:
        return False
    if waited == pid:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


def test_start_method_and_cores():
    assert start_method() in ("fork", "spawn")
    assert usable_cores() >= 1
    assert signal.getsignal(signal.SIGINT) is not signal.SIG_IGN  # only job processes ignore it
