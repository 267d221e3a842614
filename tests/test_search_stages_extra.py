"""More of the search's stages (rwp.analyses.search): the map figure's size and text against
the report's conventions (rwp.style) and the tie map beside it, and the identifiability
summary when a single setup is best."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from rwp import style
from rwp.analyses import identifiability as ident
from rwp.analyses import search
from rwp.analyses.registry import AnalysisContext
from rwp.analyses.search_config import Grid, SearchConfig, build_grid
from rwp.analyses.search_region import tie_figure
from rwp.metrics import Band
from rwp.model import Plant
from tests.test_search_stages import CONFIG, FakeSim, _fig_claims
from tests.test_search_stages_identify import IDENT


def _grid() -> Grid:
    return Grid(np.array([10.0, 20.0, 76.0]), np.array([10.0, 20.0, math.inf]), ("paper",),
                ("printed",), np.array([32e6]), (Band("relative", 0.02),))  # fmt: skip


def test_the_search_map_is_drawn_as_the_tie_map_and_fits_the_report_column():
    grid = _grid()
    best = np.zeros((3, 3))
    fig = search._map_figure(grid, best, 3, Plant(), 6, 1)
    tie = np.zeros(grid.shape, bool)
    tie[0, 1] = True
    joint = {"best_setup": {"setup_u_bound": 20.0, "setup_x1_0_deg": 10.0}, "n_ties": 1}
    ties = tie_figure(grid, tie, Plant(), joint, 6)
    assert tuple(fig.get_size_inches()) == tuple(ties.get_size_inches())
    assert fig.get_size_inches()[0] <= style.MAX_WIDTH_INCHES
    legend = fig.axes[0].get_legend()
    assert legend.get_texts() and {t.get_fontsize() for t in legend.get_texts()} == {
        style.TEXT_PT}  # fmt: skip


def test_a_single_best_setup_is_the_whole_tie_set(monkeypatch, tmp_path):
    """One point above all others: the tie set is that point, at the printed a."""
    monkeypatch.setattr(search, "simulate", FakeSim())
    monkeypatch.setattr(ident, "run_stages", lambda icfg, a0, b0, main, memo: ([main], []))

    def measure_set(cfg, icfg, frames, score_cells, groups, a0, b0, claims, rescore):
        return type("Set", (), {"refined": frames[0].iloc[:1].assign(stage="refine"),
                                "cells": pd.DataFrame(), "document": {}})()  # fmt: skip

    monkeypatch.setattr(search, "measure_set", measure_set)
    cfg = SearchConfig.model_validate({**CONFIG, "identifiability": IDENT})
    grid = build_grid(cfg)
    score = np.zeros(grid.shape, int)
    score[1, 0, 0, 1, 1, 0] = 3
    ctx = AnalysisContext(results_root=tmp_path, spec_path=tmp_path / "search.yaml")
    more = search.identify(cfg, _fig_claims()[:5], ctx, grid, score, np.zeros(grid.shape))
    s = more["summary"]
    assert (s["best_score"], s["best_score_printed_a"]) == (3, 3)
    assert (s["n_tie_points"], s["n_tie_points_printed_a"]) == (1, 1)
    tie = more["tables"]["tie_points"].iloc[0]
    assert (tie["x1_0_deg"], tie["U"], tie["scaling"]) == (6.0, 10.0, "ref8")
    assert tie["q21"] == pytest.approx(32e6)
