"""What the search's data pin down (rwp.analyses.identifiability), on small made-up tables:
the gain the IOC puts on b u, the profiles, the tied intervals and what bounds each side
(closed, the physical domain or the grid's edge), the tie points and the best point, and
the stages' axes (the domain stage, the (a, b) stages, widening, the fine stages).

No simulation: every table is written here and every expected value worked out by hand.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from pydantic import ValidationError

from rwp.analyses import identifiability as ident

B_LIMIT = ident.B_LIMIT


def config(**over: object) -> ident.IdentifiabilityConfig:
    data: dict[str, object] = {
        "b": [0.54], "a": [39.2],
        "x1_0_deg": {"start": 30.0, "stop": 90.0, "step": 30.0},
        "b_times_u": {"start": 43.2, "stop": 86.4, "step": 43.2},
        "domain_x1_0_deg": {"start": 100.0, "stop": 180.0, "step": 40.0},
    }  # fmt: skip
    data.update(over)
    return ident.IdentifiabilityConfig.model_validate(data)


# ----------------------------------------------------------------------------- the config


def test_the_config_takes_any_positive_finite_b_and_a_one_value_or_more():
    cfg = config(b=[0.5], a=[0.25])  # below 1 and a single value each: accepted
    assert cfg.b == [0.5] and cfg.a == [0.25]
    for bad in ([0.0], [-1.0], [math.inf], [math.nan], []):
        with pytest.raises(ValidationError):
            config(b=bad)
        with pytest.raises(ValidationError):
            config(a=bad)


# ----------------------------------------------------------------------------- the gains


def test_kappa_is_eq_33s_gain_worked_by_hand():
    """Ts = 0.25, b = 2, q22 = 3: Ts b^2 q22 = 3 over 1 + 3 (0.5)^2 / 2 = 1.375."""
    assert float(ident.kappa(2.0, 3.0, 0.25)) == pytest.approx(3.0 / 1.375, rel=1e-14)
    # Ts = 0.5, b = 3, q22 = 8: 36 over 1 + 8 (1.5)^2 / 2 = 10
    assert float(ident.kappa(3.0, 8.0, 0.5)) == pytest.approx(3.6, rel=1e-14)


def test_kappa_is_its_limit_2_over_ts_times_r_over_1_plus_r():
    """With r = q22 (Ts b)^2 / 2: kappa = (2/Ts) r / (1 + r), rising to 2/Ts (another way
    to write eq. (33)'s gain), elementwise over an array of b."""
    ts, q22 = 0.01, 7.0
    b = np.array([0.3, 2.0, 7.5, 40.0])
    r = q22 * (ts * b) ** 2 / 2
    assert np.allclose(ident.kappa(b, q22, ts), (2 / ts) * r / (1 + r), rtol=1e-13, atol=0)


def test_the_closed_loop_gains_are_b_u_kappa_q21_over_q22_and_kappa():
    ts, b, U, q21, q22 = 0.25, 2.0, 5.0, 6.0, 3.0
    k = 3.0 / 1.375
    bu, k1, k2 = ident.closed_loop_gains(b, U, q21, q22, ts)
    assert float(bu) == pytest.approx(10.0, rel=1e-14)
    assert float(k1) == pytest.approx(k * 2.0, rel=1e-14)
    assert float(k2) == pytest.approx(k, rel=1e-14)


# ----------------------------------------------------------------------------- the ends


def test_the_ends_of_each_parameters_physical_domain():
    end = ident.domain_end
    # U and b U: unbounded above (no saturation) is the end, nothing else
    assert end("U", "hi", math.inf) and end("b_times_U", "hi", math.inf)
    assert not end("U", "hi", 1e6) and not end("U", "lo", math.inf)
    assert not end("b_times_U", "lo", math.inf)
    # b: B_LIMIT (the last b of the search) and above, on the high side only
    assert end("b", "hi", B_LIMIT) and end("b", "hi", 2 * B_LIMIT)
    assert not end("b", "hi", B_LIMIT / 2) and not end("b", "lo", 2 * B_LIMIT)
    # x1(0): 179 deg, the last whole degree below 180, on the high side only
    assert end("x1_0_deg", "hi", 179.0) and end("x1_0_deg", "hi", 179.5)
    assert not end("x1_0_deg", "hi", 178.0) and not end("x1_0_deg", "hi", 178.9)
    assert not end("x1_0_deg", "lo", 179.0)
    # a and q21 have no end; the ends of the others do not apply to them
    for p in ("a", "q21"):
        for v in (179.0, 2 * B_LIMIT, math.inf):
            assert not end(p, "hi", v) and not end(p, "lo", v)


# ----------------------------------------------------------------------------- profiles


def _points(x1: list[float], score: list[int], fit: list[float] | None = None,
            stage: str = "s", **const: object) -> pd.DataFrame:  # fmt: skip
    n = len(x1)
    cols = {"x1_0_deg": x1, "b_times_U": 81.0, "U": 75.0, "b": 1.08, "a": 78.4, "q21": 30e6,
            "f_variant": "paper", "scaling": "printed", "band": "relative 0.02"}  # fmt: skip
    cols.update(const)
    frame = pd.DataFrame(cols, index=range(n))
    frame["score"] = score
    frame["fit"] = fit if fit is not None else [0.1 * i for i in range(n)]
    frame["stage"] = stage
    return frame


def _expected_profile(rows: list[tuple[str, float, int]], n_obs: int) -> pd.DataFrame:
    out = pd.DataFrame(rows, columns=["parameter", "value", "best_score"])
    out["max_score"] = n_obs
    out["ties"] = out["best_score"] == out["best_score"].max()
    return out


def test_the_profile_is_the_best_score_per_value_over_every_frame():
    one = _points([10.0, 20.0, 20.0], [1, 3, 2])
    two = _points([20.0, 30.0], [4, 0], b=2.16)
    prof = ident.profiles([one, two], 6)
    expected = _expected_profile([
        ("x1_0_deg", 10.0, 1), ("x1_0_deg", 20.0, 4), ("x1_0_deg", 30.0, 0),
        ("b_times_U", 81.0, 4), ("U", 75.0, 4), ("b", 1.08, 3), ("b", 2.16, 4),
        ("a", 78.4, 4), ("q21", 30e6, 4),
    ], 6)  # fmt: skip
    pd.testing.assert_frame_equal(prof, expected)


def test_the_profile_with_a_memo_is_the_same_and_keeps_each_frames_values():
    one = _points([10.0, 20.0, 20.0], [1, 3, 2])
    two = _points([20.0, 30.0], [4, 0])
    memo: dict = {}
    first = ident.profiles([one], 5, ("x1_0_deg",), memo)
    assert set(memo) == {(id(one), "x1_0_deg")}
    assert memo[(id(one), "x1_0_deg")].to_dict() == {10.0: 1, 20.0: 3}
    pd.testing.assert_frame_equal(first, ident.profiles([one], 5, ("x1_0_deg",)))
    grown = ident.profiles([one, two], 5, ("x1_0_deg",), memo)
    assert set(memo) == {(id(one), "x1_0_deg"), (id(two), "x1_0_deg")}
    pd.testing.assert_frame_equal(grown, ident.profiles([one, two], 5, ("x1_0_deg",)))
    assert grown["best_score"].tolist() == [1, 4, 0]
    assert grown["ties"].tolist() == [False, True, False]


# ----------------------------------------------------------------------------- intervals


def _profile(parameter: str, values: list[float], tied: list[bool]) -> pd.DataFrame:
    return pd.DataFrame({"parameter": parameter, "value": values,
                         "best_score": [4 if t else 3 for t in tied], "max_score": 4,
                         "ties": tied})  # fmt: skip


def _row(profile: pd.DataFrame, parameter: str) -> dict:
    out = ident.intervals(profile, {parameter: 1.5})
    assert out["parameter"].tolist() == [parameter]
    return out.iloc[0].to_dict()


def test_a_closed_interval_and_its_untied_gap():
    row = _row(_profile("U", [1.0, 2.0, 3.0, 4.0, 5.0], [False, True, False, True, False]), "U")
    assert row == {
        "parameter": "U", "unit": "1", "lo": 2.0, "hi": 4.0, "best": 1.5, "closed": True,
        "bound": "closed",
        "note": "Tied from 2 to 4, with 1 untied values inside; the values scored on both "
                "sides score less.",
    }  # fmt: skip


def test_a_closed_interval_without_gaps_says_none():
    row = _row(_profile("a", [1.0, 2.0, 3.0, 4.0], [False, True, True, False]), "a")
    assert (row["lo"], row["hi"], row["bound"]) == (2.0, 3.0, "closed")
    assert row["note"] == "Tied from 2 to 3; the values scored on both sides score less."


def test_open_above_at_179_degrees_is_the_physical_domain():
    row = _row(_profile("x1_0_deg", [60.0, 120.0, 170.0, 179.0], [False, True, True, True]),
               "x1_0_deg")  # fmt: skip
    assert (row["lo"], row["hi"], row["closed"]) == (120.0, 179.0, False)
    assert row["bound"] == "physical domain"
    assert row["note"] == "Tied from 120 to 179; open above where the physical domain ends."


def test_open_above_below_179_degrees_is_the_grid_edge():
    row = _row(_profile("x1_0_deg", [60.0, 120.0, 170.0], [False, True, True]), "x1_0_deg")
    assert (row["closed"], row["bound"]) == (False, "grid edge")
    assert row["note"] == "Tied from 120 to 170; open above at the grid's end."


def test_open_below_is_the_grid_edge_even_when_closed_at_179():
    row = _row(_profile("x1_0_deg", [60.0, 120.0, 179.0], [True, True, False]), "x1_0_deg")
    assert (row["lo"], row["hi"], row["bound"]) == (60.0, 120.0, "grid edge")
    assert row["note"] == "Tied from 60 to 120; open below at the grid's end."


def test_open_on_both_sides_one_at_the_grid_is_the_grid_edge():
    row = _row(_profile("x1_0_deg", [60.0, 120.0, 179.0], [True, True, True]), "x1_0_deg")
    assert (row["lo"], row["hi"], row["bound"]) == (60.0, 179.0, "grid edge")
    assert row["note"] == ("Tied from 60 to 179; open below at the grid's end and open above "
                           "where the physical domain ends.")  # fmt: skip


def test_an_unbounded_u_is_the_physical_domain():
    row = _row(_profile("U", [1.0, 2.0, math.inf], [False, True, True]), "U")
    assert (row["lo"], row["hi"], row["bound"]) == (2.0, math.inf, "physical domain")
    assert row["note"] == "Tied from 2 to unbounded; open above where the physical domain ends."


def test_b_tied_up_to_its_limit_is_the_physical_domain():
    row = _row(_profile("b", [0.5, 1.0, B_LIMIT], [False, True, True]), "b")
    assert row["bound"] == "physical domain"
    assert row["note"] == "Tied from 1 to 10000; open above where the physical domain ends."


def test_intervals_take_each_parameter_alone_in_order_and_skip_the_untied():
    profile = pd.concat([
        _profile("a", [1.0, 2.0, 3.0], [True, True, False]),
        _profile("x1_0_deg", [50.0, 60.0, 70.0], [False, True, False]),
        _profile("U", [5.0, 6.0], [False, False]),
        _profile("q21", [1.0, 2.0, 3.0], [False, True, True]),
    ], ignore_index=True)  # fmt: skip
    out = ident.intervals(profile, {"x1_0_deg": 60.0, "a": 1.0})
    assert list(out.columns) == ["parameter", "unit", "lo", "hi", "best", "closed", "bound",
                                 "note"]  # fmt: skip
    assert out["parameter"].tolist() == ["x1_0_deg", "a", "q21"]  # PARAMETERS' order
    assert out["lo"].tolist() == [60.0, 1.0, 2.0] and out["hi"].tolist() == [60.0, 2.0, 3.0]
    assert out["unit"].tolist() == ["deg", "(rad/s)^2", "s/rad^2"]
    assert out["best"].tolist()[:2] == [60.0, 1.0] and out["best"].isna().tolist()[2]
    assert out["bound"].tolist() == ["closed", "grid edge", "grid edge"]


# ----------------------------------------------------------------------------- tie points


def test_tie_points_are_the_best_score_of_all_frames_each_once_best_fit_first():
    one = _points([70.0, 71.0, 72.0], [4, 4, 3], fit=[0.8, 0.2, 0.0], stage="one")
    two = _points([73.0, 71.0, 60.0], [4, 4, 4], fit=[0.5, 0.2, 0.9], stage="two")
    low = _points([10.0], [2], fit=[0.0], stage="low")
    ties = ident.tie_points([low, one, two])
    expected = pd.concat([one.iloc[[1]], two.iloc[[0]], one.iloc[[0]], two.iloc[[2]]],
                         ignore_index=True)  # fmt: skip
    pd.testing.assert_frame_equal(ties, expected)


def test_tie_points_order_equal_fits_by_stage():
    one = _points([71.0], [4], fit=[0.5], stage="zeta")
    two = _points([72.0], [4], fit=[0.5], stage="alpha")
    assert ident.tie_points([one, two])["stage"].tolist() == ["alpha", "zeta"]


def test_identified_reports_the_best_tie_as_each_intervals_best():
    one = _points([60.0, 70.0, 80.0], [3, 5, 1], fit=[0.0, 0.4, 0.0])
    two = _points([65.0, 90.0], [5, 2], fit=[0.1, 0.0], b=2.16, a=39.2)
    out = ident.identified([one, two], 6)
    assert out["ties"]["x1_0_deg"].tolist() == [65.0, 70.0]
    iv = out["intervals"].set_index("parameter")
    assert iv.loc["x1_0_deg", "best"] == 65.0 and iv.loc["b", "best"] == 2.16
    assert iv.loc["a", "best"] == 39.2
    assert (iv.loc["x1_0_deg", "lo"], iv.loc["x1_0_deg", "hi"]) == (65.0, 70.0)
    pd.testing.assert_frame_equal(out["profile"], ident.profiles([one, two], 6))


# ----------------------------------------------------------------------------- the best point


def _scored(rows: list[tuple[int, float, float]]) -> pd.DataFrame:
    return pd.DataFrame(rows, columns=["score", "fit", "x1_0_deg"])


def test_the_best_point_is_the_highest_score_then_the_lowest_fit_of_all_frames():
    one = _scored([(3, 0.1, 1.0), (4, 0.8, 2.0), (4, 0.2, 3.0), (2, 0.0, 4.0)])
    two = _scored([(4, 0.5, 5.0), (2, 0.0, 6.0)])
    assert ident._best([one, two])["x1_0_deg"] == 3.0
    assert ident._best([two, one])["x1_0_deg"] == 3.0
    assert ident._best([two])["x1_0_deg"] == 5.0  # a lower fit at a lower score loses
    low = _scored([(1, 0.0, 7.0)])
    assert ident._best([low, two])["x1_0_deg"] == 5.0


def test_the_best_point_with_a_memo_keeps_each_frames_own_best():
    one = _scored([(3, 0.1, 1.0), (4, 0.2, 3.0)])
    two = _scored([(5, 0.5, 5.0), (5, 0.4, 6.0)])
    memo: dict = {}
    assert ident._best([one], memo)["x1_0_deg"] == 3.0
    assert set(memo) == {id(one)}
    assert ident._best([one, two], memo)["x1_0_deg"] == 6.0
    assert set(memo) == {id(one), id(two)} and memo[id(two)]["x1_0_deg"] == 6.0


# ----------------------------------------------------------------------------- the stages


def test_the_domain_stage_runs_up_to_below_180_degrees_at_the_printed_a_and_b():
    cfg = config()
    stage = ident.domain_stage(cfg, 78.4, 2.0)
    assert (stage.name, stage.a, stage.b) == ("domain", 78.4, 2.0)
    assert stage.x1_0_deg.tolist() == [100.0, 140.0]  # 180 deg is not in the domain
    assert stage.u_bound.tolist() == [21.6, 43.2, math.inf]  # b U / b, then unsaturated


def test_an_ab_stage_scales_b_u_with_a_and_divides_by_b():
    cfg = config()
    st = ident.ab_stage(cfg, 78.4, 39.2, 2.0)
    assert (st.name, st.a, st.b) == ("a=39.2 b=2", 39.2, 2.0)
    assert st.x1_0_deg.tolist() == [30.0, 60.0, 90.0]
    assert np.allclose(st.u_bound, [10.8, 21.6], rtol=1e-14)  # 43.2 (1/2) / 2, 86.4 (1/2) / 2
    assert ident.stage_cells(st) == [
        (30.0, 39.2, 2.0, 10.8),
        (30.0, 39.2, 2.0, 21.6),
        (60.0, 39.2, 2.0, 10.8),
        (60.0, 39.2, 2.0, 21.6),
        (90.0, 39.2, 2.0, 10.8),
        (90.0, 39.2, 2.0, 21.6),
    ]


def _stage(x1: list[float], u: list[float]) -> ident.Stage:
    return ident.Stage("s", 3.0, 2.0, np.array(x1, float), np.array(u, float))


def _top(rows: list[tuple[float, float, int]]) -> pd.DataFrame:
    return pd.DataFrame(rows, columns=["x1_0_deg", "U", "score"])


NO_EDGE = {"x1_lo": False, "x1_hi": False, "U_lo": False, "U_hi": False}


def test_edge_ties_look_at_the_stages_own_best_points_only():
    stage = _stage([20.0, 24.0, 28.0, 32.0, 36.0, 40.0, 44.0, 48.0], [2.0, 3.0, 4.0, 5.0,
                                                                       math.inf])  # fmt: skip
    frame = _top([(20.0, 4.0, 4), (36.0, 2.0, 4), (48.0, 5.0, 3), (40.0, 3.0, 1)])
    assert ident.edge_ties(frame, stage) == {**NO_EDGE, "x1_lo": True, "U_lo": True}
    frame = _top([(48.0, 3.0, 4), (36.0, 5.0, 4), (20.0, 2.0, 3), (40.0, 3.0, 1)])
    assert ident.edge_ties(frame, stage) == {**NO_EDGE, "x1_hi": True, "U_hi": True}
    inside = _top([(36.0, 3.0, 4), (40.0, 4.0, 4), (20.0, 2.0, 3), (48.0, 5.0, 1)])
    assert ident.edge_ties(inside, stage) == NO_EDGE


def test_edge_ties_stop_at_1_and_179_degrees():
    low = _stage([1.0, 5.0, 9.0], [2.0, 3.0, 4.0])
    assert ident.edge_ties(_top([(1.0, 3.0, 2), (5.0, 3.0, 1)]), low) == NO_EDGE
    two = _stage([2.0, 6.0, 10.0], [2.0, 3.0, 4.0])
    assert ident.edge_ties(_top([(2.0, 3.0, 2), (6.0, 3.0, 1)]), two) == {**NO_EDGE, "x1_lo": True}
    high = _stage([171.0, 175.0, 179.0], [2.0, 3.0, 4.0])
    assert ident.edge_ties(_top([(179.0, 3.0, 2), (175.0, 3.0, 1)]), high) == NO_EDGE
    below = _stage([170.0, 174.0, 178.0], [2.0, 3.0, 4.0])
    assert ident.edge_ties(_top([(178.0, 3.0, 2), (174.0, 3.0, 2), (170.0, 2.0, 1)]),
                           below) == {**NO_EDGE, "x1_hi": True}  # fmt: skip


def test_edge_ties_of_an_unbounded_u_alone_have_no_u_edges():
    stage = _stage([20.0, 24.0, 28.0], [math.inf])
    assert ident.edge_ties(_top([(24.0, math.inf, 3)]), stage) == NO_EDGE


def test_widening_adds_a_quarter_of_the_axis_at_the_touched_ends():
    stage = _stage([20.0, 24.0, 28.0, 32.0, 36.0, 40.0, 44.0, 48.0],
                   [3.0, 4.0, 5.0, 6.0, math.inf])  # fmt: skip
    wide = ident.widen(stage, {**NO_EDGE, "x1_lo": True, "U_lo": True})
    assert wide.x1_0_deg.tolist() == [12.0, 16.0, *stage.x1_0_deg.tolist()]
    assert wide.u_bound.tolist() == [2.0, 3.0, 4.0, 5.0, 6.0, math.inf]
    assert (wide.name, wide.a, wide.b) == ("s", 3.0, 2.0)
    up = _stage([100.0, 103.0, 106.0, 109.0], [3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0])
    wide = ident.widen(up, {**NO_EDGE, "x1_hi": True, "U_hi": True})
    assert wide.x1_0_deg.tolist() == [100.0, 103.0, 106.0, 109.0, 112.0]
    assert wide.u_bound.tolist() == [3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0, 11.0, 12.0]
    assert ident.widen(up, NO_EDGE).u_bound.tolist() == up.u_bound.tolist()
    eight = _stage([20.0, 24.0, 28.0, 32.0, 36.0, 40.0, 44.0, 48.0],
                   [3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0, math.inf])  # fmt: skip
    wide = ident.widen(eight, dict.fromkeys(NO_EDGE, True))  # two values at each end
    assert wide.x1_0_deg.tolist() == [12.0, 16.0, *eight.x1_0_deg.tolist(), 52.0, 56.0]
    assert wide.u_bound.tolist() == [1.0, 2.0, *eight.u_bound[:-1].tolist(), 11.0, 12.0,
                                     math.inf]  # fmt: skip


def test_widening_an_axis_of_one_or_two_values():
    one = ident.widen(_stage([50.0], [5.0]), dict.fromkeys(NO_EDGE, True))
    assert one.x1_0_deg.tolist() == [46.0, 50.0, 54.0]  # 4 deg, one value either side
    assert one.u_bound.tolist() == [4.0, 5.0, 6.0]  # 1 either side
    two = ident.widen(_stage([50.0, 53.0], [5.0, 7.0, math.inf]), dict.fromkeys(NO_EDGE, True))
    assert two.x1_0_deg.tolist() == [47.0, 50.0, 53.0, 56.0]
    assert two.u_bound.tolist() == [3.0, 5.0, 7.0, 9.0, math.inf]


def test_widening_stays_inside_the_domain():
    lo = dict(NO_EDGE, x1_lo=True, U_lo=True)
    at_zero = ident.widen(_stage([4.0, 8.0, 12.0, 16.0], [1.0, 2.0, 3.0, 4.0]), lo)
    assert at_zero.x1_0_deg.tolist() == [4.0, 8.0, 12.0, 16.0]  # 0 deg dropped
    assert at_zero.u_bound.tolist() == [1.0, 2.0, 3.0, 4.0]  # U = 0 dropped
    near = ident.widen(_stage([3.0, 5.0, 7.0, 9.0], [1.5, 2.5, 3.5, 4.5]), lo)
    assert near.x1_0_deg.tolist() == [1.0, 3.0, 5.0, 7.0, 9.0]
    assert near.u_bound.tolist() == [0.5, 1.5, 2.5, 3.5, 4.5]
    top = ident.widen(_stage([172.0, 176.0], [1.0, 2.0]), dict(NO_EDGE, x1_hi=True))
    assert top.x1_0_deg.tolist() == [172.0, 176.0]  # 180 deg dropped


def _fine_cfg(x1_step: float = 8.0, bu_step: float = 10.8) -> ident.IdentifiabilityConfig:
    return config(x1_0_deg={"start": 34.0, "stop": 106.0, "step": x1_step},
                  b_times_u={"start": 43.2, "stop": 129.6, "step": bu_step})  # fmt: skip


def _best_point(x1: float, bu: float, a: float = 78.4, b: float = 2.0) -> pd.Series:
    return pd.Series({"x1_0_deg": x1, "b_times_U": bu, "a": a, "b": b})


def test_the_fine_stage_steps_1_degree_and_a_quarter_b_u_step_around_the_best():
    st = ident.fine_stage(_fine_cfg(), _best_point(80.0, 86.4))
    assert (st.name, st.a, st.b) == ("fine a=78.4 b=2", 78.4, 2.0)
    assert st.x1_0_deg.tolist() == [float(x) for x in range(72, 89)]
    assert np.allclose(st.u_bound, (86.4 + np.arange(-4, 5) * 2.7) / 2.0, rtol=1e-13)
    assert (np.diff(st.u_bound) > 0).all()
    tenth = ident.fine_stage(_fine_cfg(), _best_point(80.0, 86.4), 1.1)
    assert tenth.a == pytest.approx(78.4 * 1.1) and tenth.b == 2.0
    assert np.allclose(tenth.u_bound, st.u_bound * 1.1, rtol=1e-13)
    assert tenth.x1_0_deg.tolist() == st.x1_0_deg.tolist()


def test_the_fine_stage_stays_within_one_coarse_step_of_the_best():
    st = ident.fine_stage(_fine_cfg(x1_step=2.1), _best_point(80.0, 86.4))
    assert np.allclose(st.x1_0_deg, [77.9, 78.9, 79.9, 80.9, 81.9], rtol=0, atol=1e-12)


def test_the_fine_stage_stays_inside_the_domain():
    cfg = _fine_cfg(bu_step=4.0)
    assert ident.fine_stage(cfg, _best_point(8.0, 86.4)).x1_0_deg.tolist() == [
        float(x) for x in range(1, 17)
    ]  # 0 deg dropped
    assert ident.fine_stage(cfg, _best_point(9.0, 86.4)).x1_0_deg.tolist() == [
        float(x) for x in range(1, 18)
    ]
    assert ident.fine_stage(cfg, _best_point(172.0, 86.4)).x1_0_deg.tolist() == [
        float(x) for x in range(164, 180)
    ]  # 180 deg dropped
    # b U = 2 + (-4..4) * 1: U = 0 and below dropped
    st = ident.fine_stage(cfg, _best_point(80.0, 2.0, b=4.0))
    assert st.u_bound.tolist() == [0.25, 0.5, 0.75, 1.0, 1.25, 1.5]


# ----------------------------------------------------------------------------- the point table


def test_the_points_frame_is_long_form_with_b_u_and_the_band_labels():
    columns = {
        "setup_x1_0_deg": np.array([70.0, 80.0]), "setup_u_bound": np.array([5.0, math.inf]),
        "setup_fig3_q21": np.array([30e6, 32e6]), "setup_f_variant": np.array(["paper", "f"]),
        "setup_scaling": np.array(["printed", "ref8"]),
        "setup_band_kind": np.array(["relative", "absolute"]),
        "setup_band_value": np.array([0.02, 1e-7]),
    }  # fmt: skip
    frame = ident.points_frame(columns, np.array([[3, 4]]), np.array([0.5, 0.25]), 78.4, 2.0,
                               "main")  # fmt: skip
    assert frame["b_times_U"].tolist() == [10.0, math.inf]
    assert frame["U"].tolist() == [5.0, math.inf]
    assert frame["b"].tolist() == [2.0, 2.0] and frame["a"].tolist() == [78.4, 78.4]
    assert frame["band"].tolist() == ["relative 0.02", "absolute 1e-07"]
    assert frame["score"].tolist() == [3, 4] and frame["fit"].tolist() == [0.5, 0.25]
    assert frame["stage"].tolist() == ["main", "main"]


def test_band_labels_refuse_kinds_and_values_of_different_lengths():
    assert ident.band_labels(np.array(["relative", "relative"]), np.array([0.02, 0.02])) == [
        "relative 0.02",
        "relative 0.02",
    ]
    with pytest.raises(ValueError):
        ident.band_labels(np.array(["relative", "absolute"]), np.array([0.02]))
