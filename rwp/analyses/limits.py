"""Laws against the physical limit under ``|u| <= U``, and the printed setup made to work.

Beyond the paper. For each listed Fig. 2 / Fig. 3 experiment that holds the bar, the
fewest samples any admissible input needs (:mod:`rwp.limits.timeopt`, CasADi + IPOPT on the
Euler model eq. (4)) is put beside each law's measured settling time (``metrics.csv`` of
that experiment). For the printed setup (76 deg, ``|u| <= 10``, beyond the holding limit
``asin(b U / a)``) the minimum-time manoeuvre is computed and a practical law, energy
pumping with a switch to the IOC eq. (33) (:mod:`rwp.controllers.swing`), is run through the
pipeline's simulator (:func:`rwp.sim.simulate`) and measured by :mod:`rwp.metrics`.

Two limits per setup (see :mod:`rwp.limits.timeopt`):

``origin``
    fewest samples ``N`` to reach ``x = (0, 0)`` exactly and hold it (``u = 0`` after);
``band``
    fewest samples ``k`` after which ``|x1| <= w`` up to the run's last sample, with the
    bar at rest there (so it stays for ever); ``w`` is the experiment's settling band, so
    this is the same measure as each law's ``settling_samples``: the fair ratio is
    ``settling_samples / band_limit_samples`` (>= 1 up to the solver's local optimality).

Solver failures are never numbers: every solve is a row of ``solves.csv`` with IPOPT's
status, and a limit whose bisection found no feasible solve is empty (``None`` in JSON)
with its status (``none_up_to_horizon``). ``below_status`` is the status of the solves at
``limit - 1``: ``Infeasible_Problem_Detected`` is IPOPT's local infeasibility certificate,
any other status (iteration limit, restoration failure) means the lower side is less sure.

Tables
------
``limits.csv``: one row per experiment: ``experiment, x1_0_deg, x2_0, u_bound, band_kind,
band_half_width_rad, n_samples, origin_limit_samples, origin_limit_s, origin_status,
origin_below_status, band_limit_samples, band_limit_s, band_status, band_below_status``.
``ratios.csv``: one row per law run: ``experiment, controller, law, q21, settled,
settling_samples, resimulated_settling_samples, band_limit_samples, origin_limit_samples,
ratio_to_band_limit, ratio_to_origin_limit`` (ratios empty where the run did not settle or
the limit is unknown; ``resimulated_settling_samples`` is the same run simulated again by
:func:`rwp.sim.simulate` here, a check of the reading of ``metrics.csv``).
``solves.csv``: every NLP solve: ``case, problem, n, horizon, status, iterations, seconds,
residual, feasible, start``.
``printed.csv``: the printed setup: rows ``time_optimal_origin``, ``time_optimal_band``,
``swing_law``, columns ``what, status, settling_samples, settling_s, peak_abs_u,
peak_abs_wheel_speed_rad_s, peak_abs_wheel_speed_rpm, final_wheel_speed_rad_s,
max_abs_x1_deg``.
``printed_trajectories.csv``: ``what, k, t, x1, x2, u, wheel_speed`` of those three.
``mpc.csv`` (with ``mpc.setups``): one row per setup: ``experiment, blocks, block,
horizon_samples, settled, settling_samples, settling_s, band_limit_samples,
ratio_to_band_limit, ratio_to_origin_limit, peak_abs_u, peak_abs_wheel_speed_rad_s, solves,
failed_solves, solve_ms_mean, solve_ms_max, ms_per_sample_mean`` (IPOPT wall time per
solve, one solve per block of samples); the NMPC also gets a row ``controller: NMPC`` in
``ratios.csv`` and a curve in the setup's figure.

Summary keys (``summary.json``; numbers in SI units, ``None`` where unknown)
---------------------------------------------------------------------------
``solver``: ``"casadi <version> / ipopt"``; ``n_solves``, ``n_failed_solves`` (solves that
were not feasible: infeasible, failed or rejected by the roll-out check; expected during a
bisection), ``band_definition`` (one line).
Per experiment ``<e>`` of ``setups``: ``<e>_origin_limit_s``, ``<e>_band_limit_s``,
``<e>_best_ratio_to_band_limit`` (the fastest settled law of the experiment).
Headline (config ``headline``: one experiment and one controller label):
``headline_experiment``, ``headline_controller``, ``headline_settling_s``,
``headline_band_limit_s``, ``headline_origin_limit_s``, ``headline_ratio_to_band_limit``.
Printed setup: ``printed_x1_0_deg``, ``printed_u_bound``, ``printed_holding_limit_deg``,
``printed_can_hold`` (bool: ``|x1(0)|`` inside the holding limit),
``printed_origin_limit_samples``, ``printed_origin_limit_s``, ``printed_origin_status``,
``printed_band_limit_s``, ``printed_band_status``, ``printed_optimal_max_abs_x1_deg``
(above 180: it swings through the hanging position),
``printed_optimal_peak_wheel_speed_rad_s`` / ``_rpm``,
``printed_swing_settled`` (bool), ``printed_swing_settling_s``,
``printed_swing_ratio_to_band_limit``, ``printed_swing_peak_wheel_speed_rad_s`` / ``_rpm``,
``printed_upright_by_admissible_controller`` (bool: the swing law, a feedback law with
``|u| <= U``, settles in the run), and ``verdict_line`` (one sentence built from these).
Per MPC setup ``<e>``: ``mpc_<e>_settling_s``, ``mpc_<e>_solve_ms_mean``,
``mpc_<e>_solve_ms_max``, ``mpc_<e>_ratio_to_band_limit``.
With ``roa`` (:func:`_roa_possible`): ``roa_u_bound``, ``roa_horizon_s``, ``roa_n_states``,
``roa_possible_fraction_lower``, ``roa_possible_fraction_upper``, ``roa_swing_fraction``
(roa rule, ``x1`` to 0), ``roa_swing_fraction_wrapped``, ``roa_paper_law_fraction`` (IOC,
from the roa analysis). Tables ``roa_possible.csv`` (``i_x1, i_x2, x1, x2,
swing_captured, swing_captured_wrapped, possible, how``) and ``roa_fractions.csv``
(``what, fraction, n_states, u_bound, horizon_s``).

Cost: each distinct case is solved once per run (the Fig. 2 and Fig. 3 readings share
cases); with ``max_iter`` bounding failed solves, about 2-4 s per case on a quiet machine.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import TYPE_CHECKING, Annotated, Any, Literal

import numpy as np
import pandas as pd
from numpy.typing import NDArray
from pydantic import BaseModel, ConfigDict, Field

from rwp import controllers
from rwp.analyses.registry import AnalysisContext, AnalysisDef, AnalysisOutput, register
from rwp.limits.timeopt import Case, Minimum, Solve, TimeOptimal
from rwp.metrics import Band, settling_index, summarise
from rwp.model import Plant
from rwp.sim import simulate
from rwp.sim.batch import Trajectories
from rwp.spec.schema import ControllerSpec, PlantSpec

if TYPE_CHECKING:
    from matplotlib.figure import Figure

PositiveFinite = Annotated[float, Field(gt=0, allow_inf_nan=False)]
RPM_PER_RAD_S = 60.0 / (2.0 * math.pi)


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class SolverConfig(_Strict):
    """IPOPT iteration limit per solve and the roll-out acceptance tolerance."""

    max_iter: Annotated[int, Field(ge=10, le=10000)] = 200
    check_tol: PositiveFinite = 1.0e-6


class HeadlineConfig(_Strict):
    """The experiment and controller label of the report's one line."""

    experiment: str
    controller: str


class BandConfig(_Strict):
    kind: Literal["relative", "absolute"] = "relative"
    value: PositiveFinite = 0.02


class PrintedConfig(_Strict):
    """The printed setup and the practical law run on it."""

    x1_0_deg: float = 76.0
    x2_0: float = 0.0
    u_bound: PositiveFinite = 10.0
    plant: PlantSpec = Field(default_factory=PlantSpec)
    n_samples: Annotated[int, Field(ge=10, le=200000)] = 2500
    #: Steps of the time-optimal NLPs (at most ``n_samples - 1``); the band problem keeps
    #: the bar in the band up to this sample.
    nlp_horizon: Annotated[int, Field(ge=10, le=200000)] = 1500
    band: BandConfig = Field(default_factory=BandConfig)
    controller: ControllerSpec
    band_limit: bool = True


class MpcWeightsConfig(_Strict):
    q1: PositiveFinite = 1.0
    q2: PositiveFinite = 1.0e-3
    r: PositiveFinite = 1.0e-7
    qf: PositiveFinite = 100.0


class MpcConfig(_Strict):
    """The nonlinear MPC baseline (:mod:`rwp.limits.mpc`) and the setups it runs on."""

    setups: list[str] = Field(default_factory=list)
    blocks: Annotated[int, Field(ge=1, le=1000)] = 50
    block: Annotated[int, Field(ge=1, le=1000)] = 10
    weights: MpcWeightsConfig = Field(default_factory=MpcWeightsConfig)
    max_iter: Annotated[int, Field(ge=5, le=10000)] = 100


class RoaRuleConfig(_Strict):
    """The capture box of the ``roa`` analysis (``rwp.analyses.roa.StabilityRule``)."""

    x1_tol_rad: PositiveFinite = 0.0175
    x2_tol_rad_s: PositiveFinite = 0.1
    hold_s: PositiveFinite = 0.1


class RoaPossibleConfig(_Strict):
    """Region of attraction against the possible, on the ``roa`` analysis's grid."""

    experiment: str = "roa"
    u_bound: PositiveFinite = 10.0
    rule: RoaRuleConfig = Field(default_factory=RoaRuleConfig)
    controller: ControllerSpec
    nlp: bool = True
    #: IPOPT iteration limit of these feasibility solves (a failed one stays "unknown").
    max_iter: Annotated[int, Field(ge=10, le=10000)] = 80


class LimitsConfig(_Strict):
    """Config of the ``limits`` analysis (see the module docstring)."""

    setups: Annotated[list[str], Field(min_length=1)]
    headline: HeadlineConfig
    solver: SolverConfig = Field(default_factory=SolverConfig)
    printed: PrintedConfig
    mpc: MpcConfig = Field(default_factory=MpcConfig)
    roa: RoaPossibleConfig | None = None


# ----------------------------------------------------------------------------- solving


def _below_status(m: Minimum) -> str | None:
    if m.n_star is None:
        return None
    statuses = sorted({s.status for s in m.solves if s.n == m.n_star - 1})
    return "; ".join(statuses) if statuses else None


def solve_case(
    case: Case,
    horizon: int,
    solver: SolverConfig,
    guess=None,
    band: bool = True,
    hi: int | None = None,
) -> tuple[Minimum, Minimum | None]:
    """Origin limit, then (optionally) the band limit started from the origin solution.

    ``hi``: where the origin bisection starts (default the horizon), e.g. where the guess
    trajectory comes upright.
    """
    opts = {"max_iter": solver.max_iter, "check_tol": solver.check_tol}
    origin = TimeOptimal(case, horizon, "origin", **opts).minimum(guess, hi=hi)
    if not band:
        return origin, None
    best = origin.best
    nlp = TimeOptimal(case, horizon, "band", **opts)
    if best is not None:
        return origin, nlp.minimum((best.x, best.u), hi=best.n)
    return origin, nlp.minimum(guess)


def _solve_rows(label: str, *ms: Minimum | None) -> list[dict[str, Any]]:
    rows = []
    for m in ms:
        if m is None:
            continue
        for s in m.solves:
            rows.append(
                {
                    "case": label,
                    "problem": s.problem,
                    "n": s.n,
                    "horizon": s.horizon,
                    "status": s.status,
                    "iterations": s.iterations,
                    "seconds": s.seconds,
                    "residual": s.residual,
                    "feasible": s.feasible,
                    "start": s.start,
                }
            )
    return rows


def _wrapped(traj: Trajectories) -> Trajectories:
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
    idx = int(settling_index(_wrapped(traj).x1, np.array([width]))[0])
    return idx if idx >= 0 else None


def _solution_signals(s: Solve, case: Case, c: float) -> dict[str, NDArray]:
    assert s.x is not None and s.u is not None
    u = np.append(s.u, s.u[-1] if s.problem == "band" else 0.0)
    wheel = np.concatenate([[0.0], np.cumsum(case.Ts * c * s.u)])
    return {"x1": s.x[:, 0], "x2": s.x[:, 1], "u": u, "wheel_speed": wheel}


# ----------------------------------------------------------------------------- setups


def _read_metrics(ctx: AnalysisContext, experiment: str) -> pd.DataFrame:
    path = ctx.results_root / experiment / "metrics.csv"
    if not path.is_file():
        raise FileNotFoundError(f"limits: {path} missing (run the experiment {experiment!r})")
    return pd.read_csv(path)


def _case_of(row: pd.Series) -> tuple[Case, int, str]:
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


def _resimulate(row: pd.Series, n: int) -> Trajectories:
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
        u_bound=float(row["u_bound"]), backend="numpy",
    )


def _seconds(samples: int | None, Ts: float) -> float | None:
    """``samples * Ts`` rounded to 12 digits (1130 * 1e-3 is 1.13, not 1.1300000000000001)."""
    return None if samples is None else round(samples * Ts, 12)


def _ratio(num: float | None, den: int | None) -> float | None:
    if num is None or den is None or den <= 0 or not math.isfinite(num):
        return None
    return float(num) / float(den)


def _none(value: Any) -> Any:
    if value is None:
        return None
    if isinstance(value, float | np.floating) and not math.isfinite(float(value)):
        return None
    return value


def _fig_setup(
    experiment: str, t: NDArray, optimal: dict[str, dict[str, NDArray]], laws: list
) -> Figure:
    from rwp.report.figures.limits import limits_figure

    return limits_figure(experiment, t, optimal, laws)


def _run_mpc(
    mc: MpcConfig, row: pd.Series, case: Case, n_samples: int, origin: Minimum, bandm: Minimum
) -> tuple[dict[str, Any], Trajectories]:
    """One closed-loop NMPC run of a setup, measured with the setup's band."""
    from rwp.limits.mpc import Mpc, MpcWeights

    plant = Plant(a=float(row["a"]), b=float(row["b"]), c=float(row["c"]), Ts=float(row["Ts"]))
    w = mc.weights
    ctrl = Mpc(
        plant,
        case.u_bound,
        mc.blocks,
        mc.block,
        MpcWeights(q1=w.q1, q2=w.q2, r=w.r, qf=w.qf),
        max_iter=mc.max_iter,
    )
    run = ctrl.run(case.x0, n_samples)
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
        "settling_s": _seconds(k, case.Ts),
        "band_limit_samples": bandm.n_star,
        "ratio_to_band_limit": _ratio(k, bandm.n_star),
        "ratio_to_origin_limit": _ratio(k, origin.n_star),
        "peak_abs_u": float(met["peak_abs_u"][0]),
        "peak_abs_wheel_speed_rad_s": float(met["peak_abs_wheel_speed"][0]),
        "solves": int(ms.size),
        "failed_solves": run.n_failed,
        "solve_ms_mean": float(ms.mean()),
        "solve_ms_max": float(ms.max()),
        "ms_per_sample_mean": float(ms.mean()) / mc.block,
    }, run.traj


# ----------------------------------------------------------------------------- printed


def _printed(cfg: LimitsConfig, rows_solves: list, summary: dict, tables: dict, figures: dict):
    from matplotlib.figure import Figure

    pc = cfg.printed
    pl = pc.plant
    x0 = (pc.x1_0_deg * math.pi / 180, pc.x2_0)
    plant = Plant(a=pl.a, b=pl.b, c=pl.c, Ts=pl.Ts)
    hold = plant.holding_limit(pc.u_bound)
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
        u_bound=pc.u_bound, backend="numpy",
    )
    swing_k = swing_settling(traj, width)
    settled = swing_k is not None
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
    origin, bandm = solve_case(case, H, cfg.solver, guess, band=pc.band_limit, hi=swing_k)
    rows_solves += _solve_rows("printed", origin, bandm)

    rec, sig_rows = [], []

    def add(what: str, status: str, k: int | None, sig: dict[str, NDArray] | None) -> None:
        row: dict[str, Any] = {"what": what, "status": status, "settling_samples": k}
        row["settling_s"] = _seconds(k, pl.Ts)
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
        rec.append(row)

    def sig_of(m: Minimum | None) -> dict[str, NDArray] | None:
        return None if m is None or m.best is None else _solution_signals(m.best, case, pl.c)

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
        printed_band_limit_s=bnd.get("settling_s"),
        printed_band_status=None if bandm is None else bandm.status,
        printed_optimal_max_abs_x1_deg=opt["max_abs_x1_deg"],
        printed_optimal_peak_wheel_speed_rad_s=opt["peak_abs_wheel_speed_rad_s"],
        printed_optimal_peak_wheel_speed_rpm=opt["peak_abs_wheel_speed_rpm"],
        printed_swing_settled=settled,
        printed_swing_settling_s=sw["settling_s"],
        printed_swing_ratio_to_band_limit=_ratio(swing_k, None if bandm is None else bandm.n_star),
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
    curves = [("swing law (energy pumping + eq. (33))", swing_sig, "-", None)]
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


# ----------------------------------------------------------------------------- roa


def _roa_possible(
    cfg: LimitsConfig, ctx: AnalysisContext, solves: list, summary: dict, tables: dict
) -> None:
    """States of the ``roa`` grid from which an upright equilibrium can be reached in time.

    A state counts as *possible* when some input with ``|u| <= U`` brings the bar into the
    roa capture box (``x1`` wrapped: upright after whole turns is upright) by sample
    ``N - hold`` and keeps it there; certified either by the swing law run through
    :func:`rwp.sim.simulate` (a feedback law with ``|u| <= U``), or, where that law
    does not capture the state, by a feasible solve of the origin problem at
    ``n = N - hold`` (target: the upright position nearest the swing law's end), started
    from the swing law's trajectory, then from the linear guess. A state whose solves all
    fail is *not shown possible*: ``Infeasible_Problem_Detected`` on every start counts as
    impossible for the upper bound, any other failure leaves it unknown (counted possible
    in the upper bound). The grid is odd-symmetric (eq. (4) and the swing law are odd), so
    only one of each mirror pair is solved.
    """
    from rwp.analyses.roa import StabilityRule, classify

    rc = cfg.roa
    assert rc is not None
    folder = ctx.results_root / rc.experiment
    grid_path, area_path = folder / "grid.csv", folder / "basin_area.csv"
    for path in (grid_path, area_path):
        if not path.is_file():
            raise FileNotFoundError(f"limits: roa: {path} missing (run {rc.experiment!r})")
    grid = pd.read_csv(grid_path)
    area = pd.read_csv(area_path)
    area = area[np.isclose(area["u_bound"].astype(float), rc.u_bound)]
    if area.empty:
        raise ValueError(f"limits: roa: no u_bound = {rc.u_bound:g} in {area_path}")
    n = int(area["n_samples"].iloc[0])
    states = grid[["i_x1", "i_x2", "x1", "x2"]].drop_duplicates(["i_x1", "i_x2"])
    states = states.sort_values(["i_x1", "i_x2"]).reset_index(drop=True)
    x0 = states[["x1", "x2"]].to_numpy(float)
    pl = cfg.printed.plant
    plant = Plant(a=pl.a, b=pl.b, c=pl.c, Ts=pl.Ts)
    d = controllers.get(rc.controller.law)
    traj = simulate(
        rc.controller.law,
        x0,
        n,
        params=rc.controller.params,
        options=d.resolve_options(rc.controller.options),
        plant=plant,
        u_bound=rc.u_bound, backend="numpy",
    )
    rule = StabilityRule(
        x1_tol_rad=rc.rule.x1_tol_rad, x2_tol_rad_s=rc.rule.x2_tol_rad_s, hold_s=rc.rule.hold_s
    )
    plain = classify(traj, rule)["stabilised"]
    wrapped = classify(_wrapped(traj), rule)["stabilised"]
    hold = int(np.rint(rc.rule.hold_s / pl.Ts))
    status = np.array(["swing_law" if w else "" for w in wrapped], dtype=object)
    possible = np.where(wrapped, True, None).astype(object)
    if rc.nlp:
        index = {(int(a), int(b)): i for i, (a, b) in enumerate(states[["i_x1", "i_x2"]].values)}
        n1, n2 = int(states["i_x1"].max()), int(states["i_x2"].max())
        done: dict[int, tuple[bool | None, str]] = {}
        for i in np.flatnonzero(~wrapped):
            ia, ib = int(states.at[i, "i_x1"]), int(states.at[i, "i_x2"])
            mirror = index.get((n1 - ia, n2 - ib))
            if mirror is not None and mirror in done and np.array_equal(x0[mirror], -x0[i]):
                done[i] = done[mirror]
                continue
            end = traj.x1[i, -1]
            turns = float(np.round(end / (2 * np.pi))) if np.isfinite(end) else 0.0
            case = Case(pl.a, pl.b, pl.Ts, rc.u_bound, (x0[i, 0], x0[i, 1]), 2 * np.pi * turns)
            nlp = TimeOptimal(
                case, n - 1, "origin", max_iter=rc.max_iter, check_tol=cfg.solver.check_tol
            )
            guess = (np.stack([traj.x1[i], traj.x2[i]], axis=1), traj.u[i, :-1])
            ok, tried = False, []
            for name, g in (("swing", guess), ("linear", None)):
                start = nlp.linear_guess(n - hold) if g is None else g
                sv = nlp.solve(n - hold, start, start=name)
                tried.append(sv)
                if sv.feasible:
                    ok = True
                    break
            label = f"roa x1={x0[i, 0]:.4f} x2={x0[i, 1]:.4f}"
            solves += _solve_rows(label, Minimum("origin", None, "feasibility", tuple(tried)))
            if ok:
                done[i] = (True, "solver_feasible")
            elif all(t.status == "Infeasible_Problem_Detected" for t in tried):
                done[i] = (False, "solver_infeasible")
            else:
                done[i] = (None, "solver_failed: " + "; ".join(t.status for t in tried))
        for i, (value, why) in done.items():
            possible[i], status[i] = value, why
    table = states.assign(
        swing_captured=plain,
        swing_captured_wrapped=wrapped,
        possible=possible,
        how=status,
    )
    tables["roa_possible"] = table
    n_states = len(table)
    lower = float(np.mean([p is True for p in possible]))
    upper = float(np.mean([p is not False for p in possible]))
    rows = [
        {"what": "possible, lower bound (certified states)", "fraction": lower},
        {"what": "possible, upper bound (all but solver-infeasible states)", "fraction": upper},
        {"what": f"{rc.controller.label} (roa rule, x1 to 0)", "fraction": float(plain.mean())},
        {"what": f"{rc.controller.label} (x1 wrapped)", "fraction": float(wrapped.mean())},
    ]
    for _, r in area.iterrows():
        rows.append({"what": f"{r['controller']} (roa rule, x1 to 0)", "fraction": r["fraction"]})
    tables["roa_fractions"] = pd.DataFrame(rows).assign(
        n_states=n_states, u_bound=rc.u_bound, horizon_s=n * pl.Ts
    )
    summary.update(
        roa_u_bound=rc.u_bound,
        roa_horizon_s=n * pl.Ts,
        roa_n_states=n_states,
        roa_possible_fraction_lower=lower,
        roa_possible_fraction_upper=upper,
        roa_swing_fraction=float(plain.mean()),
        roa_swing_fraction_wrapped=float(wrapped.mean()),
        roa_paper_law_fraction=float(area.loc[area["controller"] == "IOC", "fraction"].iloc[0])
        if (area["controller"] == "IOC").any()
        else None,
    )


# ----------------------------------------------------------------------------- analysis


def run_limits(cfg: LimitsConfig, ctx: AnalysisContext) -> AnalysisOutput:
    """Limits per setup, ratios per law, the printed setup; see the module docstring."""
    tables: dict[str, pd.DataFrame] = {}
    figures: dict[str, Any] = {}
    captions: dict[str, str] = {}
    import casadi

    summary: dict[str, Any] = {
        "solver": f"casadi {casadi.__version__} / ipopt",
        "band_definition": (
            "fewest samples after which |x1| stays in the experiment's settling band to the "
            "run's last sample, at rest there (held for ever), over all inputs |u| <= U"
        ),
    }
    solves: list[dict[str, Any]] = []
    limit_rows, ratio_rows, mpc_rows = [], [], []
    unknown = sorted(set(cfg.mpc.setups) - set(cfg.setups))
    if unknown:
        raise ValueError(f"limits: mpc.setups: {unknown} are not in setups")
    cache: dict[tuple, tuple[Minimum, Minimum | None]] = {}
    for experiment in cfg.setups:
        metrics = _read_metrics(ctx, experiment)
        first = metrics.iloc[0]
        if not math.isfinite(float(first["u_bound"])):
            raise ValueError(
                f"limits: setups: {experiment!r} has no bound on u (every state reaches the "
                "origin in 2 samples); list only bounded setups"
            )
        case, n_samples, band_kind = _case_of(first)
        key = (case, n_samples)
        if key not in cache:
            cache[key] = solve_case(case, n_samples - 1, cfg.solver)
            solves += _solve_rows(experiment, *cache[key])
        origin, bandm = cache[key]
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
                "origin_limit_s": _seconds(origin.n_star, Ts),
                "origin_status": origin.status,
                "origin_below_status": _below_status(origin),
                "band_limit_samples": bandm.n_star,
                "band_limit_s": _seconds(bandm.n_star, Ts),
                "band_status": bandm.status,
                "band_below_status": _below_status(bandm),
            }
        )
        laws, best_ratio = [], None
        if experiment in cfg.mpc.setups:
            mrow, mtraj = _run_mpc(cfg.mpc, first, case, n_samples, origin, bandm)
            mpc_rows.append({"experiment": experiment} | mrow)
            summary[f"mpc_{experiment}_settling_s"] = mrow["settling_s"]
            summary[f"mpc_{experiment}_solve_ms_mean"] = mrow["solve_ms_mean"]
            summary[f"mpc_{experiment}_solve_ms_max"] = mrow["solve_ms_max"]
            summary[f"mpc_{experiment}_ratio_to_band_limit"] = mrow["ratio_to_band_limit"]
        for _, row in metrics.iterrows():
            settled = bool(row["settled"])
            k = int(row["settling_samples"]) if settled else None
            traj = _resimulate(row, n_samples)
            again = summarise(traj, band=Band(row["band_kind"], float(row["band_value"])))
            resim = int(again["settling_samples"][0]) if bool(again["settled"][0]) else None
            r_band, r_origin = _ratio(k, bandm.n_star), _ratio(k, origin.n_star)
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
                    "ratio_to_origin_limit": _ratio(mrow["settling_samples"], origin.n_star),
                }
            )
            laws.append(("NMPC", {k: getattr(mtraj, k)[0] for k in ("x1", "x2", "u")}))
        summary[f"{experiment}_origin_limit_s"] = limit_rows[-1]["origin_limit_s"]
        summary[f"{experiment}_band_limit_s"] = limit_rows[-1]["band_limit_s"]
        summary[f"{experiment}_best_ratio_to_band_limit"] = best_ratio
        optimal = {}
        for name, m in (("band", bandm), ("origin", origin)):
            if m.best is not None:
                optimal[f"time-optimal ({name})"] = _solution_signals(m.best, case, 0.0)
        t = np.arange(n_samples) * Ts
        figures[f"limits_{experiment}"] = _fig_setup(experiment, t, optimal, laws)
        captions[f"limits_{experiment}"] = (
            f"{experiment}: x1, x2, u of each law against the time-optimal inputs "
            "(solid: settling band, dashed: origin), |u| <= U, Euler model eq. (4)"
        )

    _printed(cfg, solves, summary, tables, figures)
    if cfg.roa is not None:
        _roa_possible(cfg, ctx, solves, summary, tables)
    captions["printed_swing"] = (
        "Printed setup: the swing law (energy pumping, then eq. (33)) against the "
        "minimum-time manoeuvre; grey line: the hanging position x1 = pi"
    )

    limits = pd.DataFrame(limit_rows)
    ratios = pd.DataFrame(ratio_rows)
    tables["limits"] = limits
    tables["ratios"] = ratios
    tables["solves"] = pd.DataFrame(solves)
    if mpc_rows:
        tables["mpc"] = pd.DataFrame(mpc_rows)
    summary["n_solves"] = len(solves)
    summary["n_failed_solves"] = int(sum(not s["feasible"] for s in solves))

    h = cfg.headline
    if h.experiment not in cfg.setups:
        raise ValueError(f"limits: headline.experiment {h.experiment!r} is not in setups")
    sel = ratios[(ratios["experiment"] == h.experiment) & (ratios["controller"] == h.controller)]
    if len(sel) != 1:
        raise ValueError(
            f"limits: headline: {len(sel)} runs of {h.controller!r} in {h.experiment!r}"
        )
    hr = sel.iloc[0]
    lr = limits[limits["experiment"] == h.experiment].iloc[0]
    ts = (
        float(lr["band_limit_s"]) / float(lr["band_limit_samples"])
        if pd.notna(lr["band_limit_samples"])
        else None
    )
    summary.update(
        headline_experiment=h.experiment,
        headline_controller=h.controller,
        headline_settling_s=None
        if pd.isna(hr["settling_samples"]) or ts is None
        else round(float(hr["settling_samples"]) * ts, 12),
        headline_band_limit_s=_none(lr["band_limit_s"]),
        headline_origin_limit_s=_none(lr["origin_limit_s"]),
        headline_ratio_to_band_limit=_none(hr["ratio_to_band_limit"]),
    )
    summary["verdict_line"] = _verdict_line(summary)
    summary = {k: _none(v) for k, v in summary.items()}
    captions.update(
        limits="Time-optimal limits per setup (origin: reach and hold x = 0; band: enter the "
        "settling band and stay, at rest at the end)",
        ratios="Each law's settling samples as a ratio to the time-optimal limits",
        solves="Every NLP solve of the bisections, with IPOPT's status and the roll-out check",
        printed="Printed setup (76 deg, |u| <= 10): time-optimal manoeuvre and swing law",
        printed_trajectories="Signals of the printed-setup manoeuvres",
        mpc="Nonlinear MPC baseline: settling, ratio to the limit, IPOPT time per solve",
        roa_possible="Per state of the region-of-attraction grid: brought upright by the "
        "swing law, or shown possible (or not) by the time-optimal solver",
        roa_fractions="Fraction of the grid brought upright: possible (bounds) against each law",
    )
    return AnalysisOutput(tables=tables, figures=figures, summary=summary, captions=captions)


def _fmt(value: Any, spec: str = ".3f") -> str:
    return "unknown" if value is None else format(value, spec)


def _verdict_line(s: dict[str, Any]) -> str:
    head = (
        f"Fastest possible with |u| bounded ({s['headline_experiment']}): "
        f"{_fmt(s['headline_band_limit_s'])} s into the band "
        f"({_fmt(s['headline_origin_limit_s'])} s to the origin); "
        f"{s['headline_controller']} settles in {_fmt(s['headline_settling_s'])} s "
        f"(x{_fmt(s['headline_ratio_to_band_limit'], '.2f')})."
    )
    if s["printed_upright_by_admissible_controller"]:
        tail = (
            f" Printed setup ({s['printed_x1_0_deg']:g} deg, |u| <= {s['printed_u_bound']:g}): "
            f"cannot be held (limit {s['printed_holding_limit_deg']:.1f} deg) but can be swung "
            f"up: fastest {_fmt(s['printed_origin_limit_s'])} s to the origin, swing law "
            f"(energy pumping + eq. (33)) {_fmt(s['printed_swing_settling_s'])} s, peak wheel "
            f"speed {_fmt(s['printed_swing_peak_wheel_speed_rpm'], '.0f')} rpm."
        )
    else:
        tail = (
            f" Printed setup ({s['printed_x1_0_deg']:g} deg, |u| <= {s['printed_u_bound']:g}): "
            f"the swing law did not settle; time-optimal status {s['printed_origin_status']}."
        )
    return head + tail


LIMITS = register(
    AnalysisDef(
        name="limits",
        config_model=LimitsConfig,
        run=run_limits,
        description="Laws against the time-optimal limit under |u| <= U; the printed setup",
    )
)
