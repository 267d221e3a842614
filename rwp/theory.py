"""Numerical checks of Section 3: the quantities of Lemmas 1-3 as pure functions over arrays.

The general quantities take the drift ``f(x_k)`` and input matrix ``g(x_k)`` of eq. (5) as
arrays (any control-affine discrete model); the ``rwp_*`` wrappers evaluate them on the RWP
model eq. (6). States have shape ``(..., 2)`` (any leading batch shape), a single input
(``m = 1``); ``Q`` is any 2x2 matrix (the printed one is not symmetric; the quadratic form
``x^T Q x`` only sees its symmetric part).

Quantities
----------
- ``V(x) = 1/2 x^T Q x`` (eq. (9)) and ``Delta V`` per step along a trajectory (eq. (15)).
- ``beta(x) = -(1 + j)^-1 h``, ``h = g^T Q f``, ``j = 1/2 g^T Q g`` (eqs. (8), (11)) and the
  closed-loop map ``f~ = f + g beta`` (eq. (14b)).
- Inequality (12): ``f~^T Q f~ <= x^T Q x``; its margin ``f~^T Q f~ - x^T Q x`` (positive =
  violated) equals ``2 Delta V`` for the unsaturated closed loop ``x_{k+1} = f~(x_k)``.
- The Lagrangian ``L = l(x) + beta^2``, ``l = (x^T Q x - f~^T Q f~)/2`` (eqs. (25)-(26)),
  summed along a trajectory: the cost functional eq. (24), which Lemma 3 says equals
  ``V(x0)`` at the optimum.
- Linearisation at the origin: ``f~(x) ~ A_cl x``; inequality (12) holds on a neighbourhood
  of the origin (excluding it) iff ``M = A_cl^T Q_s A_cl - Q_s`` is negative definite, and a
  positive eigenvalue of ``M`` means a cone of violating states that reaches the origin.
- Eq. (33) uses only ``q21, q22``: any ``Q`` with that second row gives the same law, and
  ``[[q11, q21], [q21, q22]]`` is symmetric positive definite iff ``q22 > 0`` and
  ``q11 > q21^2 / q22``.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import brentq, minimize_scalar

from rwp.controllers.ioc import beta_2x1
from rwp.model import discrete_f, discrete_g, first_row


def as_q(Q: ArrayLike) -> NDArray:
    """``Q`` as a float 2x2 array (row-major, as Appendix 1 line 9 prints it)."""
    Q = np.asarray(Q, dtype=float)
    if Q.shape != (2, 2):
        raise ValueError(f"Q must be 2x2, got shape {Q.shape}")
    return Q


def symmetric_part(Q: ArrayLike) -> NDArray:
    """``(Q + Q^T) / 2``: the matrix the quadratic form eq. (9) actually uses."""
    Q = as_q(Q)
    return 0.5 * (Q + Q.T)


def is_symmetric(Q: ArrayLike, rtol: float = 1e-12) -> bool:
    """Whether ``Q = Q^T`` to relative tolerance ``rtol`` (eq. (8) asks for it)."""
    Q = as_q(Q)
    return bool(np.allclose(Q, Q.T, rtol=rtol, atol=0.0))


def symmetric_eigenvalues(Q: ArrayLike) -> NDArray:
    """Eigenvalues (ascending) of the symmetric part of ``Q``; all > 0 iff ``V`` is PD."""
    return np.linalg.eigvalsh(symmetric_part(Q))


def lyapunov_value(x: ArrayLike, Q: ArrayLike) -> NDArray:
    """``V(x) = 1/2 x^T Q x``, eq. (9), over the last axis of ``x``."""
    x = np.asarray(x, dtype=float)
    return 0.5 * np.einsum("...i,ij,...j->...", x, as_q(Q), x)


def delta_v(x1: ArrayLike, x2: ArrayLike, Q: ArrayLike) -> NDArray:
    """``Delta V_k = V(x_{k+1}) - V(x_k)`` (eq. (15)) along trajectories of shape ``(runs, N)``.

    Returns shape ``(runs, N-1)``; NaN where a sample is NaN (after a divergence).
    """
    x = np.stack([np.asarray(x1, dtype=float), np.asarray(x2, dtype=float)], axis=-1)
    nxt, cur = x[..., 1:, :], x[..., :-1, :]
    # 1/2 (x+ - x)^T Q_s (x+ + x): equal to V(x+) - V(x), without cancellation near 0.
    return 0.5 * np.einsum("...i,ij,...j->...", nxt - cur, symmetric_part(Q), nxt + cur)


def beta(f: ArrayLike, g: ArrayLike, Q: ArrayLike) -> NDArray:
    """``beta(x) = -(1 + j)^-1 h`` with ``h = g^T Q f``, ``j = 1/2 g^T Q g`` (eqs. (8), (11)).

    ``f`` and ``g`` have shape ``(..., 2)`` (one input); returns shape ``(...)``. The law's
    own source, :func:`rwp.controllers.ioc.ioc_beta`, on arrays.
    """
    return beta_2x1(f, g, as_q(Q))


def closed_loop(f: ArrayLike, g: ArrayLike, Q: ArrayLike) -> NDArray:
    """``f~(x) = f(x) + g(x) beta(x)``, eq. (14b)."""
    f, g = np.asarray(f, dtype=float), np.asarray(g, dtype=float)
    return f + g * beta(f, g, Q)[..., None]


def ineq12_margin(x: ArrayLike, f: ArrayLike, g: ArrayLike, Q: ArrayLike) -> NDArray:
    """``f~^T Q f~ - x^T Q x`` (inequality (12) holds where this is <= 0).

    Evaluated as ``(f~ - x)^T Q_s (f~ + x)`` with ``Q_s`` the symmetric part, which equals it
    exactly and avoids the cancellation of two nearly equal quadratic forms near the origin.
    """
    x = np.asarray(x, dtype=float)
    ft = closed_loop(f, g, Q)
    return np.einsum("...i,ij,...j->...", ft - x, symmetric_part(Q), ft + x)


def lagrangian(x: ArrayLike, f: ArrayLike, g: ArrayLike, Q: ArrayLike) -> NDArray:
    """``L(x, beta) = l(x) + beta^2`` with ``l = (x^T Q x - f~^T Q f~) / 2``, eqs. (25)-(26)."""
    b = beta(f, g, Q)
    return -0.5 * ineq12_margin(x, f, g, Q) + b * b


def rwp_fg(x: ArrayLike, model: Mapping[str, ArrayLike], f_variant: str = "paper"):
    """``f(x)`` and ``g(x)`` of eq. (6) (or Appendix 1's f) for the design ``a, b, Ts``."""
    x = np.asarray(x, dtype=float)
    f = discrete_f(x, model["a"], model["Ts"], f_variant)
    g = discrete_g(x, model["b"], model["Ts"])
    return f, g


def rwp_ineq12_margin(
    x: ArrayLike, Q: ArrayLike, model: Mapping[str, ArrayLike], f_variant: str = "paper"
) -> NDArray:
    """:func:`ineq12_margin` on the RWP model eq. (6)."""
    f, g = rwp_fg(x, model, f_variant)
    return ineq12_margin(x, f, g, Q)


def rwp_cost(
    x1: ArrayLike,
    x2: ArrayLike,
    Q: ArrayLike,
    model: Mapping[str, ArrayLike],
    f_variant: str = "paper",
) -> dict[str, NDArray]:
    """The cost functional eq. (24), truncated to the samples of trajectories ``(runs, N)``.

    ``L`` (eqs. (25)-(26)) is evaluated at every sample of the actual trajectory with the
    unsaturated ``beta`` of eq. (11) and ``f~`` of eq. (14b) (whatever input was applied).

    Returns
    -------
    dict
        ``cost`` = sum of ``L`` over the samples ``k = 0 .. N-1``, ``sum_l`` and
        ``sum_beta_sq`` (its two parts), ``V0`` = ``V(x_0)``, ``VN`` = ``V(x_{N-1})``, each of
        shape ``(runs,)``; NaN for a run with NaN samples.
    """
    x = np.stack([np.asarray(x1, dtype=float), np.asarray(x2, dtype=float)], axis=-1)
    f, g = rwp_fg(x, {k: np.asarray(v)[..., None] for k, v in model.items()}, f_variant)
    b = beta(f, g, Q)
    l_ = -0.5 * ineq12_margin(x, f, g, Q)
    v = lyapunov_value(x, Q)
    return {
        "cost": np.sum(l_ + b * b, axis=-1),
        "sum_l": np.sum(l_, axis=-1),
        "sum_beta_sq": np.sum(b * b, axis=-1),
        "V0": v[..., 0],
        "VN": v[..., -1],
    }


def rwp_linear_closed_loop(
    Q: ArrayLike, model: Mapping[str, float], f_variant: str = "paper"
) -> NDArray:
    """``A_cl`` with ``f~(x) = A_cl x + O(|x|^3)``: eq. (6) with ``sin x1 -> x1``, law eq. (11)."""
    a, b, Ts = float(model["a"]), float(model["b"]), float(model["Ts"])
    A = np.array([[1.0, float(first_row(Ts, a, f_variant))], [Ts * a, 1.0]])
    g = np.array([0.0, -Ts * b])
    gain = beta(A.T, g, Q)  # beta is linear in f: beta(x) = gain . x with f = A x
    return A + np.outer(g, gain)


def decrease_matrix(A_cl: ArrayLike, Q: ArrayLike) -> NDArray:
    """``M = A_cl^T Q_s A_cl - Q_s``: inequality (12) near the origin is ``x^T M x <= 0``."""
    Qs = symmetric_part(Q)
    A_cl = np.asarray(A_cl, dtype=float)
    M = A_cl.T @ Qs @ A_cl - Qs
    return 0.5 * (M + M.T)


def pd_q11_bound(q21: float, q22: float) -> float:
    """Smallest ``q11`` (exclusive) making ``[[q11, q21], [q21, q22]]`` positive definite."""
    if q22 <= 0:
        raise ValueError("q22 must be positive for a positive definite Q")
    return q21 * q21 / q22


def symmetric_equivalent(q11: float, q21: float, q22: float) -> NDArray:
    """``[[q11, q21], [q21, q22]]``: symmetric, same second row, hence the same law eq. (33)."""
    return np.array([[q11, q21], [q21, q22]], dtype=float)


def _relative_decrease(q11: float, q21: float, q22: float, model, f_variant: str) -> float:
    """Largest eigenvalue of ``Q^-1/2 M Q^-1/2``: ``Delta V <= lambda V`` for the linear loop."""
    Q = symmetric_equivalent(q11, q21, q22)
    M = decrease_matrix(rwp_linear_closed_loop(Q, model, f_variant), Q)
    w, U = np.linalg.eigh(Q)
    R = U @ np.diag(w**-0.5) @ U.T
    return float(np.linalg.eigvalsh(R @ M @ R).max())


def q11_decrease_interval(
    q21: float,
    q22: float,
    model: Mapping[str, float],
    f_variant: str = "paper",
    q11_max: float = 1e16,
    n_grid: int = 400,
) -> dict[str, float]:
    """The ``q11`` for which ``Q = [[q11, q21], [q21, q22]]`` is PD and ``M < 0``.

    ``M`` is affine in ``q11``, so the set where ``max eig M < 0`` is an interval; it is found
    on a log grid between the PD bound and ``q11_max`` and its ends refined with ``brentq``.
    ``best`` maximises the linearised decay rate (minimises the largest eigenvalue of
    ``Q^-1/2 M Q^-1/2``) inside it. All values are NaN when no such ``q11`` exists.
    """
    lo_pd = pd_q11_bound(q21, q22)

    def top(q11: float) -> float:
        Q = symmetric_equivalent(q11, q21, q22)
        return float(
            np.linalg.eigvalsh(
                decrease_matrix(rwp_linear_closed_loop(Q, model, f_variant), Q)
            ).max()
        )

    grid = lo_pd * np.logspace(1e-9, np.log10(q11_max / lo_pd), n_grid)
    vals = np.array([top(q) for q in grid])
    neg = np.flatnonzero(vals < 0)
    nan = {"lo": float("nan"), "hi": float("nan"), "best": float("nan"), "pd_bound": lo_pd}
    if neg.size == 0:
        return nan
    i0, i1 = neg[0], neg[-1]
    lo = grid[0] if i0 == 0 else brentq(top, grid[i0 - 1], grid[i0], xtol=1e-12 * grid[i0])
    hi = (
        grid[-1]
        if i1 == grid.size - 1
        else brentq(top, grid[i1], grid[i1 + 1], xtol=1e-12 * grid[i1])
    )
    res = minimize_scalar(
        lambda s: _relative_decrease(float(np.exp(s)), q21, q22, model, f_variant),
        bounds=(np.log(max(lo, lo_pd * (1 + 1e-9))), np.log(hi)),
        method="bounded",
        options={"xatol": 1e-6},
    )
    return {"lo": float(lo), "hi": float(hi), "best": float(np.exp(res.x)), "pd_bound": lo_pd}


def smallest_violating_radius(
    Q: ArrayLike,
    model: Mapping[str, float],
    radii: ArrayLike,
    n_angles: int = 720,
    f_variant: str = "paper",
) -> tuple[float, NDArray]:
    """Smallest ``|x|`` among states on circles of the given radii that violate ineq. (12).

    ``|x|`` is the Euclidean norm of ``(x1 [rad], x2 [rad/s])``. Returns the smallest radius
    with a violation (``inf`` if none) and the violating fraction of each circle.
    """
    radii = np.asarray(radii, dtype=float)
    th = np.linspace(0.0, 2 * np.pi, n_angles, endpoint=False)
    circle = np.exp(1j * th)  # the unit circle; no plant equation is written here
    x = radii[:, None, None] * np.stack([circle.real, circle.imag], axis=-1)[None]
    margin = rwp_ineq12_margin(x, Q, model, f_variant)
    frac = np.mean(margin > 0, axis=1)
    hit = radii[frac > 0]
    return (float(hit.min()) if hit.size else float("inf")), frac
