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
origin_below_status, origin_below_least_violation, band_limit_samples, band_limit_s,
band_status, band_below_status, band_below_least_violation, optimality``. IPOPT is a local
solver: every limit is a local optimum, an upper bound of the true minimum (``optimality``
says so); ``*_below_least_violation`` is the evidence for "infeasible one sample
earlier", the least constraint violation (rad or rad/s) IPOPT reached at ``limit - 1``
over its starts (:func:`rwp.analyses.limits.solving.below_least_violation`).
``ratios.csv``: one row per law run: ``experiment, controller, law, q21, settled,
settling_samples, resimulated_settling_samples, band_limit_samples, origin_limit_samples,
ratio_to_band_limit, ratio_to_origin_limit`` (ratios empty where the run did not settle or
the limit is unknown; ``resimulated_settling_samples`` is the same run simulated again by
:func:`rwp.sim.simulate` here, a check of the reading of ``metrics.csv``). The fair ratio is
``ratio_to_band_limit``; ``ratio_to_origin_limit`` stands only beside it: the origin limit
is a stricter target (reach x = 0 exactly), so a ratio below 1 means the law entered the
band sooner than any input can reach the origin, not that it beat a limit.
``solves.csv``: every NLP solve: ``case, problem, n, horizon, status, iterations, seconds,
residual, feasible, start, violation`` (``seconds``: IPOPT's wall time when the solve was
computed; a solve served from the cache keeps it).
``printed.csv``: the printed setup: rows ``time_optimal_origin``, ``time_optimal_band``,
``swing_law``, columns ``what, status, settling_samples, settling_s, peak_abs_u,
peak_abs_wheel_speed_rad_s, peak_abs_wheel_speed_rpm, final_wheel_speed_rad_s,
max_abs_x1_deg, optimality`` (the time-optimal rows are IPOPT's local optima: upper
bounds).
``printed_trajectories.csv``: ``what, k, t, x1, x2, u, wheel_speed`` of those three.
``mpc.csv`` (with ``mpc.setups``): one row per setup: ``experiment, blocks, block,
horizon_samples, settled, settling_samples, settling_s, band_limit_samples,
ratio_to_band_limit, ratio_to_origin_limit, peak_abs_u, peak_abs_wheel_speed_rad_s, solves,
failed_solves, solve_ms_mean, solve_ms_max, ms_per_sample_mean`` (IPOPT wall time per
solve, one solve per block of samples); the NMPC also gets a row ``controller: NMPC`` in
``ratios.csv`` and a curve in the setup's figure.

Summary keys (``summary.json``; numbers in SI units, ``None`` where unknown)
---------------------------------------------------------------------------
``solver``: ``"casadi <version> / ipopt"``; ``limit_optimality`` (one line: every limit is
IPOPT's local optimum, an upper bound); ``n_solves``, ``n_failed_solves`` (solves that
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
``printed_origin_limit_optimality`` (a local optimum: an upper bound),
``printed_band_limit_s``, ``printed_band_status``, ``printed_optimal_max_abs_x1_deg``
(above 180: it swings through the hanging position),
``printed_optimal_peak_wheel_speed_rad_s`` / ``_rpm``,
``printed_swing_settled`` (bool), ``printed_swing_settling_s``,
``printed_swing_ratio_to_band_limit``, ``printed_swing_peak_wheel_speed_rad_s`` / ``_rpm``,
``printed_upright_by_admissible_controller`` (bool: the swing law, a feedback law with
``|u| <= U``, settles in the run), and ``verdict_line`` (one sentence built from these).
Per MPC setup ``<e>``: ``mpc_<e>_settling_s``, ``mpc_<e>_solve_ms_mean``,
``mpc_<e>_solve_ms_max``, ``mpc_<e>_ratio_to_band_limit``.
With ``roa`` (:func:`~rwp.analyses.limits.roa_possible.roa_possible`): ``roa_u_bound``,
``roa_horizon_s``, ``roa_n_states``, ``roa_possible_fraction_lower``,
``roa_possible_fraction_upper``, ``roa_wrap_x1`` (the one wrapping rule, shared with the
roa analysis, whose result made under the other rule is refused),
``roa_swing_fraction_wrapped`` and ``roa_swing_fraction_unwrapped`` (the swing law with
``x1`` wrapped and with ``x1`` to 0), ``roa_paper_law_fraction`` (IOC, from the roa
analysis, under the same rule). Tables ``roa_possible.csv`` (``i_x1, i_x2, x1, x2,
swing_captured, swing_captured_wrapped, possible, how``) and ``roa_fractions.csv``
(``what, fraction, n_states, u_bound, horizon_s``).

Cost: each distinct case is solved once per run (the Fig. 2 and Fig. 3 readings share
cases); with ``max_iter`` bounding failed solves, about 2-4 s per case on a quiet machine.
The solves of the setups, the NMPC runs, the printed setup and the basin states are
independent jobs run side by side, a process per core (:mod:`~rwp.analyses.limits.jobs`);
results do not depend on how many.
Every IPOPT solve is cached by the digest of its inputs under ``<results>/.cache/ipopt``
(:mod:`rwp.limits.solve_cache`), so a repeated run (``rwp reproduce --force``) returns the
same solves without solving them again.

Modules: :mod:`~rwp.analyses.limits.config` (the spec's config),
:mod:`~rwp.analyses.limits.solving` (solves, their rows and evidence),
:mod:`~rwp.analyses.limits.jobs` (the solves as jobs run side by side),
:mod:`~rwp.analyses.limits.setups` (the listed setups), :mod:`~rwp.analyses.limits.printed`
(the printed setup), :mod:`~rwp.analyses.limits.roa_possible` (the roa grid).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pandas as pd

from rwp.analyses.limits.config import (
    BandConfig,
    HeadlineConfig,
    LimitsConfig,
    MpcConfig,
    MpcWeightsConfig,
    PrintedConfig,
    RoaPossibleConfig,
    RoaRuleConfig,
    SolverConfig,
)
from rwp.analyses.limits.jobs import run_jobs
from rwp.analyses.limits.printed import plan_printed, printed, printed_job, swing_settling
from rwp.analyses.limits.roa_possible import plan_roa, roa_jobs, roa_possible
from rwp.analyses.limits.setups import plan_setups, run_setups, setup_jobs
from rwp.analyses.limits.solving import LOCAL_OPTIMUM, none_if_nan, solve_case, solver_of
from rwp.analyses.registry import (
    AnalysisContext,
    AnalysisDef,
    AnalysisOutput,
    Cost,
    register,
)

__all__ = [
    "BandConfig", "HeadlineConfig", "LimitsConfig", "MpcConfig", "MpcWeightsConfig",
    "PrintedConfig", "RoaPossibleConfig", "RoaRuleConfig", "SolverConfig", "LIMITS",
    "roa_possible", "run_limits", "solve_case", "swing_settling",
]  # fmt: skip


def run_limits(cfg: LimitsConfig, ctx: AnalysisContext) -> AnalysisOutput:
    """Limits per setup, ratios per law, the printed setup; see the module docstring."""
    tables: dict[str, pd.DataFrame] = {}
    figures: dict[str, Any] = {}
    captions: dict[str, str] = {}
    import casadi

    summary: dict[str, Any] = {
        "solver": f"casadi {getattr(casadi, '__version__', '')} / ipopt",
        "band_definition": (
            "fewest samples after which |x1| stays in the experiment's settling band to the "
            "run's last sample, at rest there (held for ever), over all inputs |u| <= U"
        ),
        "limit_optimality": (
            f"every limit is IPOPT's {LOCAL_OPTIMUM}: feasible, checked by a roll-out; "
            "infeasible one sample earlier by IPOPT's local certificate, whose least "
            "constraint violation is recorded (limits.csv, *_below_least_violation)"
        ),
    }
    solves: list[dict[str, Any]] = []
    unknown = sorted(set(cfg.mpc.setups) - set(cfg.setups))
    if unknown:
        raise ValueError(f"limits: mpc.setups: {unknown} are not in setups")
    solver = solver_of(cfg.solver, ctx)
    # Plan every part, run all their solves as jobs side by side (the longest first), then
    # assemble each part from its solves (rwp.analyses.limits.jobs).
    planned = plan_setups(cfg, ctx)
    printed_plan = plan_printed(cfg)
    roa_plan = plan_roa(cfg, ctx) if cfg.roa is not None else None
    case_jobs, mpc_jobs = setup_jobs(cfg, planned, solver)
    state_jobs = roa_jobs(cfg, roa_plan, solver) if roa_plan is not None else {}
    jobs = [printed_job(cfg, printed_plan, solver), *case_jobs.values(), *mpc_jobs.values()]
    jobs += list(state_jobs.values())
    with ctx.progress(len(jobs), "limits (IPOPT solves: setups, NMPC, printed, basin)") as advance:
        results = iter(run_jobs(jobs, ctx.jobs, advance))
    printed_solved = next(results)
    solved = {key: next(results) for key in case_jobs}
    mpc_runs = {name: next(results) for name in mpc_jobs}
    state_solves = {i: next(results) for i in state_jobs}
    limit_rows, ratio_rows, mpc_rows = run_setups(
        cfg, planned, solved, mpc_runs, solves, summary, figures, captions
    )
    printed(cfg, printed_plan, printed_solved, solves, summary, tables, figures)
    if roa_plan is not None:
        roa_possible(cfg, roa_plan, state_solves, solves, summary, tables)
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
        headline_band_limit_s=none_if_nan(lr["band_limit_s"]),
        headline_origin_limit_s=none_if_nan(lr["origin_limit_s"]),
        headline_ratio_to_band_limit=none_if_nan(hr["ratio_to_band_limit"]),
    )
    summary["verdict_line"] = _verdict_line(summary)
    summary = {k: none_if_nan(v) for k, v in summary.items()}
    captions.update(
        limits="Time-optimal limits per setup (origin: reach and hold x = 0; band: enter the "
        "settling band and stay, at rest at the end); each an IPOPT local optimum (an upper "
        "bound), with the least constraint violation IPOPT reached one sample earlier",
        ratios="Each law's settling samples as a ratio to the time-optimal limits (the "
        "fair one: ratio_to_band_limit; ratio_to_origin_limit is against reaching x = 0 "
        "exactly, a stricter target, so below 1 is no violation of a limit)",
        solves="Every NLP solve of the bisections, with IPOPT's status and the roll-out check",
        printed="Printed setup (76 deg, |u| <= 10): time-optimal manoeuvre (a local optimum, "
        "an upper bound) and swing law",
        printed_trajectories="Signals of the printed-setup manoeuvres",
        mpc="Nonlinear MPC baseline: settling, ratio to the limit (ratio_to_origin_limit: "
        "against reaching x = 0 exactly, a stricter target), IPOPT time per solve",
        roa_possible="Per state of the region-of-attraction grid: brought upright by the "
        "swing law, or shown possible (or not) by the time-optimal solver",
        roa_fractions="Fraction of the grid brought upright: possible (bounds) against each law",
    )
    return AnalysisOutput(tables=tables, figures=figures, summary=summary, captions=captions)


def _fmt(value: Any, spec: str = ".3f") -> str:
    return "unknown" if value is None else format(value, spec)


def _verdict_line(s: dict[str, Any]) -> str:
    head = (
        f"Fastest found with |u| bounded ({s['headline_experiment']}; IPOPT local optima, "
        "upper bounds): "
        f"{_fmt(s['headline_band_limit_s'])} s into the band "
        f"({_fmt(s['headline_origin_limit_s'])} s to the origin); "
        f"{s['headline_controller']} settles in {_fmt(s['headline_settling_s'])} s "
        f"(x{_fmt(s['headline_ratio_to_band_limit'], '.2f')})."
    )
    if s["printed_upright_by_admissible_controller"]:
        tail = (
            f" Printed setup ({s['printed_x1_0_deg']:g} deg, |u| <= {s['printed_u_bound']:g}): "
            f"cannot be held (limit {s['printed_holding_limit_deg']:.1f} deg) but can be swung "
            f"up: fastest found {_fmt(s['printed_origin_limit_s'])} s to the origin (a local "
            f"optimum), swing law "
            f"(energy pumping + eq. (33)) {_fmt(s['printed_swing_settling_s'])} s, peak wheel "
            f"speed {_fmt(s['printed_swing_peak_wheel_speed_rpm'], '.0f')} rpm."
        )
    else:
        tail = (
            f" Printed setup ({s['printed_x1_0_deg']:g} deg, |u| <= {s['printed_u_bound']:g}): "
            f"the swing law did not settle; time-optimal status {s['printed_origin_status']}."
        )
    return head + tail


#: Bytes IPOPT holds per step of a time-optimal NLP (states, inputs, multipliers, the sparse
#: Jacobian and Hessian and MUMPS's factor), generously.
BYTES_PER_NLP_STEP = 16_384


def cost(cfg: LimitsConfig, spec_path: Path) -> Cost:
    """Simulated samples: the printed run and one run per setup at ``printed.n_samples``,
    the NLPs' steps (``nlp_horizon`` per setup and for the printed one), and the NMPC's
    closed loop (``blocks`` x ``block`` samples per NMPC setup, an NLP each block); the
    memory of the NLPs solved at once (one per core)."""
    p = cfg.printed
    nlps = len(cfg.setups) + 1
    mpc = len(cfg.mpc.setups) * cfg.mpc.blocks * cfg.mpc.block
    return Cost(
        samples=p.n_samples * nlps + p.nlp_horizon * nlps + mpc,
        bytes=2 * p.nlp_horizon * BYTES_PER_NLP_STEP,
        what=f"{nlps} time-optimal problems of {p.nlp_horizon} steps and the NMPC runs",
    )


LIMITS = register(
    AnalysisDef(
        name="limits",
        config_model=LimitsConfig,
        run=run_limits,
        description="Laws against the time-optimal limit under |u| <= U; the printed setup",
        typical_s=40.0,  # its IPOPT solves, in one process (benchmarks/README.md)
        cost=cost,
    )
)
