"""The IPOPT work of the ``limits`` analysis as independent jobs, run side by side.

Each part of the analysis (the listed setups, the NMPC runs, the printed setup, the basin
grid) first *plans* its solves, cheap work here; the solves then run as jobs through
``ctx.jobs`` (:class:`rwp.runs.executors.ProcessExecutor` in a run: a process per core,
results in input order), and each part is *assembled* from what came back. A job is a
:func:`functools.partial` of a module-level function on plain data (a :class:`Case`, arrays,
the :class:`~rwp.analyses.limits.solving.Solver`), so it pickles; it computes exactly what
the serial code computes (IPOPT is deterministic given its inputs), so results do not
depend on how many processes ran them. The solve cache (:mod:`rwp.limits.solve_cache`) is
shared: a job run again returns the stored solves.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

from numpy.typing import NDArray

from rwp.analyses.limits.solving import Solver
from rwp.limits.timeopt import Case, Solve
from rwp.runs.executors import Advance, Executor

Job = Callable[[], Any]


def call(job: Job) -> Any:
    """Run one job (the function the executor maps; module level, so it pickles)."""
    return job()


def run_jobs(jobs: Sequence[Job], executor: Executor, advance: Advance | None = None) -> list:
    """Every job's result, in the order given (hand the longest first: they start first)."""
    return executor.map(call, list(jobs), advance)


def feasibility(
    solver: Solver,
    case: Case,
    horizon: int,
    n: int,
    guess: tuple[NDArray, NDArray],
    max_iter: int,
) -> tuple[Solve, ...]:
    """The origin problem at sample ``n`` from ``guess`` (the swing law's run), then from
    the linear guess if that fails: the solves tried, the last one feasible if any was."""
    nlp = solver.nlp(case, horizon, "origin", max_iter=max_iter)
    tried: list[Solve] = []
    for name, g in (("swing", guess), ("linear", None)):
        start = nlp.linear_guess(n) if g is None else g
        sv = nlp.solve(n, start, start=name)
        tried.append(sv)
        if sv.feasible:
            break
    return tuple(tried)
