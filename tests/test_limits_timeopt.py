"""Time-optimal solver (rwp.limits.timeopt) against independent answers (rwp.limits.checks)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rwp.limits import checks
from rwp.limits.timeopt import Case, TimeOptimal, rollout

A, B = 78.4, 1.08


def _case(Ts, x1_deg, x2, U, **kw):
    return Case(A, B, Ts, U, (math.radians(x1_deg), x2), **kw)


@pytest.mark.parametrize(
    "Ts, x1_deg, x2, U",
    [(1e-2, 2.0, 0.0, 10.0), (1e-2, 5.0, 0.0, 20.0), (1e-2, 1.0, 0.0, 5.0), (2e-2, -3.0, 0.4, 8.0)],
)
def test_linearised_minimum_equals_linear_programme(Ts, x1_deg, x2, U):
    """On the small-angle model the minimum is an exact LP; the NLP bisection must meet it."""
    case = _case(Ts, x1_deg, x2, U, model="linearised")
    got = TimeOptimal(case, 40, "origin").minimum()
    want = checks.linear_min_samples(case.x0, A, B, Ts, U, 40)
    assert want is not None
    assert got.status == "found"
    assert got.n_star == want


@pytest.mark.parametrize(
    "Ts, x1_deg, x2, U, n_grid",
    [
        (5e-2, 10.0, 0.0, 20.0, 5),
        (5e-2, 15.0, 0.0, 25.0, 6),
        (4e-2, 10.0, 0.0, 20.0, 6),
        (5e-2, -8.0, 0.5, 12.0, 5),
    ],
)
def test_nonlinear_minimum_equals_exhaustive_grid_search(Ts, x1_deg, x2, U, n_grid):
    """Eq. (4) itself on short horizons: every input sequence on a 21-level grid is tried."""
    case = _case(Ts, x1_deg, x2, U)
    grid = checks.grid_min_samples(case.x0, A, B, Ts, U, 6, levels=21)
    assert grid == n_grid  # the independent answer for this case
    got = TimeOptimal(case, 20, "origin").minimum()
    assert got.status == "found"
    assert got.n_star == grid


def test_small_angle_nonlinear_meets_linear_limit():
    case = _case(1e-2, 1.0, 0.0, 10.0)
    lin = checks.linear_min_samples(case.x0, A, B, 1e-2, 10.0, 40)
    got = TimeOptimal(case, 40, "origin").minimum()
    assert got.n_star is not None and lin is not None
    assert abs(got.n_star - lin) <= 1


def test_solution_is_admissible_and_reaches_the_origin_in_an_independent_rollout():
    case = _case(1e-3, 6.0, 0.0, 10.0)
    got = TimeOptimal(case, 600, "origin").minimum()
    best = got.best
    assert best is not None and best.u is not None
    assert np.max(np.abs(best.u)) <= 10.0 + 1e-9
    x = rollout(case, best.u, best.n)
    assert np.max(np.abs(x[-1])) <= 1e-6
    # and n* - 1 was tried and failed
    assert any(s.n == got.n_star - 1 and not s.feasible for s in got.solves)


def test_band_minimum_stays_in_band_and_is_not_later_than_origin():
    case = _case(1e-3, 6.0, 0.0, 10.0, band=0.02 * math.radians(6.0))
    origin = TimeOptimal(case, 599, "origin").minimum()
    band = TimeOptimal(case, 599, "band").minimum()
    assert band.status == "found" and origin.status == "found"
    assert band.n_star <= origin.n_star
    x = rollout(case, band.best.u)
    assert np.all(np.abs(x[band.n_star :, 0]) <= case.band + 1e-9)
    assert abs(x[-1, 1]) <= 1e-6
    assert np.abs(x[band.n_star - 1, 0]) > case.band - 1e-9 or band.n_star == 0


def test_impossible_case_is_reported_not_given_a_number():
    """76 deg at |u| <= 10 cannot be brought upright in 50 ms: no number, statuses kept."""
    case = _case(1e-3, 76.0, 0.0, 10.0)
    got = TimeOptimal(case, 50, "origin").minimum()
    assert got.n_star is None
    assert got.status == "none_up_to_horizon"
    assert got.best is None
    assert got.solves and all(not s.feasible for s in got.solves)
    assert all(s.status for s in got.solves)


def test_case_refuses_bad_input():
    with pytest.raises(ValueError, match="u_bound"):
        Case(A, B, 1e-3, math.inf, (0.1, 0.0))
    with pytest.raises(ValueError, match="target"):
        Case(A, B, 1e-3, 10.0, (0.1, 0.0), target=1.0)
    with pytest.raises(ValueError, match="model"):
        Case(A, B, 1e-3, 10.0, (0.1, 0.0), model="rk4")


def test_rollout_check_rejects_a_solution_of_a_different_model():
    """A solve is feasible only if the numpy roll-out of eq. (4) agrees: inputs that reach
    the origin on the linearised model miss it on the nonlinear one and must be rejected."""
    lin = _case(1e-3, 7.0, 0.0, 10.0, model="linearised")
    nonlin = _case(1e-3, 7.0, 0.0, 10.0)
    best = TimeOptimal(lin, 600, "origin").minimum().best
    assert best is not None
    assert TimeOptimal(lin, 600, "origin").check(best.n, best.x, best.u) <= 1e-6
    assert TimeOptimal(nonlin, 600, "origin").check(best.n, best.x, best.u) > 1e-6
