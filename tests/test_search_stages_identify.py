"""The identifiability stages of the search (rwp.analyses.search.identify) on the made-up
simulator of tests/test_search_stages.py: which f variants the stages keep, how a stage's
cells are scored (one block of points per cell, its own plant and bound, the fall rule
varied on request, which observables each point misses), how one setup is re-scored with
the IOC's gains rescaled, and what is kept at the printed a.

The identified set's own measurement (rwp.analyses.identified_set.measure_set) is replaced
here by a stand-in that keeps the two scorers it is given and returns refined points of its
own choosing: it is tested in tests/test_identified_set.py.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest

from rwp.analyses import identifiability as ident
from rwp.analyses import search
from rwp.analyses.registry import AnalysisContext
from rwp.analyses.search_config import build_grid
from tests.progress_helpers import RecordingBars
from tests.test_search_stages import CONFIG, FakeSim, _fig_claims, _run, claim, select, world

IDENT = {
    "b": [2.16], "a": [39.2], "extend": 1, "refine": False,
    "x1_0_deg": {"start": 5.0, "stop": 7.0, "step": 1.0},
    "b_times_u": {"start": 10.8, "stop": 21.6, "step": 10.8},
    "domain_x1_0_deg": {"start": 170.0, "stop": 179.0, "step": 9.0},
}  # fmt: skip
GROUPS = [["f2_fast", "f3_ioc"], ["f2_over"], ["f3_lyap"], ["f3_pair"], ["f2_tight"]]
#: Refined points the stand-in adds: one cell at the printed a off the coarse axes (6.5
#: deg) and one at another a, in one frame.
REFINED = [(6.5, 78.4, 1.08, 10.0), (6.0, 39.2, 1.08, 10.0)]


def _claims():
    """The claims of tests/test_search_stages.py and one that only eq. (6) can meet (its
    fastest time within 5 ms of 337 ms: Appendix 1's f adds 40 ms)."""
    tight = claim("f2_tight", "fig2", select("settling_time_s", {"law": "ioc"}, "min"),
                  {"op": "approx", "value": 0.337, "abs": 0.005}, unit="s")  # fmt: skip
    return [*_fig_claims(), tight]


def scores(cfg, X, U, b, a, fv, sv, Q, B, fall=None, q_scale=1.0):
    """Observables reproduced, the missed groups (bit i: group i of :data:`GROUPS`) and the
    fit at setups given elementwise, from the closed forms."""
    w = world(cfg, X, U, b, a, fv, sv, Q, B, fall, q_scale)
    fast = w["_fast_ms"]
    w["f2_tight"] = (np.abs(fast - 337) <= 5) & w["f2_over"] | False
    w["f2_tight"] = (np.abs(fast - 337) <= 5) & ~(np.asarray(X) > (fall or cfg.fall_limit_deg))
    ok = [np.logical_and.reduce([w[c] for c in g]) for g in GROUPS]
    score = sum(o.astype(int) for o in ok)
    missed = sum(np.where(o, 0, 1 << i) for i, o in enumerate(ok))
    fits = [*w["_fits"], np.minimum(np.abs(fast - 337) / 5, 10)]
    return score, missed, np.mean(fits, axis=0), w


class StandIn:
    """In place of measure_set: keeps the scorers, scores :data:`REFINED`."""

    def __init__(self) -> None:
        self.got: dict = {}

    def __call__(self, cfg, icfg, frames, score_cells, groups, a0, b0, claims, rescore):
        self.got = {"score_cells": score_cells, "rescore": rescore, "groups": groups,
                    "frames": list(frames)}  # fmt: skip
        refined = score_cells(list(REFINED)).assign(stage="refine")
        return SimpleNamespace(refined=refined, cells=pd.DataFrame({"cell": [1, 2]}),
                               document={"measured": True})  # fmt: skip


@pytest.fixture(scope="module")
def staged(tmp_path_factory):
    bars, stand_in = RecordingBars(), StandIn()
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(search, "simulate", FakeSim())
        mp.setattr(search, "measure_set", stand_in)
        config = {**CONFIG, "observables": [["f2_fast", "f3_ioc"]], "identifiability": IDENT}
        cfg, out = _run(tmp_path_factory.mktemp("staged"), config, _claims(), bars)
    return SimpleNamespace(cfg=cfg, out=out, bars=bars, got=stand_in.got, grid=build_grid(cfg))


@pytest.fixture
def fake(monkeypatch) -> FakeSim:
    sim = FakeSim()
    monkeypatch.setattr(search, "simulate", sim)
    return sim


def test_the_search_with_stages_reports_three_steps(staged):
    bar = staged.bars.only()
    assert (bar.total, bar.steps, bar.closed) == (3, [1, 1, 1], True)


def test_the_stages_keep_the_f_variants_that_reach_the_main_grids_best(staged):
    s = staged.out.summary["identifiability"]
    cfg, grid = staged.cfg, staged.grid
    X, U, F, S, Q, B = np.meshgrid(grid.x1_0_deg, grid.u_bound, np.arange(2), np.arange(2),
                                   grid.q21, np.arange(2), indexing="ij")  # fmt: skip
    score, _, _, _ = scores(cfg, X, U, cfg.plant.b, cfg.plant.a, np.array(grid.f_variant)[F],
                            np.array(grid.scaling)[S], Q, B)  # fmt: skip
    best = {v: int(score[:, :, i].max()) for i, v in enumerate(grid.f_variant)}
    assert best["paper"] > best["appendix"] > int(score[:, :, 0].min())
    assert s["f_variant_best_scores"] == best
    assert s["stage_f_variants"] == ["paper"]
    assert set(staged.out.tables["tie_points"]["f_variant"]) == {"paper"}
    assert staged.got["groups"] == GROUPS  # not the claim the main grid could not score


def test_the_stages_count_the_observables_the_main_grid_counts(staged):
    """A claim the runs cannot measure (no such column) is left out of every stage's
    score and of the number of observables it is out of."""
    s = staged.out.summary
    assert list(s["claims_not_scored"]) == ["f3_gone"]
    assert s["identifiability"]["n_observables"] == s["n_observables"] == len(GROUPS)
    assert (staged.out.tables["profiles"]["max_score"] == len(GROUPS)).all()


def test_a_stages_cells_are_scored_a_block_per_cell(staged, fake):
    score_cells, cfg = staged.got["score_cells"], staged.cfg
    cells = [(5.0, 78.4, 1.08, 10.0), (6.0, 39.2, 2.16, 5.0), (7.0, 156.8, 0.54, math.inf),
             (6.0, 78.4, 1.08, 20.0)]  # fmt: skip
    frame = score_cells(list(cells))
    block = 1 * 2 * 2 * 2  # the kept f variant, the scalings, the q21 values, the bands
    assert len(frame) == block * len(cells)
    cell_of = np.repeat(np.arange(len(cells)), block)
    for j, name in enumerate(("x1_0_deg", "a", "b", "U")):
        assert frame[name].tolist() == [cells[i][j] for i in cell_of]
    assert np.allclose(frame["b_times_U"], frame["b"] * frame["U"])
    assert set(frame["f_variant"]) == {"paper"}
    bands = np.where(frame["band"] == "relative 0.02", 0, 1)
    score, missed, fit, _ = scores(cfg, frame["x1_0_deg"].to_numpy(), frame["U"].to_numpy(),
                                   frame["b"].to_numpy(), frame["a"].to_numpy(),
                                   frame["f_variant"].to_numpy(), frame["scaling"].to_numpy(),
                                   frame["q21"].to_numpy(), bands)  # fmt: skip
    assert frame["score"].tolist() == score.tolist()
    assert frame["missed"].tolist() == missed.tolist()
    assert np.allclose(frame["fit"], fit)
    assert len(set(score.tolist())) > 2 and len(set(missed.tolist())) > 2
    # another fall rule: the run at 6 deg falls at 5.5 deg, not under the config's 6.5
    other = score_cells(list(cells), 5.5)
    score55, missed55, _, _ = scores(cfg, frame["x1_0_deg"].to_numpy(), frame["U"].to_numpy(),
                                     frame["b"].to_numpy(), frame["a"].to_numpy(),
                                     frame["f_variant"].to_numpy(),
                                     frame["scaling"].to_numpy(), frame["q21"].to_numpy(),
                                     bands, fall=5.5)  # fmt: skip
    assert other["score"].tolist() == score55.tolist()
    assert other["missed"].tolist() == missed55.tolist()
    assert (other["score"] < frame["score"]).any()
    limits = sorted({c["fall_limit"] for c in fake.calls if c["output"] == "metrics"})
    assert limits == pytest.approx([math.radians(5.5), math.radians(6.5)])


def test_one_setup_is_rescored_with_the_iocs_gains_rescaled(staged, fake):
    rescore, cfg = staged.got["rescore"], staged.cfg
    point = pd.Series({"x1_0_deg": 5.0, "U": 10.0, "a": 78.4, "b": 1.08, "q21": 32e6,
                       "f_variant": "paper", "scaling": "ref8", "band": "absolute 0.01"})
    for q_scale in (1.0, 0.5):
        got, values = rescore(point, q_scale)
        score, _, _, w = scores(cfg, 5.0, 10.0, 1.08, 78.4, "paper", "ref8", 32e6, 1,
                                q_scale=q_scale)  # fmt: skip
        assert got == int(score)
        assert set(values) == {"f2_fast", "f2_over", "f3_ioc", "f3_lyap", "f3_pair", "f2_tight"}
        for cid in ("f3_ioc", "f3_lyap", "f3_pair"):
            assert values[cid] == pytest.approx(float(w["_values"][cid])), (cid, q_scale)
    assert rescore(point, 0.5)[1]["f3_ioc"] != rescore(point, 1.0)[1]["f3_ioc"]
    runs = [c for c in fake.calls if c["law"] == "ioc"]
    assert {float(q) for c in runs for q in c["params"]["q21"]} == {20e6, 32e6, 10e6, 16e6}
    assert all(c["runs"] == 2 and c["option"] == "paper" for c in runs)


def test_the_tables_at_the_printed_a_keep_only_its_points(staged):
    out, a0 = staged.out, staged.cfg.plant.a
    free = out.tables["profiles"]
    printed = out.tables["profiles_printed_a"]
    assert set(free[free["parameter"] == "a"]["value"]) > {a0}
    assert set(printed[printed["parameter"] == "a"]["value"]) == {a0}
    # the refined point at the printed a off the coarse axes is there, the other a's is not
    x1 = printed[printed["parameter"] == "x1_0_deg"]["value"]
    assert 6.5 in set(x1)
    assert "a" in set(out.tables["identifiability"]["parameter"])
    assert "a" not in set(out.tables["identifiability_printed_a"]["parameter"])
    assert set(out.tables["identifiability_printed_a"]["parameter"]) >= {"x1_0_deg", "U", "b"}
    s = out.summary["identifiability"]
    ties = out.tables["tie_points"]
    assert s["best_score"] == int(ties["score"].max()) == int(free["best_score"].max())
    assert s["best_score_printed_a"] == int(printed["best_score"].max())
    assert s["n_tie_points"] == len(ties) and s["n_observables"] == len(GROUPS)
    assert out.tables["identified_cells"]["cell"].tolist() == [1, 2]
    assert out.documents["identified_set"] == {"measured": True}
    assert out.documents["best_guess"]["found_after_the_fact"] is True
    assert f"({s['best_score']} of {len(GROUPS)} observables)" in out.captions["identifiability"]
    assert f"(best score {s['best_score_printed_a']} of" in out.captions[
        "identifiability_printed_a"]  # fmt: skip
    stages = {r["stage"] for r in s["stages"]}
    assert {"domain", "a=78.4 b=2.16", "a=39.2 b=1.08"} <= stages
    assert s["n_points_scored"] > len(ties)


def test_the_stages_without_a_progress_bar(staged, fake, monkeypatch, tmp_path):
    """identify on its own (no advance): the stages reduced to the main grid."""
    cfg, grid = staged.cfg, staged.grid
    monkeypatch.setattr(ident, "run_stages", lambda icfg, a0, b0, main, memo: ([main], []))
    monkeypatch.setattr(search, "measure_set", StandIn())
    ctx = AnalysisContext(results_root=tmp_path, spec_path=tmp_path / "search.yaml")
    scored = search.score_points(cfg, grid, _claims(), ctx)
    score = scored.score_claims  # any score of the grid's shape
    more = search.identify(cfg, _claims(), ctx, grid, score, scored.fit)
    assert more["summary"]["best_score"] == int(score.max())
    assert more["summary"]["stages"] == []
