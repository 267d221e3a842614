"""The time-optimal solves of the ``limits`` analysis and the rows that record them.

Each limit is the result of a bisection of IPOPT solves (:mod:`rwp.limits.timeopt`). IPOPT
is a local solver: a limit ``n*`` is feasible (checked by a numpy roll-out), so it is an
upper bound of the true minimum, a *local optimum*; "infeasible at ``n* - 1``" is IPOPT's
local certificate, recorded with its evidence, the least constraint violation the solver
found there (:func:`below_least_violation`). Solves are cached by the digest of their
inputs in the results folder's cache (:mod:`rwp.limits.solve_cache`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from rwp.analyses.limits.config import SolverConfig
from rwp.analyses.registry import AnalysisContext
from rwp.limits.jobs import Solver, solve_case
from rwp.limits.solve_cache import open_cache
from rwp.limits.timeopt import Minimum

__all__ = [
    "LOCAL_OPTIMUM", "Solver", "below_least_violation", "below_status", "none_if_nan",
    "ratio", "seconds", "solve_case", "solve_rows", "solver_of",
]  # fmt: skip

#: What a limit found by IPOPT is, said beside it wherever it is shown.
LOCAL_OPTIMUM = "local optimum (an upper bound)"


def solver_of(config: SolverConfig, ctx: AnalysisContext) -> Solver:
    """The analysis's :class:`Solver`, cached under ``<results>/.cache/ipopt``."""
    from rwp.runs.store import CACHE_DIR

    root = ctx.results_root
    cache = open_cache(root / CACHE_DIR) if root.is_dir() and not root.is_symlink() else None
    return Solver(config.max_iter, config.check_tol, cache)


def below_status(m: Minimum) -> str | None:
    """IPOPT's statuses at ``n* - 1`` (``;``-joined), None where there is no ``n*``."""
    if m.n_star is None:
        return None
    statuses = sorted({s.status for s in m.solves if s.n == m.n_star - 1})
    return "; ".join(statuses) if statuses else None


def below_least_violation(m: Minimum) -> float | None:
    """The least constraint violation IPOPT reached at ``n* - 1`` over its starts (rad or
    rad/s, the larger of the NLP's constraint violations), None where nothing was solved.

    The evidence behind "infeasible one sample earlier": a value well above the
    tolerance (1e-10) says the solver could not come near a feasible point from any start.
    """
    if m.n_star is None:
        return None
    values = [s.violation for s in m.solves if s.n == m.n_star - 1 and math.isfinite(s.violation)]
    return float(min(values)) if values else None


def solve_rows(label: str, *ms: Minimum | None) -> list[dict[str, Any]]:
    """One row per solve of ``solves.csv``."""
    rows = []
    for m in ms:
        if m is None:
            continue
        for s in m.solves:
            rows.append(
                {
                    "case": label,
                    "problem": s.problem,
                    "n": s.n,
                    "horizon": s.horizon,
                    "status": s.status,
                    "iterations": s.iterations,
                    "seconds": s.seconds,
                    "residual": s.residual,
                    "feasible": s.feasible,
                    "start": s.start,
                    "violation": s.violation,
                }
            )
    return rows


def seconds(samples: int | None, Ts: float) -> float | None:
    """``samples * Ts`` rounded to 12 digits (1130 * 1e-3 is 1.13, not 1.1300000000000001)."""
    return None if samples is None else round(samples * Ts, 12)


def ratio(num: float | None, den: int | None) -> float | None:
    """``num / den``, None where either is unknown, ``den <= 0`` or ``num`` not finite."""
    if num is None or den is None or den <= 0 or not math.isfinite(num):
        return None
    return float(num) / float(den)


def none_if_nan(value: Any) -> Any:
    """``value``, with a non-finite float as None (JSON null)."""
    if value is None:
        return None
    if isinstance(value, float | np.floating) and not math.isfinite(float(value)):
        return None
    return value
