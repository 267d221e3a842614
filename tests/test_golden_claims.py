"""CI check of the published claims: verdicts are data, and a change that flips one fails.

The claims of ``experiments/claims.yaml`` are compared with ``tests/golden/claims_golden.csv``
twice: evaluated on the committed ``results/`` (as ``rwp check`` does, without writing), and
on results computed afresh from the committed specs into a temporary folder (as
``rwp reproduce --force`` does, no cache). Every verdict must be equal and every measured
value equal within the tolerances of :mod:`rwp.claims.tolerances` (booleans and ``inf``
exactly), the ones the claims gate ``rwp check`` uses. Regenerate the golden
file after an intended change with one command: ``make golden`` (``rwp check --out results
--update-expected``).
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest

from rwp.claims import golden_differences, load_claims, read_claims_csv
from rwp.claims.gate import evaluate_replication
from rwp.claims.tolerances import ATOL, RTOL, fresh_differences
from rwp.replication import replication_specs

REPO = Path(__file__).resolve().parents[1]
RESULTS = REPO / "results"
EXPERIMENTS = REPO / "experiments"
GOLDEN = REPO / "tests" / "golden" / "claims_golden.csv"


def test_claims_equal_golden_file():
    if not (RESULTS / "claims.csv").is_file():
        pytest.skip("no committed results/: run `make reproduce`, then `make golden`")
    assert GOLDEN.is_file(), "results/ is committed but the golden file is not: run `make golden`"
    table = evaluate_replication(RESULTS, EXPERIMENTS)
    differences = golden_differences(table, read_claims_csv(GOLDEN), rtol=RTOL, atol=ATOL)
    assert not differences, (
        "claims differ from tests/golden/claims_golden.csv (if intended, run `make golden`):\n"
        + "\n".join(differences)
    )


@pytest.fixture(scope="module")
def fresh_claims(tmp_path_factory) -> pd.DataFrame:
    """Every committed spec run afresh (no cache), then the claims evaluated on it."""
    from rwp.cli import default_jobs
    from rwp.runs.runner import run_specs

    out = tmp_path_factory.mktemp("fresh_results")
    run_specs(replication_specs(EXPERIMENTS), out, force=True, jobs=default_jobs())
    return evaluate_replication(out, EXPERIMENTS)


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
