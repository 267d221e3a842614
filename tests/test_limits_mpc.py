"""Nonlinear MPC baseline (rwp.limits.mpc) on a small holdable case."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rwp.limits.mpc import Mpc, MpcWeights
from rwp.limits.timeopt import Case, TimeOptimal
from rwp.metrics import Band, summarise
from rwp.model import Plant, discrete_step

X0 = (math.radians(6.0), 0.0)


@pytest.fixture(scope="module")
def run():
    weights = MpcWeights(q1=1.0, q2=1e-3, r=1e-7, qf=100.0)
    return Mpc(Plant(), 10.0, blocks=30, block=20, weights=weights).run(X0, 700)


def test_closed_loop_is_eq4_with_admissible_inputs(run):
    t = run.traj
    assert not t.diverged[0]
    assert np.nanmax(np.abs(t.u)) <= 10.0
    x = np.stack([t.x1[0], t.x2[0]], axis=1)
    p = Plant()
    want = discrete_step(x[:-1], t.u[0, :-1], p.a, p.b, p.Ts)
    np.testing.assert_array_equal(x[1:], want)
    # the input is held over each block of 20 samples
    assert np.all(np.ptp(t.u[0, :700].reshape(-1, 20), axis=1) == 0)
    assert len(run.solve_seconds) == 35 and run.n_failed == 0


def test_settles_and_does_not_beat_the_time_optimal_limit(run):
    band = Band()
    met = summarise(run.traj, band=band)
    assert met["settled"][0]
    case = Case(78.4, 1.08, 1e-3, 10.0, X0, band=0.02 * X0[0])
    limit = TimeOptimal(case, 699, "band").minimum()
    assert limit.n_star is not None
    assert met["settling_samples"][0] >= limit.n_star
