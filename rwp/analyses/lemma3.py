"""Lemma 3 and Lemma 2 examined: cost decomposition, the kappa curve, q11, the law u = beta + w.

Part of the ``theory_checks`` analysis (``experiments/theory.yaml``, section ``lemma3``);
its tables and figures go to ``results/theory/``.

What is computed
----------------
Cost decomposition (eqs. (24)-(26)).
    With ``L = l(x) + beta(x)^2`` and ``l(x) = V(x) - V(f~(x))`` (eq. (26); ``V`` eq. (9)
    only sees the symmetric part of ``Q``), the sum of eq. (24) over samples ``0..N-1``
    telescopes for any ``Q``::

        F_N = V(x_0) - V(x_N) + sum_k beta_k^2 + S_N,
        S_N = sum_k [V(x_{k+1}) - V(f~(x_k))]   (0 when u = beta is applied unsaturated).

    So for a run that converges (``V(x_N) -> 0``) of the unsaturated law ``u = beta``,
    ``F = V(x_0) + sum beta^2 > V(x_0)``: Lemma 3's ``F* = V(x_0)`` would need ``beta = 0``
    at every sample (the open loop). The gap is not a truncation effect. The paper's proof
    uses eq. (28), ``min {l + beta^2 + V(x+) - V(x)} = 0``, which eq. (26) does not satisfy
    at ``u = beta`` (the Hamiltonian there equals ``beta^2``): eq. (26) lacks ``- beta^2``.
Kappa curve.
    The cost eq. (24) of the scaled law ``u = kappa beta(x)`` with ``L = l(x) + u^2``
    (``l`` of eq. (26), fixed), unsaturated, over a kappa grid; Lemma 3 says ``kappa = 1``
    minimises it. The grid minimum is refined with a parabola through the three grid points
    around it. Non-converged runs (``V(x_N) > converged_tol V(x_0)``) get NaN cost.
q11 dependence.
    For ``Q = [[q11, q21], [q21, q22]]`` (symmetric, the law eq. (33) does not depend on
    ``q11``) the trajectory is the same for every ``q11`` but ``V(x_0)`` is not, so
    ``F / V(x_0) = 1 + (sum beta^2 - V(x_N)) / V(x_0)`` depends on the arbitrary ``q11``.
    The interval of ``q11`` with ``Q > 0`` and inequality (12) near the origin
    (:func:`rwp.theory.q11_decrease_interval`) is reported with it.
Lemma 2's law.
    ``u = beta + w`` with ``w = -(1 + j)^-1 h~``, ``h~ = g^T Q f~`` (eqs. (14a), (19)), also
    saturated, and ``Delta V < 0`` checked along it and along ``u = beta`` in the setups of
    the config, including those that reproduce the figures (e.g. 75 deg, |u| <= 85,
    q21 = 32e6).

The closed loops are iterated here from :mod:`rwp.theory` (``x_{k+1} = f(x_k) + g u_k``,
eq. (7a), with ``f, g`` of eq. (6) from :mod:`rwp.model`): the laws ``kappa beta`` and
``beta + w`` are not registered control laws. ``u = beta`` agrees with
:func:`rwp.sim.simulate` on law ``ioc`` to rounding (tested).

Tables (``results/theory/``)
----------------------------
``cost_decomposition.csv``
    setup, Q, x1_0_rad, u_bound, n_samples, converged (V(x_N) <= converged_tol V(x_0)),
    V0, VN, sum_beta_sq, saturation_term (S_N), sum_l, F, F_over_V0, gap_over_V0
    ((F - V0)/V0), sum_beta_sq_over_V0, identity_residual
    (``|F - (V0 - VN + sum_beta_sq + S)| / V0``), F_half_over_V0 (the same sum over the
    first half of the samples: the gap does not shrink with N).
``kappa_curve.csv``
    setup, Q, kappa, converged, F, F_over_V0, VN_over_V0.
``kappa_minimum.csv``
    setup, Q, kappa_min_grid, kappa_min (parabola-refined), F_min_over_V0,
    F_at_1_over_V0, kappa_min_at_edge, stable_kappa_lo, stable_kappa_hi (linearised
    closed loop ``A + kappa g K`` with spectral radius < 1, on the grid).
``q11_dependence.csv``
    setup, q11, positive_definite, ineq12_near_origin (largest eigenvalue of the
    linearised ``M`` < 0), V0, F_over_V0.
``q11_interval.csv``
    One row: q21, q22, pd_bound (``q21^2 / q22``), lo, hi (the ``q11`` interval with
    ``Q > 0`` and the linearised inequality (12) strict near the origin), best (fastest
    linearised decay of V inside it).
``lemma2_law.csv``
    setup, law (``beta`` | ``beta_plus_w``), Q, x1_0_rad, u_bound, q21, n_samples, diverged,
    fell, final_abs_x1, frac_at_bound, frac_dV_nonneg, max_dV_over_V0.

Summary keys (added to ``summary.json``; ``<s>`` setup, ``<q>`` in {printed, qsym})
------------------------------------------------------------------------------------
``lemma3_gap_over_V0_<s>_<q>`` ((F - V0)/V0, null where not converged),
``lemma3_sum_beta_sq_over_V0_<s>_<q>``, ``lemma3_identity_residual_max`` (over all rows),
``lemma3_converged_<s>``, ``kappa_min_<s>_<q>``, ``kappa_min_abs_dev_<s>_<q>``
(``|kappa_min - 1|``), ``kappa_F_min_over_F_at_1_<s>_<q>``, ``q11_interval_lo``,
``q11_interval_hi``, ``q11_pd_bound``, ``q11_F_over_V0_range_<s>`` ([min, max] of F/V0 over the
q11 inside the interval), ``lemma2_law_frac_dV_nonneg_<s>_<law>_<q>``,
``lemma2_law_fell_<s>_<law>``, ``lemma3_statement`` (one sentence).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, Annotated, Any, Literal

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike, NDArray
from pydantic import BaseModel, ConfigDict, Field

from rwp import model as rwp_model
from rwp import theory
from rwp.controllers.saturation import saturate
from rwp.jit import python
from rwp.metrics import fell
from rwp.model import drift, first_row
from rwp.spec.schema import StepRange

if TYPE_CHECKING:
    from matplotlib.figure import Figure

FiniteFloat = Annotated[float, Field(allow_inf_nan=False)]
Positive = Annotated[float, Field(gt=0, allow_inf_nan=False)]
#: A law maps ``(f, g)`` (shapes ``(..., 2)``) to the input ``u`` (shape ``(...)``).
Law = Callable[[NDArray, NDArray], NDArray]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class Lemma2Setup(_Strict):
    """One run of Lemma 2's law: initial angle, bound (``null`` = none), ``q21`` of Q."""

    name: Annotated[str, Field(pattern=r"^[a-z][a-z0-9_]*$")]
    x1_0: FiniteFloat
    unit: Literal["deg", "rad"]
    u_bound: Positive | None = 10.0
    q21: Positive | None = None  # None: the q21 of the configured Q
    n_samples: Annotated[int, Field(ge=2, le=1_000_000)] = 1000

    def x1_0_rad(self) -> float:
        return math.radians(self.x1_0) if self.unit == "deg" else self.x1_0


class Q11Grid(_Strict):
    """Log grid of ``q11`` from ``lo_factor`` times the PD bound to ``hi``."""

    lo_factor: Annotated[float, Field(gt=1.0, allow_inf_nan=False)] = 1.0001
    hi: Positive = 1.0e13
    n: Annotated[int, Field(ge=3, le=10_000)] = 81


class Lemma3Config(_Strict):
    """The ``lemma3`` section of ``experiments/theory.yaml``."""

    n_samples: Annotated[int, Field(ge=10, le=1_000_000)] = 3000
    converged_tol: Positive = 1.0e-12
    kappa: StepRange = StepRange(start=0.0, stop=1.5, step=0.01)
    #: Setups of the kappa curve and the q11 table (None: every unsaturated setup).
    kappa_setups: list[str] | None = None
    q11: Q11Grid = Q11Grid()
    lemma2_setups: list[Lemma2Setup] = Field(default_factory=list)


# ----------------------------------------------------------------------------- laws


def beta_law(Q: ArrayLike) -> Law:
    """``u = beta(x)``, eq. (11)."""
    return lambda f, g: theory.beta(f, g, Q)


def kappa_law(kappa: ArrayLike, Q: ArrayLike) -> Law:
    """``u = kappa beta(x)``; ``kappa`` broadcasts against the batch shape."""
    k = np.asarray(kappa, dtype=float)
    return lambda f, g: k * theory.beta(f, g, Q)


def lemma2_law(Q: ArrayLike) -> Law:
    """``u = beta + w`` with ``w = -(1 + j)^-1 h~``, ``h~ = g^T Q f~`` (eqs. (14a), (19))."""
    Q = theory.as_q(Q)

    def law(f: NDArray, g: NDArray) -> NDArray:
        b = theory.beta(f, g, Q)
        ft = f + g * b[..., None]
        h_t = np.einsum("...i,ij,...j->...", g, Q, ft)
        j = 0.5 * np.einsum("...i,ij,...j->...", g, Q, g)
        return b - h_t / (1.0 + j)

    return law


def iterate(
    x0: ArrayLike,
    n_steps: int,
    model: Mapping[str, float],
    law: Law,
    u_bound: ArrayLike = math.inf,
    f_variant: str = "paper",
) -> tuple[NDArray, NDArray]:
    """Iterate eq. (7a) ``x_{k+1} = f(x_k) + g(x_k) sat(u_k)`` for a batch of ``x0``
    (``u_bound`` broadcasts against the batch shape).

    Returns the states ``(..., n_steps + 1, 2)`` and applied inputs ``(..., n_steps)``;
    a run whose state overflows is NaN from there on.

    Each step computes what :func:`rwp.theory.rwp_fg` and
    :func:`rwp.controllers.saturation.saturate` compute, with the same operations, but what
    does not change from step to step is taken once: ``g(x) = (0, -Ts b)`` (it depends on
    the batch's shape only), the coefficients of ``f`` and the check of the bound.
    """
    x = np.array(x0, dtype=float)
    xs = np.empty((*x.shape[:-1], n_steps + 1, 2))
    us = np.empty((*x.shape[:-1], n_steps))
    xs[..., 0, :] = x
    g = theory.rwp_fg(x, model, f_variant)[1]
    t1 = first_row(model["Ts"], model["a"], f_variant)  # as discrete_f takes them
    ts_a = np.asarray(model["Ts"], dtype=float) * np.asarray(model["a"], dtype=float)
    f_of, clip_to = python(drift), python(rwp_model.saturate)
    bound = np.asarray(u_bound, dtype=float)
    if n_steps > 0:
        saturate(np.zeros(()), bound)  # the bound's check, once
    with np.errstate(over="ignore", invalid="ignore"):
        for k in range(n_steps):
            f1, f2 = f_of(x[..., 0], x[..., 1], t1, ts_a)
            f = np.stack(np.broadcast_arrays(f1, f2), axis=-1)
            u = np.asarray(clip_to(np.asarray(law(f, g), dtype=float), bound), dtype=float)
            x = f + g * u[..., None]
            x = np.where(np.isfinite(x).all(axis=-1, keepdims=True), x, np.nan)
            xs[..., k + 1, :] = x
            us[..., k] = u
    return xs, us


# ----------------------------------------------------------------------------- costs


def cost_terms(
    xs: ArrayLike, us: ArrayLike, Q: ArrayLike, model: Mapping[str, float],
    f_variant: str = "paper", weight: Literal["beta", "u"] = "beta",
) -> dict[str, NDArray]:  # fmt: skip
    """Eq. (24) summed over ``k = 0..N-1`` and the terms of its telescoped form.

    ``weight="beta"`` sums ``l + beta^2`` (eq. (25) as printed); ``weight="u"`` sums
    ``l + u^2`` (the cost of a law other than ``beta``). See the module docstring.
    """
    xs, us = np.asarray(xs, dtype=float), np.asarray(us, dtype=float)
    x, nxt = xs[..., :-1, :], xs[..., 1:, :]
    f, g = theory.rwp_fg(x, model, f_variant)
    b = theory.beta(f, g, Q)
    ft = f + g * b[..., None]
    Qs = theory.symmetric_part(Q)
    l_ = -0.5 * theory.ineq12_margin(x, f, g, Q)
    sat = 0.5 * np.einsum("...i,ij,...j->...", nxt - ft, Qs, nxt + ft)  # V(x+) - V(f~)
    v = theory.lyapunov_value(xs, Q)
    w = b * b if weight == "beta" else us * us
    return {
        "F": np.sum(l_ + w, axis=-1),
        "sum_l": np.sum(l_, axis=-1),
        "sum_beta_sq": np.sum(b * b, axis=-1),
        "sum_u_sq": np.sum(us * us, axis=-1),
        "saturation_term": np.sum(sat, axis=-1),
        "V0": v[..., 0],
        "VN": v[..., -1],
    }


def hamiltonian(
    x: ArrayLike, u: ArrayLike, Q: ArrayLike, model: Mapping[str, float], f_variant: str = "paper"
) -> NDArray:
    """``H(x, u) = l(x) + u^2 + V(f + g u) - V(x)`` (eqs. (26)-(28), with ``u`` for ``beta``).

    At ``u = beta`` it equals ``beta^2`` (not 0 as eq. (28) needs); for a symmetric ``Q`` its
    minimiser over ``u`` is ``beta / 2``.
    """
    x = np.asarray(x, dtype=float)
    u = np.asarray(u, dtype=float)
    f, g = theory.rwp_fg(x, model, f_variant)
    l_ = -0.5 * theory.ineq12_margin(x, f, g, Q)
    nxt = f + g * u[..., None]
    return l_ + u * u + theory.lyapunov_value(nxt, Q) - theory.lyapunov_value(x, Q)


def linear_gain(Q: ArrayLike, model: Mapping[str, float], f_variant: str = "paper") -> NDArray:
    """``K`` with ``beta(x) = K x + O(|x|^3)`` (eq. (11) on eq. (6) with ``sin x1 -> x1``)."""
    a, b, Ts = (float(model[k]) for k in ("a", "b", "Ts"))
    A = np.array([[1.0, Ts * a if f_variant == "appendix" else Ts], [Ts * a, 1.0]])
    g = np.array([0.0, -Ts * b])
    Q = theory.as_q(Q)
    return -(g @ Q @ A) / (1.0 + 0.5 * g @ Q @ g)


def stable_kappa_range(
    kappas: NDArray, Q: ArrayLike, model: Mapping[str, float], f_variant: str = "paper"
) -> tuple[float, float]:
    """Smallest and largest grid ``kappa`` whose linearised loop ``A + kappa g K`` is stable."""
    a, b, Ts = (float(model[k]) for k in ("a", "b", "Ts"))
    A = np.array([[1.0, Ts * a if f_variant == "appendix" else Ts], [Ts * a, 1.0]])
    g = np.array([0.0, -Ts * b])
    K = linear_gain(Q, model, f_variant)
    rho = np.array([np.abs(np.linalg.eigvals(A + k * np.outer(g, K))).max() for k in kappas])
    ok = kappas[rho < 1.0]
    return (float(ok.min()), float(ok.max())) if ok.size else (math.nan, math.nan)


def refine_minimum(kappas: NDArray, cost: NDArray) -> tuple[float, float, bool]:
    """Grid argmin of ``cost`` (NaN ignored), parabola-refined; ``(k_grid, k_ref, at_edge)``."""
    finite = np.isfinite(cost)
    if not finite.any():
        return math.nan, math.nan, False
    i = int(np.nanargmin(np.where(finite, cost, np.nan)))
    at_edge = i == 0 or i == len(kappas) - 1 or not (finite[i - 1] and finite[i + 1])
    if at_edge:
        return float(kappas[i]), float(kappas[i]), True
    (k0, k1, k2), (c0, c1, c2) = kappas[i - 1 : i + 2], cost[i - 1 : i + 2]
    denom = (k0 - k1) * (k0 - k2) * (k1 - k2)
    A = (k2 * (c1 - c0) + k1 * (c0 - c2) + k0 * (c2 - c1)) / denom
    B = (k2 * k2 * (c0 - c1) + k1 * k1 * (c2 - c0) + k0 * k0 * (c1 - c2)) / denom
    k_ref = -B / (2 * A) if A > 0 else k1
    return float(kappas[i]), float(k_ref), False


# ----------------------------------------------------------------------------- analysis


def _none(value: float) -> float | None:
    return float(value) if np.isfinite(value) else None


def run_lemma3(
    cfg: Lemma3Config,
    setups: list[Any],
    Qs: Mapping[str, NDArray],
    model: Mapping[str, float],
    q11_for: Callable[[float], float],
) -> tuple[dict[str, pd.DataFrame], dict[str, Figure], dict[str, Any], dict[str, str]]:
    """Tables, figures, summary keys and captions of the module docstring.

    ``setups`` are the ``theory_checks`` setups (``name``, ``x0_rad()``, ``u_bound``);
    ``Qs`` maps ``printed``/``qsym`` to Q; ``q11_for(q21)`` gives the ``q11`` of the
    symmetric equivalent for another ``q21`` (Lemma 2 setups).
    """
    n = cfg.n_samples
    summary: dict[str, Any] = {}
    by_name = {s.name: s for s in setups}

    # -- cost decomposition per run, u = beta (saturated where the setup is); the setups
    # iterated as one batch per Q (each run's values are those of iterating it alone)
    bounds = np.array([math.inf if s.u_bound is None else s.u_bound for s in setups])
    starts = np.array([s.x0_rad() for s in setups], dtype=float).reshape(len(setups), 2)
    runs = {qn: iterate(starts, n, model, beta_law(Q), bounds) for qn, Q in Qs.items()}
    rows, resid = [], []
    for i, s in enumerate(setups):
        bound = math.inf if s.u_bound is None else s.u_bound
        x0 = np.array(s.x0_rad())
        for qn, Q in Qs.items():
            xs, us = runs[qn][0][i], runs[qn][1][i]
            t = {k: float(v) for k, v in cost_terms(xs, us, Q, model).items()}
            half = cost_terms(xs[: n // 2 + 1], us[: n // 2], Q, model)
            conv = bool(np.isfinite(t["VN"]) and abs(t["VN"]) <= cfg.converged_tol * abs(t["V0"]))
            ident = abs(t["F"] - (t["V0"] - t["VN"] + t["sum_beta_sq"] + t["saturation_term"]))
            r = ident / abs(t["V0"]) if np.isfinite(ident) else math.nan
            resid.append(r)
            rows.append({
                "setup": s.name, "Q": qn, "x1_0_rad": float(x0[0]), "u_bound": bound,
                "n_samples": n, "converged": conv, "V0": t["V0"], "VN": t["VN"],
                "sum_beta_sq": t["sum_beta_sq"], "saturation_term": t["saturation_term"],
                "sum_l": t["sum_l"], "F": t["F"], "F_over_V0": t["F"] / t["V0"],
                "gap_over_V0": (t["F"] - t["V0"]) / t["V0"],
                "sum_beta_sq_over_V0": t["sum_beta_sq"] / t["V0"],
                "identity_residual": r,
                "F_half_over_V0": float(half["F"]) / t["V0"],
            })  # fmt: skip
            key = f"{s.name}_{qn}"
            summary[f"lemma3_gap_over_V0_{key}"] = (
                _none((t["F"] - t["V0"]) / t["V0"]) if conv else None
            )
            summary[f"lemma3_sum_beta_sq_over_V0_{key}"] = _none(t["sum_beta_sq"] / t["V0"])
            summary[f"lemma3_converged_{s.name}"] = conv
    summary["lemma3_identity_residual_max"] = _none(float(np.nanmax(resid)))
    decomposition = pd.DataFrame(rows)

    # -- kappa curve, unsaturated
    kappas = np.round(np.array(cfg.kappa.values()), 12)
    k_rows, m_rows, curves = [], [], {}
    kappa_setups = (
        [s.name for s in setups if s.u_bound is None]
        if cfg.kappa_setups is None
        else cfg.kappa_setups
    )
    for name in kappa_setups:
        if name not in by_name:
            raise ValueError(f"lemma3.kappa_setups: unknown setup {name!r}")
        x0 = np.broadcast_to(np.array(by_name[name].x0_rad()), (len(kappas), 2))
        for qn, Q in Qs.items():
            xs, us = iterate(x0, n, model, kappa_law(kappas, Q))
            terms = cost_terms(xs, us, Q, model, weight="u")
            small = np.abs(terms["VN"]) <= cfg.converged_tol * np.abs(terms["V0"])
            conv = np.isfinite(terms["VN"]) & small
            F = np.where(conv, terms["F"], np.nan)
            v0 = float(terms["V0"][0])
            curves[(name, qn)] = F / v0
            for k, c, f_, vn in zip(kappas, conv, F, terms["VN"], strict=True):
                k_rows.append({"setup": name, "Q": qn, "kappa": float(k), "converged": bool(c),
                               "F": float(f_), "F_over_V0": float(f_) / v0,
                               "VN_over_V0": float(vn) / v0})  # fmt: skip
            kg, kr, edge = refine_minimum(kappas, F)
            lo, hi = stable_kappa_range(kappas, Q, model)
            i1 = int(np.argmin(np.abs(kappas - 1.0)))
            m_rows.append({
                "setup": name, "Q": qn, "kappa_min_grid": kg, "kappa_min": kr,
                "F_min_over_V0": float(np.nanmin(F)) / v0, "F_at_1_over_V0": float(F[i1]) / v0,
                "kappa_min_at_edge": edge, "stable_kappa_lo": lo, "stable_kappa_hi": hi,
            })  # fmt: skip
            key = f"{name}_{qn}"
            summary[f"kappa_min_{key}"] = _none(kr)
            summary[f"kappa_min_abs_dev_{key}"] = _none(abs(kr - 1.0))
            summary[f"kappa_F_min_over_F_at_1_{key}"] = _none(float(np.nanmin(F) / F[i1]))

    # -- q11 dependence (symmetric Q, same second row)
    q21, q22 = float(Qs["printed"][1, 0]), float(Qs["printed"][1, 1])
    interval = theory.q11_decrease_interval(q21, q22, model)
    pd_bound = interval["pd_bound"]
    q11s = np.unique(np.concatenate([
        np.geomspace(pd_bound * cfg.q11.lo_factor, cfg.q11.hi, cfg.q11.n),
        [v for v in (interval["lo"], interval["hi"], interval["best"]) if np.isfinite(v)],
    ]))  # fmt: skip
    q_rows = []
    summary.update({"q11_pd_bound": pd_bound, "q11_interval_lo": _none(interval["lo"]),
                    "q11_interval_hi": _none(interval["hi"])})  # fmt: skip
    starts = np.array([by_name[name].x0_rad() for name in kappa_setups], dtype=float)
    xs_all, us_all = iterate(starts.reshape(-1, 2), n, model, beta_law(Qs["qsym"]))
    for j, name in enumerate(kappa_setups):
        xs, us = xs_all[j], us_all[j]
        inside = []
        for q11 in q11s:
            Q = theory.symmetric_equivalent(q11, q21, q22)
            t = {k: float(v) for k, v in cost_terms(xs, us, Q, model).items()}
            M = theory.decrease_matrix(theory.rwp_linear_closed_loop(Q, model), Q)
            near = bool(np.linalg.eigvalsh(M).max() < 0)
            pdq = bool(theory.symmetric_eigenvalues(Q)[0] > 0)
            q_rows.append({"setup": name, "q11": float(q11), "positive_definite": pdq,
                           "ineq12_near_origin": near, "V0": t["V0"],
                           "F_over_V0": t["F"] / t["V0"]})  # fmt: skip
            if near and pdq:
                inside.append(t["F"] / t["V0"])
        summary[f"q11_F_over_V0_range_{name}"] = (
            [float(min(inside)), float(max(inside))] if inside else None
        )
    q11_table = pd.DataFrame(q_rows)

    # -- Lemma 2's law u = beta + w, and u = beta, in the configured setups; the setups of
    # one law (the same q21 and run length) iterated as one batch
    laws = (("beta", beta_law), ("beta_plus_w", lemma2_law))
    groups: dict[tuple[float, int], list[int]] = {}
    for i, s in enumerate(cfg.lemma2_setups):
        groups.setdefault((q21 if s.q21 is None else s.q21, s.n_samples), []).append(i)
    lemma2_runs: dict[tuple[int, str], tuple[NDArray, NDArray]] = {}
    for (q21_s, n_s), members in groups.items():
        Qp = np.array(Qs["printed"], dtype=float)
        Qp[1, 0] = q21_s
        chosen = [cfg.lemma2_setups[i] for i in members]
        starts = np.array([[s.x1_0_rad(), 0.0] for s in chosen])
        bounds = np.array([math.inf if s.u_bound is None else s.u_bound for s in chosen])
        for law_name, make in laws:
            xs_all, us_all = iterate(starts, n_s - 1, model, make(Qp), bounds)
            for j, i in enumerate(members):
                lemma2_runs[(i, law_name)] = (xs_all[j], us_all[j])
    l_rows = []
    for i, s in enumerate(cfg.lemma2_setups):
        bound = math.inf if s.u_bound is None else s.u_bound
        q21_s = q21 if s.q21 is None else s.q21
        Qp = np.array(Qs["printed"], dtype=float)
        Qp[1, 0] = q21_s
        Qset = {"printed": Qp, "qsym": theory.symmetric_equivalent(q11_for(q21_s), q21_s, q22)}
        x0 = np.array([s.x1_0_rad(), 0.0])
        for law_name, _ in laws:
            # the law eq. (11)/(19) with the printed Q; V measured with each Q
            xs, us = lemma2_runs[(i, law_name)]
            fallen = bool(fell(xs[None, :, 0])[0])
            for qn, Q in Qset.items():
                v = theory.lyapunov_value(xs, Q)
                dv = theory.delta_v(xs[None, :, 0], xs[None, :, 1], Q)[0]
                dv = dv[np.isfinite(dv)]
                frac = float(np.mean(dv >= 0)) if dv.size else math.nan
                l_rows.append({
                    "setup": s.name, "law": law_name, "Q": qn, "x1_0_rad": float(x0[0]),
                    "u_bound": bound, "q21": q21_s, "n_samples": s.n_samples,
                    "diverged": bool(~np.isfinite(xs).all()), "fell": fallen,
                    "final_abs_x1": abs(float(xs[-1, 0])),
                    "frac_at_bound": float(np.mean(np.abs(us) >= bound)) if np.isfinite(bound)
                    else 0.0,
                    "frac_dV_nonneg": frac,
                    "max_dV_over_V0": float(dv.max() / v[0]) if dv.size else math.nan,
                })  # fmt: skip
                summary[f"lemma2_law_frac_dV_nonneg_{s.name}_{law_name}_{qn}"] = _none(frac)
            summary[f"lemma2_law_fell_{s.name}_{law_name}"] = fallen
    lemma2 = pd.DataFrame(l_rows)

    unsat = decomposition[decomposition["converged"] & ~np.isfinite(decomposition["u_bound"])]
    gaps = unsat["gap_over_V0"]
    summary["lemma3_statement"] = (
        "F = V(x0) - V(x_N) + sum beta^2 (+ a saturation term) for every Q; in every "
        f"converged unsaturated run the gap (F - V(x0))/V(x0) = sum beta^2 / V(x0) lies in "
        f"[{gaps.min():.4g}, {gaps.max():.4g}]: F* = V(x0) fails, not by truncation."
        if len(gaps)
        else "No unsaturated run converged: the decomposition is shown for finite N only."
    )
    figures = {
        "kappa_curve_plot": _kappa_figure(kappas, curves),
        "q11_dependence_plot": _q11_figure(q11_table, interval),
    }
    captions = {
        "cost_decomposition": "Cost eq. (24) of u = beta along each run and its telescoped "
        "terms F = V(x0) - V(x_N) + sum beta^2 + S (S: saturation term, 0 unsaturated); "
        "gap_over_V0 = (F - V(x0))/V(x0) is the failure of Lemma 3's F* = V(x0).",
        "kappa_curve": "Cost eq. (24) with L = l(x) + u^2 of u = kappa beta, unsaturated, per "
        "kappa; NaN where the run has not converged.",
        "kappa_minimum": "Minimiser of the kappa curve (grid and parabola-refined) against "
        "Lemma 3's kappa = 1, and the kappa range where the linearised loop is stable.",
        "q11_dependence": "F/V(x0) of u = beta for Q = [[q11, q21], [q21, q22]]: the law and "
        "the trajectory do not depend on q11, the ratio does.",
        "q11_interval": "The q11 of Q = [[q11, q21], [q21, q22]] for which Q > 0 (above "
        "pd_bound = q21^2/q22) and inequality (12) holds near the origin (linearised decrease "
        "matrix negative definite): lo < q11 < hi.",
        "lemma2_law": "Lemma 2's law u = beta + w (eq. (19)) and u = beta, saturated as "
        "configured: fraction of steps with Delta V >= 0 for the printed Q and Q_sym.",
        "kappa_curve_plot": "F/V(x0) of u = kappa beta (unsaturated); Lemma 3 puts the minimum "
        "at kappa = 1 (dashed).",
        "q11_dependence_plot": "F/V(x0) of u = beta against the arbitrary q11 of a symmetric Q "
        "with the printed second row; shaded: Q > 0 and inequality (12) near the origin.",
    }
    tables = {
        "cost_decomposition": decomposition,
        "kappa_curve": pd.DataFrame(k_rows),
        "kappa_minimum": pd.DataFrame(m_rows),
        "q11_dependence": q11_table,
        "q11_interval": pd.DataFrame(
            [{"q21": q21, "q22": q22, **{k: interval[k] for k in ("pd_bound", "lo", "hi", "best")}}]
        ),  # fmt: skip
        "lemma2_law": lemma2,
    }
    return tables, figures, summary, captions


def _kappa_figure(kappas: NDArray, curves: Mapping[tuple[str, str], NDArray]) -> Figure:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7.0, 3.6))
    fig.subplots_adjust(left=0.11, right=0.97, bottom=0.15, top=0.9)
    ax = fig.add_subplot()
    for (name, qn), c in curves.items():
        ax.plot(kappas, c, lw=1.3, label=f"{name}, Q {qn}")
        i = int(np.nanargmin(c)) if np.isfinite(c).any() else None
        if i is not None:
            ax.plot(kappas[i], c[i], "o", ms=4, color=ax.lines[-1].get_color())
    ax.axvline(1.0, ls="--", color="0.4", lw=1.0)
    ax.set_yscale("log")
    ax.set_xlabel("kappa (u = kappa beta)")
    ax.set_ylabel("F / V(x0)")
    ax.set_title("Cost eq. (24) of u = kappa beta, unsaturated (dots: minima)")
    ax.legend(fontsize=7)
    return fig


def _q11_figure(table: pd.DataFrame, interval: Mapping[str, float]) -> Figure:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7.0, 3.6))
    fig.subplots_adjust(left=0.11, right=0.97, bottom=0.15, top=0.9)
    ax = fig.add_subplot()
    for name, sub in table.groupby("setup", sort=False):
        ax.semilogx(sub["q11"], sub["F_over_V0"], lw=1.3, label=str(name))
    if np.isfinite(interval["lo"]) and np.isfinite(interval["hi"]):
        ax.axvspan(interval["lo"], interval["hi"], color="0.85", label="Q > 0 and (12) near 0")
    ax.axhline(1.0, ls="--", color="0.4", lw=1.0)
    ax.set_xlabel("q11 of Q = [[q11, q21], [q21, q22]]")
    ax.set_ylabel("F / V(x0)")
    ax.set_title("Lemma 3's ratio depends on the arbitrary q11 (same law eq. (33))")
    ax.legend(fontsize=7)
    return fig
