"""The printed setup (76 deg, ``|u| <= 10``, beyond the holding limit): a swing law run
through :func:`rwp.sim.simulate` and the minimum-time manoeuvre (IPOPT, a local optimum:
an upper bound of the true minimum) started from it; see :mod:`rwp.analyses.limits`."""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from rwp import controllers
from rwp.analyses.limits.config import LimitsConfig
from rwp.analyses.limits.jobs import Job
from rwp.analyses.limits.solving import (
    LOCAL_OPTIMUM,
    Solver,
    ratio,
    seconds,
    solve_case,
    solve_rows,
)
from rwp.limits.timeopt import Case, Minimum, Solve
from rwp.metrics import Band, settling_index
from rwp.model import Plant
from rwp.sim import simulate
from rwp.sim.batch import Trajectories

RPM_PER_RAD_S = 60.0 / (2.0 * math.pi)


def wrapped(traj: Trajectories) -> Trajectories:
    """The same runs with x1 wrapped to ``(-pi, pi]`` (upright after a full turn is upright)."""
    x1 = traj.x1 - 2.0 * np.pi * np.round(traj.x1 / (2.0 * np.pi))
    return replace(traj, x1=x1)


def swing_settling(traj: Trajectories, width: float) -> int | None:
    """The sample from which a swing-up run's wrapped angle stays within ``width`` (rad) of
    upright to its end, or None if it never does (a diverged run's NaN counts as outside).

    A swing-up passes the horizontal by design, so the regulation rule of
    :func:`rwp.metrics.summarise` (a run whose bar fell never counts as settled) does not
    apply to it; :func:`rwp.metrics.settling_index` on the wrapped angle is the measure.
    """
    idx = int(settling_index(wrapped(traj).x1, np.array([width]))[0])
    return idx if idx >= 0 else None


def solution_signals(s: Solve, case: Case, c: float) -> dict[str, NDArray]:
    """x1, x2, u and the wheel speed (from rest, ``c`` per unit of u) of a feasible solve."""
    assert s.x is not None and s.u is not None
    u = np.append(s.u, s.u[-1] if s.problem == "band" else 0.0)
    wheel = np.concatenate([[0.0], np.cumsum(case.Ts * c * s.u)])
    return {"x1": s.x[:, 0], "x2": s.x[:, 1], "u": u, "wheel_speed": wheel}


@dataclass(frozen=True)
class PrintedPlan:
    """The printed setup before its solves: the swing law's run and settling sample, the
    time-optimal case started from it (its upright target), the horizon and the guess."""

    traj: Trajectories
    swing_k: int | None
    case: Case
    horizon: int
    guess: tuple[NDArray, NDArray]


def plan_printed(cfg: LimitsConfig) -> PrintedPlan:
    """Run the swing law of the printed setup and pose its time-optimal problem."""
    pc = cfg.printed
    pl = pc.plant
    x0 = (pc.x1_0_deg * math.pi / 180, pc.x2_0)
    plant = Plant(a=pl.a, b=pl.b, c=pl.c, Ts=pl.Ts)
    band = Band(pc.band.kind, pc.band.value)
    width = float(band.width(np.array([x0[0]]))[0])
    d = controllers.get(pc.controller.law)
    traj = simulate(
        pc.controller.law,
        list(x0),
        pc.n_samples,
        params=pc.controller.params,
        options=d.resolve_options(pc.controller.options),
        plant=plant,
        u_bound=pc.u_bound,
        backend="numpy",
    )
    swing_k = swing_settling(traj, width)
    # The time-optimal problem, started from the law's trajectory (its upright target).
    turns = float(np.round(traj.x1[0, -1] / (2 * np.pi))) if np.isfinite(traj.x1[0, -1]) else 0.0
    case = Case(pl.a, pl.b, pl.Ts, pc.u_bound, x0, target=2 * np.pi * turns, band=width)
    H = min(pc.nlp_horizon, pc.n_samples - 1)
    guess = (np.stack([traj.x1[0, : H + 1], traj.x2[0, : H + 1]], axis=1), traj.u[0, :H])
    if swing_k is not None and swing_k > H:
        raise ValueError(
            f"limits: printed.nlp_horizon {H} is shorter than the swing law's settling "
            f"({swing_k} samples); raise it"
        )
    return PrintedPlan(traj, swing_k, case, H, guess)


def printed_job(cfg: LimitsConfig, plan: PrintedPlan, solver: Solver) -> Job:
    """The job of the printed setup: its origin limit, then its band limit."""
    return functools.partial(
        solve_case, plan.case, plan.horizon, solver, plan.guess,
        band=cfg.printed.band_limit, hi=plan.swing_k,
    )  # fmt: skip


def printed(
    cfg: LimitsConfig,
    plan: PrintedPlan,
    solved: tuple[Minimum, Minimum | None],
    rows_solves: list,
    summary: dict,
    tables: dict,
    figures: dict,
) -> None:
    """The printed setup from its plan and its limits (``solved``): ``printed.csv``,
    ``printed_trajectories.csv``, the summary keys and the figure."""
    from matplotlib.figure import Figure

    pc = cfg.printed
    pl = pc.plant
    x0 = (pc.x1_0_deg * math.pi / 180, pc.x2_0)
    hold = Plant(a=pl.a, b=pl.b, c=pl.c, Ts=pl.Ts).holding_limit(pc.u_bound)
    traj, swing_k, case = plan.traj, plan.swing_k, plan.case
    settled = swing_k is not None
    origin, bandm = solved
    rows_solves += solve_rows("printed", origin, bandm)

    rec, sig_rows = [], []

    def add(what: str, status: str, k: int | None, sig: dict[str, NDArray] | None) -> None:
        row: dict[str, Any] = {"what": what, "status": status, "settling_samples": k}
        row["settling_s"] = seconds(k, pl.Ts)
        if sig is None:
            row.update(
                peak_abs_u=None,
                peak_abs_wheel_speed_rad_s=None,
                peak_abs_wheel_speed_rpm=None,
                final_wheel_speed_rad_s=None,
                max_abs_x1_deg=None,
            )
        else:
            peak_w = float(np.nanmax(np.abs(sig["wheel_speed"])))
            row.update(
                peak_abs_u=float(np.nanmax(np.abs(sig["u"]))),
                peak_abs_wheel_speed_rad_s=peak_w,
                peak_abs_wheel_speed_rpm=peak_w * RPM_PER_RAD_S,
                final_wheel_speed_rad_s=float(sig["wheel_speed"][-1]),
                max_abs_x1_deg=float(np.nanmax(np.abs(sig["x1"]))) * 180 / math.pi,
            )
            n = sig["x1"].size
            sig_rows.append(
                pd.DataFrame(
                    {"what": what, "k": np.arange(n), "t": np.arange(n) * pl.Ts}
                    | {key: sig[key] for key in ("x1", "x2", "u", "wheel_speed")}
                )
            )
        row["optimality"] = LOCAL_OPTIMUM if what.startswith("time_optimal") else None
        rec.append(row)

    def sig_of(m: Minimum | None) -> dict[str, NDArray] | None:
        return None if m is None or m.best is None else solution_signals(m.best, case, pl.c)

    add("time_optimal_origin", origin.status, origin.n_star, sig_of(origin))
    if bandm is not None:
        add("time_optimal_band", bandm.status, bandm.n_star, sig_of(bandm))
    swing_sig = {
        "x1": traj.x1[0],
        "x2": traj.x2[0],
        "u": traj.u[0],
        "wheel_speed": traj.wheel_speed[0],
    }
    add("swing_law", "settled" if settled else "did_not_settle", swing_k, swing_sig)
    table = pd.DataFrame(rec)
    tables["printed"] = table
    if sig_rows:
        tables["printed_trajectories"] = pd.concat(sig_rows, ignore_index=True)

    by = {r["what"]: r for r in rec}
    opt = by["time_optimal_origin"]
    bnd = by.get("time_optimal_band", {})
    sw = by["swing_law"]
    summary.update(
        printed_x1_0_deg=pc.x1_0_deg,
        printed_u_bound=pc.u_bound,
        printed_holding_limit_deg=math.degrees(hold),
        printed_can_hold=bool(abs(x0[0]) <= hold),
        printed_origin_limit_samples=origin.n_star,
        printed_origin_limit_s=opt["settling_s"],
        printed_origin_status=origin.status,
        printed_origin_limit_optimality=LOCAL_OPTIMUM,
        printed_band_limit_s=bnd.get("settling_s"),
        printed_band_status=None if bandm is None else bandm.status,
        printed_optimal_max_abs_x1_deg=opt["max_abs_x1_deg"],
        printed_optimal_peak_wheel_speed_rad_s=opt["peak_abs_wheel_speed_rad_s"],
        printed_optimal_peak_wheel_speed_rpm=opt["peak_abs_wheel_speed_rpm"],
        printed_swing_settled=settled,
        printed_swing_settling_s=sw["settling_s"],
        printed_swing_ratio_to_band_limit=ratio(swing_k, None if bandm is None else bandm.n_star),
        printed_swing_peak_wheel_speed_rad_s=sw["peak_abs_wheel_speed_rad_s"],
        printed_swing_peak_wheel_speed_rpm=sw["peak_abs_wheel_speed_rpm"],
        printed_upright_by_admissible_controller=settled,
    )

    fig = Figure(figsize=(7.0, 7.6), layout="constrained")
    axes = fig.subplots(4, 1, sharex=True)
    labels = (
        ("x1", "x1 (rad)"),
        ("x2", "x2 (rad/s)"),
        ("u", "u"),
        ("wheel_speed", "wheel speed (rad/s)"),
    )
    curves: list[tuple[str, dict[str, NDArray], str, str | None]] = [
        ("swing law (energy pumping + eq. (33))", swing_sig, "-", None)
    ]
    for name, m, style in (("origin", origin, "--"), ("band", bandm, ":")):
        s = sig_of(m)
        if s is not None:
            curves.append((f"time-optimal ({name})", s, style, "k"))
    for ax, (key, ylabel) in zip(axes, labels, strict=True):
        for label, s, style, color in curves:
            t = np.arange(s[key].size) * pl.Ts
            ax.plot(t, s[key], style, color=color, lw=1.1, label=label)
        ax.set_ylabel(ylabel)
    axes[0].axhline(math.pi, color="0.6", lw=0.6)
    axes[-1].set_xlabel("t (s)")
    axes[0].set_title(f"x1(0) = {pc.x1_0_deg:g} deg, |u| <= {pc.u_bound:g}: swing-up")
    axes[0].legend(fontsize=7)
    figures["printed_swing"] = fig
