"""Every registered law written as ``u = G1 x1 + G2 x2 + G3 sin(x1)`` with per-run gains.

The fast simulator (``rwp.fast``) evaluates this one form for every law, so each law needs a
``gains(p, model, **options) -> (G1, G2, G3)`` entry here; ``p`` is the law's resolved (and
prepared) parameter dict and ``model`` its design model ``a, b, Ts``, all arrays ``(runs,)``.

- Eq. (33) (``ioc``): ``u = tb (q21 f1 + q22 f2) / (1 + q22 tb^2 / 2)`` with ``tb = Ts b``,
  ``f1 = T1 x2 + x1``, ``f2 = Ts a sin x1 + x2`` and ``T1 = Ts`` (eq. (6)) or ``Ts a``
  (Appendix 1), hence ``G = s (q21, q21 T1 + q22, q22 Ts a)`` with
  ``s = tb / (1 + q22 tb^2 / 2)``.
- Eqs. (8)-(11) (``ioc_general``) on eq. (6): ``g = [0, -Ts b]`` so ``h = g^T Q f`` and
  ``j = g^T Q g / 2`` use only Q's second row; the law equals eq. (33).
- Eq. (34) (``lyapunov``): ``G = s (k1, k2, 2 a)``, ``s = 1/(Ts b)`` (printed) or ``1/b``
  (ref. [8]).
- Eq. (35) (``idapbc``): ``G = s (-j1 alpha, r2, a)``, same ``s``.
- LQR baseline: ``G = (-K1, -K2, 0)``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

import numpy as np
from numpy.typing import NDArray

Gains = tuple[NDArray, NDArray, NDArray]
GainsFn = Callable[..., Gains]


def _ioc(p: Mapping[str, NDArray], model: Mapping[str, NDArray], f_variant: str) -> Gains:
    """Eq. (33) (and eqs. (8)-(11), which reduce to it) in gain form."""
    a, b, Ts = model["a"], model["b"], model["Ts"]
    q21, q22 = p["q21"], p["q22"]
    tb = Ts * b
    s = tb / (1.0 + 0.5 * q22 * tb * tb)
    first_row = Ts * a if f_variant == "appendix" else Ts
    return s * q21, s * (q21 * first_row + q22), s * q22 * Ts * a


def _scale(model: Mapping[str, NDArray], scaling: str) -> NDArray:
    return 1.0 / (model["Ts"] * model["b"]) if scaling == "printed" else 1.0 / model["b"]


def _lyapunov(p: Mapping[str, NDArray], model: Mapping[str, NDArray], scaling: str) -> Gains:
    """Eq. (34) in gain form."""
    s = _scale(model, scaling)
    return s * p["k1"], s * p["k2"], s * 2.0 * model["a"]


def _idapbc(p: Mapping[str, NDArray], model: Mapping[str, NDArray], scaling: str) -> Gains:
    """Eq. (35) in gain form."""
    s = _scale(model, scaling)
    return s * (-p["j1"] * p["alpha"]), s * p["r2"], s * model["a"]


def _lqr(p: Mapping[str, NDArray], model: Mapping[str, NDArray]) -> Gains:
    """LQR baseline ``u = -(K1 x1 + K2 x2)`` (``K`` from the law's ``prepare``)."""
    return -p["K1"], -p["K2"], np.zeros_like(p["K1"])


#: Law name -> gain function; must cover ``rwp.controllers.names()``.
GAINS: dict[str, GainsFn] = {
    "ioc": _ioc,
    "ioc_general": _ioc,
    "lyapunov": _lyapunov,
    "idapbc": _idapbc,
    "lqr": _lqr,
}


def gains_for(name: str) -> GainsFn:
    """The gain function of a registered law, or a clear error if it has none."""
    try:
        return GAINS[name]
    except KeyError:
        raise KeyError(
            f"law {name!r} has no gain form in rwp.fast_gains.GAINS (covered: {sorted(GAINS)}); "
            "add one, or use rwp.simulate.simulate"
        ) from None
