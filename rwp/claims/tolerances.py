"""How close measured values must stay to the expected claims file to count as unchanged.

Shared by the claims gate (``rwp check``, :mod:`rwp.claims.gate`) and the golden-file tests.
Verdicts are compared exactly; measured values within a relative and an absolute tolerance
(booleans and ``inf`` exactly), see :func:`rwp.claims.golden_differences`.
"""

from __future__ import annotations

import pandas as pd

from rwp.claims.expected import golden_differences

#: Values recomputed from the committed CSVs (written with "%.10g") agree to the last printed
#: digit; the tolerance only absorbs platform rounding.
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


def rtol_for(claim_id: str) -> float:
    """The relative tolerance of a claim's measured value: :data:`CHAOTIC_RTOL` or
    :data:`FRESH_RTOL`."""
    return CHAOTIC_RTOL.get(claim_id, FRESH_RTOL)


def fresh_differences(table: pd.DataFrame, golden: pd.DataFrame) -> list[str]:
    """:func:`~rwp.claims.golden_differences` with each claim's :func:`rtol_for` and
    :data:`FRESH_ATOL`: one line per difference, sorted."""
    out: list[str] = []
    for rtol in sorted({FRESH_RTOL, *CHAOTIC_RTOL.values()}):
        now = table[table["claim_id"].map(rtol_for) == rtol]
        then = golden[golden["claim_id"].map(rtol_for) == rtol]
        out += golden_differences(now, then, rtol=rtol, atol=FRESH_ATOL)
    return sorted(out)
