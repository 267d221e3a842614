"""Reaction wheel pendulum model: continuous eq. (2), discrete eqs. (4)-(6).

The paper's state is ``x = (x1, x2) = (phi, dphi/dt)``, the bar angle from the upright
vertical and its rate. The wheel obeys ``theta'' = c u`` (eq. (1), second row); it is not
part of the controlled state but its speed is reported.

All functions are pure and vectorised: states are arrays whose last axis has length 2,
any leading batch shape broadcasts against the parameters.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

#: Paper values, stated once: a and b from Section 4 (after ref. [8]); c from ref. [8];
#: Ts from Appendix 1.
PAPER_A = 78.4
PAPER_B = 1.08
PAPER_C = 198.0
PAPER_TS = 1e-3

#: Names of the discrete-model variants used by the controllers' internal prediction.
#: ``"paper"`` is eq. (6); ``"appendix"`` is Appendix 1, line 12, whose first row reads
#: ``Ts*a*x2 + x1`` instead of ``Ts*x2 + x1``.
F_VARIANTS = ("paper", "appendix")


@dataclass(frozen=True)
class Plant:
    """Plant constants of eq. (1)-(2) and the sampling time of eq. (3).

    Parameters
    ----------
    a : float
        Gravity term coefficient, (rad/s)^2 (Section 4: 78.4).
    b : float
        Input gain on the bar, rad/s^2 per unit of u (Section 4: 1.08).
    c : float
        Input gain on the wheel, ``theta'' = c u`` (ref. [8]: 198).
    Ts : float
        Sampling (discretisation) time in seconds, eq. (3) (Appendix 1: 1e-3).
    """

    a: float = PAPER_A
    b: float = PAPER_B
    c: float = PAPER_C
    Ts: float = PAPER_TS

    def __post_init__(self) -> None:
        for name in ("a", "b", "c", "Ts"):
            value = getattr(self, name)
            if not np.isfinite(value):
                raise ValueError(f"Plant.{name} must be finite, got {value!r}")
        if self.Ts <= 0:
            raise ValueError(f"Plant.Ts must be positive, got {self.Ts!r}")

    def holding_limit(self, u_bound: float) -> float:
        """Largest |x1| (rad) at which ``|u| <= u_bound`` can still hold the bar.

        Equilibrium of eq. (2) needs ``a sin(x1) = b u``; with ``|u| <= U`` this is possible
        only where ``|sin x1| <= b U / a``. Returns pi/2 when ``b U >= a``.
        """
        ratio = self.b * u_bound / self.a
        return float(np.arcsin(ratio)) if ratio < 1 else float(np.pi / 2)


def continuous_rhs(x: ArrayLike, u: ArrayLike, a: ArrayLike, b: ArrayLike) -> NDArray:
    """Right-hand side of eq. (2): ``x1' = x2``, ``x2' = a sin(x1) - b u``.

    Eq. (1) prints the first row as ``phi' = a sin(phi) - b u``; with ``x2 = x1'`` eq. (2)
    makes it a second-order equation, which is what is implemented.
    """
    x = np.asarray(x, dtype=float)
    x1, x2 = x[..., 0], x[..., 1]
    return np.stack([x2 + 0.0 * x1, a * np.sin(x1) - b * np.asarray(u, dtype=float)], axis=-1)


def discrete_f(x: ArrayLike, a: ArrayLike, Ts: ArrayLike, variant: str = "paper") -> NDArray:
    """Drift ``f(x_k)`` of eq. (6), or of Appendix 1 line 12 with ``variant="appendix"``.

    ``paper``:    f = [Ts x2 + x1,   Ts a sin(x1) + x2]
    ``appendix``: f = [Ts a x2 + x1, Ts a sin(x1) + x2]
    """
    x = np.asarray(x, dtype=float)
    x1, x2 = x[..., 0], x[..., 1]
    if variant not in F_VARIANTS:
        raise ValueError(f"unknown f variant {variant!r}; expected one of {F_VARIANTS}")
    first_gain = Ts * a if variant == "appendix" else Ts
    return np.stack([first_gain * x2 + x1, Ts * a * np.sin(x1) + x2], axis=-1)


def discrete_g(x: ArrayLike, b: ArrayLike, Ts: ArrayLike) -> NDArray:
    """Input vector ``g(x_k) = [0, -Ts b]`` of eq. (6), broadcast to the batch of ``x``."""
    x = np.asarray(x, dtype=float)
    gb = -np.asarray(Ts, dtype=float) * np.asarray(b, dtype=float)
    shape = np.broadcast_shapes(x.shape[:-1], np.shape(gb))
    return np.stack([np.zeros(shape), np.broadcast_to(gb, shape)], axis=-1)


def discrete_step(x: ArrayLike, u: ArrayLike, a: ArrayLike, b: ArrayLike, Ts: ArrayLike) -> NDArray:
    """One step of the Euler model eq. (4): ``x(k+1) = f(x_k) + g(x_k) u_k`` (eq. (5))."""
    f = discrete_f(x, a, Ts, "paper")
    g = discrete_g(x, b, Ts)
    return f + g * np.asarray(u, dtype=float)[..., None]


def linearised(plant: Plant) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """Linearisation of eq. (2) at the origin and of eq. (4) at the origin.

    Returns
    -------
    A, B : ndarray
        Continuous: ``x' = A x + B u`` with ``A = [[0, 1], [a, 0]]``, ``B = [[0], [-b]]``.
    Ad, Bd : ndarray
        Euler-discrete (eq. (4)): ``Ad = I + Ts A``, ``Bd = Ts B``.
    """
    A = np.array([[0.0, 1.0], [plant.a, 0.0]])
    B = np.array([[0.0], [-plant.b]])
    return A, B, np.eye(2) + plant.Ts * A, plant.Ts * B
