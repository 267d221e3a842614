"""rwp.metrics: the rules a metric's definition states, each on a few hand-made samples."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from rwp.metrics import Band, fraction_at_bound, summarise
from rwp.sim.batch import Trajectories


def _traj(x1: np.ndarray, wheel_speed: np.ndarray | None = None, Ts: float = 0.01) -> Trajectories:
    runs = x1.shape[0]
    return Trajectories(
        x1=x1, x2=np.zeros_like(x1), u=np.zeros_like(x1),
        wheel_speed=np.zeros_like(x1) if wheel_speed is None else wheel_speed,
        Ts=np.full(runs, Ts), u_bound=np.full(runs, 10.0), diverged=np.zeros(runs, bool),
        diverged_at=np.full(runs, -1),
    )  # fmt: skip


def test_a_band_cannot_be_changed_after_it_is_made():
    """Band() is the shared default of settling_time and summarise: a band changed in place
    would change every later default measurement."""
    band = Band()
    with pytest.raises(dataclasses.FrozenInstanceError):
        band.value = 0.5  # type: ignore[misc]
    assert Band() == band and hash(Band()) == hash(band)


def test_at_the_bound_means_within_a_relative_1e_9_of_it_by_default():
    """|u| >= bound (1 - rtol), rtol = 1e-9: 0.5e-9 below the bound is at it, 1.5e-9 is not."""
    bound = 10.0
    u = np.array([[bound * (1 - 0.5e-9), bound * (1 - 1.5e-9)]])
    assert fraction_at_bound(u, [bound])[0] == pytest.approx(0.5)
    assert fraction_at_bound(u, [bound], rtol=2e-9)[0] == pytest.approx(1.0)


def test_summarise_falls_at_pi_over_2_by_default():
    """The bar falls when |x1| passes horizontal, pi/2: 1.55 rad does not, 1.6 rad does; a
    fall_limit given replaces it."""
    x1 = np.array([[0.1, 1.55, 0.0, 0.0], [0.1, 1.6, 0.0, 0.0], [0.1, -1.6, 0.0, 0.0]])
    assert summarise(_traj(x1))["fell"].tolist() == [False, True, True]
    assert summarise(_traj(x1), fall_limit=1.5)["fell"].tolist() == [True, True, True]
    assert summarise(_traj(x1), fall_limit=1.7)["fell"].tolist() == [False, False, False]


def test_final_wheel_speed_is_the_last_sample_signed_or_inf():
    """The last sample of theta' (its sign kept, unlike final_abs_x1), inf where it is not
    finite; the peak is over the finite samples."""
    x1 = np.array([[0.1, 0.05, 0.0], [0.1, 0.05, 0.0]])
    ws = np.array([[1.0, -7.0, -2.5], [1.0, 3.0, np.nan]])
    m = summarise(_traj(x1, ws))
    np.testing.assert_array_equal(m["final_wheel_speed"], [-2.5, np.inf])
    np.testing.assert_array_equal(m["peak_abs_wheel_speed"], [7.0, 3.0])
