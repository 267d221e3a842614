"""Gain optimisation of the inverse optimal control eq. (33) (the paper's future work).

Section 5 proposes "optimization methods to find the best control gains, i.e., components
of the Q matrix". Eq. (33) involves only ``q21`` and ``q22``; this analysis chooses them to
minimise, separately, the ISE of ``x1`` and the settling time of ``x1``, each on the
discrete model eq. (4) with the input saturated at ``|u| <= U`` (Appendix 1, lines 18-22),
for each initial state of the config.

Search: the cost on a grid of ``(log10 q21, log10 q22)`` (the landscape, chunked over the
context's executor), then ``scipy.optimize.differential_evolution`` on the log-gains with
a fixed seed, its first population the best landscape points (``vectorized``: each
generation is one batched simulation, run in this process). A gain pair is *feasible* for
the ISE when the bar neither falls (``|x1| > pi/2``) nor diverges, and for the settling time
when, in addition, ``x1`` settles in the run; infeasible pairs cost ``inf`` in the tables and
:data:`PENALTY` inside the optimiser. Every reported number comes from
:func:`rwp.metrics.summarise` on a fresh simulation of the gains. Every run uses the
compiled batch simulator :func:`rwp.sim.simulate` (equal to the numpy backend to
rounding).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, Literal

import numpy as np
import pandas as pd
from numpy.typing import NDArray
from pydantic import Field, model_validator
from scipy.optimize import differential_evolution

from rwp.analyses.registry import (
    BYTES_PER_HELD_SAMPLE,
    BYTES_PER_RESULT_ROW,
    AnalysisContext,
    AnalysisDef,
    AnalysisOutput,
    Cost,
    register,
)
from rwp.analyses.roa import (
    FiniteFloat,
    SimulateFn,
    Span,
    _Strict,
    holding_limit,
    make_batch,
    run_batches,
)
from rwp.metrics import Band, summarise
from rwp.model import gravity_term
from rwp.runs.executors import Executor, SerialExecutor
from rwp.sim import simulate
from rwp.sim.batch import Trajectories
from rwp.spec.schema import BandSpec, Name, PlantSpec, PositiveFloat

if TYPE_CHECKING:
    from matplotlib.figure import Figure

#: Cost the optimiser sees for an infeasible gain pair (finite, so that a population that is
#: infeasible everywhere counts as converged).
PENALTY = 1.0e6

#: Metric columns kept from ``rwp.metrics.summarise``.
METRIC_COLUMNS = (
    "settling_time_s",
    "settled",
    "overshoot_pct",
    "x2_settling_time_s",
    "peak_abs_u",
    "frac_at_bound",
    "ise_x1",
    "iae_x1",
    "final_abs_x1",
    "final_wheel_speed",
    "fell",
    "diverged",
)


#: The names of the objectives of the optimisation (:data:`OBJECTIVES`).
ObjectiveName = Literal["ise", "settling_time"]
OBJECTIVE_NAMES: tuple[ObjectiveName, ...] = ("ise", "settling_time")


@dataclass(frozen=True)
class Objective:
    """A cost on the metrics of a run: ``column`` where ``feasible``, else ``inf``."""

    name: str
    column: str
    needs_settling: bool
    description: str

    def cost(self, metrics: Mapping[str, NDArray]) -> NDArray:
        ok = ~np.asarray(metrics["fell"]) & ~np.asarray(metrics["diverged"])
        if self.needs_settling:
            ok &= np.asarray(metrics["settled"])
        return np.where(ok, np.asarray(metrics[self.column], dtype=float), np.inf)


OBJECTIVES: dict[str, Objective] = {
    o.name: o
    for o in (
        Objective("ise", "ise_x1", False, "ISE of x1, Ts sum x1^2 (s rad^2)"),
        Objective("settling_time", "settling_time_s", True, "settling time of x1 (s)"),
    )
}


# ----------------------------------------------------------------------------- config


class Case(_Strict):
    """An initial state and bound to optimise from; ``unit`` applies to x1 and x2 (per s)."""

    label: Name
    x1: FiniteFloat
    x2: FiniteFloat = 0.0
    unit: Literal["deg", "rad"]
    u_bound: PositiveFloat | None = 10.0

    def x0(self) -> tuple[float, float]:
        f = math.radians if self.unit == "deg" else float
        return f(self.x1), f(self.x2)

    def bound(self) -> float:
        return math.inf if self.u_bound is None else float(self.u_bound)


class LogAxis(Span):
    """``num`` values of ``log10`` of a gain, evenly spaced from ``min`` to ``max``."""

    num: Annotated[int, Field(ge=2, le=1001)]


class Landscape(_Strict):
    """The grid of ``(log10 q21, log10 q22)``; it is also the optimiser's search box."""

    log10_q21: LogAxis = LogAxis(min=5.0, max=9.0, num=21)
    log10_q22: LogAxis = LogAxis(min=4.0, max=8.0, num=21)


class Optimiser(_Strict):
    """``scipy.optimize.differential_evolution`` settings (vectorised, deferred updating)."""

    seed: int = 0
    population: Annotated[int, Field(ge=5)] = 10
    maxiter: Annotated[int, Field(ge=1)] = 10
    tol: PositiveFloat = 1.0e-9
    init: Literal["landscape", "latinhypercube"] = "landscape"


class Gains(_Strict):
    q21: PositiveFloat = 32.0e6
    q22: PositiveFloat = 1.2e6


class GainsConfig(_Strict):
    """Config of the ``gains`` analysis (law ``ioc``, eq. (33))."""

    cases: Annotated[list[Case], Field(min_length=1)]
    objectives: Annotated[list[ObjectiveName], Field(min_length=1)] = Field(
        default_factory=lambda: list(OBJECTIVE_NAMES)
    )
    f_variant: Literal["paper", "appendix"] = "paper"
    paper_gains: Gains = Gains()
    landscape: Landscape = Landscape()
    optimiser: Optimiser = Optimiser()
    n_samples: Annotated[int, Field(ge=2, le=1_000_000)] = 1000
    plant: PlantSpec = PlantSpec()
    band: BandSpec = BandSpec()
    x2_band: BandSpec = BandSpec()
    chunk_size: Annotated[int, Field(ge=1)] = 4096

    @model_validator(mode="after")
    def _unique(self) -> GainsConfig:
        labels = [c.label for c in self.cases]
        if len(set(labels)) != len(labels):
            raise ValueError(f"case labels must be unique, got {labels}")
        if len(set(self.objectives)) != len(self.objectives):
            raise ValueError("objectives must be distinct")
        return self


# ----------------------------------------------------------------------------- evaluation


def reduce_metrics(traj: Trajectories, band: Band, x2_band: Band) -> dict[str, NDArray]:
    """The :data:`METRIC_COLUMNS` of :func:`rwp.metrics.summarise`."""
    m = summarise(traj, band, x2_band)
    return {k: m[k] for k in METRIC_COLUMNS}


def evaluate(
    config: GainsConfig,
    case: Case,
    log_q21: NDArray,
    log_q22: NDArray,
    executor: Executor,
    simulate_fn: SimulateFn = simulate,
) -> dict[str, NDArray]:
    """Metrics of eq. (33) with gains ``10**log_q21, 10**log_q22`` from ``case``."""
    return evaluate_many(config, [(case, log_q21, log_q22)], executor, simulate_fn)[0]


def evaluate_many(
    config: GainsConfig,
    jobs: list[tuple[Case, NDArray, NDArray]],
    executor: Executor,
    simulate_fn: SimulateFn = simulate,
) -> list[dict[str, NDArray]]:
    """:func:`evaluate` for several cases in one executor ``map``."""
    batches = []
    for case, lq21, lq22 in jobs:
        lq21, lq22 = np.broadcast_arrays(np.asarray(lq21, float), np.asarray(lq22, float))
        n = lq21.size
        batches.append(
            make_batch(
                "ioc",
                np.tile(case.x0(), (n, 1)),
                config.n_samples,
                params={"q21": 10.0 ** lq21.ravel(), "q22": 10.0 ** lq22.ravel()},
                options={"f_variant": config.f_variant},
                plant=config.plant.model_dump(),
                u_bound=case.bound(),
            )
        )
    band = Band(config.band.kind, config.band.value)
    x2_band = Band(config.x2_band.kind, config.x2_band.value)
    reduce = partial(reduce_metrics, band=band, x2_band=x2_band)
    return run_batches(batches, reduce, executor, config.chunk_size, simulate_fn)


def landscape_grid(
    config: GainsConfig, executor: Executor, simulate_fn: SimulateFn = simulate
) -> pd.DataFrame:
    """Metrics and costs on the landscape grid for every case (one row per case and pair)."""
    l1, l2 = config.landscape.log10_q21.values(), config.landscape.log10_q22.values()
    L1, L2 = np.meshgrid(l1, l2, indexing="ij")
    jobs = [(case, L1.ravel(), L2.ravel()) for case in config.cases]
    results = evaluate_many(config, jobs, executor, simulate_fn)
    frames = []
    for case, res in zip(config.cases, results, strict=True):
        cols = {f"cost_{name}": OBJECTIVES[name].cost(res) for name in config.objectives}
        frames.append(
            pd.DataFrame(
                {
                    "case": case.label,
                    "i_q21": np.repeat(np.arange(l1.size), l2.size),
                    "i_q22": np.tile(np.arange(l2.size), l1.size),
                    "log10_q21": L1.ravel(),
                    "log10_q22": L2.ravel(),
                    "q21": 10.0 ** L1.ravel(),
                    "q22": 10.0 ** L2.ravel(),
                    **cols,
                    **res,
                }
            )
        )
    return pd.concat(frames, ignore_index=True)


@dataclass(frozen=True)
class Optimum:
    """Result of one optimisation: log-gains, cost, gain pairs simulated, generations, and
    whether the optimum lies on the edge of the search box."""

    log_q21: float
    log_q22: float
    cost: float
    n_evaluations: int
    n_generations: int
    on_boundary: bool


def optimise(
    config: GainsConfig,
    case: Case,
    objective: str,
    landscape: pd.DataFrame,
    simulate_fn: SimulateFn = simulate,
) -> Optimum:
    """Differential evolution on ``(log10 q21, log10 q22)`` within the landscape box.

    The population is evaluated in this process (one batched simulation per generation):
    a generation is too small to be worth shipping to a cluster.
    """
    obj = OBJECTIVES[objective]
    ax1, ax2 = config.landscape.log10_q21, config.landscape.log10_q22
    opt = config.optimiser
    serial = SerialExecutor()
    evaluated = [0]

    def func(x: NDArray) -> NDArray:
        x = np.atleast_2d(np.asarray(x, float).T).T  # (2, S)
        evaluated[0] += x.shape[1]
        metrics = evaluate(config, case, x[0], x[1], serial, simulate_fn)
        cost = obj.cost(metrics)
        return np.where(np.isfinite(cost), cost, PENALTY)

    if opt.init == "landscape":
        sel = landscape[landscape["case"] == case.label]
        cost = sel[f"cost_{objective}"].to_numpy()
        order = np.argsort(np.where(np.isfinite(cost), cost, PENALTY), kind="stable")
        pts = sel[["log10_q21", "log10_q22"]].to_numpy()[order[: opt.population]]
        init: NDArray | str = pts
    else:
        init = "latinhypercube"
    result = differential_evolution(
        func,
        bounds=[(ax1.min, ax1.max), (ax2.min, ax2.max)],
        maxiter=opt.maxiter,
        popsize=max(1, opt.population // 2),
        tol=opt.tol,
        rng=np.random.default_rng(opt.seed),
        polish=False,
        init=init,
        updating="deferred",
        vectorized=True,
    )
    edge = 0.01
    on_boundary = bool(
        min(result.x[0] - ax1.min, ax1.max - result.x[0]) <= edge * (ax1.max - ax1.min)
        or min(result.x[1] - ax2.min, ax2.max - result.x[1]) <= edge * (ax2.max - ax2.min)
    )
    return Optimum(
        log_q21=float(result.x[0]),
        log_q22=float(result.x[1]),
        cost=float(result.fun) if result.fun < PENALTY else math.inf,
        n_evaluations=evaluated[0],
        n_generations=int(result.nit),
        on_boundary=on_boundary,
    )


# ----------------------------------------------------------------------------- outputs


def optimum_table(
    config: GainsConfig,
    landscape: pd.DataFrame,
    optima: dict[tuple[str, str], Optimum],
    simulate_fn: SimulateFn = simulate,
) -> pd.DataFrame:
    """Per case and objective: the optimum and the paper's gains, re-simulated and measured."""
    rows = []
    paper = (math.log10(config.paper_gains.q21), math.log10(config.paper_gains.q22))
    for case in config.cases:
        x1_0, x2_0 = case.x0()
        limit, all_angles = holding_limit(config.plant, case.bound())
        for name in config.objectives:
            opt = optima[(case.label, name)]
            sel = landscape[landscape["case"] == case.label]
            pts = {"optimum": (opt.log_q21, opt.log_q22), "paper": paper}
            lq21 = np.array([p[0] for p in pts.values()])
            lq22 = np.array([p[1] for p in pts.values()])
            m = evaluate(config, case, lq21, lq22, SerialExecutor(), simulate_fn)
            cost = OBJECTIVES[name].cost(m)
            for i, which in enumerate(pts):
                rows.append(
                    {
                        "case": case.label,
                        "objective": name,
                        "gains": which,
                        "x1_0_deg": math.degrees(x1_0),
                        "x2_0": x2_0,
                        "u_bound": case.bound(),
                        "beyond_holding_limit": bool(not all_angles and abs(x1_0) > limit),
                        "q21": 10.0 ** lq21[i],
                        "q22": 10.0 ** lq22[i],
                        "log10_q21": lq21[i],
                        "log10_q22": lq22[i],
                        "cost": cost[i],
                        "on_boundary": opt.on_boundary if which == "optimum" else False,
                        "n_evaluations": opt.n_evaluations if which == "optimum" else 0,
                        "landscape_feasible_fraction": float(
                            np.isfinite(sel[f"cost_{name}"]).mean()
                        ),
                        **{k: v[i].item() for k, v in m.items()},
                    }
                )
    return pd.DataFrame(rows)


#: Fixed layout of the landscape figure, in inches: per panel, the margin left of it (y
#: label), its width, the gap to its colour bar, the bar's width and the room right of the
#: bar (tick labels and the objective's label); the title room above, the height and the
#: room below (x label).
LANDSCAPE_INCHES = {
    "left": 0.75,
    "panel_w": 3.3,
    "gap": 0.12,
    "bar_w": 0.15,
    "right": 1.05,
    "top": 0.35,
    "panel_h": 2.7,
    "bottom": 0.55,
}


def _plain_log_formatter(**kwargs: Any) -> Any:
    """A :class:`~matplotlib.ticker.LogFormatter` whose colour-bar tick labels on a log
    scale are plain numbers (``0.006``, ``0.9``): the ticks it labels, without mathtext.
    The class is made here, so that importing this module does not import Matplotlib."""
    from matplotlib.ticker import LogFormatter

    class _PlainLogFormatter(LogFormatter):
        def __call__(self, x: float, pos: int | None = None) -> str:
            return f"{x:.3g}" if super().__call__(x, pos) else ""

    return _PlainLogFormatter(**kwargs)


def _landscape_axes(fig: Figure, rows: int, cols: int) -> list[list[tuple]]:
    """Per cell ``(panel rect, colour-bar rect)`` in figure fractions (a fixed layout:
    no constrained layout, and every colour bar's label inside the figure)."""
    g = LANDSCAPE_INCHES
    width, height = fig.get_size_inches()
    cell_w = g["left"] + g["panel_w"] + g["gap"] + g["bar_w"] + g["right"]
    cell_h = g["top"] + g["panel_h"] + g["bottom"]
    out = []
    for r in range(rows):
        bottom = height - (r + 1) * cell_h + g["bottom"]
        row = []
        for c in range(cols):
            left = c * cell_w + g["left"]
            bar = left + g["panel_w"] + g["gap"]
            row.append(
                (
                    (left / width, bottom / height, g["panel_w"] / width, g["panel_h"] / height),
                    (bar / width, bottom / height, g["bar_w"] / width, g["panel_h"] / height),
                )
            )
        out.append(row)
    return out


def landscape_figure(config: GainsConfig, landscape: pd.DataFrame, table: pd.DataFrame) -> Figure:
    """Cost over ``(q21, q22)`` per case (rows) and objective (columns), log colour scale;
    grey where infeasible; star: optimum; cross: the paper's gains."""
    from matplotlib.colors import LogNorm
    from matplotlib.figure import Figure

    l1, l2 = config.landscape.log10_q21.values(), config.landscape.log10_q22.values()
    nc, no = len(config.cases), len(config.objectives)
    g = LANDSCAPE_INCHES
    width = no * (g["left"] + g["panel_w"] + g["gap"] + g["bar_w"] + g["right"])
    fig = Figure(figsize=(width, nc * (g["top"] + g["panel_h"] + g["bottom"])))
    rects = _landscape_axes(fig, nc, no)
    for r, case in enumerate(config.cases):
        sel = landscape[landscape["case"] == case.label]
        for c, name in enumerate(config.objectives):
            panel, bar = rects[r][c]
            ax = fig.add_axes(panel)
            z = np.full((l1.size, l2.size), np.nan)
            z[sel["i_q21"], sel["i_q22"]] = sel[f"cost_{name}"].to_numpy()
            z = np.where(np.isfinite(z), z, np.nan)
            ax.set_facecolor("#bdbdbd")
            if np.isfinite(z).any():
                lo, hi = np.nanmin(z), np.nanmax(z)
                norm = LogNorm(vmin=max(lo, 1e-12), vmax=max(hi, lo * 1.0001, 1e-12))
                # An image of the regular grid (cells centred on the grid points): as a
                # nearest-shaded mesh, but one picture instead of a path per cell.
                d1, d2 = (l1[-1] - l1[0]) / (l1.size - 1), (l2[-1] - l2[0]) / (l2.size - 1)
                mesh = ax.imshow(
                    z.T,
                    origin="lower",
                    extent=(l1[0] - d1 / 2, l1[-1] + d1 / 2, l2[0] - d2 / 2, l2[-1] + d2 / 2),
                    aspect="auto",
                    interpolation="nearest",
                    norm=norm,
                    cmap="viridis",
                )
                cbar = fig.colorbar(mesh, cax=fig.add_axes(bar))
                cbar.set_label(OBJECTIVES[name].description)
                # plain-text tick labels (no mathtext layout), a subset of the minor ticks
                for axis_formatter in (
                    cbar.ax.yaxis.set_major_formatter,
                    cbar.ax.yaxis.set_minor_formatter,
                ):
                    axis_formatter(
                        _plain_log_formatter(labelOnlyBase=False, minor_thresholds=(2, 0.5))
                    )
                cbar.ax.tick_params(which="both", labelsize=8)
            else:
                ax.text(
                    0.5,
                    0.8,
                    "bar falls for every\ngain on the grid",
                    ha="center",
                    va="center",
                    transform=ax.transAxes,
                    fontsize=9,
                )
            rows = table[(table["case"] == case.label) & (table["objective"] == name)]
            for which, marker, colour in (("optimum", "*", "#e41a1c"), ("paper", "X", "white")):
                row = rows[rows["gains"] == which].iloc[0]
                if which == "optimum" and not np.isfinite(row["cost"]):
                    continue  # nothing feasible was found: no optimum to mark
                ax.plot(
                    row["log10_q21"],
                    row["log10_q22"],
                    marker=marker,
                    ms=12,
                    color=colour,
                    mec="black",
                    ls="none",
                    label=which,
                )
            ax.set_xlim(l1[0], l1[-1])
            ax.set_ylim(l2[0], l2[-1])
            ax.set_xlabel("log10 q21")
            ax.set_ylabel("log10 q22")
            ax.set_title(f"{case.label}: {name}", fontsize=9)
            ax.legend(fontsize=7, loc="lower right")
    return fig


def run(
    config: GainsConfig, ctx: AnalysisContext, *, simulate_fn: SimulateFn = simulate
) -> AnalysisOutput:
    """The ``gains`` analysis: landscape, optima, their metrics, the landscape figure."""
    landscape = landscape_grid(config, ctx.executor, simulate_fn)
    optima: dict[tuple[str, str], Optimum] = {
        (case.label, name): optimise(config, case, name, landscape, simulate_fn)
        for case in config.cases
        for name in config.objectives
    }
    table = optimum_table(config, landscape, optima, simulate_fn)
    summary: dict[str, Any] = {"cases": {}}
    for case in config.cases:
        x1_0, _ = case.x0()
        sel = landscape[landscape["case"] == case.label]
        entry: dict[str, Any] = {
            "x1_0_deg": math.degrees(x1_0),
            "u_bound": None if math.isinf(case.bound()) else case.bound(),
            "a_sin_x1_0": gravity_term(x1_0, config.plant),
            "b_u_bound": config.plant.b * case.bound() if math.isfinite(case.bound()) else None,
            "landscape_fell_fraction": float(sel["fell"].mean()),
            "fell_for_every_gain": bool(
                sel["fell"].all()
                and table[(table["case"] == case.label) & (table["gains"] == "optimum")]["fell"]
                .astype(bool)
                .all()
            ),
            "objectives": {},
        }
        for name in config.objectives:
            rows = table[(table["case"] == case.label) & (table["objective"] == name)]
            opt = rows[rows["gains"] == "optimum"].iloc[0]
            pap = rows[rows["gains"] == "paper"].iloc[0]
            entry["objectives"][name] = {
                "q21": float(opt["q21"]),
                "q22": float(opt["q22"]),
                "cost": _json(opt["cost"]),
                "paper_cost": _json(pap["cost"]),
                "on_boundary": bool(opt["on_boundary"]),
                "n_evaluations": int(opt["n_evaluations"]),
                "landscape_within_1pct_of_optimum": near_optimal_fraction(
                    sel[f"cost_{name}"].to_numpy(), opt["cost"], 0.01
                ),
            }
        summary["cases"][case.label] = entry
    captions = {
        "optimum": (
            "Optimal (q21, q22) of eq. (33) per initial state and objective (differential "
            "evolution on log-gains, seeded), and the paper's gains (q21 = 32e6, q22 = 12e5), "
            "each re-simulated with |u| <= U and measured with rwp.metrics.summarise; "
            "cost = inf where the bar falls (or, for the settling time, does not settle). "
            "on_boundary: the optimum lies on the edge of the search box."
        ),
        "landscape": "Metrics and costs of eq. (33) on the (log10 q21, log10 q22) grid.",
        "gain_landscape": (
            "Cost landscape over (q21, q22) per initial state (rows) and objective "
            "(columns), log colour scale; grey: the bar falls (or does not settle); "
            "star: optimum found; cross: the paper's gains."
        ),
    }
    return AnalysisOutput(
        tables={"optimum": table, "landscape": landscape},
        figures={"gain_landscape": landscape_figure(config, landscape, table)},
        summary=summary,
        captions=captions,
    )


def near_optimal_fraction(costs: NDArray, best: float, rel: float) -> float | None:
    """Fraction of landscape points whose cost is within ``rel`` of ``best`` (a measure of
    how flat the landscape is around its optimum); ``None`` if nothing is feasible."""
    if not math.isfinite(best):
        return None
    return float(np.mean(costs <= best * (1.0 + rel)))


def _json(value: float) -> float | None:
    """A float for summary.json: ``None`` where not finite."""
    return float(value) if math.isfinite(value) else None


def cost(config: GainsConfig, spec_path: Path) -> Cost:
    """Per case, the landscape grid and, per objective, differential evolution's population
    (``population`` x 2 gains) over ``maxiter + 1`` generations, ``n_samples`` each."""
    land = config.landscape
    evaluations = land.log10_q21.num * land.log10_q22.num + len(config.objectives) * (
        2 * config.optimiser.population * (config.optimiser.maxiter + 1)
    )
    runs = len(config.cases) * evaluations
    held = min(config.chunk_size, runs) * config.n_samples * BYTES_PER_HELD_SAMPLE
    return Cost(
        samples=runs * config.n_samples,
        bytes=held + runs * BYTES_PER_RESULT_ROW,
        what=f"{runs} runs x {config.n_samples} samples",
    )


GAINS = register(
    AnalysisDef(
        name="gains",
        config_model=GainsConfig,
        run=run,
        description="Optimal (q21, q22) of eq. (33) for ISE and settling time under |u| <= U",
        cost=cost,
    )
)
