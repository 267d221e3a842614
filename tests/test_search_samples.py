"""Time claims in the search compared in whole samples (rwp.analyses.search_samples)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from rwp.analyses.search import FIG2_KEYS, score_claim
from rwp.analyses.search_samples import claim_passes, in_samples, is_time_claim
from rwp.claims.evaluate import load_claims

REPO = Path(__file__).resolve().parents[1]
CLAIMS = {c.id: c for c in load_claims(REPO / "experiments" / "claims.yaml").claims}
TS = 1e-3


def test_edges_of_a_time_claim_pass_and_beyond_fail():
    claim = CLAIMS["fig2_fastest_settling"]  # about 0.4 s, +-10 %: 360 ... 440 samples
    assert is_time_claim(claim)
    got = claim_passes(claim, np.array([0.36, 0.44, 0.359, 0.441, 0.4, np.inf, np.nan]), TS)
    assert got.tolist() == [True, True, False, False, True, False, False]


def test_other_time_claims_at_their_edges():
    ge = CLAIMS["fig2_x2_at_least_500ms"]  # >= 0.5 s - 10 %: 450 samples on
    assert claim_passes(ge, np.array([0.45, 0.449]), TS).tolist() == [True, False]
    diff = CLAIMS["fig3_ioc_110_samples_faster"]  # 0.11 s +- 0.01 s: 100 ... 120 samples
    assert claim_passes(diff, np.array([0.1, 0.12, 0.099, 0.121]), TS).tolist() == [
        True, True, False, False]  # fmt: skip
    c = in_samples(CLAIMS["fig3_ioc_360ms_conclusion"].compare, TS)
    assert (c.value, c.tolerance) == (360.0, 36.0)


def test_non_time_claims_unchanged():
    claim = CLAIMS["fig3_ioc_no_overshoot"]  # overshoot <= 1 %
    assert not is_time_claim(claim)
    assert claim_passes(claim, np.array([1.0, 1.0000001]), TS).tolist() == [True, False]


def test_search_scoring_passes_360_samples_for_400_ms():
    """The search's own scoring path (reduce, then compare): 0.360 s reproduces "about
    400 samples +- 10 %", as do 0.440 s; 0.359 s does not."""
    claim = CLAIMS["fig2_fastest_settling"]
    times = [0.36, 0.44, 0.359]
    frame = pd.DataFrame({
        "law": "ioc", "q21": 20e6, "settling_time_s": times, "fell": False,
        "ix": [0.0, 1.0, 2.0], "ib": 0.0, "if": 0.0, "iband": 0.0,
    })  # fmt: skip
    assert set(FIG2_KEYS) <= set(frame.columns)
    ok, value = score_claim(claim, frame, frame, {}, (3, 1, 1, 1, 1, 1), TS)
    assert ok[:, 0, 0, 0, 0, 0].tolist() == [True, True, False]
    assert np.allclose(value[:, 0, 0, 0, 0, 0], times)
