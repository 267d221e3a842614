"""The IPOPT work of the ``limits`` analysis as jobs: plain functions of plain data.

A job is a :func:`functools.partial` of a function here on plain data (a :class:`Case`,
arrays, a :class:`Solver`), so it pickles and a process started afresh runs it after
importing only this light module, :mod:`rwp.limits.timeopt` and CasADi (not the analyses).
Each computes exactly what the same call computes in the analysis's own process (IPOPT is
deterministic given its inputs). :mod:`rwp.analyses.limits.jobs` runs them side by side.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from numpy.typing import NDArray

from rwp.limits.mpc import Mpc, MpcRun, MpcWeights
from rwp.limits.solve_cache import SolveCache
from rwp.limits.timeopt import Case, Minimum, Solve, TimeOptimal
from rwp.model import Plant

Job = Callable[[], Any]


def call(job: Job) -> Any:
    """Run one job (the function an executor maps; module level, so it pickles)."""
    return job()


@dataclass(frozen=True)
class Solver:
    """IPOPT's settings for the analysis and where its solves are cached (None: nowhere)."""

    max_iter: int
    check_tol: float
    cache: SolveCache | None = None

    def nlp(self, case: Case, horizon: int, problem: str, max_iter: int | None = None):
        """The :class:`TimeOptimal` NLP of a case with these settings."""
        it = self.max_iter if max_iter is None else max_iter
        return TimeOptimal(case, horizon, problem, max_iter=it, check_tol=self.check_tol,
                           cache=self.cache)  # fmt: skip


def solve_case(
    case: Case,
    horizon: int,
    solver: Solver,
    guess: tuple[NDArray, NDArray] | None = None,
    band: bool = True,
    hi: int | None = None,
) -> tuple[Minimum, Minimum | None]:
    """Origin limit, then (optionally) the band limit started from the origin solution.

    ``hi``: where the origin bisection starts (default the horizon), e.g. where the guess
    trajectory comes upright.
    """
    origin = solver.nlp(case, horizon, "origin").minimum(guess, hi=hi)
    if not band:
        return origin, None
    best = origin.best
    nlp = solver.nlp(case, horizon, "band")
    if best is not None:
        assert best.x is not None and best.u is not None
        return origin, nlp.minimum((best.x, best.u), hi=best.n)
    return origin, nlp.minimum(guess)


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


def mpc_closed_loop(
    plant: Plant,
    u_bound: float,
    blocks: int,
    block: int,
    weights: MpcWeights,
    max_iter: int,
    x0: tuple[float, float],
    n_samples: int,
) -> MpcRun:
    """One closed-loop NMPC run (IPOPT at every block of samples, :mod:`rwp.limits.mpc`)."""
    ctrl = Mpc(plant, u_bound, blocks, block, weights, max_iter=max_iter)
    return ctrl.run(x0, n_samples)
