"""Inverse optimal control: the general form eqs. (8)-(11) and the closed form eq. (33)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rwp.controllers.registry import ControllerDef, Params, register
from rwp.model import F_VARIANTS, discrete_f, discrete_g

#: Appendix 1, line 9: ``Q = [12e3, 2e4; 32e6, 12e5]`` (row-major; not symmetric).
APPENDIX_Q = ((12e3, 2e4), (32e6, 12e5))


def ioc_general(f: ArrayLike, g: ArrayLike, Q: ArrayLike) -> NDArray:
    """Inverse optimal control for any control-affine discrete model, eqs. (8)-(11).

    ``h = g^T Q f`` (8a), ``j = 1/2 g^T Q g`` (8b), ``u = beta(x) = -(I + j)^-1 h`` (11).

    Parameters
    ----------
    f : array_like, shape (..., n)
        Drift ``f(x_k)`` of eq. (5).
    g : array_like, shape (..., n, m)
        Input matrix ``g(x_k)`` of eq. (5).
    Q : array_like, shape (..., n, n)
        Weight matrix; any square matrix is accepted (eq. (8) asks for ``Q = Q^T > 0``,
        the printed one is not symmetric, so symmetry is not enforced here).

    Returns
    -------
    ndarray, shape (..., m)
    """
    f = np.asarray(f, dtype=float)
    g = np.asarray(g, dtype=float)
    Q = np.asarray(Q, dtype=float)
    gT = np.swapaxes(g, -1, -2)
    h = gT @ Q @ f[..., None]  # (..., m, 1)
    j = 0.5 * gT @ Q @ g  # (..., m, m)
    eye = np.eye(g.shape[-1])
    return -np.linalg.solve(eye + j, h)[..., 0]


def _q_matrix(p: Params) -> NDArray:
    return np.stack([np.stack([p["q11"], p["q12"]], -1), np.stack([p["q21"], p["q22"]], -1)], -2)


def ioc_general_law(x1: NDArray, x2: NDArray, p: Params, model: Params, f_variant: str) -> NDArray:
    """Eqs. (8)-(11) on the RWP model eq. (6) (or Appendix 1's f), with all four q entries."""
    x = np.stack([x1, x2], axis=-1)
    f = discrete_f(x, model["a"], model["Ts"], f_variant)
    g = discrete_g(x, model["b"], model["Ts"])[..., None]
    return ioc_general(f, g, _q_matrix(p))[..., 0]


def ioc_closed_law(x1: NDArray, x2: NDArray, p: Params, model: Params, f_variant: str) -> NDArray:
    """Closed form eq. (33).

    ``u = Ts b (q21 f1 + q22 f2) / (1 + 1/2 q22 (Ts b)^2)`` with ``f1 = Ts x2 + x1`` (eq. (6))
    or ``f1 = Ts a x2 + x1`` (Appendix 1), ``f2 = Ts a sin(x1) + x2``. Only q21 and q22
    enter: since ``g = [0, -Ts b]``, the first row of Q is multiplied by zero.
    """
    a, b, Ts = model["a"], model["b"], model["Ts"]
    if f_variant not in F_VARIANTS:
        raise ValueError(f"unknown f variant {f_variant!r}; expected one of {F_VARIANTS}")
    f1 = (Ts * a if f_variant == "appendix" else Ts) * x2 + x1
    f2 = Ts * a * np.sin(x1) + x2
    tb = Ts * b
    return tb * (p["q21"] * f1 + p["q22"] * f2) / (1.0 + 0.5 * p["q22"] * tb * tb)


_Q_DEFAULTS = {
    "q11": APPENDIX_Q[0][0],
    "q12": APPENDIX_Q[0][1],
    "q21": APPENDIX_Q[1][0],
    "q22": APPENDIX_Q[1][1],
}

IOC = register(
    ControllerDef(
        name="ioc",
        law=ioc_closed_law,
        defaults={"q21": APPENDIX_Q[1][0], "q22": APPENDIX_Q[1][1]},
        options={"f_variant": F_VARIANTS},
        equation="Eq. (33)",
        description="Inverse optimal control, closed form",
    )
)

IOC_GENERAL = register(
    ControllerDef(
        name="ioc_general",
        law=ioc_general_law,
        defaults=dict(_Q_DEFAULTS),
        options={"f_variant": F_VARIANTS},
        equation="Eqs. (8)-(11)",
        description="Inverse optimal control, general form",
    )
)
