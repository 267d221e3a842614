"""CI check of the published claims: verdicts are data, and a change that flips one fails.

The claims of ``experiments/claims.yaml`` are compared with ``tests/golden/claims_golden.csv``
twice: evaluated on the committed ``results/`` (as ``rwp check`` does, without writing), and
on results computed afresh from the committed specs into a temporary folder (as
``rwp reproduce --force`` does, no cache). Every verdict must be equal and every measured
value equal within a stated tolerance (booleans and ``inf`` exactly). Regenerate the golden
file after an intended change with one command: ``make golden`` (``rwp check --out results
--write-golden tests/golden/claims_golden.csv``).
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest

from rwp.claims import golden_differences, load_claims, read_claims_csv
from rwp.claims.evaluate import discover_specs, evaluate

REPO = Path(__file__).resolve().parents[1]
RESULTS = REPO / "results"
EXPERIMENTS = REPO / "experiments"
GOLDEN = REPO / "tests" / "golden" / "claims_golden.csv"
#: Measured values are recomputed from the committed CSVs (written with "%.10g"), so they
#: agree to the last printed digit; the tolerance only absorbs platform rounding.
RTOL = 1e-6
ATOL = 1e-9

#: Fresh runs: values are computed again, so they may differ from the golden file by
#: floating-point rounding (another CPU's ``sin``, another summation order) as well as by the
#: golden file's "%.10g". Nudging every initial state by 1e-15 (a few ulps) moves the smooth
#: claims (settling times, overshoots, Lemma 2/3 and inequality (12) values) by at most
#: 1e-9 relative, so 1e-6 admits rounding with a wide margin, while the smallest real change
#: (one sample of settling time, 1 ms of ~0.4 s; one step of a Lemma 2 fraction, 1/999) is
#: 1e-3 relative or more. ``FRESH_ATOL`` covers values that are zero (no overshoot).
FRESH_RTOL = 1e-6
FRESH_ATOL = 1e-9
#: Claims whose measured value is chaotic where the loop chatters at the bound: the high-gain
#: comparators (1/(Ts b) scaling) switch between +-U from sample to sample, and which sample
#: switches hangs on the last bits of the state. The same 1e-15 nudge moves the overlap of the
#: Lyapunov and IDA-PBC curves (a difference of two chattering signals) by up to 3e-4
#: relative (2 % for a 1e-13 nudge) and the final wheel speed of the |u| <= 85 reading (a sum
#: of the chattering input) by 3e-3. These values are compared at 5 % (verdicts exactly): that
#: admits rounding, and still catches a changed law or setup, which moves them by O(1).
CHAOTIC_RTOL = {"fig3_comparators_overlap": 0.05, "wheel_speed_to_zero": 0.05}


def test_claims_equal_golden_file():
    if not (RESULTS / "claims.csv").is_file():
        pytest.skip("no committed results/: run `make reproduce`, then `make golden`")
    assert GOLDEN.is_file(), "results/ is committed but the golden file is not: run `make golden`"
    claims = load_claims(EXPERIMENTS / "claims.yaml")
    table = evaluate(claims, discover_specs(EXPERIMENTS), RESULTS)
    differences = golden_differences(table, read_claims_csv(GOLDEN), rtol=RTOL, atol=ATOL)
    assert not differences, (
        "claims differ from tests/golden/claims_golden.csv (if intended, run `make golden`):\n"
        + "\n".join(differences)
    )


def fresh_differences(table: pd.DataFrame, golden: pd.DataFrame) -> list[str]:
    """:func:`golden_differences` at :data:`FRESH_RTOL`, or per claim :data:`CHAOTIC_RTOL`."""

    def rtol_of(frame: pd.DataFrame) -> pd.Series:
        return frame["claim_id"].map(lambda c: CHAOTIC_RTOL.get(c, FRESH_RTOL))

    out = []
    for rtol in sorted({FRESH_RTOL, *CHAOTIC_RTOL.values()}):
        now, then = table[rtol_of(table) == rtol], golden[rtol_of(golden) == rtol]
        out += golden_differences(now, then, rtol=rtol, atol=FRESH_ATOL)
    return sorted(out)


@pytest.fixture(scope="module")
def fresh_claims(tmp_path_factory) -> pd.DataFrame:
    """Every committed spec run afresh (no cache), then the claims evaluated on it."""
    from rwp.cli import default_jobs, experiment_specs
    from rwp.runs.runner import run_specs

    out = tmp_path_factory.mktemp("fresh_results")
    run_specs(experiment_specs(EXPERIMENTS), out, force=True, jobs=default_jobs())
    return evaluate(load_claims(EXPERIMENTS / "claims.yaml"), discover_specs(EXPERIMENTS), out)


@pytest.mark.slow
def test_fresh_run_of_committed_specs_equals_golden_file(fresh_claims):
    assert GOLDEN.is_file(), "no golden file: run `make reproduce`, then `make golden`"
    golden = read_claims_csv(GOLDEN)
    differences = fresh_differences(fresh_claims, golden)
    assert not differences, (
        "claims of a fresh run differ from tests/golden/claims_golden.csv "
        "(if intended, run `make reproduce` then `make golden`):\n" + "\n".join(differences)
    )


def test_fresh_comparison_catches_a_flipped_verdict_and_a_moved_value():
    if not GOLDEN.is_file():
        pytest.skip("no golden file yet: run `make reproduce`, then `make golden`")
    golden = read_claims_csv(GOLDEN)
    assert fresh_differences(golden, golden) == []
    flipped = golden.copy()
    i = flipped.index[flipped.verdict == "reproduced"][0]
    flipped.loc[i, "verdict"] = "not reproduced"
    assert len(fresh_differences(flipped, golden)) == 1
    for claim_id, factor in (("fig3_ioc_370ms", 1.001), ("fig3_comparators_overlap", 1.2)):
        moved = golden.copy()
        rows = moved.index[
            (moved.claim_id == claim_id)
            & moved.measured.map(lambda v: isinstance(v, float) and 0 < abs(v) < float("inf"))
        ]
        assert len(rows), claim_id
        moved.loc[rows[0], "measured"] = golden.loc[rows[0], "measured"] * factor
        assert any("measured" in d for d in fresh_differences(moved, golden)), claim_id


def test_golden_file_covers_every_claim():
    if not GOLDEN.is_file():
        pytest.skip("no golden file yet: run `make reproduce`, then `make golden`")
    golden = read_claims_csv(GOLDEN)
    ids = {c.id for c in load_claims(EXPERIMENTS / "claims.yaml").claims}
    assert set(golden["claim_id"]) == ids
    assert set(golden["verdict"]) <= {"reproduced", "not reproduced", "not applicable"}
