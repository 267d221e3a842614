"""The IPOPT work of the ``limits`` analysis run as independent jobs, side by side.

Each part of the analysis (the listed setups, the NMPC runs, the printed setup, the basin
grid) first *plans* its solves, cheap work here; the solves then run as jobs
(:mod:`rwp.limits.jobs`) through ``ctx.jobs`` (:class:`rwp.runs.executors.ProcessExecutor`
in a run: a process per core, results in input order), and each part is *assembled* from
what came back. The results do not depend on how many processes ran the jobs. The solve
cache (:mod:`rwp.limits.solve_cache`) is shared: a job run again returns the stored solves.
"""

from __future__ import annotations

from collections.abc import Sequence

from rwp.limits.jobs import Job, call
from rwp.runs.executors import Advance, Executor

__all__ = ["Job", "run_jobs"]


def run_jobs(jobs: Sequence[Job], executor: Executor, advance: Advance | None = None) -> list:
    """Every job's result, in the order given (hand the longest first: they start first)."""
    return executor.map(call, list(jobs), advance)
