"""Discretisation study: the Euler model eq. (4) against the continuous reference.

The same runs are repeated at several step sizes in two ways:

``law_at_Ts``
    The whole loop at ``Ts`` in ``sample_times``: the law is evaluated (and, for eq. (33),
    recomputed, since it contains ``Ts``) every ``Ts``, the plant is the Euler model eq. (4)
    with step ``Ts``, and ``N = horizon_s / Ts`` keeps the horizon. Its reference is the same
    sampled law at the same ``Ts`` on the continuous plant eq. (2) with the input held
    (:func:`rwp.sim.reference.sampled_reference`). For laws whose formula does not contain
    ``Ts`` (eqs. (34)-(35) with ``scaling: ref8``) the error against the continuous-time law
    (:func:`rwp.sim.reference.simulate_continuous_law`) is also given: it adds the sampling error.
``substep``
    The controller at ``controller_Ts`` (1 ms) with the input held, while the Euler model is
    sub-stepped ``m`` times per sample (step ``h = controller_Ts / m``); its reference is the
    sampled law at ``controller_Ts`` on the continuous plant.

The error is ``max |x1 - x1_ref|`` (and the same for x2) over the instants common to every
step size of the study (multiples of the largest one, within the horizon); the observed
order is the least-squares slope of ``log(error)`` against ``log(step)``. The Euler method
is first order, so a slope near 1 is expected where the error is dominated by the
integration and not by a discontinuity (saturation switching) or by round-off.

Tables: ``errors.csv`` (case, mode, controller_Ts, plant_step, substeps, n_samples,
diverged, max_abs_dx1, max_abs_dx2, max_abs_dx1_all_samples, max_abs_dx1_vs_continuous,
ref_max_abs_dx1_vs_continuous) and ``orders.csv`` (case, mode, quantity, order_fit,
order_first_pair, order_last_pair, step_min, step_max). Summary keys:
``order_x1_<case>_<mode>``, ``order_x2_<case>_<mode>``, ``order_x1_vs_continuous_<case>``
(cases with ``continuous_law``), ``max_abs_dx1_<case>_<mode>_<step as %.0e>``, and
``reference_rtol``, ``reference_atol``.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, Literal

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike, NDArray
from pydantic import BaseModel, ConfigDict, Field, model_validator

from rwp.analyses.registry import (
    BYTES_PER_HELD_SAMPLE,
    AnalysisContext,
    AnalysisDef,
    AnalysisOutput,
    Cost,
    register,
)
from rwp.jit import python
from rwp.model import DIVERGENCE_THRESHOLD, rhs, saturate
from rwp.sim.batch import Trajectories, plant_batch
from rwp.sim.batch import per_run as _batch
from rwp.sim.reference import (
    DEFAULT_ATOL,
    DEFAULT_RTOL,
    Control,
    combine_controls,
    make_control,
    sampled_reference,
    simulate_continuous_law,
)
from rwp.spec.schema import ControllerSpec, PlantSpec

if TYPE_CHECKING:
    from matplotlib.figure import Figure

FiniteFloat = Annotated[float, Field(allow_inf_nan=False)]
PositiveFinite = Annotated[float, Field(gt=0, allow_inf_nan=False)]
MODES = ("law_at_Ts", "substep")


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class CaseConfig(_Strict):
    """One run of the study: a controller, an initial state and a saturation bound."""

    name: Annotated[str, Field(pattern=r"^[a-z][a-z0-9_]*$")]
    why: str = ""
    controller: ControllerSpec
    x1_0: FiniteFloat
    x2_0: FiniteFloat = 0.0
    unit: Literal["deg", "rad"]
    u_bound: PositiveFinite | None = None
    continuous_law: bool = False

    def x0_rad(self) -> tuple[float, float]:
        """``(x1(0), x2(0))`` in rad, rad/s; degrees convert as Appendix 1 line 6."""
        if self.unit == "deg":
            return self.x1_0 * math.pi / 180, self.x2_0 * math.pi / 180
        return self.x1_0, self.x2_0


class TsStudyConfig(_Strict):
    """Config of the ``ts_study`` analysis."""

    plant: PlantSpec = PlantSpec()
    horizon_s: PositiveFinite = 1.0
    sample_times: Annotated[list[PositiveFinite], Field(min_length=2)] = [1e-3, 5e-4, 1e-4]
    controller_Ts: PositiveFinite = 1e-3
    substeps: Annotated[list[Annotated[int, Field(ge=1, le=10_000)]], Field(min_length=2)] = [
        1,
        2,
        10,
    ]
    rtol: PositiveFinite = DEFAULT_RTOL
    atol: PositiveFinite = DEFAULT_ATOL
    cases: Annotated[list[CaseConfig], Field(min_length=1)]

    @model_validator(mode="after")
    def _check(self) -> TsStudyConfig:
        names = [c.name for c in self.cases]
        if len(set(names)) != len(names):
            raise ValueError("case names must be unique")
        coarse = max(*self.sample_times, self.controller_Ts)
        for ts in sorted({*self.sample_times, self.controller_Ts}):
            for what, total in (("horizon_s", self.horizon_s), ("the largest step", coarse)):
                ratio = total / ts
                if abs(ratio - round(ratio)) > 1e-6 * ratio:
                    raise ValueError(f"{what} must be a whole multiple of every step ({ts:g} s)")
        if len(set(self.sample_times)) != len(self.sample_times):
            raise ValueError("sample_times must be distinct")
        if len(set(self.substeps)) != len(self.substeps):
            raise ValueError("substeps must be distinct")
        return self


def n_for(horizon_s: float, Ts: float) -> int:
    """Samples covering ``[0, horizon_s)`` at step ``Ts``: ``round(horizon_s / Ts)``."""
    return int(round(horizon_s / Ts))


def euler_sampled(
    control: Control,
    x0: NDArray,
    n_samples: ArrayLike,
    substeps: ArrayLike,
    pl: dict[str, NDArray],
    bound: NDArray,
    divergence_threshold: float = DIVERGENCE_THRESHOLD,
) -> Trajectories:
    """Batch core of :func:`simulate_substepped` with per-run ``N`` and sub-step count.

    Samples of a run beyond its own ``N`` are NaN (arrays have ``max N`` columns).
    """
    n = x0.shape[0]
    n_each = np.broadcast_to(np.asarray(n_samples, dtype=int), (n,))
    m_each = np.broadcast_to(np.asarray(substeps, dtype=int), (n,))
    n_max, m_max = int(n_each.max()), int(m_each.max())
    a, b, c, Ts = pl["a"], pl["b"], pl["c"], pl["Ts"]
    h = Ts / m_each
    out = {k: np.full((n, n_max), np.nan) for k in ("x1", "x2", "u", "w")}
    s1, s2, w = x0[:, 0].copy(), x0[:, 1].copy(), np.zeros(n)
    diverged = np.zeros(n, dtype=bool)
    diverged_at = np.full(n, -1)
    for k in range(n_max):
        live = ~diverged & (n_each > k)
        if not live.any():
            break
        idx = np.flatnonzero(live)
        out["x1"][idx, k], out["x2"][idx, k], out["w"][idx, k] = s1[idx], s2[idx], w[idx]
        uk = np.zeros(n)
        uk[idx] = python(saturate)(control(idx, s1[idx], s2[idx]), bound[idx])
        out["u"][idx, k] = uk[idx]
        with np.errstate(all="ignore"):
            for j in range(m_max):
                on = j < m_each
                d1, d2 = python(rhs)(s1, s2, uk, a, b)  # eq. (2)
                n1, n2 = s1 + h * d1, s2 + h * d2
                s1, s2 = np.where(on, n1, s1), np.where(on, n2, s2)
            w = w + Ts * c * uk
        inside = (np.abs(s1) <= divergence_threshold) & (np.abs(s2) <= divergence_threshold)
        bad = live & ~inside & (n_each > k + 1)
        if bad.any():
            diverged[bad] = True
            diverged_at[bad] = k + 1
            s1[bad] = s2[bad] = 0.0  # frozen; their samples stay NaN
    return Trajectories(
        x1=out["x1"],
        x2=out["x2"],
        u=out["u"],
        wheel_speed=out["w"],
        Ts=Ts.copy(),
        u_bound=bound,
        diverged=diverged,
        diverged_at=diverged_at,
    )


def simulate_substepped(
    controller: str,
    x0: ArrayLike,
    n_samples: int,
    substeps: int,
    *,
    params: dict[str, Any] | None = None,
    options: dict[str, str] | None = None,
    plant: dict[str, ArrayLike] | None = None,
    u_bound: ArrayLike = np.inf,
) -> Trajectories:
    """The controller at ``Ts`` with the input held, the Euler model sub-stepped.

    Between samples ``k`` and ``k+1`` the Euler model eq. (4) is applied ``substeps`` times
    with step ``h = Ts / substeps`` and ``u[k]`` held; ``substeps = 1`` is the loop of
    :func:`rwp.sim.simulate`. Outputs are sampled at ``k Ts``. The wheel speed is
    ``w[k+1] = w[k] + Ts c u[k]`` (exact under the hold, as in the simulator). Written here
    because the simulator has one plant step per sample by design (Appendix 1).
    """
    x0 = np.atleast_2d(np.asarray(x0, dtype=float))
    n = x0.shape[0]
    pl = plant_batch(plant or {}, n)
    model = {k: pl[k] for k in ("a", "b", "Ts")}
    control = make_control(controller, n, params=params, options=options, model=model)
    return euler_sampled(control, x0, n_samples, substeps, pl, _batch(u_bound, n, "u_bound"))


def observed_order(steps: ArrayLike, errors: ArrayLike) -> dict[str, float]:
    """Slope of ``log(error)`` against ``log(step)``: least squares over all points, and
    between the two largest and the two smallest steps. NaN if an error is not positive and
    finite (e.g. a diverged run)."""
    h = np.asarray(steps, dtype=float)
    e = np.asarray(errors, dtype=float)
    order = np.argsort(h)[::-1]
    h, e = h[order], e[order]
    if not (np.all(np.isfinite(e)) and np.all(e > 0)):
        return {"order_fit": np.nan, "order_first_pair": np.nan, "order_last_pair": np.nan}
    lh, le = np.log(h), np.log(e)
    slope = float(np.polyfit(lh, le, 1)[0])
    return {
        "order_fit": slope,
        "order_first_pair": float((le[0] - le[1]) / (lh[0] - lh[1])),
        "order_last_pair": float((le[-2] - le[-1]) / (lh[-2] - lh[-1])),
    }


def _max_abs(x: NDArray, y: NDArray) -> float:
    d = np.abs(np.asarray(x) - np.asarray(y))
    return float(np.max(d)) if np.all(np.isfinite(d)) else math.inf


def _common(traj_row: NDArray, Ts: float, coarse: float, n_common: int) -> NDArray:
    stride = int(round(coarse / Ts))
    return traj_row[: n_common * stride : stride][:n_common]


def _batch_inputs(cfg: TsStudyConfig, runs: list[tuple[int, float, int]], base: dict):
    """Control, x0, N, plant, bounds and wheel speed for runs ``(case index, Ts, m)``."""
    n_runs = len(runs)
    x0 = np.array([cfg.cases[ci].x0_rad() for ci, _, _ in runs])
    plb = plant_batch({**base, "Ts": np.array([ts for _, ts, _ in runs])}, n_runs)
    model = {k: plb[k] for k in ("a", "b", "Ts")}
    controls = [
        make_control(
            case.controller.law,
            n_runs,
            params=case.controller.params,
            options=case.controller.options,
            model=model,
        )
        for case in cfg.cases
    ]
    control = combine_controls(controls, [ci for ci, _, _ in runs])
    bounds = np.array(
        [np.inf if cfg.cases[ci].u_bound is None else cfg.cases[ci].u_bound for ci, _, _ in runs]
    )
    n_each = np.array([n_for(cfg.horizon_s, ts) for _, ts, _ in runs])
    return control, x0, n_each, plb, bounds, np.zeros(n_runs)


def run_ts_study(cfg: TsStudyConfig, ctx: AnalysisContext) -> AnalysisOutput:
    """Run both modes for every case; see the module docstring for outputs."""
    del ctx
    pl = cfg.plant
    base = {"a": pl.a, "b": pl.b, "c": pl.c}
    steps_a = sorted(cfg.sample_times, reverse=True)
    all_ts = sorted({*steps_a, cfg.controller_Ts}, reverse=True)
    coarse = max(max(steps_a), cfg.controller_Ts)
    n_common = n_for(cfg.horizon_s, coarse)

    # one batched reference (every case at every sample time) and one batched Euler run
    # (mode law_at_Ts: every case at every Ts; mode substep: every case at every m)
    ref_runs = [(ci, ts) for ci in range(len(cfg.cases)) for ts in all_ts]
    ref = sampled_reference(
        *_batch_inputs(cfg, [(ci, ts, 1) for ci, ts in ref_runs], base),
        rtol=cfg.rtol,
        atol=cfg.atol,
    )
    ref_row = {run: i for i, run in enumerate(ref_runs)}
    runs_a = [(ci, ts, 1) for ci in range(len(cfg.cases)) for ts in steps_a]
    runs_b = [(ci, cfg.controller_Ts, m) for ci in range(len(cfg.cases)) for m in cfg.substeps]
    rows, eu_a = [], None
    for mode, eu_runs in (("law_at_Ts", runs_a), ("substep", runs_b)):
        control, x0, n_each, plb, bounds, _ = _batch_inputs(cfg, eu_runs, base)
        eu = euler_sampled(control, x0, n_each, [m for _, _, m in eu_runs], plb, bounds)
        eu_a = eu if eu_a is None else eu_a
        for i, (ci, ts, m) in enumerate(eu_runs):
            n = int(n_each[i])
            r = ref_row[(ci, ts)]
            rows.append(
                _error_row(
                    cfg.cases[ci].name,
                    mode,
                    ts,
                    ts / m,
                    m,
                    n,
                    eu,
                    i,
                    ref.x1[r, :n],
                    ref.x2[r, :n],
                    coarse,
                    n_common,
                )
            )
    for ci, case in enumerate(cfg.cases):
        if not case.continuous_law:
            continue
        spec = case.controller
        fine = min(steps_a)
        cont = simulate_continuous_law(
            spec.law,
            np.array([case.x0_rad()]),
            n_for(cfg.horizon_s, fine),
            params=spec.params,
            options=spec.options,
            plant={**base, "Ts": fine},
            u_bound=np.inf if case.u_bound is None else case.u_bound,
            rtol=cfg.rtol,
            atol=cfg.atol,
        )
        cx1 = _common(cont.x1[0], fine, coarse, n_common)
        for i, (cj, ts, _m) in enumerate(runs_a):
            if cj != ci:
                continue
            n = n_for(cfg.horizon_s, ts)
            rx1 = ref.x1[ref_row[(ci, ts)], :n]
            rows[i]["max_abs_dx1_vs_continuous"] = _max_abs(
                _common(_known(eu_a).x1[i, :n], ts, coarse, n_common), cx1
            )
            rows[i]["ref_max_abs_dx1_vs_continuous"] = _max_abs(
                _common(rx1, ts, coarse, n_common), cx1
            )
    errors = pd.DataFrame(rows)
    order_rows: list[dict[str, Any]] = []
    summary: dict[str, Any] = {"reference_rtol": cfg.rtol, "reference_atol": cfg.atol}
    for case in cfg.cases:
        for mode in MODES:
            sub = errors[(errors["case"] == case.name) & (errors["mode"] == mode)]
            quantities = [("dx1", "max_abs_dx1"), ("dx2", "max_abs_dx2")]
            if mode == "law_at_Ts" and case.continuous_law:
                quantities.append(("dx1_vs_continuous", "max_abs_dx1_vs_continuous"))
            for qname, col in quantities:
                o = observed_order(sub["plant_step"], sub[col])
                order_rows.append(
                    {
                        "case": case.name,
                        "mode": mode,
                        "quantity": qname,
                        **o,
                        "step_min": float(sub["plant_step"].min()),
                        "step_max": float(sub["plant_step"].max()),
                    }
                )
                key = {"dx1": "order_x1", "dx2": "order_x2"}.get(qname, "order_x1_vs_continuous")
                suffix = f"{case.name}_{mode}" if qname != "dx1_vs_continuous" else case.name
                summary[f"{key}_{suffix}"] = _json_float(o["order_fit"])
            for _, row in sub.iterrows():
                summary[f"max_abs_dx1_{case.name}_{mode}_{row['plant_step']:.0e}"] = _json_float(
                    row["max_abs_dx1"]
                )
    orders = pd.DataFrame(order_rows)
    captions = {
        "errors": "Euler model eq. (4) against the continuous plant eq. (2) under the same "
        "sampled law (input held): max |x - x_ref| over the instants common to all step "
        f"sizes (multiples of {coarse:g} s, horizon {cfg.horizon_s:g} s). law_at_Ts: the loop "
        f"at each Ts; substep: controller at {cfg.controller_Ts:g} s, Euler sub-stepped.",
        "orders": "Observed order of the Euler model's error: slope of log(error) against "
        "log(step) (least squares, and first/last pairs).",
        "orders_plot": "Error of the Euler model against the continuous reference versus the "
        "plant step; dashed: slope 1.",
    }
    return AnalysisOutput(
        tables={"errors": errors, "orders": orders},
        figures={"orders_plot": _figure(errors, cfg)},
        summary=summary,
        captions=captions,
    )


def _known(traj: Trajectories | None) -> Trajectories:
    """``traj``, which the caller has set (the first Euler batch)."""
    assert traj is not None
    return traj


def _json_float(value: float) -> float | None:
    return float(value) if np.isfinite(value) else None


def _error_row(
    case: str,
    mode: str,
    controller_ts: float,
    step: float,
    substeps: int,
    n: int,
    traj: Trajectories,
    i: int,
    rx1: NDArray,
    rx2: NDArray,
    coarse: float,
    n_common: int,
) -> dict[str, Any]:
    def common(sig: NDArray) -> NDArray:
        return _common(sig, controller_ts, coarse, n_common)

    x1, x2 = traj.x1[i, :n], traj.x2[i, :n]
    return {
        "case": case,
        "mode": mode,
        "controller_Ts": controller_ts,
        "plant_step": step,
        "substeps": substeps,
        "n_samples": n,
        "diverged": bool(traj.diverged[i]),
        "max_abs_dx1": _max_abs(common(x1), common(rx1)),
        "max_abs_dx2": _max_abs(common(x2), common(rx2)),
        "max_abs_dx1_all_samples": _max_abs(x1, rx1),
        "max_abs_dx1_vs_continuous": np.nan,
        "ref_max_abs_dx1_vs_continuous": np.nan,
    }


_SUPERSCRIPTS = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")


def _power_of_ten(value: float, _pos: int | None = None) -> str:
    if not (value > 0 and math.isfinite(value)):
        return ""
    exponent = math.log10(value)
    if abs(exponent - round(exponent)) > 1e-9:
        return ""
    return "10" + str(int(round(exponent))).translate(_SUPERSCRIPTS)


def power_of_ten_ticks(*axes: Any) -> None:
    """Label the major ticks of log-scale ``axes`` (``ax.xaxis``, ``ax.yaxis``) as plain
    text with Unicode superscripts (``10⁻³``) instead of mathtext, which matplotlib parses
    for every label and which cost more than drawing the figure."""
    from matplotlib.ticker import FuncFormatter

    for axis in axes:
        axis.set_major_formatter(FuncFormatter(_power_of_ten))


def _figure(errors: pd.DataFrame, cfg: TsStudyConfig) -> Figure:
    from matplotlib.figure import Figure

    width, height = 8.0, 3.4
    fig = Figure(figsize=(width, height))
    # A fixed layout in inches (tight_layout measured every text and cost more than drawing).
    fig.subplots_adjust(
        left=0.85 / width, right=1 - 0.15 / width, bottom=0.55 / height, top=1 - 0.3 / height,
        wspace=0.08,
    )  # fmt: skip
    axes = fig.subplots(1, 2, sharey=True)
    titles = {
        "law_at_Ts": "(a) law and Euler step at Ts",
        "substep": "(b) law at 1 ms, Euler sub-stepped",
    }
    if cfg.controller_Ts != 1e-3:
        titles["substep"] = f"(b) law at {cfg.controller_Ts:g} s, Euler sub-stepped"
    for ax, mode in zip(axes, MODES, strict=True):
        sub = errors[errors["mode"] == mode]
        for case in cfg.cases:
            c = sub[sub["case"] == case.name].sort_values("plant_step")
            ok = np.isfinite(c["max_abs_dx1"]) & (c["max_abs_dx1"] > 0)
            ax.loglog(c["plant_step"][ok], c["max_abs_dx1"][ok], "o-", label=case.name)
        finite = sub[np.isfinite(sub["max_abs_dx1"]) & (sub["max_abs_dx1"] > 0)]
        if len(finite):
            h = np.array([finite["plant_step"].min(), finite["plant_step"].max()])
            anchor = finite.loc[finite["plant_step"].idxmax(), "max_abs_dx1"]
            ax.loglog(h, anchor * h / h.max(), "k--", lw=0.8, label="slope 1")
        power_of_ten_ticks(ax.xaxis, ax.yaxis)
        ax.set_title(titles[mode], fontsize=9)
        ax.set_xlabel("plant step [s]")
        ax.legend(fontsize=7)
    axes[0].set_ylabel("max |x1 - x1_ref| [rad]")
    return fig


def cost(config: TsStudyConfig, spec_path: Path) -> Cost:
    """Per case, the whole loop at each sampling period and the plant stepped ``substeps``
    times per controller period, over ``horizon_s``; the continuous reference at the finest
    step counted as one more run of each. Every run's trajectory is kept."""
    T = config.horizon_s
    steps = sum(T / ts for ts in config.sample_times) + sum(
        T / config.controller_Ts * m for m in config.substeps
    )
    steps += T / min(*config.sample_times, config.controller_Ts) * 2
    samples = int(math.ceil(steps)) * len(config.cases)
    return Cost(
        samples=samples,
        bytes=samples * BYTES_PER_HELD_SAMPLE,
        what=f"{len(config.cases)} cases over {T:g} s at the sampling periods and substeps",
    )


TS_STUDY = register(
    AnalysisDef(
        name="ts_study",
        config_model=TsStudyConfig,
        run=run_ts_study,
        description="Discretisation study: Euler model error and its observed order",
        cost=cost,
    )
)
