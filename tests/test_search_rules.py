"""The reconstruction search's judging rules, stated on the functions' contracts
(rwp.analyses.search, rwp.analyses.identifiability): how close a setup comes to a claim
(the fit, over the tolerance), which setup ranks first (score, then fit), where a tied
interval ends (closed, the physical domain, the grid's edge) and which way a stage is
widened when its ties touch an end.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from rwp.analyses import identifiability as ident
from rwp.analyses import search
from rwp.claims.schema import Claim


def claim_of(value: float, **tolerance: float) -> Claim:
    return Claim.model_validate({
        "id": "c", "where": {"section": "s", "quote": "q"}, "statement": "s",
        "source": {"kind": "metrics"}, "tolerance_note": "n",
        "measure": {"select": {"column": "settling_time_s"}},
        "compare": {"op": "approx", "value": value, **tolerance},
    })  # fmt: skip


# ----------------------------------------------------------------------------- the fit


def test_the_fit_is_the_distance_over_the_tolerance_not_over_the_published_value():
    """0.4 s +- 10 %: the tolerance is 0.04 s; 0.44 s is one tolerance away (fit 1), not a
    tenth of the published value (0.1)."""
    claim = claim_of(0.4, rel=0.1)
    fit = search._fit(claim, np.array([0.4, 0.44, 0.38, 0.3]))
    assert fit == pytest.approx([0.0, 1.0, 0.5, 2.5])
    absolute = claim_of(2.0, abs=0.5)
    assert search._fit(absolute, np.array([3.0]))[0] == pytest.approx(2.0)


def test_the_fit_is_capped_and_a_missing_or_infinite_value_is_at_the_cap():
    claim = claim_of(0.4, rel=0.1)
    fit = search._fit(claim, np.array([100.0, math.inf, math.nan, -math.inf]))
    assert fit.tolist() == [search.FIT_CAP] * 4
    assert search.FIT_CAP > 1


# ----------------------------------------------------------------------------- the rank


def _frame(rows: list[tuple], stage: str = "main") -> pd.DataFrame:
    frame = pd.DataFrame(rows, columns=["score", "fit", *ident.PARAMETERS[:2]])
    for p in ident.PARAMETERS[2:]:
        frame[p] = 1.0
    frame["f_variant"], frame["scaling"], frame["band"], frame["stage"] = "paper", "", "", stage
    return frame


def test_the_best_point_is_the_highest_score_then_the_closest_fit():
    a = _frame([(3, 0.9, 70.0, 10.0), (4, 0.8, 71.0, 10.0), (4, 0.2, 72.0, 10.0)])
    b = _frame([(4, 0.5, 73.0, 10.0), (2, 0.0, 74.0, 10.0)], stage="other")
    best = ident._best([a, b])
    assert best["x1_0_deg"] == 72.0
    assert ident._best([b])["x1_0_deg"] == 73.0  # a lower fit with a lower score loses


def test_tie_points_are_every_point_at_the_top_score_best_fit_first():
    a = _frame([(4, 0.8, 71.0, 10.0), (4, 0.2, 72.0, 10.0), (3, 0.0, 60.0, 10.0)])
    b = _frame([(4, 0.5, 73.0, 10.0), (4, 0.2, 72.0, 10.0)], stage="other")
    ties = ident.tie_points([a, b])
    assert ties["x1_0_deg"].tolist() == [72.0, 73.0, 71.0]  # the repeated point once
    assert (ties["score"] == 4).all()


# ----------------------------------------------------------------------------- the ends


def test_the_end_of_the_physical_domain():
    assert ident.domain_end("x1_0_deg", "hi", 179.0)  # the grid's last degree below 180
    assert not ident.domain_end("x1_0_deg", "hi", 178.0)
    assert not ident.domain_end("x1_0_deg", "lo", 179.0)
    assert ident.domain_end("U", "hi", math.inf)
    assert ident.domain_end("b_times_U", "hi", math.inf)
    assert not ident.domain_end("U", "hi", 1e6)
    assert not ident.domain_end("U", "lo", math.inf)
    assert ident.domain_end("b", "hi", ident.B_LIMIT)
    assert not ident.domain_end("b", "hi", ident.B_LIMIT / 2)
    assert not ident.domain_end("a", "hi", 1e9)


def _profile(parameter: str, values: list[float], tied: list[bool]) -> pd.DataFrame:
    return pd.DataFrame({"parameter": parameter, "value": values,
                         "best_score": [4 if t else 3 for t in tied], "max_score": 4,
                         "ties": tied})  # fmt: skip


def _interval(profile: pd.DataFrame, parameter: str) -> pd.Series:
    out = ident.intervals(profile, {parameter: 1.0})
    return out.set_index("parameter").loc[parameter]


def test_an_interval_open_at_179_degrees_ends_at_the_physical_domain():
    row = _interval(_profile("x1_0_deg", [60.0, 120.0, 170.0, 179.0],
                             [False, True, True, True]), "x1_0_deg")  # fmt: skip
    assert (row["lo"], row["hi"]) == (120.0, 179.0)
    assert not row["closed"] and row["bound"] == "physical domain"
    assert "open above where the physical domain ends" in row["note"]


def test_an_interval_open_below_179_degrees_ends_at_the_grid_edge():
    row = _interval(_profile("x1_0_deg", [60.0, 120.0, 170.0], [False, True, True]), "x1_0_deg")
    assert row["bound"] == "grid edge" and "open above at the grid's end" in row["note"]
    low = _interval(_profile("x1_0_deg", [60.0, 120.0, 179.0], [True, True, False]), "x1_0_deg")
    assert low["bound"] == "grid edge" and "open below at the grid's end" in low["note"]


def test_a_closed_interval_counts_its_untied_gaps():
    row = _interval(_profile("U", [1.0, 2.0, 3.0, 4.0, 5.0], [False, True, False, True, False]),
                    "U")  # fmt: skip
    assert row["closed"] and row["bound"] == "closed"
    assert (row["lo"], row["hi"]) == (2.0, 4.0)
    assert "with 1 untied values inside" in row["note"]
    assert "unbounded" not in row["note"]


def test_an_unbounded_u_is_the_physical_domain():
    row = _interval(_profile("U", [1.0, 2.0, math.inf], [False, True, True]), "U")
    assert row["bound"] == "physical domain" and "to unbounded" in row["note"]


def test_parameters_without_ties_have_no_interval():
    profile = pd.concat([_profile("U", [1.0, 2.0], [True, False]),
                         _profile("a", [1.0, 2.0], [False, False])])  # fmt: skip
    out = ident.intervals(profile, {})
    assert out["parameter"].tolist() == ["U"]


# ----------------------------------------------------------------------------- widening


def _stage(x1: list[float], u: list[float]) -> ident.Stage:
    return ident.Stage("s", 1.0, 1.0, np.array(x1, float), np.array(u, float))


def _ties(stage: ident.Stage, x1: float, u: float) -> pd.DataFrame:
    return pd.DataFrame({"x1_0_deg": [x1, 50.0], "U": [u, 5.0], "score": [4, 3]})


def test_ties_at_a_stages_lowest_values_widen_it_downward():
    x1 = [20.0, 24.0, 28.0, 32.0, 36.0, 40.0, 44.0, 48.0]
    stage = _stage(x1, [2.0, 3.0, 4.0, 5.0, math.inf])
    edges = ident.edge_ties(_ties(stage, 20.0, 2.0), stage)
    assert edges == {"x1_lo": True, "x1_hi": False, "U_lo": True, "U_hi": False}
    wide = ident.widen(stage, edges)
    assert wide.x1_0_deg.tolist() == [12.0, 16.0, *stage.x1_0_deg.tolist()]
    assert wide.u_bound[:2].tolist() == [1.0, 2.0] and math.isinf(wide.u_bound[-1])
    assert (wide.a, wide.b, wide.name) == (stage.a, stage.b, stage.name)


def test_ties_at_a_stages_highest_values_widen_it_upward_within_the_domain():
    stage = _stage([170.0, 172.0, 174.0, 176.0], [2.0, 3.0, 4.0, 5.0])
    edges = ident.edge_ties(_ties(stage, 176.0, 5.0), stage)
    assert edges == {"x1_lo": False, "x1_hi": True, "U_lo": False, "U_hi": True}
    wide = ident.widen(stage, edges)
    assert wide.x1_0_deg.tolist() == [170.0, 172.0, 174.0, 176.0, 178.0]
    assert wide.u_bound.tolist() == [2.0, 3.0, 4.0, 5.0, 6.0]


def test_no_widening_past_the_ends_of_the_domain():
    stage = _stage([1.0, 2.0, 3.0, 4.0], [1.0, 2.0])
    assert not ident.edge_ties(_ties(stage, 1.0, 2.0), stage)["x1_lo"]  # 1 deg: the end
    top = _stage([175.0, 179.0], [1.0, 2.0])
    assert not ident.edge_ties(_ties(top, 179.0, 1.0), top)["x1_hi"]
    low = ident.widen(_stage([2.0, 6.0, 10.0, 14.0], [0.5, 1.5]),
                      {"x1_lo": True, "x1_hi": False, "U_lo": True, "U_hi": False})  # fmt: skip
    assert (low.x1_0_deg > 0).all() and (low.u_bound > 0).all()


def test_the_domain_stage_stops_below_180_degrees_and_adds_the_unbounded_u():
    cfg = ident.IdentifiabilityConfig.model_validate(_cfg_data())
    stage = ident.domain_stage(cfg, a0=2.0, b0=4.0)
    assert stage.x1_0_deg.max() < ident.X1_DOMAIN_DEG
    assert math.isinf(stage.u_bound[-1])
    assert np.allclose(stage.u_bound[:-1], np.array(cfg.b_times_u.values()) / 4.0)


def _cfg_data() -> dict:
    from pathlib import Path

    from rwp.spec.safe_yaml import load_yaml_file

    repo = Path(__file__).resolve().parents[1]
    return load_yaml_file(repo / "experiments" / "search.yaml")["config"]["identifiability"]
