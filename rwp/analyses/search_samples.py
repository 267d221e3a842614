"""Time claims compared in whole samples, as the search scores them.

A settling time is a whole number of samples ``k`` (``settling_time_s = k Ts``), so a
claim on a time in seconds (``unit: s``: "about 400 samples, i.e., 400 ms" +- 10 %) is a
statement about ``k``. Compared in floating-point seconds the edges are lost to rounding:
``|0.36 - 0.4| = 0.040000000000000036 > 0.04`` rejects 360 samples for "400 +- 40
samples". Here the measured time becomes ``rint(t / Ts)`` samples and the published value
and its tolerance become samples too (``value / Ts`` and ``tolerance / Ts``, rounded to
:data:`DECIMALS` places, which removes the rounding of the division and nothing else), so
that a value exactly at a tolerance edge passes, as ``<=`` says.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rwp.claims.reduce import passes
from rwp.claims.schema import Claim, Comparison

#: Places kept of ``value / Ts`` and ``tolerance / Ts`` (in samples): enough for any
#: tolerance the claims print (1 ms at Ts = 1 ms is 1 sample), far coarser than rounding.
DECIMALS = 6
#: The unit of a claim measured in seconds.
SECONDS = "s"


def is_time_claim(claim: Claim) -> bool:
    """A numeric claim on a time in seconds (compared in whole samples)."""
    return claim.unit == SECONDS and not isinstance(claim.compare.value, bool)


def in_samples(comparison: Comparison, Ts: float) -> Comparison:
    """The comparison with its value and tolerance in samples (``/ Ts``, rounded)."""
    return Comparison(
        op=comparison.op,
        value=round(float(comparison.value) / Ts, DECIMALS),
        abs=round(comparison.tolerance / Ts, DECIMALS),
        rel=0.0,
        require_finite=comparison.require_finite,
    )


def claim_passes(claim: Claim, values: ArrayLike, Ts: float) -> NDArray:
    """Whether each measured value meets the claim: a time claim in whole samples
    (``rint(t / Ts)`` against the value and tolerance in samples), any other as
    :func:`rwp.claims.reduce.passes`. ``inf`` (did not settle) and NaN keep their meaning."""
    if not is_time_claim(claim):
        return passes(values, claim.compare)
    v = np.asarray(values, dtype=float)
    with np.errstate(invalid="ignore", divide="ignore"):
        k = np.where(np.isfinite(v), np.rint(v / Ts), v)
    return passes(k, in_samples(claim.compare, Ts))
