"""The comparators of Section 4.2: the Lyapunov law eq. (34) and the IDA-PBC law eq. (35).

Both are printed with the factor ``1/(Ts b)``; ref. [8] (and the continuous design they come
from) uses ``1/b``. The option ``scaling`` selects ``"printed"`` (``1/(Ts b)``) or
``"ref8"`` (``1/b``).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from rwp.controllers.registry import ControllerDef, Params, register

SCALINGS = ("printed", "ref8")


#: Gain factor of Eqs. (34)-(35) per scaling: as printed ``1/(Ts b)``, or ref. [8]'s ``1/b``.
_SCALE = {
    "printed": lambda model: 1.0 / (model["Ts"] * model["b"]),
    "ref8": lambda model: 1.0 / model["b"],
}


def _scale(model: Params, scaling: str) -> NDArray:
    try:
        return _SCALE[scaling](model)
    except KeyError:
        raise ValueError(f"unknown scaling {scaling!r}; expected one of {SCALINGS}") from None


def lyapunov_law(x1: NDArray, x2: NDArray, p: Params, model: Params, scaling: str) -> NDArray:
    """Eq. (34): ``u = (1/(Ts b)) (k1 x1 + k2 x2 + 2 a sin x1)`` (``1/b`` with ``ref8``)."""
    return _scale(model, scaling) * (p["k1"] * x1 + p["k2"] * x2 + 2.0 * model["a"] * np.sin(x1))


def idapbc_law(x1: NDArray, x2: NDArray, p: Params, model: Params, scaling: str) -> NDArray:
    """Eq. (35): ``u = (1/(Ts b)) (-j1 alpha x1 + r2 x2 + a sin x1)`` (``1/b`` with ``ref8``).

    The paper numbers this equation "(30)" where it is printed; it is cited as (35).
    """
    return _scale(model, scaling) * (
        -p["j1"] * p["alpha"] * x1 + p["r2"] * x2 + model["a"] * np.sin(x1)
    )


LYAPUNOV = register(
    ControllerDef(
        name="lyapunov",
        law=lyapunov_law,
        defaults={"k1": 3500.0, "k2": 135.0},
        options={"scaling": SCALINGS},
        equation="Eq. (34)",
        description="Lyapunov-based control of ref. [8]",
    )
)

IDAPBC = register(
    ControllerDef(
        name="idapbc",
        law=idapbc_law,
        defaults={"j1": -1.0, "alpha": 3500.0, "r2": 135.0},
        options={"scaling": SCALINGS},
        equation="Eq. (35)",
        description="IDA-PBC of ref. [14]",
    )
)
