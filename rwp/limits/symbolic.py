"""The model's scalar equations (:mod:`rwp.model`) evaluated on numbers or CasADi symbols.

The time-optimal NLPs and the MPC are built from the same functions the simulators run:
:func:`rwp.jit.python` gives back each equation's Python source (plain arithmetic and
``np.sin``), and ``np.sin`` of a CasADi ``SX``/``MX`` dispatches to the symbol's own
``sin``, so the graph is eq. (4) itself rather than a second transcription of it.
"""

from __future__ import annotations

import warnings
from typing import Any

from rwp import model
from rwp.jit import python

#: The step of each model the limits are posed on: eq. (4), or eq. (4) linearised at the
#: origin (the small-angle limit).
STEPS = {"euler": model.euler_step, "linearised": model.linear_step}


def step(kind: str, x1: Any, x2: Any, u: Any, ts: float, a: float, b: float) -> tuple[Any, Any]:
    """``x(k+1)`` of the model ``kind`` (a key of :data:`STEPS`) on numbers, arrays or symbols.

    ``Ts a`` and ``Ts b`` are formed here once, as the simulators form them.
    """
    fn = python(STEPS[kind])
    with warnings.catch_warnings():
        # CasADi announces (once) that numpy functions on its symbols follow the input type;
        # that is the behaviour relied on here.
        warnings.simplefilter("ignore", FutureWarning)
        return fn(x1, x2, u, ts, ts * a, ts * b)
