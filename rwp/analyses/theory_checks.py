"""Numerical checks of Lemmas 1-3 (Section 3) for the printed Q and a symmetric equivalent.

For the printed ``Q`` (Appendix 1, line 9) and for ``Q_sym = [[q11', q21], [q21, q22]]``
(symmetric, same second row, hence the same law eq. (33)) this analysis evaluates

- the symmetry of ``Q`` and the eigenvalues of its symmetric part (eq. (8) asks ``Q = Q^T > 0``);
- along the closed-loop trajectories of each setup (discrete model eq. (4), law eq. (33),
  saturation as in Appendix 1): ``Delta V`` per step with ``V = 1/2 x^T Q x`` (eqs. (9),
  (15)) and the fraction of steps with ``Delta V >= 0`` (Lemma 2, eq. (23) claims < 0);
- inequality (12) on a state grid: the fraction of grid points violating it, and whether the
  violating set reaches the origin, from the linearisation (``x^T M x`` with
  ``M = A_cl^T Q_s A_cl - Q_s``, see :mod:`rwp.theory`) and numerically on circles of radii
  down to ``10^radius_min_exp``;
- the cost functional eq. (24) with ``L`` of eqs. (25)-(26) summed along each trajectory,
  against ``V(x0)`` (Lemma 3 states ``F* = V(x0)``);
- the wheel speed at the end of each run (``theta'' = c u``, c = 198).

``q11'`` is, unless the config fixes it, the value inside the interval where ``Q_sym`` is PD
and the linearised ``M`` is negative definite that maximises the linearised decay rate of
``V`` (:func:`rwp.theory.q11_decrease_interval`); the law does not depend on it.

Tables
------
``q_matrices.csv``
    One row per Q (``printed``, ``qsym``): q11, q12, q21, q22, symmetric, sym_eig_min,
    sym_eig_max, positive_definite, lin_M_eig_min, lin_M_eig_max.
``lemma_checks.csv``
    One row per setup x Q: setup, Q, x1_0_rad, x2_0, u_bound, n_samples, diverged, fell,
    final_abs_x1, frac_at_bound, n_steps, frac_dV_nonneg, max_dV, frac_ineq12_violated_along,
    V0, VN, sum_l, sum_beta_sq, cost, cost_over_V0, final_wheel_speed.
``ineq12_grid.csv``
    One row per Q: x1_max_rad, x2_max_rad_s, n_grid, violation_fraction,
    min_violating_norm_grid, min_violating_radius_rings, lin_M_eig_max, reaches_origin.
``ineq12_rings.csv``
    One row per Q x radius: Q, radius, violation_fraction (fraction of the circle).

Summary (``summary.json``; ``<q>`` in {printed, qsym}, ``<s>`` a setup name of the config;
``null`` stands for "none"/infinite)
-----------------------------------------------------------------------------------------
q_printed, q_printed_symmetric, q_printed_sym_eigs, q_printed_sym_min_eig,
q_printed_positive_definite, q_sym_equivalent, q_sym_q11, q_sym_q11_pd_bound,
q_sym_q11_interval_lo, q_sym_q11_interval_hi, q_sym_min_eig, q_sym_positive_definite,
same_law_max_abs_du (max |u_printed - u_qsym| over the grid, eq. (11) with each Q),
ineq12_violation_fraction_<q>, ineq12_violation_reaches_origin_<q>,
ineq12_min_violating_norm_<q>, ineq12_lin_M_eig_max_<q>,
lemma2_frac_dV_nonneg_<s>_<q>, lemma2_max_dV_<s>_<q>, lemma3_cost_over_V0_<s>_<q>,
lemma3_cost_<s>_<q>, lemma3_V0_<s>_<q>, final_wheel_speed_<s>, diverged_<s>, fell_<s>,
final_abs_x1_<s>, setups (names in order).

Lemma 3 and Lemma 2 examined (config section ``lemma3``): the tables
``cost_decomposition``, ``kappa_curve``, ``kappa_minimum``, ``q11_dependence``,
``q11_interval``, ``lemma2_law``, the figures ``kappa_curve_plot`` and
``q11_dependence_plot`` and their summary keys are documented in
:mod:`rwp.analyses.lemma3`.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, Literal

import numpy as np
import pandas as pd
from pydantic import BaseModel, ConfigDict, Field, model_validator

from rwp import theory
from rwp.analyses.lemma3 import Lemma3Config, run_lemma3
from rwp.analyses.registry import (
    AnalysisContext,
    AnalysisDef,
    AnalysisOutput,
    Cost,
    register,
)
from rwp.analyses.ts_study import power_of_ten_ticks
from rwp.controllers.ioc import APPENDIX_Q
from rwp.metrics import fell, fraction_at_bound
from rwp.sim import simulate
from rwp.spec.schema import PlantSpec

if TYPE_CHECKING:
    from matplotlib.figure import Figure

FiniteFloat = Annotated[float, Field(allow_inf_nan=False)]
Q_NAMES = ("printed", "qsym")


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class SetupConfig(_Strict):
    """One closed-loop run: initial state and saturation (``u_bound: null`` = none)."""

    name: Annotated[str, Field(pattern=r"^[a-z][a-z0-9_]*$")]
    x1_0: FiniteFloat
    x2_0: FiniteFloat = 0.0
    unit: Literal["deg", "rad"]
    u_bound: Annotated[float, Field(gt=0, allow_inf_nan=False)] | None = 10.0
    n_samples: Annotated[int, Field(ge=2, le=1_000_000)] = 1000

    def x0_rad(self) -> tuple[float, float]:
        """``(x1(0), x2(0))`` in rad, rad/s; degrees convert as Appendix 1 line 6."""
        if self.unit == "deg":
            return self.x1_0 * math.pi / 180, self.x2_0 * math.pi / 180
        return self.x1_0, self.x2_0


class GridConfig(_Strict):
    """State grid for inequality (12): ``|x1| <= x1_max_rad``, ``|x2| <= x2_max_rad_s``."""

    x1_max_rad: Annotated[float, Field(gt=0, allow_inf_nan=False)] = math.pi / 2
    x2_max_rad_s: Annotated[float, Field(gt=0, allow_inf_nan=False)] = 10.0
    n: Annotated[int, Field(ge=3, le=4001)] = 401
    radius_min_exp: FiniteFloat = -8.0
    radius_max_exp: FiniteFloat = 0.0
    n_radii: Annotated[int, Field(ge=2, le=1000)] = 33
    n_angles: Annotated[int, Field(ge=8, le=100_000)] = 720

    @model_validator(mode="after")
    def _radii(self) -> GridConfig:
        if self.radius_min_exp >= self.radius_max_exp:
            raise ValueError("radius_min_exp must be below radius_max_exp")
        return self


class TheoryConfig(_Strict):
    """Config of the ``theory_checks`` analysis."""

    q: Annotated[list[list[FiniteFloat]], Field(min_length=2, max_length=2)] = [
        list(APPENDIX_Q[0]),
        list(APPENDIX_Q[1]),
    ]
    q11_sym: Annotated[float, Field(gt=0, allow_inf_nan=False)] | None = None
    plant: PlantSpec = PlantSpec()
    setups: Annotated[list[SetupConfig], Field(min_length=1)]
    grid: GridConfig = GridConfig()
    lemma3: Lemma3Config = Lemma3Config()

    @model_validator(mode="after")
    def _check(self) -> TheoryConfig:
        if any(len(row) != 2 for row in self.q):
            raise ValueError("q must be a 2x2 matrix [[q11, q12], [q21, q22]]")
        if self.q[1][1] <= 0:
            raise ValueError("q22 must be positive")
        names = [s.name for s in self.setups]
        if len(set(names)) != len(names):
            raise ValueError("setup names must be unique")
        return self


def _finite_or_none(value: float) -> float | None:
    return float(value) if np.isfinite(value) else None


def _q_matrices(cfg: TheoryConfig, model: dict[str, float]) -> tuple[dict[str, np.ndarray], dict]:
    Qp = theory.as_q(cfg.q)
    q21, q22 = float(Qp[1, 0]), float(Qp[1, 1])
    interval = theory.q11_decrease_interval(q21, q22, model)
    q11 = cfg.q11_sym if cfg.q11_sym is not None else interval["best"]
    if not np.isfinite(q11):  # no q11 gives a linearised decrease: take 2x the PD bound
        q11 = 2.0 * interval["pd_bound"]
    return {"printed": Qp, "qsym": theory.symmetric_equivalent(q11, q21, q22)}, interval


def _q11_for(q21: float, q22: float, model: dict[str, float]) -> float:
    """The ``q11`` of the symmetric equivalent for ``q21`` (as :func:`_q_matrices` picks it)."""
    interval = theory.q11_decrease_interval(q21, q22, model)
    return interval["best"] if np.isfinite(interval["best"]) else 2.0 * interval["pd_bound"]


def run_theory_checks(cfg: BaseModel, ctx: AnalysisContext) -> AnalysisOutput:
    """Evaluate the checks of the module docstring; see there for tables and summary keys."""
    assert isinstance(cfg, TheoryConfig)  # the registry validated it with config_model
    del ctx
    pl = cfg.plant
    model = {"a": pl.a, "b": pl.b, "Ts": pl.Ts}
    Qs, interval = _q_matrices(cfg, model)
    q21, q22 = float(Qs["printed"][1, 0]), float(Qs["printed"][1, 1])
    summary: dict[str, Any] = {"setups": [s.name for s in cfg.setups]}

    q_rows = []
    lin_top = {}
    for name, Q in Qs.items():
        eig = theory.symmetric_eigenvalues(Q)
        M = theory.decrease_matrix(theory.rwp_linear_closed_loop(Q, model), Q)
        m_eig = np.linalg.eigvalsh(M)
        lin_top[name] = float(m_eig.max())
        q_rows.append(
            {
                "Q": name,
                "q11": Q[0, 0],
                "q12": Q[0, 1],
                "q21": Q[1, 0],
                "q22": Q[1, 1],
                "symmetric": theory.is_symmetric(Q),
                "sym_eig_min": eig[0],
                "sym_eig_max": eig[1],
                "positive_definite": bool(eig[0] > 0),
                "lin_M_eig_min": m_eig[0],
                "lin_M_eig_max": m_eig[1],
            }
        )
    eig_p = theory.symmetric_eigenvalues(Qs["printed"])
    eig_s = theory.symmetric_eigenvalues(Qs["qsym"])
    summary.update(
        {
            "q_printed": Qs["printed"].tolist(),
            "q_printed_symmetric": theory.is_symmetric(Qs["printed"]),
            "q_printed_sym_eigs": eig_p.tolist(),
            "q_printed_sym_min_eig": float(eig_p[0]),
            "q_printed_positive_definite": bool(eig_p[0] > 0),
            "q_sym_equivalent": Qs["qsym"].tolist(),
            "q_sym_q11": float(Qs["qsym"][0, 0]),
            "q_sym_q11_pd_bound": float(interval["pd_bound"]),
            "q_sym_q11_interval_lo": _finite_or_none(interval["lo"]),
            "q_sym_q11_interval_hi": _finite_or_none(interval["hi"]),
            "q_sym_min_eig": float(eig_s[0]),
            "q_sym_positive_definite": bool(eig_s[0] > 0),
        }
    )

    # inequality (12) on the grid and on circles around the origin
    g = cfg.grid
    x1g, x2g = np.meshgrid(
        np.linspace(-g.x1_max_rad, g.x1_max_rad, g.n),
        np.linspace(-g.x2_max_rad_s, g.x2_max_rad_s, g.n),
    )
    xg = np.stack([x1g, x2g], axis=-1)
    radii = np.logspace(g.radius_min_exp, g.radius_max_exp, g.n_radii)
    f, gg = theory.rwp_fg(xg, model)
    summary["same_law_max_abs_du"] = float(
        np.max(np.abs(theory.beta(f, gg, Qs["printed"]) - theory.beta(f, gg, Qs["qsym"])))
    )
    grid_rows, ring_rows, maps = [], [], {}
    for name, Q in Qs.items():
        viol = theory.rwp_ineq12_margin(xg, Q, model) > 0
        maps[name] = viol
        norms = np.hypot(x1g, x2g)[viol]
        r_min, frac = theory.smallest_violating_radius(Q, model, radii, g.n_angles)
        reaches = bool(lin_top[name] > 0)
        grid_rows.append(
            {
                "Q": name,
                "x1_max_rad": g.x1_max_rad,
                "x2_max_rad_s": g.x2_max_rad_s,
                "n_grid": g.n,
                "violation_fraction": float(viol.mean()),
                "min_violating_norm_grid": float(norms.min()) if norms.size else np.inf,
                "min_violating_radius_rings": r_min,
                "lin_M_eig_max": lin_top[name],
                "reaches_origin": reaches,
            }
        )
        ring_rows += [
            {"Q": name, "radius": r, "violation_fraction": fr}
            for r, fr in zip(radii, frac, strict=True)
        ]
        summary[f"ineq12_violation_fraction_{name}"] = float(viol.mean())
        summary[f"ineq12_violation_reaches_origin_{name}"] = reaches
        summary[f"ineq12_min_violating_norm_{name}"] = _finite_or_none(r_min)
        summary[f"ineq12_lin_M_eig_max_{name}"] = lin_top[name]

    # along trajectories
    lemma_rows, trajs = [], {}
    for s in cfg.setups:
        x0 = np.array([s.x0_rad()])
        bound = np.inf if s.u_bound is None else s.u_bound
        traj = simulate(
            "ioc",
            x0,
            s.n_samples,
            params={"q21": q21, "q22": q22},
            options={"f_variant": "paper"},
            plant={"a": pl.a, "b": pl.b, "c": pl.c, "Ts": pl.Ts},
            u_bound=bound,
            backend="numpy",
        )
        trajs[s.name] = traj
        w_end = float(traj.wheel_speed[0, -1])
        summary[f"final_wheel_speed_{s.name}"] = _finite_or_none(w_end)
        summary[f"diverged_{s.name}"] = bool(traj.diverged[0])
        summary[f"fell_{s.name}"] = bool(fell(traj.x1)[0])
        summary[f"final_abs_x1_{s.name}"] = _finite_or_none(abs(float(traj.x1[0, -1])))
        xs = np.stack([traj.x1[0], traj.x2[0]], axis=-1)
        for name, Q in Qs.items():
            dv = theory.delta_v(traj.x1, traj.x2, Q)[0]
            dv = dv[np.isfinite(dv)]
            cost = theory.rwp_cost(traj.x1, traj.x2, Q, model)
            along = theory.rwp_ineq12_margin(xs, Q, model)
            along = along[np.isfinite(along)]
            c0 = float(cost["cost"][0])
            v0 = float(cost["V0"][0])
            ratio = c0 / v0 if v0 != 0 else np.inf
            frac_nonneg = float(np.mean(dv >= 0)) if dv.size else np.nan
            lemma_rows.append(
                {
                    "setup": s.name,
                    "Q": name,
                    "x1_0_rad": x0[0, 0],
                    "x2_0": x0[0, 1],
                    "u_bound": bound,
                    "n_samples": s.n_samples,
                    "diverged": bool(traj.diverged[0]),
                    "fell": bool(fell(traj.x1)[0]),
                    "final_abs_x1": abs(float(traj.x1[0, -1])),
                    "frac_at_bound": float(fraction_at_bound(traj.u, traj.u_bound)[0]),
                    "n_steps": int(dv.size),
                    "frac_dV_nonneg": frac_nonneg,
                    "max_dV": float(dv.max()) if dv.size else np.nan,
                    "frac_ineq12_violated_along": float(np.mean(along > 0)),
                    "V0": v0,
                    "VN": float(cost["VN"][0]),
                    "sum_l": float(cost["sum_l"][0]),
                    "sum_beta_sq": float(cost["sum_beta_sq"][0]),
                    "cost": c0,
                    "cost_over_V0": ratio,
                    "final_wheel_speed": w_end,
                }
            )
            key = f"{s.name}_{name}"
            summary[f"lemma2_frac_dV_nonneg_{key}"] = _finite_or_none(frac_nonneg)
            summary[f"lemma2_max_dV_{key}"] = _finite_or_none(
                float(dv.max()) if dv.size else np.nan
            )
            summary[f"lemma3_cost_over_V0_{key}"] = _finite_or_none(ratio)
            summary[f"lemma3_cost_{key}"] = _finite_or_none(c0)
            summary[f"lemma3_V0_{key}"] = _finite_or_none(v0)

    figures = {
        "ineq12_map": _map_figure(maps, g),
        "lyapunov_along": _v_figure(trajs, Qs, cfg),
    }
    q_label = f"Q_sym = [[{Qs['qsym'][0, 0]:.4g}, {q21:.4g}], [{q21:.4g}, {q22:.4g}]]"
    captions = {
        "q_matrices": "The printed Q (Appendix 1) and its symmetric equivalent "
        f"{q_label}: symmetry, eigenvalues of the symmetric part, and eigenvalues of the "
        "linearised decrease matrix M = A_cl^T Q_s A_cl - Q_s (ineq. (12) near 0 needs M < 0).",
        "lemma_checks": "Along each closed-loop run (eq. (4), law eq. (33)): Delta V per step "
        "(Lemma 2), ineq. (12) at the visited states, the cost eq. (24) over V(x0) (Lemma 3), "
        "and the final wheel speed.",
        "ineq12_grid": "Inequality (12) on the state grid: fraction violated, smallest "
        "violating |x| on the grid and on circles around the origin, and whether the "
        "violating set reaches the origin (largest eigenvalue of M > 0).",
        "ineq12_rings": "Fraction of each circle |x| = r around the origin violating ineq. (12).",
        "ineq12_map": "States violating inequality (12) (dark) for the printed Q and Q_sym.",
        "lyapunov_along": "V(x_k) = 1/2 x^T Q x along the runs, for the printed Q and Q_sym "
        "(log scale; dotted: -V where V is negative, possible only for an indefinite Q).",
    }
    # Lemma 3 decomposition, kappa curve, q11 dependence, Lemma 2's law (rwp.analyses.lemma3)
    l3_tables, l3_figures, l3_summary, l3_captions = run_lemma3(
        cfg.lemma3, list(cfg.setups), Qs, model, lambda q: _q11_for(q, q22, model)
    )
    summary.update(l3_summary)
    figures.update(l3_figures)
    captions.update(l3_captions)
    return AnalysisOutput(
        tables={
            "q_matrices": pd.DataFrame(q_rows),
            "lemma_checks": pd.DataFrame(lemma_rows),
            "ineq12_grid": pd.DataFrame(grid_rows),
            "ineq12_rings": pd.DataFrame(ring_rows),
            **l3_tables,
        },
        figures=figures,
        summary=summary,
        captions=captions,
    )


def _fixed_layout(fig: Figure, width: float, height: float, wspace: float) -> None:
    """Margins in inches (``tight_layout`` measured every text and cost more than drawing)."""
    fig.subplots_adjust(
        left=0.85 / width, right=1 - 0.15 / width, bottom=0.55 / height, top=1 - 0.3 / height,
        wspace=wspace,
    )  # fmt: skip


def _map_figure(maps: dict[str, np.ndarray], g: GridConfig) -> Figure:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8.0, 3.4))
    _fixed_layout(fig, 8.0, 3.4, wspace=0.08)
    axes = fig.subplots(1, len(maps), sharey=True)
    for ax, (name, viol) in zip(np.atleast_1d(axes), maps.items(), strict=True):
        ax.imshow(
            viol,
            origin="lower",
            aspect="auto",
            cmap="Greys",
            vmin=0,
            vmax=1,
            extent=(-g.x1_max_rad, g.x1_max_rad, -g.x2_max_rad_s, g.x2_max_rad_s),
            interpolation="nearest",
        )
        ax.set_title(f"{name}: {100 * viol.mean():.1f} % violate (12)")
        ax.set_xlabel("x1 [rad]")
    np.atleast_1d(axes)[0].set_ylabel("x2 [rad/s]")
    return fig


def _v_figure(trajs, Qs, cfg: TheoryConfig) -> Figure:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8.0, 3.4))
    _fixed_layout(fig, 8.0, 3.4, wspace=0.3)
    axes = fig.subplots(1, len(Qs))
    for ax, (name, Q) in zip(np.atleast_1d(axes), Qs.items(), strict=True):
        for s in cfg.setups:
            tr = trajs[s.name]
            v = theory.lyapunov_value(np.stack([tr.x1[0], tr.x2[0]], axis=-1), Q)
            t = tr.time()[0]
            (line,) = ax.semilogy(t, np.where(v > 0, v, np.nan), lw=1.2, label=s.name)
            if np.any(v < 0):
                ax.semilogy(t, np.where(v < 0, -v, np.nan), ":", lw=1.2, color=line.get_color())
        power_of_ten_ticks(ax.yaxis)
        ax.set_title(f"V along runs, Q = {name} (dotted: -V where V < 0)", fontsize=9)
        ax.set_xlabel("t [s]")
        ax.legend(fontsize=7)
    return fig


#: Bytes per point of the Delta V grid held at once (states, V, Delta V, u and masks).
BYTES_PER_GRID_POINT = 160


def cost(config: TheoryConfig, spec_path: Path) -> Cost:
    """The setups' runs, the grid's and the rays' one-step evaluations, and Lemma 3's runs
    (one per kappa value and per q11 value, ``n_samples`` each); the grid held at once."""
    g, lemma = config.grid, config.lemma3
    runs = sum(s.n_samples for s in config.setups)
    grid = g.n**2 + g.n_radii * g.n_angles
    lemma3 = (lemma.kappa.size() + lemma.q11.n) * lemma.n_samples * max(len(config.setups), 1)
    return Cost(
        samples=runs + grid + lemma3,
        bytes=g.n**2 * BYTES_PER_GRID_POINT,
        what=f"a {g.n} x {g.n} grid, {len(config.setups)} setups and Lemma 3's runs",
    )


THEORY_CHECKS = register(
    AnalysisDef(
        name="theory_checks",
        config_model=TheoryConfig,
        run=run_theory_checks,
        description="Lemmas 1-3: symmetry of Q, Delta V, inequality (12), cost eq. (24)",
        cost=cost,
    )
)
