"""Reconstruction search (rwp.analyses.search): its scores equal rwp check's verdicts.

A small grid is scored by the search (compiled simulator, grouped reductions); then each of
its points is rebuilt as Fig. 2 and Fig. 3 experiments with the reference simulator
(rwp.simulate) and checked by rwp check. Both must agree claim by claim.
"""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from rwp.analyses import get
from rwp.analyses.registry import AnalysisContext
from rwp.claims import check
from rwp.metrics import Band, summarise
from rwp.runs.progress import BarFactory, no_progress
from tests.numpy_sim import simulate
from tests.progress_helpers import RecordingBars

REPO = Path(__file__).resolve().parents[1]
Q21 = [20e6, 32e6]
CONFIG = {
    "x1_0_deg": {"start": 5.0, "stop": 6.0, "step": 1.0},
    "x1_0_rad_extra": [0.12],
    "u_bound": {"start": 10.0, "stop": 20.0, "step": 10.0},
    "include_unbounded": False,
    "f_variant": ["paper"],
    "scaling": ["ref8"],
    "q21": Q21,
    "bands": [{"kind": "relative", "value": 0.02}],
    "claims": [
        "fig2_fastest_settling",
        "fig2_first_order_below_30e6",
        "fig2_overshoot_above_30e6",
        "fig3_ioc_370ms",
        "fig3_comparators_overlap",
        "fig3_ioc_faster",
    ],
    "top": 50,
    "chunk_size": 5,
}


def run_search(tmp_path: Path, config: dict, progress: BarFactory = no_progress):
    (tmp_path / "claims.yaml").write_text((REPO / "experiments" / "claims.yaml").read_text())
    spec = tmp_path / "search.yaml"
    spec.write_text(yaml.safe_dump({"kind": "analysis", "analysis": "search", "title": "t",
                                    "config": config}))  # fmt: skip
    definition = get("search")
    cfg = definition.config_model.model_validate(config)
    return definition.run(
        cfg, AnalysisContext(results_root=tmp_path, spec_path=spec, progress=progress)
    )


BARS = RecordingBars()


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    return run_search(tmp_path_factory.mktemp("search"), CONFIG, BARS)


def test_the_search_without_stages_reports_one_step(small):
    bar = BARS.only()
    assert (bar.total, bar.steps, bar.closed) == (1, [1], True)


def write_sim(res: Path, stem: str, runs, x1_0_deg: float, u_bound: float) -> None:
    rows, trajs = [], []
    for run_id, (law, params, options) in enumerate(runs):
        tr = simulate(law, [[np.radians(x1_0_deg), 0.0]], 1000, params=params, options=options,
                      u_bound=u_bound)  # fmt: skip
        row = {"run_id": run_id, "law": law, "q21": params.get("q21", np.nan)}
        row.update({k: v[0] for k, v in summarise(tr, Band(), Band()).items()})
        rows.append(row)
        trajs.append(pd.DataFrame({"run_id": run_id, "k": np.arange(1000), "x1": tr.x1[0]}))
    (res / stem).mkdir(parents=True)
    pd.DataFrame(rows).to_csv(res / stem / "metrics.csv", index=False, float_format="%.17g")
    pd.concat(trajs).to_csv(res / stem / "trajectories.csv", index=False, float_format="%.17g")


def test_ranked_table_columns_and_order(small):
    ranked = small.tables["ranked"]
    setup_cols = ["setup_x1_0_deg", "setup_u_bound", "setup_f_variant", "setup_scaling",
                  "setup_fig3_q21", "setup_band_kind", "setup_band_value"]  # fmt: skip
    for col in [*setup_cols, "score", "n_claims"]:
        assert col in ranked.columns
    assert len(ranked) == 3 * 2 * 2  # every point of the small grid
    assert ranked["rank"].tolist() == list(range(1, len(ranked) + 1))
    assert (np.diff(ranked["score"].to_numpy()) <= 0).all()
    passes = ranked[[c for c in ranked.columns if c.startswith("pass_")]]
    assert (passes.sum(axis=1).to_numpy() == ranked["score"].to_numpy()).all()
    assert ranked["n_claims"].iloc[0] == passes.shape[1] == small.summary["n_claims"]
    assert small.summary["grid_shape"]["x1_0"] == 3
    assert "search_map" in small.figures and len(small.tables["map"]) == 3 * 2


def test_the_search_map_marks_the_printed_and_the_rank_1_points(small):
    """The map carries a cross at the as-printed point and a star at rank 1, each drawn
    at its grid cell and named with its values in the legend."""
    ax = small.figures["search_map"].axes[0]
    texts = [t.get_text() for t in ax.get_legend().get_texts()]
    rank1 = small.tables["ranked"].iloc[0]
    u = rank1["setup_u_bound"]
    u_text = f"{u:g}" if np.isfinite(u) else "none"
    assert f"rank 1 ({rank1['setup_x1_0_deg']:g} deg, U = {u_text})" in texts
    assert any(t.startswith("as printed (") for t in texts)
    markers = {line.get_marker(): line for line in ax.get_lines() if line.get_marker() != "None"}
    assert set(markers) >= {"x", "*"}
    assert markers["*"].get_ydata()[0] == pytest.approx(rank1["setup_x1_0_deg"])


def test_scores_equal_rwp_check(small, tmp_path):
    ranked = small.tables["ranked"]
    exp, res = tmp_path / "experiments", tmp_path / "results"
    exp.mkdir()
    (exp / "claims.yaml").write_text((REPO / "experiments" / "claims.yaml").read_text())
    stems = {}
    for i, point in ranked.iterrows():
        x1, ub, q = point.setup_x1_0_deg, point.setup_u_bound, point.setup_fig3_q21
        key = (x1, ub)
        if key not in stems:  # one Fig. 2 experiment per (x1(0), U)
            stems[key] = f"fig2_{len(stems)}"
            write_sim(res, stems[key], [("ioc", {"q21": v, "q22": 1.2e6}, {}) for v in Q21],
                      x1, ub)  # fmt: skip
            (exp / f"{stems[key]}.yaml").write_text(
                yaml.safe_dump({"setup": "reading", "figure": {"kind": "fig2"}})
            )
        stem3 = f"fig3_{i}"
        runs = [("ioc", {"q21": q, "q22": 1.2e6}, {}), ("lyapunov", {}, {"scaling": "ref8"}),
                ("idapbc", {}, {"scaling": "ref8"})]  # fmt: skip
        write_sim(res, stem3, runs, x1, ub)
        (exp / f"{stem3}.yaml").write_text(
            yaml.safe_dump({"setup": "reading", "figure": {"kind": "fig3"}})
        )
    df = check(res, exp)
    compared = 0
    for i, point in ranked.iterrows():
        fig2 = stems[(point.setup_x1_0_deg, point.setup_u_bound)]
        for col in [c for c in ranked.columns if c.startswith("pass_")]:
            claim = col.removeprefix("pass_")
            stem = fig2 if claim.startswith("fig2") else f"fig3_{i}"
            verdict = df[(df.claim_id == claim) & (df.experiment == stem)].verdict.iloc[0]
            assert (verdict == "reproduced") == bool(point[col]), (claim, stem, verdict)
            compared += 1
    assert compared == len(ranked) * small.summary["n_claims"]


def test_search_says_when_nothing_reproduces(tmp_path):
    config = {
        **CONFIG,
        "x1_0_deg": {"start": 76.0, "stop": 76.0, "step": 1.0},
        "x1_0_rad_extra": [],
        "u_bound": {"start": 10.0, "stop": 10.0, "step": 1.0},
    }
    out = run_search(tmp_path, config)  # the printed 76 deg with |u| <= 10: the bar falls
    assert out.summary["best_score"] == 0
    assert set(out.summary["claims_never_reproduced"]) == set(out.summary["claims"])
    assert out.summary["statement"].startswith("No grid point of the search reproduces")


def test_config_refuses_unknown_keys():
    model = get("search").config_model
    with pytest.raises(Exception, match="extra"):
        model.model_validate({**CONFIG, "typo": 1})


def test_committed_spec_loads():
    from rwp.spec.load import load_spec

    spec = load_spec(REPO / "experiments" / "search.yaml")
    cfg = spec.parsed_config()
    n_x1 = len(cfg.x1_0_deg.values()) + len(cfg.x1_0_rad_extra)
    assert n_x1 >= 80 and len(cfg.u_bound.values()) >= 19
    assert list(itertools.chain(cfg.f_variant, cfg.scaling)) == [
        "paper",
        "appendix",
        "printed",
        "ref8",
    ]
