"""Region of attraction against the possible: which states of the ``roa`` grid some input
with ``|u| <= U`` can bring upright (the swing law, or a feasible IPOPT solve); see
:mod:`rwp.analyses.limits`."""

from __future__ import annotations

import functools
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from rwp import controllers
from rwp.analyses.limits.config import LimitsConfig
from rwp.analyses.limits.jobs import Job
from rwp.analyses.limits.printed import wrapped as wrapped_angles
from rwp.analyses.limits.solving import Solver, solve_rows
from rwp.analyses.registry import AnalysisContext
from rwp.limits.jobs import feasibility
from rwp.limits.timeopt import Case, Minimum, Solve
from rwp.model import Plant
from rwp.sim import simulate


@dataclass(frozen=True)
class RoaPlan:
    """The basin grid before its solves: the states, the swing law's runs from them and
    which captured them, and the states to solve (the first of each mirror pair that the
    swing law did not capture) with their cases and guesses."""

    states: pd.DataFrame
    #: ``(x1, x2)`` of each state, rows as in ``states``.
    x0: NDArray
    area: pd.DataFrame
    n: int
    hold: int
    plain: NDArray
    wrapped: NDArray
    #: ``{state index: (case, guess)}`` of the states solved, in grid order.
    to_solve: dict[int, tuple[Case, tuple[NDArray, NDArray]]]
    #: ``{state index: mirror index}`` of the states that take their mirror's answer.
    mirrored: dict[int, int]


def plan_roa(cfg: LimitsConfig, ctx: AnalysisContext) -> RoaPlan:
    """Read the roa grid, run the swing law from every state, pose the solves."""
    from rwp.analyses.roa import StabilityRule, classify

    rc = cfg.roa
    assert rc is not None
    folder = ctx.results_root / rc.experiment
    grid_path, area_path = folder / "grid.csv", folder / "basin_area.csv"
    from rwp.runs.store import result_exists, result_frame  # the results folder's door

    for path in (grid_path, area_path):
        if not result_exists(path):
            raise FileNotFoundError(f"limits: roa: {path} missing (run {rc.experiment!r})")
    grid = result_frame(grid_path)
    area = result_frame(area_path)
    area = area[np.isclose(area["u_bound"].astype(float), rc.u_bound)]
    if area.empty:
        raise ValueError(f"limits: roa: no u_bound = {rc.u_bound:g} in {area_path}")
    n = int(area["n_samples"].iloc[0])
    _same_wrapping(folder / "summary.json", rc.rule.wrap_x1)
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
        u_bound=rc.u_bound,
        backend="numpy",
    )
    rule = StabilityRule(
        x1_tol_rad=rc.rule.x1_tol_rad, x2_tol_rad_s=rc.rule.x2_tol_rad_s, hold_s=rc.rule.hold_s
    )
    plain = np.asarray(classify(traj, rule)["stabilised"])
    wrapped = np.asarray(classify(wrapped_angles(traj), rule)["stabilised"])
    hold = int(np.rint(rc.rule.hold_s / pl.Ts))
    to_solve: dict[int, tuple[Case, tuple[NDArray, NDArray]]] = {}
    mirrored: dict[int, int] = {}
    if rc.nlp:
        index = {(int(a), int(b)): i for i, (a, b) in enumerate(states[["i_x1", "i_x2"]].values)}
        n1, n2 = int(states["i_x1"].max()), int(states["i_x2"].max())
        for i in map(int, np.flatnonzero(~wrapped)):
            ia, ib = int(states.at[i, "i_x1"]), int(states.at[i, "i_x2"])
            mirror = index.get((n1 - ia, n2 - ib))
            seen = mirror is not None and (mirror in to_solve or mirror in mirrored)
            if mirror is not None and seen and np.array_equal(x0[mirror], -x0[i]):
                mirrored[i] = mirror
                continue
            end = traj.x1[i, -1]
            turns = float(np.round(end / (2 * np.pi))) if np.isfinite(end) else 0.0
            case = Case(pl.a, pl.b, pl.Ts, rc.u_bound, (x0[i, 0], x0[i, 1]), 2 * np.pi * turns)
            guess = (np.stack([traj.x1[i], traj.x2[i]], axis=1), traj.u[i, :-1])
            to_solve[i] = (case, guess)
    return RoaPlan(states, x0, area, n, hold, plain, wrapped, to_solve, mirrored)


def roa_jobs(cfg: LimitsConfig, plan: RoaPlan, solver: Solver) -> dict[int, Job]:
    """One job per state to solve: the origin problem at ``n = N - hold``, started from the
    swing law's run, then from the linear guess (:func:`rwp.limits.jobs.feasibility`)."""
    assert cfg.roa is not None
    n, hold, max_iter = plan.n, plan.hold, cfg.roa.max_iter
    return {
        i: functools.partial(feasibility, solver, case, n - 1, n - hold, guess, max_iter)
        for i, (case, guess) in plan.to_solve.items()
    }


def roa_possible(
    cfg: LimitsConfig,
    plan: RoaPlan,
    solved: dict[int, tuple[Solve, ...]],
    solves: list,
    summary: dict,
    tables: dict,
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
    only one of each mirror pair is solved (:func:`plan_roa`); ``solved`` holds the solves
    of each state solved (:func:`roa_jobs`).
    """
    rc = cfg.roa
    assert rc is not None
    pl = cfg.printed.plant
    states, x0, area, n = plan.states, plan.x0, plan.area, plan.n
    plain, wrapped = plan.plain, plan.wrapped
    ruled = wrapped if rc.rule.wrap_x1 else plain
    how = "x1 wrapped" if rc.rule.wrap_x1 else "x1 to 0"
    status = np.array(["swing_law" if w else "" for w in wrapped], dtype=object)
    possible = np.array([True if w else None for w in wrapped], dtype=object)
    done: dict[int, tuple[bool | None, str]] = {}
    for i in sorted([*plan.to_solve, *plan.mirrored]):
        if i in plan.mirrored:
            done[i] = done[plan.mirrored[i]]
            continue
        tried = solved[i]
        label = f"roa x1={x0[i, 0]:.4f} x2={x0[i, 1]:.4f}"
        solves += solve_rows(label, Minimum("origin", None, "feasibility", tuple(tried)))
        if any(t.feasible for t in tried):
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
        {"what": f"{rc.controller.label} (roa rule, {how})", "fraction": float(ruled.mean())},
        {"what": f"{rc.controller.label} (x1 to 0, not wrapped)", "fraction": float(plain.mean())},
    ]
    for _, r in area.iterrows():
        rows.append({"what": f"{r['controller']} (roa rule, {how})", "fraction": r["fraction"]})
    tables["roa_fractions"] = pd.DataFrame(rows).assign(
        n_states=n_states, u_bound=rc.u_bound, horizon_s=n * pl.Ts
    )
    summary.update(
        roa_u_bound=rc.u_bound,
        roa_horizon_s=n * pl.Ts,
        roa_n_states=n_states,
        roa_possible_fraction_lower=lower,
        roa_possible_fraction_upper=upper,
        roa_wrap_x1=rc.rule.wrap_x1,
        roa_swing_fraction_unwrapped=float(plain.mean()),
        roa_swing_fraction_wrapped=float(wrapped.mean()),
        roa_paper_law_fraction=float(area.loc[area["controller"] == "IOC", "fraction"].iloc[0])
        if (area["controller"] == "IOC").any()
        else None,
    )


def _same_wrapping(summary_path: Path, wrap_x1: bool) -> None:
    """Refuse a roa result made under the other wrapping rule (its ``summary.json``)."""
    from rwp.folder import FolderError
    from rwp.runs.store import result_bytes, result_exists  # the results folder's door

    if not result_exists(summary_path):
        return
    try:
        theirs = json.loads(result_bytes(summary_path).decode("utf-8")).get("wrap_x1")
    except (FolderError, ValueError, AttributeError):
        return
    if theirs is not None and bool(theirs) != wrap_x1:
        raise ValueError(
            f"limits: roa.rule.wrap_x1 is {str(wrap_x1).lower()} but {summary_path} was made "
            f"with wrap_x1 {str(bool(theirs)).lower()}; use one wrapping rule"
        )
