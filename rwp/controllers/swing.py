"""Swing-up and catch for the printed setup (not in the paper): energy pumping, then eq. (33).

With ``|u| <= 10`` the bar can be held only where ``a |sin x1| <= b U`` (7.9 deg), so from
76 deg no law of the paper can hold it; it can still be *swung* up. Away from upright the
law pumps the energy of eq. (2), ``E = x2^2 / 2 + a cos x1`` (``E = a`` upright at rest),
toward the upright level; since ``dE/dt = -b u x2``, the input ``u = kE (E - a) x2`` moves
``E`` toward ``a`` (``dE/dt = -b kE (E - a) x2^2``). Inside the catch region
``|x1| <= theta_c`` and ``|x2| <= omega_c`` (``x1`` wrapped to ``(-pi, pi]``, so a bar that
comes upright after a full turn is caught too) the IOC eq. (33) takes over. The saturation
``|u| <= U`` is the simulator's, as for every law.

The law is one scalar function :func:`swing_ioc` ``u = law(x1, x2, p)`` of ``np.sin``,
``np.cos``, ``np.floor`` and arithmetic only (the switch is a product of comparisons, not
an ``if``), so the same body runs on numpy arrays and compiles unchanged with
``numba.njit``; ``p`` is the short float vector :func:`swing_vector` builds once per run.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from rwp.controllers.registry import ControllerDef, Params, register

#: Layout of the parameter vector ``p`` of :func:`swing_ioc`.
P_FIELDS = ("a", "k_energy", "theta_catch", "omega_catch", "q21", "q22", "s", "t1", "Tsa")


def swing_ioc(x1, x2, p):
    """Energy pumping away from upright, the IOC eq. (33) inside the catch region.

    Parameters
    ----------
    x1, x2 : float or ndarray
        Bar angle (rad, from upright, not wrapped) and rate (rad/s).
    p : sequence of float (or of arrays broadcasting with ``x1``)
        ``(a, kE, theta_c, omega_c, q21, q22, s, t1, Ts a)`` with
        ``s = Ts b / (1 + q22 (Ts b)^2 / 2)`` and ``t1 = Ts`` (eq. (6)), see
        :func:`swing_vector`.
    """
    w = x1 - 2.0 * np.pi * np.floor((x1 + np.pi) / (2.0 * np.pi))
    energy = 0.5 * x2 * x2 + p[0] * np.cos(x1)
    pump = p[1] * (energy - p[0]) * x2
    ioc = p[6] * (p[4] * (p[7] * x2 + w) + p[5] * (p[8] * np.sin(w) + x2))
    inside = (np.abs(w) <= p[2]) * (np.abs(x2) <= p[3])
    return inside * ioc + (1 - inside) * pump


def swing_vector(params: Params, model: Params) -> NDArray:
    """The vector ``p`` of :func:`swing_ioc`, one row per run: shape ``(runs, 9)``."""
    a, b, Ts = (np.asarray(model[k], dtype=float) for k in ("a", "b", "Ts"))
    q22 = np.asarray(params["q22"], dtype=float)
    tb = Ts * b
    cols = [
        a,
        params["k_energy"],
        params["theta_catch"],
        params["omega_catch"],
        params["q21"],
        q22,
        tb / (1.0 + 0.5 * q22 * tb * tb),
        Ts,
        Ts * a,
    ]
    return np.stack(np.broadcast_arrays(*[np.asarray(c, dtype=float) for c in cols]), axis=-1)


def _prepare(p: Params, model: Params) -> dict[str, NDArray]:
    out = dict(p)
    out["P"] = swing_vector(p, model)
    return out


def _law(x1: NDArray, x2: NDArray, p: Params, model: Params) -> NDArray:
    del model  # resolved into p["P"] by _prepare
    return swing_ioc(x1, x2, p["P"].T)


SWING = register(
    ControllerDef(
        name="swing_ioc",
        law=_law,
        defaults={
            "k_energy": 2.0,
            "theta_catch": 0.1,
            "omega_catch": 2.0,
            "q21": 32.0e6,
            "q22": 12.0e5,
        },
        equation="energy pumping, then Eq. (33) (not in the paper)",
        description="Swing-up by energy pumping with a switch to the IOC near upright",
        prepare=_prepare,
    )
)
