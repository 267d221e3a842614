"""LQR baseline on the Euler model eq. (4) linearised at the origin (not in the paper)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from rwp.controllers.registry import ControllerDef, Params, register
from rwp.jit import scalar


def lqr_gain(a: float, b: float, Ts: float, q1: float, q2: float, r: float) -> NDArray:
    """Gain ``K`` of ``u = -K x`` from ``control.dlqr`` on ``Ad = I + Ts A``, ``Bd = Ts B``.

    ``A = [[0, 1], [a, 0]]`` and ``B = [0, -b]^T`` linearise eq. (2) at the origin; the cost
    is ``sum x^T diag(q1, q2) x + r u^2``. python-control is imported here, not at module
    import, because it costs about a second of start-up that most runs do not need.
    """
    import control

    Ad = np.array([[1.0, Ts], [Ts * a, 1.0]])
    Bd = np.array([[0.0], [-Ts * b]])
    K, _, _ = control.dlqr(Ad, Bd, np.diag([q1, q2]), np.array([[r]]))
    return np.asarray(K, dtype=float)[0]


def lqr_prepare(p: Params, model: Params) -> tuple[NDArray, ...]:
    """``P = (K1, K2)`` of :func:`lqr_kernel`: one gain per distinct (a, b, Ts, q1, q2, r)."""
    keys = np.stack(
        np.broadcast_arrays(model["a"], model["b"], model["Ts"], p["q1"], p["q2"], p["r"]), -1
    )
    unique, inverse = np.unique(keys.reshape(-1, 6), axis=0, return_inverse=True)
    gains = np.array([lqr_gain(*row) for row in unique])
    k = gains[inverse.reshape(-1)]
    return k[:, 0].reshape(keys.shape[:-1]), k[:, 1].reshape(keys.shape[:-1])


@scalar
def lqr_kernel(x1, x2, p):
    """``u = -(K1 x1 + K2 x2)``; ``p = (K1, K2)``."""
    return -(p[0] * x1 + p[1] * x2)


def lqr_law(x1: NDArray, x2: NDArray, p: Params, model: Params) -> NDArray:
    """The LQR law on arrays (see :func:`lqr_kernel`)."""
    return LQR.law(x1, x2, p, model)


LQR = register(
    ControllerDef(
        name="lqr",
        kernel=lqr_kernel,
        prepare=lqr_prepare,
        defaults={"q1": 1.0e4, "q2": 1.0e2, "r": 1.0},
        units={"q1": "1/rad^2", "q2": "s^2/rad^2", "r": "1"},
        equation="baseline (not in the paper)",
        description="Discrete LQR on the linearised Euler model",
    )
)
