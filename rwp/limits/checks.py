"""Independent answers for the time-optimal solver of :mod:`rwp.limits.timeopt`.

Neither uses CasADi or IPOPT:

- :func:`linear_min_samples` — the small-angle limit: on eq. (4) linearised at the origin,
  ``x_{k+1} = Ad x_k + Bd u_k``, reaching ``x_N = 0`` with ``|u| <= U`` is the linear
  feasibility problem ``sum_j Ad^(N-1-j) Bd u_j = -Ad^N x_0`` with box bounds, solved
  exactly (up to the LP tolerance) by scipy's HiGHS; the fewest such ``N`` by bisection
  (feasibility is monotone in ``N``: the origin is held with ``u = 0``).
- :func:`grid_min_samples` — the nonlinear model eq. (4) on a short horizon: the first
  ``N - 2`` inputs run over a grid of levels in ``[-U, U]`` (every combination), and the
  last two are then fixed by ``x_N = (t, 0)`` (the first row of eq. (4) fixes
  ``x2_{N-1}``, hence ``u_{N-2}``; the second row fixes ``u_{N-1}``); ``N`` is reachable
  on the grid when both are admissible. A grid can miss a thin feasible set, so this gives
  an upper bound of the true minimum that meets it whenever the feasible set is not thin.

Written here because no library solves discrete minimum-time problems by enumeration. The
plant step is the model's own (:func:`rwp.model.euler_step`, through
:mod:`rwp.limits.symbolic`): what is independent of the solver is the method (enumeration
and an exact LP, no NLP), not the equation.
"""

from __future__ import annotations

import itertools

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import linprog

from rwp.limits import symbolic


def linear_reachable(
    x0: tuple[float, float], n: int, a: float, b: float, Ts: float, u_bound: float
) -> bool:
    """Whether the linearised eq. (4) can reach ``x_n = 0`` from ``x0`` with ``|u| <= U``."""
    Ad = np.array([[1.0, Ts], [Ts * a, 1.0]])
    Bd = np.array([0.0, -Ts * b])
    cols = np.empty((2, n))
    p = Bd.copy()
    for j in range(n - 1, -1, -1):  # column j multiplies u_j: Ad^(n-1-j) Bd
        cols[:, j] = p
        p = Ad @ p
    rhs = -np.linalg.matrix_power(Ad, n) @ np.asarray(x0, dtype=float)
    # Scale rows so the equality tolerance is relative to the size of the columns.
    scale = np.maximum(np.abs(cols).max(axis=1), 1e-300)
    res = linprog(
        np.zeros(n),
        A_eq=cols / scale[:, None],
        b_eq=rhs / scale,
        bounds=[(-u_bound, u_bound)] * n,
        method="highs",
    )
    return bool(res.status == 0)


def linear_min_samples(
    x0: tuple[float, float], a: float, b: float, Ts: float, u_bound: float, n_max: int
) -> int | None:
    """Fewest ``N <= n_max`` with :func:`linear_reachable`; None if ``n_max`` is not enough."""
    if not linear_reachable(x0, n_max, a, b, Ts, u_bound):
        return None
    lo, hi = 0, n_max
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if linear_reachable(x0, mid, a, b, Ts, u_bound):
            hi = mid
        else:
            lo = mid
    return hi


def grid_reachable(
    x0: tuple[float, float],
    n: int,
    a: float,
    b: float,
    Ts: float,
    u_bound: float,
    levels: int = 21,
    target: float = 0.0,
) -> bool:
    """Whether some grid input sequence brings eq. (4) to ``x_n = (target, 0)`` (``n >= 2``)."""
    if n < 2:
        raise ValueError("grid_reachable needs n >= 2")
    grid = np.linspace(-u_bound, u_bound, levels)
    free = n - 2
    combos: NDArray
    if free:
        combos = np.array(list(itertools.product(grid, repeat=free)))
    else:
        combos = np.zeros((1, 0))
    x1 = np.full(len(combos), float(x0[0]))
    x2 = np.full(len(combos), float(x0[1]))
    for j in range(free):
        x1, x2 = symbolic.step("euler", x1, x2, combos[:, j], Ts, a, b)
    # The last two inputs solve eq. (4) for x_n = (target, 0): the unforced step gives
    # x1_{n-1} and the x2_{n-1} it needs, the input makes up the difference.
    x1_next, free_x2 = symbolic.step("euler", x1, x2, 0.0, Ts, a, b)
    x2_next = (target - x1_next) / Ts
    u_a = (free_x2 - x2_next) / (Ts * b)
    _, free_x2_next = symbolic.step("euler", x1_next, x2_next, 0.0, Ts, a, b)
    u_b = free_x2_next / (Ts * b)
    ok = (np.abs(u_a) <= u_bound) & (np.abs(u_b) <= u_bound)
    return bool(ok.any())


def grid_min_samples(
    x0: tuple[float, float],
    a: float,
    b: float,
    Ts: float,
    u_bound: float,
    n_max: int,
    levels: int = 21,
) -> int | None:
    """Fewest ``N`` in ``2 .. n_max`` with :func:`grid_reachable` (searched upwards)."""
    for n in range(2, n_max + 1):
        if grid_reachable(x0, n, a, b, Ts, u_bound, levels):
            return n
    return None
