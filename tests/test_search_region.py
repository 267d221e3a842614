"""The search's tie set as a region, per-figure bests, plausibility (rwp.analyses.search_region)."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from test_search import CONFIG, run_search

from rwp.analyses.search_region import (
    RPM_PER_RAD_S,
    observable_groups,
    observable_score,
    ranking,
)
from tests.numpy_sim import simulate

GROUPED = {
    **CONFIG,
    "claims": [*CONFIG["claims"], "fig3_ioc_360ms_conclusion"],
    "observables": [["fig3_ioc_370ms", "fig3_ioc_360ms_conclusion"]],
}


@pytest.fixture(scope="module")
def grouped(tmp_path_factory):
    return run_search(tmp_path_factory.mktemp("region"), GROUPED)


def test_groups_and_score_by_brute_force():
    groups = observable_groups(["a", "b", "c", "d"], [["b", "c"], ["x"]])
    assert groups == [["b", "c"], ["a"], ["d"]]
    rng = np.random.default_rng(0)
    flags = {k: rng.random((4, 3)) < 0.5 for k in "abcd"}
    s = observable_score(flags, groups)
    for i, j in itertools.product(range(4), range(3)):
        want = (
            int(flags["a"][i, j])
            + int(flags["d"][i, j])
            + int(flags["b"][i, j] and flags["c"][i, j])
        )
        assert s[i, j] == want


def test_ranking_breaks_ties_by_fit_then_grid_order():
    score = np.array([2, 3, 3, 3, 1])
    fit = np.array([0.0, 0.5, 0.2, 0.2, 0.0])
    assert ranking(score, fit).tolist() == [2, 3, 1, 0, 4]


def test_repeated_observable_counted_once(grouped):
    r = grouped.tables["ranked"]
    a, b = r["pass_fig3_ioc_370ms"].astype(int), r["pass_fig3_ioc_360ms_conclusion"].astype(int)
    # score = every claim once, except the two on one curve: one point when both pass
    assert (r["score"] == r["score_claims"] - a - b + a * b).all()
    assert ((a * b) == 1).any()  # the small grid has points where both pass
    region = grouped.summary["region"]
    assert region["scoring"]["n_observables"] == len(GROUPED["claims"]) - 1
    assert ["fig3_ioc_370ms", "fig3_ioc_360ms_conclusion"] in region["scoring"]["observables"]


def test_tie_set_and_per_figure_bests_by_brute_force(grouped):
    r = grouped.tables["ranked"]  # every point of the small grid
    region = grouped.summary["region"]
    best = r["score"].max()
    ties = r[r["score"] == best]
    assert region["joint"]["best_score"] == best
    assert region["joint"]["n_ties"] == len(ties) == len(grouped.tables["ties"])
    assert region["joint"]["ranges"]["x1_0_deg"] == [ties["setup_x1_0_deg"].min(),
                                                    ties["setup_x1_0_deg"].max()]  # fmt: skip
    assert region["joint"]["best_setup"]["setup_x1_0_deg"] == r["setup_x1_0_deg"].iloc[0]
    fig2 = [c for c in r.columns if c.startswith("pass_fig2")]
    fig3 = [c for c in r.columns if c.startswith("pass_fig3")]
    s2 = r[fig2].sum(axis=1)
    both = r["pass_fig3_ioc_370ms"] & r["pass_fig3_ioc_360ms_conclusion"]
    s3 = r[fig3].sum(axis=1) - r["pass_fig3_ioc_370ms"] - r["pass_fig3_ioc_360ms_conclusion"] + both
    assert region["fig2"]["best_score"] == s2.max()
    assert region["fig2"]["n_ties"] == int((s2 == s2.max()).sum())
    assert region["fig3"]["best_score"] == s3.max()
    assert region["fig3"]["n_ties"] == int((s3 == s3.max()).sum())
    assert "setup_scaling" not in region["fig2"]["best_setup"]
    pa = region["printed_angle"]
    assert pa["as_printed_rank"] >= 1 and "tie_map" in grouped.figures


def test_plausibility_against_the_simulated_input(grouped):
    p = grouped.summary["region"]["plausibility"]
    s = p["setup"]
    row = next(x for x in p["runs"] if x["figure"] == "fig3" and x["law"] == "ioc")
    bound = math.inf if s["setup_u_bound"] is None else s["setup_u_bound"]
    tr = simulate("ioc", np.array([[math.radians(s["setup_x1_0_deg"]), 0.0]]), 1000,
                  params={"q21": s["setup_fig3_q21"], "q22": 1.2e6},
                  options={"f_variant": s["setup_f_variant"]},
                  plant={"a": 78.4, "b": 1.08, "c": 198.0, "Ts": 1e-3}, u_bound=bound)  # fmt: skip
    u = tr.u[0]
    assert row["peak_abs_u"] == pytest.approx(np.abs(u).max())
    # wheel speed: theta'' = c u integrated, to within one sample of c Ts u
    integral = 198.0 * 1e-3 * np.sum(u)
    assert abs(row["final_wheel_speed_rad_s"] - integral) <= 198.0 * 1e-3 * np.abs(u).max() + 1e-9
    assert row["final_wheel_speed_rpm"] == pytest.approx(
        row["final_wheel_speed_rad_s"] * 60 / (2 * math.pi)
    )
    assert RPM_PER_RAD_S == pytest.approx(9.5493, rel=1e-4)
    assert p["max_peak_abs_u"] >= row["peak_abs_u"]


def test_summary_counts_observables(grouped):
    s = grouped.summary
    assert s["n_observables"] == s["region"]["scoring"]["n_observables"] == s["n_claims"] - 1
    assert s["best_score"] == s["region"]["joint"]["best_score"]
    assert s["n_points_with_best_score"] == s["region"]["joint"]["n_ties"]
