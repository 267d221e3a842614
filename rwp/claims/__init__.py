"""Published claims as data (``experiments/claims.yaml``), their evaluation (``rwp check``)
and the register of deviations between the paper's parts (``experiments/deviations.yaml``)."""

from rwp.claims.evaluate import (
    COLUMNS,
    VERDICTS,
    ClaimsError,
    check,
    load_claims,
    read_claims_csv,
    write_golden,
)
from rwp.claims.expected import golden_differences

__all__ = [
    "COLUMNS",
    "VERDICTS",
    "ClaimsError",
    "check",
    "golden_differences",
    "load_claims",
    "read_claims_csv",
    "write_golden",
]
