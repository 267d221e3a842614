"""Metrics against analytic first- and second-order responses and python-control."""

from __future__ import annotations

import control
import numpy as np
import pytest

from rwp import metrics
from rwp.metrics import (
    Band,
    fell,
    final_abs,
    fraction_at_bound,
    iae,
    ise,
    overshoot_pct,
    peak_abs,
    settling_index,
    settling_time,
    summarise,
)
from tests.numpy_sim import simulate

TS = 1e-3


def first_order(x0, tau, n, Ts=TS):
    t = np.arange(n) * Ts
    return t, x0 * np.exp(-t / tau)


def second_order(x0, zeta, wn, n, Ts=TS):
    """Free response of ``x'' + 2 zeta wn x' + wn^2 x = 0`` from ``x(0) = x0, x'(0) = 0``."""
    t = np.arange(n) * Ts
    wd = wn * np.sqrt(1 - zeta**2)
    x = (
        x0
        * np.exp(-zeta * wn * t)
        * (np.cos(wd * t) + zeta / np.sqrt(1 - zeta**2) * np.sin(wd * t))
    )
    return t, x


# ---------------------------------------------------------------- settling time


@pytest.mark.parametrize("x0", [0.2, -1.3])
@pytest.mark.parametrize("tau", [0.05, 0.1, 0.137])
def test_first_order_settling_is_tau_ln50_quantised(x0, tau):
    _, x = first_order(x0, tau, 2000)
    st = settling_time(x[None, :], TS)[0]
    t_exact = tau * np.log(50.0)  # exp(-t/tau) = 0.02
    # Sample-quantised: the first sample k Ts at or after t_exact.
    assert st == pytest.approx(np.ceil(t_exact / TS) * TS, abs=1e-15)
    assert t_exact <= st < t_exact + TS
    assert overshoot_pct(x[None, :])[0] == 0.0


def test_relative_band_value_is_selectable():
    tau = 0.08
    _, x = first_order(0.5, tau, 3000)
    for frac in (0.05, 0.02, 0.01):
        st = settling_time(x[None, :], TS, Band("relative", frac))[0]
        t_exact = tau * np.log(1 / frac)
        assert t_exact <= st < t_exact + TS


def test_absolute_band_in_rad():
    tau, x0 = 0.1, 0.2
    _, x = first_order(x0, tau, 2000)
    st = settling_time(x[None, :], TS, Band("absolute", 0.01))[0]
    t_exact = tau * np.log(x0 / 0.01)
    assert t_exact <= st < t_exact + TS
    # An absolute band wider than |x1(0)| is met from the first sample.
    assert settling_time(x[None, :], TS, Band("absolute", 1.0))[0] == 0.0


@pytest.mark.parametrize("zeta", [0.2, 0.35, 0.6])
def test_second_order_overshoot_and_settling(zeta):
    wn, x0 = 20.0, 0.1
    _, x = second_order(x0, zeta, wn, 3000)
    wd = wn * np.sqrt(1 - zeta**2)
    sigma = zeta * wn
    # Overshoot: the first peak on the opposite side, at t = pi/wd, of size
    # x0 exp(-zeta pi / sqrt(1 - zeta^2)). Sampling can only miss the top of the peak, by at
    # most |x''| (Ts/2)^2 / 2 with |x''| <= wn^2 |x| there.
    expected = 100 * np.exp(-zeta * np.pi / np.sqrt(1 - zeta**2))
    got = overshoot_pct(x[None, :])[0]
    assert got <= expected + 1e-9
    assert expected - got <= 100 * 0.5 * wn**2 * (TS / 2) ** 2 + 1e-9
    # Settling: |x| is bounded by the envelope x0 exp(-sigma t) / sqrt(1 - zeta^2), so it is
    # inside the 2 % band for good once the envelope is; the peaks of |x| are
    # x0 exp(-sigma n pi / wd) at t = n pi / wd, so the last exit lies after the last peak
    # above the band.
    st = settling_time(x[None, :], TS)[0]
    t_env = np.log(1 / (0.02 * np.sqrt(1 - zeta**2))) / sigma
    n_last = np.floor(np.log(1 / 0.02) / (sigma * np.pi / wd))  # last peak above 2 %
    assert n_last * np.pi / wd < st <= t_env + TS
    assert st < (n_last + 1) * np.pi / wd + TS


def test_did_not_settle_is_inf():
    t = np.arange(500) * TS
    const = np.full((1, 500), 0.1)
    assert settling_time(const, TS)[0] == np.inf
    assert settling_index(const, [0.001])[0] == -1
    # Inside the band except at the very last sample: not settled.
    x = 0.1 * np.exp(-t / 0.01)
    x[-1] = 0.05
    assert settling_time(x[None, :], TS)[0] == np.inf
    # Settled exactly at the last sample.
    x[-1] = 0.0
    x[-2] = 0.05
    assert settling_time(x[None, :], TS)[0] == pytest.approx(499 * TS)


def test_batch_per_run_ts_and_reference():
    _, a = first_order(0.1, 0.05, 1000)
    _, b = first_order(0.1, 0.05, 1000, Ts=2e-3)
    st = settling_time(np.stack([a, b]), np.array([1e-3, 2e-3]))
    t_exact = 0.05 * np.log(50)
    assert t_exact <= st[0] < t_exact + 1e-3
    assert t_exact <= st[1] < t_exact + 2e-3
    # An explicit reference magnitude replaces |x(0)|.
    st_ref = settling_time(a[None, :], TS, reference=np.array([0.05]))[0]
    assert 0.05 * np.log(100) <= st_ref < 0.05 * np.log(100) + TS


def test_nan_handling():
    _, x = first_order(0.1, 0.05, 400)
    x = x.copy()
    x[300:] = np.nan  # a diverged run after sample 300
    s = x[None, :]
    assert settling_time(s, TS)[0] == np.inf
    assert overshoot_pct(s)[0] == 0.0
    assert peak_abs(s)[0] == pytest.approx(0.1)
    assert ise(s, TS)[0] == np.inf and iae(s, TS)[0] == np.inf
    assert final_abs(s)[0] == np.inf
    assert fell(s)[0]
    u = np.array([[10.0, -10.0, np.nan, 3.0]])
    assert fraction_at_bound(u, np.array([10.0]))[0] == pytest.approx(2 / 3)


def test_overshoot_sign_and_scale():
    x = np.array([[0.2, 0.1, -0.03, -0.05, 0.01, 0.0], [-0.2, -0.1, 0.04, 0.0, 0.0, 0.0]])
    np.testing.assert_allclose(overshoot_pct(x), [25.0, 20.0])
    assert overshoot_pct(np.array([[0.0, 0.1, -0.1]]))[0] == 0.0  # x1(0) = 0


def test_fraction_at_bound():
    u = np.array([[10.0, -10.0, 5.0, 10.0 * (1 - 1e-12), 3.0], [1.0, 2.0, 3.0, 4.0, 5.0]])
    np.testing.assert_allclose(fraction_at_bound(u, np.array([10.0, np.inf])), [0.6, 0.0])


@pytest.mark.parametrize("tau", [0.02, 0.1])
def test_ise_iae_of_exponential(tau):
    x0, n = 0.3, 1500
    T = n * TS
    _, x = first_order(x0, tau, n)
    s = x[None, :]
    ise_exact = x0**2 * tau / 2 * (1 - np.exp(-2 * T / tau))
    iae_exact = x0 * tau * (1 - np.exp(-T / tau))
    # Left rectangle rule on a decreasing function overestimates by at most Ts (f(0) - f(T)).
    assert 0 < ise(s, TS)[0] - ise_exact <= TS * x0**2
    assert 0 < iae(s, TS)[0] - iae_exact <= TS * x0
    # And it is exactly the geometric sum.
    r = np.exp(-TS / tau)
    assert ise(s, TS)[0] == pytest.approx(TS * x0**2 * (1 - r ** (2 * n)) / (1 - r**2), rel=1e-12)
    assert iae(-s, TS)[0] == pytest.approx(TS * x0 * (1 - r**n) / (1 - r), rel=1e-12)


def test_fell():
    x = np.array([[0.1, 1.5, np.pi / 2, 0.0], [0.1, -1.6, 0.0, 0.0], [0.1, 1.5708, 0.0, 0.0]])
    assert fell(x).tolist() == [False, True, True]
    assert fell(x, limit=2.0).tolist() == [False, False, False]


def test_band_validation():
    with pytest.raises(ValueError, match="kind"):
        Band("percent", 0.02)
    for bad in (0.0, -0.1, np.inf, np.nan):
        with pytest.raises(ValueError, match="band value"):
            Band("relative", bad)


# ---------------------------------------------------------------- cross-check: python-control


@pytest.mark.parametrize("kind, zeta", [("over", 1.5), ("critical", 1.0), ("under", 0.3)])
def test_against_control_step_info(kind, zeta):
    # python-control's step_info measures a step to a final value; a response regulated to
    # zero from x1(0) becomes one with y = 1 - x1/x1(0) (from 0 to 1), with the final value
    # given as 1 (its default would be the last sample). Its SettlingTime is a sample time
    # T[k] with the "outside" test |y - 1| >= 2 %, ours |x1| > 2 % |x1(0)|: both are
    # quantised to the same grid (sample k at k Ts), so they agree exactly; they could differ
    # by one sample only if a sample lay on the band edge to within rounding
    # (1 - (1 - r) vs r), which none of these does. Overshoot of y past 1 is the excursion
    # of x1 past 0, so those agree to rounding.
    wn, x0, n = 15.0, 0.12, 2000
    sys = control.ss([[0, 1], [-(wn**2), -2 * zeta * wn]], [[0], [1]], [[1, 0]], [[0]])
    t = np.arange(n) * TS
    resp = control.initial_response(sys, T=t, X0=[x0, 0.0])
    x1 = np.asarray(resp.outputs).reshape(-1)
    info = control.step_info(1 - x1 / x1[0], T=t, yfinal=1.0, SettlingTimeThreshold=0.02)
    st = settling_time(x1[None, :], TS)[0]
    assert np.isfinite(st)
    assert st == pytest.approx(info["SettlingTime"], abs=1e-12)
    # Against the analytic value where there is one.
    if kind == "under":
        assert info["Overshoot"] == pytest.approx(
            100 * np.exp(-zeta * np.pi / np.sqrt(1 - zeta**2)), rel=1e-4
        )
    assert overshoot_pct(x1[None, :])[0] == pytest.approx(info["Overshoot"], abs=1e-9)
    if kind == "under":
        assert info["Overshoot"] > 10
    else:
        assert info["Overshoot"] == 0


# ---------------------------------------------------------------- summarise

SUMMARY_COLUMNS = [
    "settling_time_s",
    "settling_samples",
    "settled",
    "overshoot_pct",
    "x2_settling_time_s",
    "peak_abs_u",
    "frac_at_bound",
    "u_sign_changes_per_s",
    "ise_x1",
    "iae_x1",
    "final_abs_x1",
    "final_wheel_speed",
    "peak_abs_wheel_speed",
    "fell",
    "diverged",
    "outcome",
]


def test_summarise_columns_and_consistency():
    traj = simulate("ioc", [[0.12, 0.0], [0.05, 0.0], [1.0, 0.0]], 1000, u_bound=10.0)
    m = summarise(traj)
    assert list(m) == SUMMARY_COLUMNS
    assert list(metrics.SUMMARY_COLUMNS) == SUMMARY_COLUMNS
    for col in m.values():
        assert np.shape(col) == (3,)
    settled = m["settled"]
    np.testing.assert_array_equal(settled, np.isfinite(m["settling_time_s"]))
    assert m["outcome"].tolist() == ["settled", "settled", "fell"]
    np.testing.assert_array_equal(
        m["settling_samples"][settled], np.rint(m["settling_time_s"][settled] / TS)
    )
    assert np.all(m["settling_samples"][~settled] == -1)
    np.testing.assert_allclose(m["peak_abs_u"], np.max(np.abs(traj.u), axis=1))
    np.testing.assert_allclose(m["final_wheel_speed"], traj.wheel_speed[:, -1])
    # x2 band relative to max |x2| of each run.
    for i in range(3):
        ref = np.max(np.abs(traj.x2[i]))
        st2 = settling_time(traj.x2[i : i + 1], TS, reference=np.array([ref]))[0]
        assert m["x2_settling_time_s"][i] == st2
    # 1 rad is far beyond the 7.9 deg holding limit: the bar falls, the others do not.
    assert m["fell"].tolist() == [False, False, True]


# ---------------------------------------------------------------- outcome semantics

from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402
from hypothesis.extra.numpy import arrays  # noqa: E402

from rwp.jit import HAVE_NUMBA  # noqa: E402
from rwp.sim.batch import Trajectories  # noqa: E402
from tests import numpy_sim as fast  # noqa: E402


def _traj(x1: np.ndarray, diverged: np.ndarray) -> Trajectories:
    runs, n = x1.shape
    return Trajectories(
        x1=x1,
        x2=np.zeros_like(x1),
        u=np.zeros_like(x1),
        wheel_speed=np.zeros_like(x1),
        Ts=np.full(runs, TS),
        u_bound=np.full(runs, 10.0),
        diverged=diverged,
        diverged_at=np.where(diverged, n - 1, -1),
    )


@settings(deadline=None)
@given(
    x1=arrays(
        float,
        st.tuples(st.integers(1, 4), st.integers(1, 40)),
        elements=st.floats(-3.0, 3.0, allow_nan=False).map(lambda v: round(v, 6)),
    ),
    tail=st.integers(0, 3),
)
def test_outcome_semantics_property(x1, tail):
    """Whatever the signal: ``settled`` and ``fell`` are exclusive, the overshoot is NaN
    exactly where the run fell or diverged, and ``outcome`` names one of the four cases."""
    x1 = x1.copy()
    diverged = np.zeros(x1.shape[0], dtype=bool)
    if tail and x1.shape[1] > 1:  # a NaN tail on the first run: it diverged
        x1[0, -min(tail, x1.shape[1] - 1) :] = np.nan
        diverged[0] = True
    m = summarise(_traj(x1, diverged))
    assert not np.any(m["settled"] & m["fell"])
    gone = m["fell"] | m["diverged"]
    np.testing.assert_array_equal(np.isnan(m["overshoot_pct"]), gone)
    assert np.all(np.isinf(m["settling_time_s"][gone]))
    assert np.all(m["settling_samples"][gone] == -1)
    for i, outcome in enumerate(m["outcome"]):
        assert outcome in metrics.OUTCOMES
        expected = (
            "diverged" if m["diverged"][i] else "fell" if m["fell"][i]
            else "settled" if m["settled"][i] else "not settled within N"
        )  # fmt: skip
        assert outcome == expected


def test_fallen_run_reports_no_overshoot():
    """A bar that passes horizontal and swings back has neither an overshoot nor a settling
    time: 0.0 % or a finite time would read as a measured first-order response."""
    x = np.array([[0.5, 1.0, 2.0, 1.0, 0.0, 0.0], [0.5, 0.2, 0.0, 0.0, 0.0, 0.0]])
    m = summarise(_traj(x, np.array([False, False])))
    assert m["fell"].tolist() == [True, False]
    assert np.isnan(m["overshoot_pct"][0]) and m["overshoot_pct"][1] == 0.0
    assert m["settled"].tolist() == [False, True]
    assert m["outcome"].tolist() == ["fell", "settled"]


@pytest.mark.parametrize("backend", ["numpy", "numba"] if HAVE_NUMBA else ["numpy"])
def test_streaming_metrics_fallen_run_reports_no_overshoot(backend):
    """The metrics-only path gives the same semantics: the printed setup (76 deg, |u| <= 10)
    falls; its overshoot is NaN, it is not settled, its outcome is ``fell``."""
    x0 = [[np.deg2rad(76.0), 0.0], [0.05, 0.0]]
    m = fast.simulate_metrics("ioc", x0, 1000, u_bound=10.0, backend=backend)
    assert m["fell"].tolist() == [True, False]
    assert np.isnan(m["overshoot_pct"][0]) and np.isfinite(m["overshoot_pct"][1])
    assert m["outcome"].tolist() == ["fell", "settled"]


def test_short_run_is_not_settled_within_n_not_fallen():
    m = summarise(simulate("ioc", [[0.12, 0.0]], 50, u_bound=10.0))
    assert m["outcome"].tolist() == ["not settled within N"]
    assert not m["fell"][0] and np.isfinite(m["overshoot_pct"][0])


# ---------------------------------------------------------------- chattering


def _sign_changes_loop(row: np.ndarray) -> int:
    """Plain loop: switches between u > 0 and u < 0, zeros and NaN skipped."""
    prev, count = 0, 0
    for v in row:
        if not np.isfinite(v) or v == 0:
            continue
        s = 1 if v > 0 else -1
        if prev and s != prev:
            count += 1
        prev = s
    return count


@settings(deadline=None)
@given(
    u=arrays(
        float,
        st.tuples(st.integers(1, 4), st.integers(1, 30)),
        elements=st.sampled_from([-10.0, -0.5, 0.0, 0.5, 10.0, np.nan]),
    )
)
def test_sign_changes_per_s_match_a_plain_loop(u):
    got = metrics.sign_changes_per_s(u, TS)
    for i, row in enumerate(u):
        n_finite = int(np.isfinite(row).sum())
        want = _sign_changes_loop(row) / (n_finite * TS) if n_finite else 0.0
        assert got[i] == pytest.approx(want, rel=1e-12)


def test_relay_switching_every_sample():
    n = 1000
    u = np.where(np.arange(n) % 2 == 0, 10.0, -10.0)[None, :]
    assert metrics.sign_changes_per_s(u, TS)[0] == pytest.approx((n - 1) / (n * TS))
    smooth = np.linspace(5.0, -5.0, n)[None, :]
    assert metrics.sign_changes_per_s(smooth, TS)[0] == pytest.approx(1 / (n * TS))


def test_overshoot_is_scaled_by_x1_0_not_by_the_peak():
    """A run pushed away from upright first (peak 0.5 rad from x1(0) = 0.1 rad) that then
    passes zero by 0.05 rad overshoots 50 % of |x1(0)|, not 10 % of its peak."""
    x = np.array([[0.1, 0.3, 0.5, 0.2, -0.05, -0.01, 0.0]])
    assert overshoot_pct(x)[0] == pytest.approx(50.0)
    assert overshoot_pct(-x)[0] == pytest.approx(50.0)


def test_settling_samples_is_the_whole_sample_count():
    """settling_samples is k for a run that settles at sample k, also where k Ts / Ts is
    a hair below k in floating point (floor would give k - 1; the limits' ratios use it)."""
    k = next(k for k in range(1, 40_000) if np.floor((k * TS) / TS) != k)
    n = k + 50
    x1 = np.zeros((1, n))
    x1[0, 0] = 1.0
    x1[0, 1:k] = 0.5  # outside the 2 % band up to sample k - 1
    traj = _traj(x1, np.array([False]))
    cols = summarise(traj, Band(), Band())
    assert cols["settling_samples"][0] == k
    assert cols["settling_time_s"][0] == pytest.approx(k * TS)


# ---------------------------------------------------------------- definitions on hand-made signals


def test_a_sample_exactly_on_the_band_edge_is_inside():
    # 2 % of |x1(0)| = 1 is 0.02: samples at +-0.02 are settled, 0.0201 is not
    x = np.array([[1.0, 0.5, 0.02, -0.02], [1.0, 0.5, 0.0201, 0.0]])
    np.testing.assert_array_equal(settling_index(x, [0.02, 0.02]), [2, 3])
    np.testing.assert_allclose(settling_time(x, 0.5), [1.0, 1.5])


def test_a_run_inside_the_band_from_the_start_settles_at_sample_0_beside_one_that_does_not():
    x = np.array([[0.01, 0.0, -0.01], [0.01, 1.0, 1.0]])
    np.testing.assert_array_equal(settling_index(x, [0.01, 0.01]), [0, -1])


def test_overshoot_of_hand_made_signals():
    # x1(0) = -2 approaches from below, swings to +0.5 past zero: 25 %; NaN samples ignored
    x = np.array([[-2.0, -0.5, 0.5, np.nan], [3.0, 1.0, 0.0, 0.0], [0.0, 0.3, -0.3, 0.0]])
    np.testing.assert_allclose(overshoot_pct(x), [25.0, 0.0, 0.0])


def test_fraction_at_bound_counts_the_bound_itself_and_finite_samples_only():
    u = np.array([[1.0, -1.0, 0.5, 0.0], [2.0, np.nan, np.nan, np.nan], [np.nan] * 4])
    bound = np.array([1.0, 2.0, 1.0])
    np.testing.assert_allclose(fraction_at_bound(u, bound, rtol=0.0), [0.5, 1.0, 0.0])
    np.testing.assert_allclose(fraction_at_bound(u, [np.inf] * 3), [0.0, 0.0, 0.0])


def test_final_abs_is_the_last_sample_or_inf():
    np.testing.assert_array_equal(final_abs([[1.0, -0.25], [1.0, np.nan]]), [0.25, np.inf])


def test_run_outcome_by_precedence_from_0_1_flags():
    # flags as read back from a table (0/1 numbers), one run of each outcome
    settled, fell_, diverged = [1, 1, 1, 0], [0, 1, 1, 0], [0, 0, 1, 0]
    assert metrics.run_outcome(settled, fell_, diverged).tolist() == [
        "settled", "fell", "diverged", "not settled within N",
    ]  # fmt: skip


def test_apply_outcome_on_a_diverged_run_that_did_not_fall():
    columns = {
        "settling_time_s": np.array([0.4, 0.4, 0.4]),
        "x2_settling_time_s": np.array([0.5, 0.5, 0.5]),
        "settling_samples": np.array([400, 400, 400]),
        "settled": np.array([1, 1, 1]),
        "overshoot_pct": np.array([3.0, 3.0, 3.0]),
        "fell": np.array([0, 1, 0]),
        "diverged": np.array([0, 0, 1]),
    }
    out = metrics.apply_outcome(columns)
    np.testing.assert_array_equal(out["settling_time_s"], [0.4, np.inf, np.inf])
    np.testing.assert_array_equal(out["x2_settling_time_s"], [0.5, np.inf, np.inf])
    np.testing.assert_array_equal(out["overshoot_pct"], [3.0, np.nan, np.nan])
    assert out["settling_samples"].tolist() == [400, -1, -1]
    assert out["settling_samples"].dtype.kind == "i"  # whole samples, written as integers
    assert out["settled"].tolist() == [True, False, False] and out["settled"].dtype == bool
    assert out["outcome"].tolist() == ["settled", "fell", "diverged"]


def test_summarise_uses_its_bands_and_the_run_sample_time():
    n, Ts = 200, 0.01
    t = np.arange(n) * Ts
    x1 = np.exp(-t / 0.2)[None, :] * np.array([[0.1], [0.1]])
    x1[1, -1] = 0.05  # leaves every band at the last sample: not settled, not fallen
    x2 = -np.exp(-t / 0.2)[None, :] * np.array([[0.5], [0.5]])
    u = np.where(np.arange(n) % 2 == 0, 1.0, -1.0)[None, :].repeat(2, axis=0)
    traj = Trajectories(
        x1=x1, x2=x2, u=u, wheel_speed=np.zeros_like(x1), Ts=np.full(2, Ts),
        u_bound=np.full(2, 10.0), diverged=np.zeros(2, bool), diverged_at=np.full(2, -1),
    )  # fmt: skip
    band, x2_band = Band("relative", 0.05), Band("absolute", 0.05)
    m = summarise(traj, band=band, x2_band=x2_band)
    np.testing.assert_array_equal(m["settling_time_s"], [settling_time(x1, Ts, band)[0], np.inf])
    assert m["settling_time_s"][0] != settling_time(x1, Ts)[0]  # not the default 2 % band
    ref = np.max(np.abs(x2), axis=1)
    np.testing.assert_array_equal(
        m["x2_settling_time_s"], settling_time(x2, Ts, x2_band, reference=ref)
    )
    assert m["x2_settling_time_s"][0] != settling_time(x2, Ts, reference=ref)[0]
    assert m["settling_samples"].tolist() == [round(m["settling_time_s"][0] / Ts), -1]
    assert m["outcome"].tolist() == ["settled", "not settled within N"]
    np.testing.assert_allclose(m["u_sign_changes_per_s"], (n - 1) / (n * Ts))
    np.testing.assert_allclose(m["ise_x1"], Ts * np.sum(x1**2, axis=1))
    np.testing.assert_allclose(m["iae_x1"], Ts * np.sum(np.abs(x1), axis=1))
