"""Identifiability of the search (rwp.analyses.identifiability): the exact invariance of the
closed loops in b and U, and the profile and interval logic on small frames."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from rwp.analyses import identifiability as ident
from tests.numpy_sim import simulate
from tests.progress_helpers import RecordingBars

TS = 1e-3
X0 = [[math.radians(40.0), 0.0]]
PLANT = {"a": 78.4, "c": 198.0, "Ts": TS}


def _bar(law, b, U, n=1000, **kw):
    tr = simulate(law, X0, n, plant={**PLANT, "b": b}, u_bound=U, **kw)
    return tr.x1[0], tr.x2[0], tr.u[0]


@pytest.mark.parametrize("law", ["lyapunov", "idapbc"])
def test_comparators_see_only_b_times_u(law):
    """Eqs. (34)-(35): b beta does not depend on b, so (b, U) and (lam b, U/lam) give the
    same bar (ref. [8]'s 1/b scaling, smooth; the printed 1/(Ts b) chatters, so over a
    short horizon), and u scales by 1/lam."""
    lam = 8.0
    for scaling, n in (("ref8", 1000), ("printed", 40)):
        x1, x2, u = _bar(law, 1.08, 80.0, n, options={"scaling": scaling})
        y1, y2, v = _bar(law, 1.08 * lam, 80.0 / lam, n, options={"scaling": scaling})
        assert np.allclose(x1, y1, rtol=1e-9, atol=1e-12)
        assert np.allclose(x2, y2, rtol=1e-9, atol=1e-9)
        assert np.allclose(u, lam * v, rtol=1e-9, atol=1e-9)


def test_ioc_invariant_with_q_rescaled_and_not_without():
    """Eq. (33): (b, U, q21, q22) -> (lam b, U/lam, q21/lam^2, q22/lam^2) leaves the bar
    unchanged; at fixed q the gain kappa(b) changes and so does the bar."""
    lam, q21, q22 = 5.0, 30e6, 1.2e6
    x1, x2, _ = _bar("ioc", 1.08, 80.0, params={"q21": q21, "q22": q22})
    y1, y2, _ = _bar("ioc", 1.08 * lam, 80.0 / lam,
                     params={"q21": q21 / lam**2, "q22": q22 / lam**2})  # fmt: skip
    assert np.allclose(x1, y1, rtol=1e-8, atol=1e-10)
    assert np.allclose(x2, y2, rtol=1e-8, atol=1e-8)
    g0 = ident.closed_loop_gains(1.08, 80.0, q21, q22, TS)
    g1 = ident.closed_loop_gains(1.08 * lam, 80.0 / lam, q21 / lam**2, q22 / lam**2, TS)
    assert np.allclose(g0, g1, rtol=1e-12)
    z1, _, _ = _bar("ioc", 1.08 * lam, 80.0 / lam, params={"q21": q21, "q22": q22})
    assert np.abs(z1 - x1).max() > 1e-3


def test_kappa_rises_to_its_limit():
    q22 = 1.2e6
    limit = 2.0 / TS
    k = ident.kappa(np.array([0.27, 1.08, 9.0, ident.B_LIMIT]), q22, TS)
    assert (np.diff(k) > 0).all()
    r = 0.5 * q22 * (TS * 1.08) ** 2  # 0.7: kappa(1.08) is 41 % of the limit
    assert k[1] / limit == pytest.approx(r / (1 + r), rel=1e-12)
    assert abs(k[-1] / limit - 1) < 1e-7


def _frame(x1, score, b=1.08, stage="s"):
    n = len(x1)
    return pd.DataFrame({"x1_0_deg": x1, "b_times_U": 81.0, "U": 75.0, "b": b, "a": 78.4,
                         "q21": 30e6, "f_variant": "paper", "scaling": "printed",
                         "band": "relative 0.02", "score": score,
                         "fit": np.linspace(0, 1, n), "stage": stage})  # fmt: skip


def test_profile_interval_closes_and_reports_gaps():
    f = _frame([10.0, 20.0, 30.0, 40.0, 50.0], [3, 5, 4, 5, 2])
    prof = ident.profiles([f], 6)
    x = prof[prof["parameter"] == "x1_0_deg"]
    assert x["best_score"].tolist() == [3, 5, 4, 5, 2]
    assert x["ties"].tolist() == [False, True, False, True, False]
    assert (prof["max_score"] == 6).all()
    iv = ident.intervals(prof, {"x1_0_deg": 20.0}).set_index("parameter")
    assert (iv.loc["x1_0_deg", "lo"], iv.loc["x1_0_deg", "hi"]) == (20.0, 40.0)
    assert bool(iv.loc["x1_0_deg", "closed"]) and iv.loc["x1_0_deg", "bound"] == "closed"
    assert "1 untied values inside" in iv.loc["x1_0_deg", "note"]
    # b has one value only: open on both sides, at the grid's edge
    assert iv.loc["b", "bound"] == "grid edge" and not bool(iv.loc["b", "closed"])


def test_profile_max_over_the_others_and_domain_ends():
    """Two stages: the profile takes the best over both; a tie at b's limit or at 179 deg
    ends at the physical domain, a tie at the last value scored elsewhere at the grid."""
    lo_b = _frame([100.0, 179.0], [1, 4], b=1.08, stage="one")
    hi_b = _frame([100.0, 179.0], [4, 2], b=ident.B_LIMIT, stage="two")
    prof = ident.profiles([lo_b, hi_b], 5)
    iv = ident.intervals(prof, {}).set_index("parameter")
    assert prof[prof["parameter"] == "x1_0_deg"]["best_score"].tolist() == [4, 4]
    assert iv.loc["x1_0_deg", "bound"] == "grid edge"  # open below at 100 deg
    assert iv.loc["b", "lo"] == 1.08 and iv.loc["b", "bound"] == "grid edge"
    only_hi = ident.intervals(ident.profiles([_frame([179.0], [1], stage="a"),
                                              _frame([179.0], [4], b=ident.B_LIMIT)], 5),
                              {}).set_index("parameter")  # fmt: skip
    assert only_hi.loc["b", "bound"] == "physical domain"
    assert (only_hi.loc["b", "lo"], only_hi.loc["b", "hi"]) == (ident.B_LIMIT, ident.B_LIMIT)
    ties = ident.tie_points([lo_b, hi_b])
    assert len(ties) == 2 and (ties["score"] == 4).all()
    assert ties["fit"].is_monotonic_increasing


def test_stages_cover_the_domain_and_scale_b_u_with_a():
    cfg = ident.IdentifiabilityConfig(
        b=[0.54, 2.16], a=[39.2],
        x1_0_deg={"start": 30.0, "stop": 90.0, "step": 30.0},
        b_times_u={"start": 43.2, "stop": 86.4, "step": 43.2},
        domain_x1_0_deg={"start": 100.0, "stop": 190.0, "step": 40.0},
    )  # fmt: skip
    dom = ident.domain_stage(cfg, 78.4, 1.08)
    assert dom.x1_0_deg.tolist() == [100.0, 140.0]  # below 180 deg
    assert math.isinf(dom.u_bound[-1])
    st = ident.ab_stage(cfg, 78.4, 78.4, 2.16)
    assert np.allclose(st.u_bound * 2.16, [43.2, 86.4])
    st = ident.ab_stage(cfg, 78.4, 39.2, 1.08)
    assert np.allclose(st.u_bound * 1.08, [21.6, 43.2])  # scaled by a / a0


def test_run_stages_extends_b_and_a_while_their_ends_tie():
    """A made-up score that ties wherever a <= 78.4: the a list is extended downward
    ``extend`` times and stays open there; b is scored up to its limit."""
    cfg = ident.IdentifiabilityConfig(
        b=[0.54], a=[39.2, 156.8], extend=2, refine=False,
        x1_0_deg={"start": 30.0, "stop": 90.0, "step": 30.0},
        b_times_u={"start": 43.2, "stop": 86.4, "step": 43.2},
        domain_x1_0_deg={"start": 100.0, "stop": 140.0, "step": 40.0},
    )  # fmt: skip

    def score_stages(batch):
        return [score_stage(stage) for stage in batch]

    def score_stage(stage):
        n = stage.x1_0_deg.size
        f = _frame(stage.x1_0_deg, np.full(n, 3 if stage.a <= 78.4 else 1), b=stage.b,
                   stage=stage.name)  # fmt: skip
        f["a"] = stage.a
        f["score"] = np.where(f["x1_0_deg"] == 60.0, f["score"], 0)  # ties inside the box
        return f

    main = _frame([30.0, 60.0, 90.0], [0, 3, 0], stage="main")
    frames, records = ident.run_stages(cfg, 78.4, 1.08, main, score_stages)
    prof = ident.profiles(frames, 5)
    a = prof[prof["parameter"] == "a"].set_index("value")
    assert sorted(a.index) == [9.8, 19.6, 39.2, 78.4, 156.8]
    assert a.loc[156.8, "ties"] == False and a.loc[9.8, "ties"] == True  # noqa: E712
    assert ident.B_LIMIT in set(prof[prof["parameter"] == "b"]["value"])
    iv = ident.intervals(prof, {}).set_index("parameter")
    assert iv.loc["a", "bound"] == "grid edge" and iv.loc["a", "lo"] == 9.8
    assert iv.loc["b", "bound"] == "grid edge"  # open below at 0.135, at the domain above
    assert iv.loc["b", "lo"] == 0.135 and iv.loc["b", "hi"] == ident.B_LIMIT
    assert (
        "below at the grid's end and open above where the physical domain ends"
        in (iv.loc["b", "note"])
    )
    assert {r["stage"] for r in records} >= {"domain", "a=9.8 b=1.08", "a=78.4 b=10000"}


IDENT = {
    "b": [2.16],
    "a": [39.2],
    "extend": 1,
    "x1_0_deg": {"start": 5.0, "stop": 6.0, "step": 1.0},
    "b_times_u": {"start": 10.8, "stop": 21.6, "step": 10.8},
    "domain_x1_0_deg": {"start": 170.0, "stop": 179.0, "step": 9.0},
}


BARS = RecordingBars()


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    from test_search import CONFIG, run_search

    config = {**CONFIG, "identifiability": IDENT}
    return run_search(tmp_path_factory.mktemp("ident"), config, BARS)


def test_the_search_reports_its_three_steps_to_the_end(small):
    bar = BARS.only()
    assert (bar.total, bar.steps, bar.closed) == (3, [1, 1, 1], True)
    assert bar.label.startswith("search")


def test_region_document_is_the_joint_set_beside_the_figures(small):
    doc, region = small.documents["region"], small.summary["region"]
    assert doc["joint_points"] == region["joint"]["n_ties"] == len(small.tables["ties"])
    assert (doc["fig2_points"], doc["fig3_points"]) == (region["fig2"]["n_ties"],
                                                        region["fig3"]["n_ties"])  # fmt: skip
    assert doc["observables"] == region["scoring"]["n_observables"]
    assert doc["ranges"]["x1_0_deg"] == region["joint"]["ranges"]["x1_0_deg"]


def test_identifiability_tables_and_best_guess(small):
    iv = small.tables["identifiability"]
    assert list(iv.columns) == ["parameter", "unit", "lo", "hi", "best", "closed", "bound",
                                "note"]  # fmt: skip
    assert set(iv["bound"]) <= {"closed", "physical domain", "grid edge"}
    assert (iv["lo"] <= iv["hi"]).all()
    prof = small.tables["profiles"]
    assert list(prof.columns) == ["parameter", "value", "best_score", "max_score", "ties"]
    ties = small.tables["tie_points"]
    top = int(prof["best_score"].max())
    assert (ties["score"] == top).all() and prof["ties"].sum() >= len(set(iv["parameter"]))
    # the stages reached b's limit and 179 deg
    assert ident.B_LIMIT in set(prof[prof["parameter"] == "b"]["value"])
    assert 179.0 in set(prof[prof["parameter"] == "x1_0_deg"]["value"])
    guess = small.documents["best_guess"]
    assert guess["found_after_the_fact"] is True
    names = [p["name"] for p in guess["points"]]
    assert names[0] == "q21" and "x1_0_deg" in names and names[-1] == "a"
    for p in guess["points"]:
        assert p["statement"] and p["evidence"]
    bu = [p for p in guess["points"] if p["name"] == "b_times_U"]
    for p in bu:
        first, second = p["readings"]
        assert first["b"] * first["u_bound"] == pytest.approx(p["value"])
        assert second["b"] * second["u_bound"] == pytest.approx(p["value"])
        assert second["u_bound"] == 10.0 and second["u_over_printed_bound"] <= 1.0 + 1e-12


def test_fine_stage_scales_b_u_with_a():
    cfg = ident.IdentifiabilityConfig(
        b=[2.16], a=[39.2],
        x1_0_deg={"start": 34.0, "stop": 106.0, "step": 8.0},
        b_times_u={"start": 43.2, "stop": 129.6, "step": 10.8},
        domain_x1_0_deg={"start": 103.0, "stop": 179.0, "step": 4.0},
    )  # fmt: skip
    best = pd.Series({"x1_0_deg": 80.0, "b_times_U": 86.4, "a": 78.4, "b": 2.0})
    st = ident.fine_stage(cfg, best)
    assert st.x1_0_deg.tolist() == list(np.arange(72.0, 89.0))
    assert np.allclose(st.u_bound * 2.0, 86.4 + np.arange(-4, 5) * 2.7)
    half = ident.fine_stage(cfg, best, 0.5)
    assert (half.a, half.b) == (39.2, 2.0)
    assert np.allclose(half.u_bound, st.u_bound * 0.5)


def _cell_points(cells, block=3):
    """Points of cells as an independent scorer would give them: ``block`` rows per cell,
    the score a function of the cell alone."""
    rows = [{"x1_0_deg": x, "a": a, "b": b, "U": u, "k": k, "score": int(x + min(u, 99.0) + k) % 5,
             "fit": x * u / 100 + k, "stage": ""}
            for x, a, b, u in cells for k in range(block)]  # fmt: skip
    return pd.DataFrame(rows)


def test_cell_memo_scores_each_cell_once_and_gives_each_stage_its_own_points():
    calls = []

    def score_cells(cells):
        calls.append(list(cells))
        return _cell_points(cells)

    memo = ident.CellMemo(score_cells, 3)
    coarse = ident.Stage("s", 78.4, 1.08, np.array([10.0, 20.0]), np.array([5.0, math.inf]))
    wide = ident.widen(coarse, {"x1_lo": False, "x1_hi": True, "U_lo": False, "U_hi": True})
    other = ident.Stage("t", 39.2, 1.08, np.array([10.0]), np.array([5.0]))
    first = memo([coarse, other, coarse])
    second = memo([wide])
    scored = [c for batch in calls for c in batch]
    assert len(scored) == len(set(scored))  # no cell twice, over the batches
    assert set(scored) == {*ident.stage_cells(wide), *ident.stage_cells(other)}
    for stage, frame in [(coarse, first[0]), (other, first[1]), (coarse, first[2]),
                         (wide, second[0])]:  # fmt: skip
        expected = _cell_points(ident.stage_cells(stage)).assign(stage=stage.name)
        pd.testing.assert_frame_equal(frame, expected)


def test_band_labels_match_the_per_point_format():
    kinds = np.array(["relative", "absolute", "relative", "absolute"])
    values = np.array([0.02, 0.01, 0.02, 1e-7])
    assert ident.band_labels(kinds, values) == [
        f"{k} {v:g}" for k, v in zip(kinds, values, strict=True)
    ] == ["relative 0.02", "absolute 0.01", "relative 0.02", "absolute 1e-07"]
