"""Reaction wheel pendulum model: continuous eq. (2), discrete eqs. (4)-(6).

The paper's state is ``x = (x1, x2) = (phi, dphi/dt)``, the bar angle from the upright
vertical and its rate. The wheel obeys ``theta'' = c u`` (eq. (1), second row); it is not
part of the controlled state but its speed is reported.

All functions are pure and vectorised: states are arrays whose last axis has length 2,
any leading batch shape broadcasts against the parameters.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rwp import paper
from rwp.jit import clip, python, scalar

#: Paper values (re-exported from :mod:`rwp.paper`, where they are stated once).
PAPER_A = paper.A
PAPER_B = paper.B
PAPER_C = paper.C
PAPER_TS = paper.TS

#: Names of the discrete-model variants used by the controllers' internal prediction.
#: ``"paper"`` is eq. (6); ``"appendix"`` is Appendix 1, line 12, whose first row reads
#: ``Ts*a*x2 + x1`` instead of ``Ts*x2 + x1``.
F_VARIANTS = ("paper", "appendix")

#: A state beyond this magnitude (or non-finite) counts as diverged.
DIVERGENCE_THRESHOLD = 1e6

#: Largest magnitude of an initial angle x1(0), rad: one turn. The state is an angle; a start
#: beyond it is almost always degrees given as radians (76 for 76 deg). The spec loader and
#: ``rwp.sim.simulate`` both refuse one.
MAX_ABS_X1 = 2 * np.pi


# --------------------------------------------------------------------- scalar equations
# Each equation once, over floats (compiled by numba) or arrays (``rwp.jit.python``).


@scalar
def rhs(x1, x2, u, a, b):
    """Eq. (2): ``(x1', x2') = (x2, a sin(x1) - b u)``."""
    return x2, a * np.sin(x1) - b * u


@scalar
def drift(x1, x2, t1, ts_a):
    """Drift ``f(x_k)`` of eq. (6): ``(t1 x2 + x1, Ts a sin(x1) + x2)``.

    ``t1 = Ts`` is eq. (6); ``t1 = Ts a`` is Appendix 1, line 12 (see :func:`first_row`).
    """
    return t1 * x2 + x1, ts_a * np.sin(x1) + x2


@scalar
def euler_step(x1, x2, u, ts, ts_a, ts_b):
    """Eq. (4): ``x(k+1) = f(x_k) + g(x_k) u_k`` with ``g = (0, -Ts b)`` (eqs. (5)-(6))."""
    f1, f2 = drift(x1, x2, ts, ts_a)
    return f1, f2 - ts_b * u


@scalar
def linear_step(x1, x2, u, ts, ts_a, ts_b):
    """Eq. (4) linearised at the origin (``sin x1`` replaced by ``x1``): ``Ad x + Bd u`` of
    :func:`linearised`, written as :func:`euler_step` is (the small-angle model)."""
    return ts * x2 + x1, ts_a * x1 + x2 - ts_b * u


@scalar
def saturate(u, bound):
    """``|u| <= bound`` as Appendix 1, lines 18-22 (``inf``: none; NaN passes through)."""
    return clip(u, -bound, bound)


@scalar
def wheel_step(w, ts_c, u):
    """Wheel speed under ``theta'' = c u`` (eq. (1)), Euler step: ``w + Ts c u``."""
    return w + ts_c * u


@scalar
def bounded(n1, n2, u, threshold):
    """The divergence rule: True while ``|x1|, |x2| <= threshold`` and ``u`` is finite.

    ``threshold`` must be finite (non-finite states then fail the comparison).
    """
    return (np.abs(n1) <= threshold) & (np.abs(n2) <= threshold) & (np.abs(u) < np.inf)


def first_row(Ts: ArrayLike, a: ArrayLike, variant: str) -> NDArray:
    """The coefficient ``t1`` of x2 in f's first row: ``Ts`` (eq. (6)) or ``Ts a`` (App. 1)."""
    if variant not in F_VARIANTS:
        raise ValueError(f"unknown f variant {variant!r}; expected one of {F_VARIANTS}")
    ts, a_ = np.asarray(Ts, dtype=float), np.asarray(a, dtype=float)
    return ts * a_ if variant == "appendix" else ts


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
        """Largest |x1| (rad) at which ``|u| <= u_bound`` can still hold the bar
        (:func:`holding_limit` of this plant)."""
        return float(holding_limit(self.a, self.b, u_bound))


def holding_limit(a: ArrayLike, b: ArrayLike, u_bound: ArrayLike) -> NDArray:
    """Largest |x1| (rad) at which ``|u| <= U`` can still hold the bar, per plant ``(a, b)``.

    Equilibrium of eq. (2) needs ``a sin(x1) = b u``; with ``|u| <= U`` this is possible
    only where ``|sin x1| <= b U / a``: ``asin(min(b U / a, 1))``, pi/2 when ``b U >= a``.
    Broadcasts over arrays of plants.
    """
    b_, u_, a_ = (np.asarray(v, dtype=float) for v in (b, u_bound, a))
    return np.arcsin(np.minimum(b_ * u_ / a_, 1.0))


def gravity_term(x1: float, plant: Any) -> float:
    """``a |sin x1|``: the bar's acceleration at rest without input (eq. (2), ``x2 = u = 0``),
    which an input must cancel to hold it at ``x1``; ``plant`` has attributes ``a``, ``b``."""
    return abs(float(python(rhs)(x1, 0.0, 0.0, plant.a, plant.b)[1]))


def continuous_rhs(x: ArrayLike, u: ArrayLike, a: ArrayLike, b: ArrayLike) -> NDArray:
    """:func:`rhs` (eq. (2)) on states of shape ``(..., 2)``.

    Eq. (1) prints the first row as ``phi' = a sin(phi) - b u``; with ``x2 = x1'`` eq. (2)
    makes it a second-order equation, which is what is implemented.
    """
    x = np.asarray(x, dtype=float)
    d1, d2 = python(rhs)(x[..., 0], x[..., 1], np.asarray(u, dtype=float), a, b)
    return np.stack(np.broadcast_arrays(d1, d2), axis=-1)


def discrete_f(x: ArrayLike, a: ArrayLike, Ts: ArrayLike, variant: str = "paper") -> NDArray:
    """:func:`drift` of eq. (6), or of Appendix 1 line 12 with ``variant="appendix"``.

    ``paper``:    f = [Ts x2 + x1,   Ts a sin(x1) + x2]
    ``appendix``: f = [Ts a x2 + x1, Ts a sin(x1) + x2]
    """
    x = np.asarray(x, dtype=float)
    t1 = first_row(Ts, a, variant)
    ts_a = np.asarray(Ts, dtype=float) * np.asarray(a, dtype=float)
    f1, f2 = python(drift)(x[..., 0], x[..., 1], t1, ts_a)
    return np.stack(np.broadcast_arrays(f1, f2), axis=-1)


def discrete_g(x: ArrayLike, b: ArrayLike, Ts: ArrayLike) -> NDArray:
    """Input vector ``g(x_k) = [0, -Ts b]`` of eq. (6), broadcast to the batch of ``x``."""
    x = np.asarray(x, dtype=float)
    gb = -np.asarray(Ts, dtype=float) * np.asarray(b, dtype=float)
    shape = np.broadcast_shapes(x.shape[:-1], np.shape(gb))
    return np.stack([np.zeros(shape), np.broadcast_to(gb, shape)], axis=-1)


def discrete_step(x: ArrayLike, u: ArrayLike, a: ArrayLike, b: ArrayLike, Ts: ArrayLike) -> NDArray:
    """:func:`euler_step`, eq. (4), on states of shape ``(..., 2)``."""
    x = np.asarray(x, dtype=float)
    ts = np.asarray(Ts, dtype=float)
    ts_a, ts_b = ts * np.asarray(a, dtype=float), ts * np.asarray(b, dtype=float)
    n1, n2 = python(euler_step)(x[..., 0], x[..., 1], np.asarray(u, dtype=float), ts, ts_a,
                                ts_b)  # fmt: skip
    return np.stack(np.broadcast_arrays(n1, n2), axis=-1)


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
