"""Inverse optimal control: the general form eqs. (8)-(11) and the closed form eq. (33)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rwp import paper
from rwp.controllers.registry import ControllerDef, Params, register
from rwp.jit import python, scalar
from rwp.model import F_VARIANTS, drift, first_row

#: Appendix 1, line 9 (see :mod:`rwp.paper`).
APPENDIX_Q = paper.APPENDIX_Q


@scalar
def ioc_beta(f1, f2, g1, g2, q11, q12, q21, q22):
    """Eqs. (8)-(11) for two states and one input: ``u = beta(x) = -(1 + j)^-1 h``.

    ``h = g^T Q f`` (8a), ``j = 1/2 g^T Q g`` (8b), any (not necessarily symmetric) ``Q``.
    """
    h = g1 * (q11 * f1 + q12 * f2) + g2 * (q21 * f1 + q22 * f2)
    j = 0.5 * (g1 * (q11 * g1 + q12 * g2) + g2 * (q21 * g1 + q22 * g2))
    return -h / (1.0 + j)


@scalar
def ioc_general_kernel(x1, x2, p):
    """Eqs. (8)-(11) on the RWP model eq. (6): ``p = (q11, q12, q21, q22, t1, Ts a, Ts b)``."""
    f1, f2 = drift(x1, x2, p[4], p[5])
    return ioc_beta(f1, f2, 0.0, -p[6], p[0], p[1], p[2], p[3])


@scalar
def ioc33(x1, x2, p):
    """Eq. (33), ``u = Ts b (q21 f1 + q22 f2) / (1 + q22 (Ts b)^2 / 2)``, expanded in x1, x2
    and sin x1: ``u = p0 x1 + p1 x2 + p2 sin x1`` (``p`` from :func:`ioc_prepare`).

    With ``f1 = t1 x2 + x1`` (``t1 = Ts``, eq. (6); ``Ts a``, Appendix 1, line 12) and
    ``f2 = Ts a sin x1 + x2``, and ``s = Ts b / (1 + q22 (Ts b)^2 / 2)``: ``p = (s q21,
    s (q21 t1 + q22), s q22 Ts a)``. Only q21 and q22 enter: since ``g = [0, -Ts b]``, the
    first row of Q is multiplied by zero. The expanded form is eq. (33) to rounding; its
    per-sample dependency chain is two operations after ``sin`` instead of five.
    """
    return p[0] * x1 + p[1] * x2 + p[2] * np.sin(x1)


def ioc_prepare(p: Params, model: Params, f_variant: str = "paper") -> tuple[NDArray, ...]:
    """``P`` of :func:`ioc33`."""
    a, b, Ts = model["a"], model["b"], model["Ts"]
    tb = Ts * b
    q21, q22 = p["q21"], p["q22"]
    s = tb / (1.0 + 0.5 * q22 * tb * tb)
    return s * q21, s * (q21 * first_row(Ts, a, f_variant) + q22), s * q22 * Ts * a


def ioc_general_prepare(p: Params, model: Params, f_variant: str = "paper") -> tuple[NDArray, ...]:
    """``P`` of :func:`ioc_general_kernel`."""
    a, b, Ts = model["a"], model["b"], model["Ts"]
    t1 = first_row(Ts, a, f_variant)
    return p["q11"], p["q12"], p["q21"], p["q22"], t1, Ts * a, Ts * b


def ioc_general(f: ArrayLike, g: ArrayLike, Q: ArrayLike) -> NDArray:
    """Inverse optimal control for any control-affine discrete model, eqs. (8)-(11).

    ``h = g^T Q f`` (8a), ``j = 1/2 g^T Q g`` (8b), ``u = beta(x) = -(I + j)^-1 h`` (11), for
    ``n`` states and ``m`` inputs (the RWP's two states and one input use :func:`ioc_beta`,
    which this equals there; this matrix form serves models of other sizes).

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


def beta_2x1(f: ArrayLike, g: ArrayLike, Q: ArrayLike) -> NDArray:
    """:func:`ioc_beta` on arrays: ``f``, ``g`` of shape ``(..., 2)``, ``Q`` ``(2, 2)``."""
    f, g, Q = np.asarray(f, dtype=float), np.asarray(g, dtype=float), np.asarray(Q, dtype=float)
    return python(ioc_beta)(f[..., 0], f[..., 1], g[..., 0], g[..., 1], Q[0, 0], Q[0, 1],
                            Q[1, 0], Q[1, 1])  # fmt: skip


def ioc_general_law(x1: NDArray, x2: NDArray, p: Params, model: Params, f_variant: str) -> NDArray:
    """Eqs. (8)-(11) on the RWP model eq. (6) (or Appendix 1's f), with all four q entries."""
    return IOC_GENERAL.law(x1, x2, p, model, f_variant=f_variant)


def ioc_closed_law(x1: NDArray, x2: NDArray, p: Params, model: Params, f_variant: str) -> NDArray:
    """Closed form eq. (33) on arrays (see :func:`ioc33`)."""
    return IOC.law(x1, x2, p, model, f_variant=f_variant)


_Q_DEFAULTS = {
    "q11": APPENDIX_Q[0][0],
    "q12": APPENDIX_Q[0][1],
    "q21": APPENDIX_Q[1][0],
    "q22": APPENDIX_Q[1][1],
}
#: Units of Q's entries: the cost is ``x^T Q x`` with x1 in rad and x2 in rad/s.
_Q_UNITS = {"q11": "1/rad^2", "q12": "s/rad^2", "q21": "s/rad^2", "q22": "s^2/rad^2"}

IOC = register(
    ControllerDef(
        name="ioc",
        kernel=ioc33,
        prepare=ioc_prepare,
        defaults={"q21": APPENDIX_Q[1][0], "q22": APPENDIX_Q[1][1]},
        units={k: _Q_UNITS[k] for k in ("q21", "q22")},
        options={"f_variant": F_VARIANTS},
        equation="Eq. (33)",
        description="Inverse optimal control, closed form",
    )
)

IOC_GENERAL = register(
    ControllerDef(
        name="ioc_general",
        kernel=ioc_general_kernel,
        prepare=ioc_general_prepare,
        defaults=dict(_Q_DEFAULTS),
        units=dict(_Q_UNITS),
        options={"f_variant": F_VARIANTS},
        equation="Eqs. (8)-(11)",
        description="Inverse optimal control, general form",
    )
)
