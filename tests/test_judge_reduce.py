"""rwp.claims.reduce: the size of the edge slack, stated in the module (EDGE_RTOL)."""

from __future__ import annotations

import pytest

from rwp.claims.reduce import edge_slack, passes
from rwp.claims.schema import Comparison


@pytest.mark.parametrize(
    "value, abs_, scale",
    [(0.4, 0.04, 0.4), (0.01, 0.5, 0.5)],  # the larger of |value| and the tolerance
)
def test_the_edge_slack_is_1e_9_of_the_larger_of_value_and_tolerance(value, abs_, scale):
    """Rounding past an edge passes: half the slack beyond it does, one and a half do not."""
    comparison = Comparison(op="le", value=value, abs=abs_)
    assert edge_slack(comparison) == pytest.approx(1e-9 * scale, rel=1e-12)
    edge = value + abs_
    assert passes([edge + 0.5e-9 * scale, edge + 1.5e-9 * scale], comparison).tolist() == [
        True, False,
    ]  # fmt: skip
