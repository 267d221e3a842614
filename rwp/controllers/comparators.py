"""The comparators of Section 4.2: the Lyapunov law eq. (34) and the IDA-PBC law eq. (35).

Both are printed with the factor ``1/(Ts b)``; ref. [8] (and the continuous design they come
from) uses ``1/b``. The option ``scaling`` selects ``"printed"`` (``1/(Ts b)``) or
``"ref8"`` (``1/b``).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from numpy.typing import NDArray

from rwp import paper
from rwp.controllers.registry import ControllerDef, Law, Params, Prepare, register
from rwp.jit import scalar

SCALINGS = ("printed", "ref8")


#: Gain factor of Eqs. (34)-(35) per scaling: as printed ``1/(Ts b)``, or ref. [8]'s ``1/b``.
_SCALE = {
    "printed": lambda model: 1.0 / (model["Ts"] * model["b"]),
    "ref8": lambda model: 1.0 / model["b"],
}


def _scale(model: Params, scaling: str) -> NDArray:
    try:
        return np.asarray(_SCALE[scaling](model), dtype=float)
    except KeyError:
        raise ValueError(f"unknown scaling {scaling!r}; expected one of {SCALINGS}") from None


@scalar
def lyapunov34(x1, x2, p):
    """Eq. (34): ``u = s (k1 x1 + k2 x2 + 2 a sin x1)``; ``p = (s, k1, k2, a)``."""
    return p[0] * (p[1] * x1 + p[2] * x2 + 2.0 * p[3] * np.sin(x1))


@scalar
def idapbc35(x1, x2, p):
    """Eq. (35): ``u = s (-j1 alpha x1 + r2 x2 + a sin x1)``; ``p = (s, -j1 alpha, r2, a)``.

    The paper numbers this equation "(30)" where it is printed; it is cited as (35).
    """
    return p[0] * (p[1] * x1 + p[2] * x2 + p[3] * np.sin(x1))


def lyapunov_prepare(p: Params, model: Params, scaling: str = "printed") -> tuple[NDArray, ...]:
    """``P`` of :func:`lyapunov34`: ``s = 1/(Ts b)`` (printed) or ``1/b`` (ref. [8])."""
    return _scale(model, scaling), p["k1"], p["k2"], model["a"]


def idapbc_prepare(p: Params, model: Params, scaling: str = "printed") -> tuple[NDArray, ...]:
    """``P`` of :func:`idapbc35`."""
    return _scale(model, scaling), -p["j1"] * p["alpha"], p["r2"], model["a"]


def lyapunov_law(x1: NDArray, x2: NDArray, p: Params, model: Params, scaling: str) -> NDArray:
    """Eq. (34) on arrays (see :func:`lyapunov34`)."""
    return LYAPUNOV.law(x1, x2, p, model, scaling=scaling)


def idapbc_law(x1: NDArray, x2: NDArray, p: Params, model: Params, scaling: str) -> NDArray:
    """Eq. (35) on arrays (see :func:`idapbc35`)."""
    return IDAPBC.law(x1, x2, p, model, scaling=scaling)


def _comparator(
    name: str, kernel: Law, prepare: Prepare, gains: Mapping[str, float],
    units: dict[str, str], equation: str, description: str,
) -> ControllerDef:
    """Register a comparator: its gains as defaults and the shared option ``scaling``."""
    return register(ControllerDef(
        name=name, kernel=kernel, prepare=prepare, defaults=dict(gains), units=units,
        options={"scaling": SCALINGS}, equation=equation, description=description,
    ))  # fmt: skip


LYAPUNOV = _comparator(
    "lyapunov", lyapunov34, lyapunov_prepare, paper.LYAPUNOV_GAINS,
    {"k1": "rad/s^2 per rad", "k2": "rad/s^2 per rad/s"},
    "Eq. (34)", "Lyapunov-based control of ref. [8]",
)  # fmt: skip
IDAPBC = _comparator(
    "idapbc", idapbc35, idapbc_prepare, paper.IDAPBC_GAINS,
    {"j1": "1", "alpha": "rad/s^2 per rad", "r2": "rad/s^2 per rad/s"},
    "Eq. (35)", "IDA-PBC of ref. [14]",
)  # fmt: skip
