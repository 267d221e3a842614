"""Parametric robustness: controllers designed on the nominal a, b run on perturbed plants.

Each law (eqs. (33)-(35), LQR baseline) keeps its *design* model at the nominal constants
of Section 4 (``simulate(..., design={"a", "b", "Ts"})``) while the simulated plant eq. (4)
has ``a (1 + da)`` and ``b (1 + db)`` with ``|da|, |db| <= max_rel``: on a grid (containing
the nominal plant exactly) and on a seeded Monte Carlo sample (``numpy.random.Generator``,
uniform). Each run is classified with the rule of :mod:`rwp.analyses.roa` and measured with
:func:`rwp.metrics.summarise`; per controller the table gives the fraction stabilised and
the distribution of settling time and overshoot. Runs use the compiled batch simulator
:func:`rwp.sim.simulate` (equal to the numpy backend to rounding; see
:mod:`rwp.analyses.roa` on loops held only by the saturation, whose single runs are
sensitive to rounding).

A perturbed plant can make the initial state impossible to hold: with ``|u| <= U`` the
bar can be held only where ``a |sin x1| <= b U``; ``holdable`` records whether
``|x1(0)|`` is within that limit for the true plant (:func:`rwp.model.holding_limit`).
With a fixed start (``start.mode: fixed``) the fraction stabilised then mostly measures
that holding limit. With ``start.mode: holding_fraction`` (the committed spec) every
perturbed plant starts at ``x1(0) = fraction * asin(b' U / a')``, the same fraction of its
own holding limit (sign of ``initial_state.x1``, ``x2(0)`` from ``initial_state``): every
start is holdable, and the study measures the effect of the a, b mismatch between design
and plant on each law.

Summary keys (``summary.json``): ``x1_0_rad``, ``x2_0`` (the configured initial state),
``start_mode``, ``start_fraction`` (null for a fixed start), ``start`` (sentence),
``x1_0_rad_range`` ([min, max] of the starts actually run), ``lqr_weights`` (Bryson's rule:
:mod:`rwp.analyses.lqr_weights`), ``u_bound``, ``max_rel``, ``grid``, ``mc_samples``,
``seed``, ``controllers`` (label -> sample kind -> fractions and statistics).
"""

from __future__ import annotations

import math
from functools import partial
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Literal

import numpy as np
import pandas as pd
from numpy.typing import NDArray
from pydantic import Field, field_validator, model_validator

from rwp.analyses.lqr_weights import check_lqr_weights, lqr_summary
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
    LawSetConfig,
    SimulateFn,
    StabilityRule,
    _Strict,
    classify,
    make_batch,
    n_chunks,
    run_batches,
)
from rwp.metrics import Band, summarise
from rwp.model import gravity_term, holding_limit
from rwp.runs.executors import Executor
from rwp.runs.progress import BarFactory, no_progress
from rwp.sim import simulate
from rwp.sim.batch import Trajectories
from rwp.spec.schema import BandSpec, InitialState, PlantSpec, PositiveFloat

if TYPE_CHECKING:
    from matplotlib.figure import Figure

#: Metric columns kept from ``rwp.metrics.summarise``.
METRIC_COLUMNS = (
    "settling_time_s",
    "settled",
    "overshoot_pct",
    "peak_abs_u",
    "frac_at_bound",
    "ise_x1",
    "final_abs_x1",
    "final_wheel_speed",
    "fell",
)


class Perturbation(_Strict):
    """Relative perturbations of a and b: a ``grid_num x grid_num`` grid over
    ``[-max_rel, max_rel]^2`` and ``mc_samples`` uniform draws with ``seed``."""

    max_rel: Annotated[float, Field(gt=0, lt=1)] = 0.2
    grid_num: Annotated[int, Field(ge=1, le=401)] = 9
    mc_samples: Annotated[int, Field(ge=0, le=1_000_000)] = 200
    seed: int = 20200401

    @field_validator("grid_num")
    @classmethod
    def _odd(cls, value: int) -> int:
        if value % 2 == 0:
            raise ValueError("grid_num must be odd, so that the grid contains the nominal plant")
        return value


class Start(_Strict):
    """Initial angle: ``fixed`` (``initial_state``) or ``holding_fraction`` of each perturbed
    plant's holding limit ``asin(b' U / a')`` (needs a finite bound)."""

    mode: Literal["fixed", "holding_fraction"] = "fixed"
    fraction: Annotated[float, Field(gt=0, le=1)] = 0.5


class RobustnessConfig(LawSetConfig):
    """Config of the ``robustness`` analysis; ``plant`` holds the nominal (design) values."""

    initial_state: InitialState
    start: Start = Start()
    u_bound: PositiveFloat | None = 10.0
    n_samples: Annotated[int, Field(ge=2, le=1_000_000)] = 2000
    plant: PlantSpec = PlantSpec()
    perturbation: Perturbation = Perturbation()
    rule: StabilityRule = StabilityRule()
    band: BandSpec = BandSpec()
    x2_band: BandSpec = BandSpec()

    @model_validator(mode="after")
    def _start_and_lqr(self) -> RobustnessConfig:
        if self.start.mode == "holding_fraction" and self.u_bound is None:
            raise ValueError("start.mode holding_fraction needs a finite u_bound")
        check_lqr_weights(self.controllers, self.lqr_weights)
        return self

    def x0(self) -> tuple[float, float]:
        s = self.initial_state
        return s.to_rad(s.x1), s.to_rad(s.x2)

    def bound(self) -> float:
        return math.inf if self.u_bound is None else float(self.u_bound)


# ----------------------------------------------------------------------------- samples


def perturbations(p: Perturbation) -> pd.DataFrame:
    """The perturbed plants: ``sample`` (grid | monte_carlo), ``da``, ``db`` (fractions).

    Grid values are made exactly antisymmetric, so the centre is exactly 0 (the nominal).
    """
    v = np.linspace(-p.max_rel, p.max_rel, p.grid_num)
    v = (v - v[::-1]) / 2.0
    DA, DB = np.meshgrid(v, v, indexing="ij")
    rng = np.random.default_rng(p.seed)
    mc_a = rng.uniform(-p.max_rel, p.max_rel, p.mc_samples)
    mc_b = rng.uniform(-p.max_rel, p.max_rel, p.mc_samples)
    return pd.DataFrame(
        {
            "sample": ["grid"] * DA.size + ["monte_carlo"] * p.mc_samples,
            "index": np.concatenate([np.arange(DA.size), np.arange(p.mc_samples)]),
            "da": np.concatenate([DA.ravel(), mc_a]),
            "db": np.concatenate([DB.ravel(), mc_b]),
        }
    )


def reduce_runs(
    traj: Trajectories, rule: StabilityRule, band: Band, x2_band: Band
) -> dict[str, NDArray]:
    """Classification (:func:`rwp.analyses.roa.classify`) and the metric columns."""
    m = summarise(traj, band, x2_band)
    return {**classify(traj, rule), **{k: m[k] for k in METRIC_COLUMNS}}


def start_angles(config: RobustnessConfig, a: NDArray, b: NDArray) -> NDArray:
    """``x1(0)`` per perturbed plant: fixed, or ``fraction * asin(min(b U / a, 1))``."""
    x1_0 = config.x0()[0]
    if config.start.mode == "fixed":
        return np.full(np.shape(a), x1_0)
    limit = holding_limit(a, b, config.bound())
    return math.copysign(1.0, x1_0) * config.start.fraction * limit


def robustness_runs(
    config: RobustnessConfig,
    executor: Executor,
    simulate_fn: SimulateFn = simulate,
    progress: BarFactory = no_progress,
) -> pd.DataFrame:
    """One row per controller and perturbed plant, with its classification and metrics;
    ``progress`` (a bar factory, :mod:`rwp.runs.progress`) counts the simulated chunks."""
    samples = perturbations(config.perturbation)
    nominal = config.plant
    a = nominal.a * (1.0 + samples["da"].to_numpy())
    b = nominal.b * (1.0 + samples["db"].to_numpy())
    U = config.bound()
    x1_start = start_angles(config, a, b)
    x2_0 = config.x0()[1]
    plant = {"a": a, "b": b, "c": nominal.c, "Ts": nominal.Ts}
    design = {"a": nominal.a, "b": nominal.b, "Ts": nominal.Ts}
    x0 = np.column_stack([x1_start, np.full(len(samples), x2_0)])
    batches = [
        make_batch(
            c.law,
            x0,
            config.n_samples,
            params=c.params,
            options=c.options,
            plant=plant,
            u_bound=U,
            design=design,
        )
        for c in config.controllers
    ]
    band = Band(config.band.kind, config.band.value)
    x2_band = Band(config.x2_band.kind, config.x2_band.value)
    reduce = partial(reduce_runs, rule=config.rule, band=band, x2_band=x2_band)
    label = "robustness (perturbed plants, controller by controller)"
    with progress(n_chunks(batches, config.chunk_size), label) as advance:
        results = run_batches(batches, reduce, executor, config.chunk_size, simulate_fn, advance)
    # Inside the holding limit (or every angle, where b U >= a), on the upright side.
    holdable = (b * U >= a) | (np.abs(x1_start) <= holding_limit(a, b, U))
    frames = []
    for c, res in zip(config.controllers, results, strict=True):
        frames.append(
            pd.DataFrame(
                {
                    "controller": c.label,
                    "law": c.law,
                    "scaling": c.options.get("scaling", ""),
                    "sample": samples["sample"],
                    "index": samples["index"],
                    "da_pct": 100.0 * samples["da"],
                    "db_pct": 100.0 * samples["db"],
                    "a": a,
                    "b": b,
                    "x1_0_rad": x1_start,
                    "holdable": holdable,
                    **res,
                }
            )
        )
    return pd.concat(frames, ignore_index=True)


def _stats(values: NDArray, prefix: str) -> dict[str, float]:
    v = values[np.isfinite(values)]
    if v.size == 0:
        return {f"{prefix}_{k}": math.nan for k in ("median", "p10", "p90", "max")}
    return {
        f"{prefix}_median": float(np.median(v)),
        f"{prefix}_p10": float(np.percentile(v, 10)),
        f"{prefix}_p90": float(np.percentile(v, 90)),
        f"{prefix}_max": float(np.max(v)),
    }


def summary_table(runs: pd.DataFrame, config: RobustnessConfig) -> pd.DataFrame:
    """Per controller and sample kind: fractions stabilised, settled and holdable, and the
    distribution of settling time (settled runs) and overshoot (stabilised runs); the
    nominal plant's values (grid centre) alongside."""
    rows = []
    centre = (config.perturbation.grid_num**2 - 1) // 2
    for c in config.controllers:
        mine = runs[runs["controller"] == c.label]
        nom = mine[(mine["sample"] == "grid") & (mine["index"] == centre)].iloc[0]
        for kind in ("grid", "monte_carlo"):
            sel = mine[mine["sample"] == kind]
            if sel.empty:
                continue
            stab = sel["stabilised"].to_numpy(bool)
            settled = sel["settled"].to_numpy(bool) & stab
            rows.append(
                {
                    "controller": c.label,
                    "law": c.law,
                    "scaling": c.options.get("scaling", ""),
                    "sample": kind,
                    "n": int(len(sel)),
                    "fraction_stabilised": float(stab.mean()),
                    "fraction_settled": float(settled.mean()),
                    "fraction_holdable": float(sel["holdable"].mean()),
                    **_stats(np.where(settled, sel["settling_time_s"], np.inf), "settling_time_s"),
                    **_stats(np.where(stab, sel["overshoot_pct"], np.inf), "overshoot_pct"),
                    "nominal_stabilised": bool(nom["stabilised"]),
                    "nominal_settling_time_s": float(nom["settling_time_s"]),
                    "nominal_overshoot_pct": float(nom["overshoot_pct"]),
                }
            )
    return pd.DataFrame(rows)


# ----------------------------------------------------------------------------- figures


def map_figure(runs: pd.DataFrame, config: RobustnessConfig) -> Figure:
    """Settling time over the (da, db) grid per controller; grey: not stabilised or not
    settled; dashed: where ``a sin|x1(0)| = b U`` (holdable to its upper left)."""
    from matplotlib.figure import Figure

    p = config.perturbation
    n = p.grid_num
    edge = 100.0 * p.max_rel * (1 + 1 / max(n - 1, 1))
    nc = len(config.controllers)
    cols = min(nc, 3)
    rws = math.ceil(nc / cols)
    width, height = 3.6 * cols + 1.2, 3.1 * rws + 0.5
    fig = Figure(figsize=(width, height))
    fig.subplots_adjust(
        left=0.7 / width,
        right=1 - 0.1 / width,
        bottom=0.5 / height,
        top=1 - 0.35 / height,
        wspace=0.35,
        hspace=0.45,
    )
    axes = np.atleast_1d(fig.subplots(rws, cols, squeeze=False)).ravel()
    grid = runs[runs["sample"] == "grid"]
    st_all = grid["settling_time_s"].to_numpy()
    ok_all = grid["stabilised"].to_numpy(bool) & np.isfinite(st_all)
    vmin = float(st_all[ok_all].min()) if ok_all.any() else 0.0
    vmax = float(st_all[ok_all].max()) if ok_all.any() else 1.0
    x1_0, _ = config.x0()
    U = config.bound()
    mesh = None
    for ax, c in zip(axes, config.controllers, strict=False):
        sel = grid[grid["controller"] == c.label]
        st = sel["settling_time_s"].to_numpy()
        ok = sel["stabilised"].to_numpy(bool) & np.isfinite(st)
        z = np.where(ok, st, np.nan).reshape(n, n)
        ax.set_facecolor("#bdbdbd")
        mesh = ax.imshow(
            z.T,
            origin="lower",
            extent=(-edge, edge, -edge, edge),
            aspect="auto",
            vmin=vmin,
            vmax=max(vmax, vmin + 1e-9),
            cmap="viridis",
            interpolation="nearest",
        )
        if math.isfinite(U) and config.start.mode == "fixed":
            da = np.linspace(-edge, edge, 50)
            k = gravity_term(x1_0, config.plant) / (config.plant.b * U)
            ax.plot(da, 100.0 * ((1 + da / 100.0) * k - 1), "r--", lw=1.0)
        ax.set_xlim(-edge, edge)
        ax.set_ylim(-edge, edge)
        ax.set_title(f"{c.label}: {ok.mean():.0%} settled", fontsize=9)
        ax.set_xlabel("da [%]")
        ax.set_ylabel("db [%]")
    for ax in axes[nc:]:
        ax.set_visible(False)
    if mesh is not None:
        fig.colorbar(mesh, ax=list(axes[:nc]), label="settling time [s]")
    return fig


def distribution_figure(runs: pd.DataFrame, config: RobustnessConfig) -> Figure:
    """Box plots over the Monte Carlo sample: settling time (settled, stabilised runs) and
    overshoot (stabilised runs) per controller, with the fraction stabilised."""
    from matplotlib.figure import Figure

    mc = runs[runs["sample"] == "monte_carlo"]
    if mc.empty:
        mc = runs[runs["sample"] == "grid"]
    labels = [c.label for c in config.controllers]
    fig = Figure(figsize=(max(6.0, 1.3 * len(labels) + 2), 6.2), layout="constrained")
    ax1, ax2 = fig.subplots(2, 1, sharex=True)
    st, ov, frac = [], [], []
    for label in labels:
        sel = mc[mc["controller"] == label]
        stab = sel["stabilised"].to_numpy(bool)
        t = sel["settling_time_s"].to_numpy()
        st.append(t[stab & np.isfinite(t)])
        ov.append(sel["overshoot_pct"].to_numpy()[stab])
        frac.append(stab.mean() if len(sel) else 0.0)
    pos = np.arange(1, len(labels) + 1)
    for ax, data, ylabel in ((ax1, st, "settling time [s]"), (ax2, ov, "overshoot [%]")):
        keep = [i for i, d in enumerate(data) if d.size]
        if keep:
            ax.boxplot([data[i] for i in keep], positions=pos[keep], widths=0.6)
        ax.set_ylabel(ylabel)
        ax.grid(True, axis="y", alpha=0.3)
    for x, f in zip(pos, frac, strict=True):
        ax1.annotate(
            f"{f:.0%} stab.",
            (x, 1.0),
            xycoords=("data", "axes fraction"),
            ha="center",
            va="bottom",
            fontsize=7,
        )
    ax2.set_xticks(pos, labels, rotation=20, fontsize=8)
    return fig


# ----------------------------------------------------------------------------- analysis


def run(
    config: RobustnessConfig, ctx: AnalysisContext, *, simulate_fn: SimulateFn = simulate
) -> AnalysisOutput:
    """The ``robustness`` analysis: per-run table, summary table, map and box plots."""
    runs = robustness_runs(config, ctx.executor, simulate_fn, ctx.progress)
    table = summary_table(runs, config)
    p = config.perturbation
    x1_0, x2_0 = config.x0()

    def clean(v: float) -> float | None:
        return float(v) if math.isfinite(v) else None

    start = (
        f"x1(0) = {config.start.fraction:g} of each perturbed plant's holding limit asin(b U / a)"
        if config.start.mode == "holding_fraction"
        else f"x1(0) = {x1_0:.4g} rad for every plant"
    )
    summary: dict = {
        "x1_0_rad": x1_0,
        "x2_0": x2_0,
        "start_mode": config.start.mode,
        "start_fraction": config.start.fraction if config.start.mode != "fixed" else None,
        "start": start,
        "x1_0_rad_range": [float(runs["x1_0_rad"].min()), float(runs["x1_0_rad"].max())],
        "lqr_weights": lqr_summary(config.controllers, config.lqr_weights),
        "u_bound": None if config.u_bound is None else float(config.u_bound),
        "max_rel": p.max_rel,
        "grid": f"{p.grid_num} x {p.grid_num}",
        "mc_samples": p.mc_samples,
        "seed": p.seed,
        "controllers": {},
    }
    for row in table.itertuples():
        entry = summary["controllers"].setdefault(row.controller, {})
        entry[row.sample] = {
            "fraction_stabilised": row.fraction_stabilised,
            "fraction_holdable": row.fraction_holdable,
            "settling_time_s_median": clean(row.settling_time_s_median),
            "settling_time_s_max": clean(row.settling_time_s_max),
            "overshoot_pct_median": clean(row.overshoot_pct_median),
            "overshoot_pct_max": clean(row.overshoot_pct_max),
        }
    pct = 100 * p.max_rel
    setting = (
        f"designed on a = {config.plant.a:g}, b = {config.plant.b:g}; plants with a and b off "
        f"by up to +-{pct:g} % ({p.grid_num} x {p.grid_num} grid and {p.mc_samples} Monte "
        f"Carlo draws, seed {p.seed}); {start}, x2(0) = {x2_0:g}, "
        f"|u| <= {'inf' if config.u_bound is None else f'{config.u_bound:g}'}, "
        f"{config.n_samples * config.plant.Ts:g} s runs"
    )
    captions = {
        "robustness": (
            f"Parametric robustness per controller, {setting}: fraction stabilised (rule of "
            "the roa analysis), settled (band on x1) and holdable (a sin|x1(0)| <= b U), and "
            "the distribution of settling time and overshoot; nominal_*: the unperturbed plant."
        ),
        "runs": "Every perturbed run: da, db, classification and metrics.",
        "robustness_maps": (
            f"Settling time over the (da, db) grid, {setting}; grey: not stabilised or not "
            "settled; dashed red: a sin|x1(0)| = b U (above it the state is holdable)."
        ),
        "robustness_distributions": (
            f"Settling time and overshoot over the Monte Carlo sample, {setting}."
        ),
    }
    return AnalysisOutput(
        tables={"robustness": table, "runs": runs},
        figures={
            "robustness_maps": map_figure(runs, config),
            "robustness_distributions": distribution_figure(runs, config),
        },
        summary=summary,
        captions=captions,
    )


def cost(config: RobustnessConfig, spec_path: Path) -> Cost:
    """Every law on every perturbed plant (the grid and the Monte Carlo draws), ``n_samples``
    each; a chunk of runs' trajectories held at once, and a row per run."""
    p = config.perturbation
    runs = len(config.controllers) * (p.grid_num**2 + p.mc_samples)
    held = min(config.chunk_size, runs) * config.n_samples * BYTES_PER_HELD_SAMPLE
    return Cost(
        samples=runs * config.n_samples,
        bytes=held + runs * BYTES_PER_RESULT_ROW,
        what=f"{runs} runs x {config.n_samples} samples",
    )


ROBUSTNESS = register(
    AnalysisDef(
        name="robustness",
        config_model=RobustnessConfig,
        run=run,
        description="Controllers designed on nominal a, b run on plants perturbed by +-20 %",
        cost=cost,
    )
)
