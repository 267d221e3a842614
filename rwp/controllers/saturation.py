"""Input saturation |u| <= U on arrays (the scalar rule is :func:`rwp.model.saturate`)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rwp import model
from rwp.jit import python


def saturate(u: ArrayLike, bound: ArrayLike) -> NDArray:
    """Clip ``u`` to ``[-bound, bound]``; ``bound = inf`` means unsaturated.

    Appendix 1 clips the computed control before it enters the plant and stores the clipped
    value, which is what this returns.
    """
    bound = np.asarray(bound, dtype=float)
    if np.any(bound <= 0):
        raise ValueError("saturation bound must be positive (use inf for none)")
    return np.asarray(python(model.saturate)(np.asarray(u, dtype=float), bound), dtype=float)
