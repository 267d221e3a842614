"""The listed Fig. 2 / Fig. 3 setups against their time-optimal limits: the limits of each
setup's case, each law's settling as a ratio to them, the NMPC baseline and the figure; see
:mod:`rwp.analyses.limits`."""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd

from rwp import controllers
from rwp.analyses.limits.config import LimitsConfig, MpcConfig
from rwp.analyses.limits.jobs import Job
from rwp.analyses.limits.printed import solution_signals
from rwp.analyses.limits.solving import (
    LOCAL_OPTIMUM,
    Solver,
    below_least_violation,
    below_status,
    ratio,
    seconds,
    solve_case,
    solve_rows,
)
from rwp.analyses.registry import AnalysisContext
from rwp.limits.jobs import mpc_closed_loop
from rwp.limits.mpc import MpcRun, MpcWeights
from rwp.limits.timeopt import Case, Minimum
from rwp.metrics import Band, summarise
from rwp.model import Plant
from rwp.sim import simulate
from rwp.sim.batch import Trajectories

if TYPE_CHECKING:
    from matplotlib.figure import Figure
    from numpy.typing import NDArray


def read_metrics(ctx: AnalysisContext, experiment: str) -> pd.DataFrame:
    """``metrics.csv`` of a listed experiment, or a one-line error naming the file."""
    path = ctx.results_root / experiment / "metrics.csv"
    from rwp.runs.store import result_exists, result_frame  # the results folder's door

    if not result_exists(path):
        raise FileNotFoundError(f"limits: {path} missing (run the experiment {experiment!r})")
    return result_frame(path)


def case_of(row: pd.Series) -> tuple[Case, int, str]:
    """The time-optimal case of an experiment's run (plant, bound, start, settling band),
    its number of samples and its band kind."""
    width = Band(row["band_kind"], float(row["band_value"])).width(
        np.array([float(row["x1_0_rad"])])
    )[0]
    case = Case(
        a=float(row["a"]),
        b=float(row["b"]),
        Ts=float(row["Ts"]),
        u_bound=float(row["u_bound"]),
        x0=(float(row["x1_0_rad"]), float(row["x2_0"])),
        band=float(width),
    )
    return case, int(row["n_samples"]), str(row["band_kind"])


def resimulate(row: pd.Series, n: int) -> Trajectories:
    """A run of ``metrics.csv`` simulated again here (a check of the reading)."""
    d = controllers.get(str(row["law"]))
    params = {k: float(row[k]) for k in d.defaults if k in row and pd.notna(row[k])}
    options = {k: str(row[k]) for k in d.options if k in row and pd.notna(row[k])}
    plant = Plant(a=float(row["a"]), b=float(row["b"]), c=float(row["c"]), Ts=float(row["Ts"]))
    return simulate(
        str(row["law"]),
        [float(row["x1_0_rad"]), float(row["x2_0"])],
        n,
        params=params,
        options=options,
        plant=plant,
        u_bound=float(row["u_bound"]),
        backend="numpy",
    )


def setup_figure(
    experiment: str, t: NDArray, optimal: dict[str, dict[str, NDArray]], laws: list
) -> Figure:
    """x1, x2, u of each law against the time-optimal inputs of one setup
    (drawn by :func:`rwp.report.figures.limits.limits_figure`)."""
    from rwp.report.figures.limits import limits_figure

    return limits_figure(experiment, t, optimal, laws)


def mpc_row(
    mc: MpcConfig, row: pd.Series, case: Case, run: MpcRun, origin: Minimum, bandm: Minimum
) -> dict[str, Any]:
    """The ``mpc.csv`` row of one NMPC run, measured with the setup's band."""
    met = summarise(run.traj, band=Band(row["band_kind"], float(row["band_value"])))
    settled = bool(met["settled"][0])
    k = int(met["settling_samples"][0]) if settled else None
    ms = 1e3 * run.solve_seconds
    return {
        "blocks": mc.blocks,
        "block": mc.block,
        "horizon_samples": mc.blocks * mc.block,
        "settled": settled,
        "settling_samples": k,
        "settling_s": seconds(k, case.Ts),
        "band_limit_samples": bandm.n_star,
        "ratio_to_band_limit": ratio(k, bandm.n_star),
        "ratio_to_origin_limit": ratio(k, origin.n_star),
        "peak_abs_u": float(met["peak_abs_u"][0]),
        "peak_abs_wheel_speed_rad_s": float(met["peak_abs_wheel_speed"][0]),
        "solves": int(ms.size),
        "failed_solves": run.n_failed,
        "solve_ms_mean": float(ms.mean()),
        "solve_ms_max": float(ms.max()),
        "ms_per_sample_mean": float(ms.mean()) / mc.block,
    }


@dataclass(frozen=True)
class Setup:
    """One listed setup: its ``metrics.csv``, its first run's row, its time-optimal case,
    number of samples and band kind."""

    experiment: str
    metrics: pd.DataFrame
    first: pd.Series
    case: Case
    n_samples: int
    band_kind: str

    @property
    def key(self) -> tuple[Case, int]:
        """Setups with the same key (the Fig. 2 and Fig. 3 readings) share their solves."""
        return (self.case, self.n_samples)

    @property
    def plant(self) -> Plant:
        r = self.first
        return Plant(a=float(r["a"]), b=float(r["b"]), c=float(r["c"]), Ts=float(r["Ts"]))


def plan_setups(cfg: LimitsConfig, ctx: AnalysisContext) -> list[Setup]:
    """The listed setups, read from their experiments' ``metrics.csv``."""
    planned = []
    for experiment in cfg.setups:
        metrics = read_metrics(ctx, experiment)
        first = metrics.iloc[0]
        if not math.isfinite(float(first["u_bound"])):
            raise ValueError(
                f"limits: setups: {experiment!r} has no bound on u (every state reaches the "
                "origin in 2 samples); list only bounded setups"
            )
        case, n_samples, band_kind = case_of(first)
        planned.append(Setup(experiment, metrics, first, case, n_samples, band_kind))
    return planned


def setup_jobs(
    cfg: LimitsConfig, planned: list[Setup], solver: Solver
) -> tuple[dict[tuple[Case, int], Job], dict[str, Job]]:
    """The jobs of the setups: the limits of each distinct case, and each NMPC run."""
    cases: dict[tuple[Case, int], Job] = {}
    for st in planned:
        if st.key not in cases:
            cases[st.key] = functools.partial(solve_case, st.case, st.n_samples - 1, solver)
    mpc: dict[str, Job] = {}
    for st in planned:
        if st.experiment in cfg.mpc.setups:
            w, mc = cfg.mpc.weights, cfg.mpc
            weights = MpcWeights(q1=w.q1, q2=w.q2, r=w.r, qf=w.qf)
            mpc[st.experiment] = functools.partial(
                mpc_closed_loop, st.plant, st.case.u_bound, mc.blocks, mc.block, weights,
                mc.max_iter, st.case.x0, st.n_samples,
            )  # fmt: skip
    return cases, mpc


def run_setups(
    cfg: LimitsConfig,
    planned: list[Setup],
    solved: dict[tuple[Case, int], tuple[Minimum, Minimum | None]],
    mpc_runs: dict[str, MpcRun],
    solves: list[dict[str, Any]],
    summary: dict[str, Any],
    figures: dict[str, Any],
    captions: dict[str, str],
) -> tuple[list[dict[str, Any]], list[dict[str, Any]], list[dict[str, Any]]]:
    """Per listed setup (:func:`plan_setups`), from its case's limits (``solved``) and its
    NMPC run: the limits, each law's ratios, the NMPC row, the figure; returns the rows of
    ``limits.csv``, ``ratios.csv`` and ``mpc.csv``. Setups sharing a case (the Fig. 2 and
    Fig. 3 readings) share its solves, listed once under the first of them."""
    limit_rows: list[dict[str, Any]] = []
    ratio_rows: list[dict[str, Any]] = []
    mpc_rows: list[dict[str, Any]] = []
    listed: set[tuple[Case, int]] = set()
    for st in planned:
        experiment, metrics, first = st.experiment, st.metrics, st.first
        case, n_samples, band_kind = st.case, st.n_samples, st.band_kind
        if st.key not in listed:
            listed.add(st.key)
            solves += solve_rows(experiment, *solved[st.key])
        origin, bandm = solved[st.key]
        assert bandm is not None
        Ts = case.Ts
        limit_rows.append(
            {
                "experiment": experiment,
                "x1_0_deg": math.degrees(case.x0[0]),
                "x2_0": case.x0[1],
                "u_bound": case.u_bound,
                "band_kind": band_kind,
                "band_half_width_rad": case.band,
                "n_samples": n_samples,
                "origin_limit_samples": origin.n_star,
                "origin_limit_s": seconds(origin.n_star, Ts),
                "origin_status": origin.status,
                "origin_below_status": below_status(origin),
                "origin_below_least_violation": below_least_violation(origin),
                "band_limit_samples": bandm.n_star,
                "band_limit_s": seconds(bandm.n_star, Ts),
                "band_status": bandm.status,
                "band_below_status": below_status(bandm),
                "band_below_least_violation": below_least_violation(bandm),
                "optimality": LOCAL_OPTIMUM,
            }
        )
        laws, best_ratio = [], None
        if experiment in cfg.mpc.setups:
            mrun = mpc_runs[experiment]
            mrow, mtraj = mpc_row(cfg.mpc, first, case, mrun, origin, bandm), mrun.traj
            mpc_rows.append({"experiment": experiment} | mrow)
            summary[f"mpc_{experiment}_settling_s"] = mrow["settling_s"]
            summary[f"mpc_{experiment}_solve_ms_mean"] = mrow["solve_ms_mean"]
            summary[f"mpc_{experiment}_solve_ms_max"] = mrow["solve_ms_max"]
            summary[f"mpc_{experiment}_ratio_to_band_limit"] = mrow["ratio_to_band_limit"]
        for _, row in metrics.iterrows():
            settled = bool(row["settled"])
            k = int(row["settling_samples"]) if settled else None
            traj = resimulate(row, n_samples)
            again = summarise(traj, band=Band(row["band_kind"], float(row["band_value"])))
            resim = int(again["settling_samples"][0]) if bool(again["settled"][0]) else None
            r_band, r_origin = ratio(k, bandm.n_star), ratio(k, origin.n_star)
            if r_band is not None:
                best_ratio = r_band if best_ratio is None else min(best_ratio, r_band)
            ratio_rows.append(
                {
                    "experiment": experiment,
                    "controller": row["controller"],
                    "law": row["law"],
                    "q21": row.get("q21"),
                    "settled": settled,
                    "settling_samples": k,
                    "resimulated_settling_samples": resim,
                    "band_limit_samples": bandm.n_star,
                    "origin_limit_samples": origin.n_star,
                    "ratio_to_band_limit": r_band,
                    "ratio_to_origin_limit": r_origin,
                }
            )
            label = str(row["controller"])
            if "q21" in row and pd.notna(row["q21"]) and metrics["controller"].nunique() == 1:
                label = f"{label} q21={float(row['q21']):.3g}"
            laws.append((label, {"x1": traj.x1[0], "x2": traj.x2[0], "u": traj.u[0]}))
        if experiment in cfg.mpc.setups:
            ratio_rows.append(
                {
                    "experiment": experiment,
                    "controller": "NMPC",
                    "law": "mpc",
                    "q21": None,
                    "settled": mrow["settled"],
                    "settling_samples": mrow["settling_samples"],
                    "resimulated_settling_samples": None,
                    "band_limit_samples": bandm.n_star,
                    "origin_limit_samples": origin.n_star,
                    "ratio_to_band_limit": mrow["ratio_to_band_limit"],
                    "ratio_to_origin_limit": ratio(mrow["settling_samples"], origin.n_star),
                }
            )
            laws.append(("NMPC", {k: getattr(mtraj, k)[0] for k in ("x1", "x2", "u")}))
        summary[f"{experiment}_origin_limit_s"] = limit_rows[-1]["origin_limit_s"]
        summary[f"{experiment}_band_limit_s"] = limit_rows[-1]["band_limit_s"]
        summary[f"{experiment}_best_ratio_to_band_limit"] = best_ratio
        optimal = {}
        for name, m in (("band", bandm), ("origin", origin)):
            if m.best is not None:
                optimal[f"time-optimal ({name})"] = solution_signals(m.best, case, 0.0)
        t = np.arange(n_samples) * Ts
        figures[f"limits_{experiment}"] = setup_figure(experiment, t, optimal, laws)
        captions[f"limits_{experiment}"] = (
            f"{experiment}: x1, x2, u of each law against the time-optimal inputs "
            "(solid: settling band, dashed: origin), |u| <= U, Euler model eq. (4)"
        )
    return limit_rows, ratio_rows, mpc_rows
