"""CI check of the published claims: verdicts are data, and a change that flips one fails.

The claims of ``experiments/claims.yaml`` are evaluated on the committed ``results/`` (as
``rwp check`` does, without writing) and compared with ``tests/golden/claims_golden.csv``:
every verdict must be equal and every measured value equal within ``RTOL``/``ATOL``
(booleans and ``inf`` exactly). Regenerate the golden file after an intended change with
one command: ``make golden`` (``rwp check --out results --write-golden
tests/golden/claims_golden.csv``).
"""

from __future__ import annotations

from pathlib import Path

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


def test_golden_file_covers_every_claim():
    if not GOLDEN.is_file():
        pytest.skip("no golden file yet: run `make reproduce`, then `make golden`")
    golden = read_claims_csv(GOLDEN)
    ids = {c.id for c in load_claims(EXPERIMENTS / "claims.yaml").claims}
    assert set(golden["claim_id"]) == ids
    assert set(golden["verdict"]) <= {"reproduced", "not reproduced", "not applicable"}
