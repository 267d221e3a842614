"""Region of attraction under input saturation (beyond the paper).

Section 4.2 of the paper states that the laws eqs. (33)-(35) have "global asymptotic
stability properties"; with ``|u| <= U`` the bar can be held only where
``a |sin x1| <= b U`` (the holding limit). This analysis maps, for each controller and
each bound U, a grid of initial states ``(x1(0), x2(0))`` of the discrete model eq. (4)
into *stabilised* or not, and tabulates the area of each basin.

Classification rule (:func:`classify`, :class:`StabilityRule`): a run is *stabilised* when

1. it never diverged (``Trajectories.diverged`` is False), and
2. there is a capture sample ``k*`` from which ``|x1[k]| <= x1_tol_rad`` and
   ``|x2[k]| <= x2_tol_rad_s`` hold for every ``k >= k*`` up to the last sample, and
3. the run stays in that box for at least ``hold_s`` seconds: ``(N - k*) Ts >= hold_s``.

With ``rule.wrap_x1`` (the committed spec sets it) the test on ``x1`` uses ``x1`` wrapped
to ``[-pi, pi)``: a run that goes over the top and ends upright at ``x1 = 2 pi n`` is
upright (the bar is), counted as stabilised; without it only ``x1 -> 0`` counts. The
basin is a finite-horizon basin (stabilised *within the run*); ``horizon.csv`` gives the
fraction captured by earlier times from the same runs, which shows how it grows with the
horizon.

Sensitive states (``sensitivity_rel``, default 1e-12): every state is also run from four
perturbed initial states ``x0 + rel s max(|x0|, 1)`` (per component, sign patterns
``s`` in ``(+,+), (-,-), (+,-), (-,+)``, closed under negation so the symmetry shortcut
stays exact). A state whose class differs among these five runs is *sensitive*: its
class hangs on rounding (chattering or saturation-held loops). Each grid state is
``stabilised`` (all five runs), ``not_stabilised`` (none) or ``sensitive``; ``fraction``
in ``basin_area.csv`` counts the robustly stabilised states, ``fraction_sensitive`` the
sensitive ones. On every state that neither the numpy nor the compiled simulator finds
sensitive, the two give the same class (tested); four perturbations find most but not all
of the rounding-sensitive states of a loop that switches between the bounds.

Summary keys (``summary.json``): ``rule`` (sentence), ``grid`` (sentence), ``n_samples``,
``n_runs_simulated``, ``basin_fraction`` and ``sensitive_fraction`` (controller -> bound
label -> fraction), ``wrap_x1``, ``n_upright_by_wrap`` (runs counted upright only because
``x1`` is wrapped), ``sensitivity_rel``, ``lqr_weights`` (Bryson's rule inputs, weights and
a sentence: :mod:`rwp.analyses.lqr_weights`), ``basin_area_rad2_s``.

The batched-simulation helpers (:class:`Batch`, :func:`run_batches`) split work into
chunks with :func:`rwp.runs.executors.chunks` and map them over the executor of the
:class:`~rwp.analyses.registry.AnalysisContext`; results are concatenated in chunk order,
so any executor gives results identical to the serial one. The simulator is one injectable
callable with the signature of :func:`rwp.sim.simulate`; the default is the compiled
batch simulator :func:`rwp.sim.simulate` (the law's own scalar source compiled, the
same operations as the numpy backend the numpy backend, so equal to it bit for bit), used for
every run of an analysis.

Rounding-sensitive loops: where the loop is held only by the saturation (the printed
scaling ``1/(Ts b)`` of eqs. (34)-(35) at large bounds, e.g. U = 85, whose input switches
between the bounds), single runs depend on last-bit rounding in the law: a different but
equally valid evaluation order of the law (for example ``G1 x1 + G2 x2 + G3 sin x1`` instead
of the printed form) classifies a sizeable share of the states of those maps differently.
That is a property of those loops, not an error of either simulator; the basin fractions of
those maps are known only to that extent. Chunking, executors and the symmetry shortcut
are exact for either.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from functools import partial
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, Self

import numpy as np
import pandas as pd
from numpy.typing import NDArray
from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from rwp import controllers
from rwp.analyses.lqr_weights import BrysonWeights, check_lqr_weights, lqr_summary
from rwp.analyses.registry import (
    BYTES_PER_HELD_SAMPLE,
    BYTES_PER_RESULT_ROW,
    AnalysisContext,
    AnalysisDef,
    AnalysisOutput,
    Cost,
    register,
)
from rwp.metrics import settling_index
from rwp.model import Plant
from rwp.runs.executors import Executor, chunks
from rwp.runs.progress import Advance, BarFactory, no_progress
from rwp.sim import simulate
from rwp.sim.batch import Trajectories
from rwp.spec.schema import ControllerSpec, PlantSpec, PositiveFloat

if TYPE_CHECKING:
    from matplotlib.figure import Figure

SimulateFn = Callable[..., Trajectories]
Reducer = Callable[[Trajectories], dict[str, NDArray]]
FiniteFloat = Annotated[float, Field(allow_inf_nan=False)]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


# ----------------------------------------------------------------------------- chunked runs


@dataclass(frozen=True)
class Batch:
    """Runs of one law; every per-run array has shape ``(n,)`` (``x0``: ``(n, 2)``)."""

    controller: str
    x0: NDArray
    n_samples: int
    params: Mapping[str, NDArray]
    options: Mapping[str, str]
    plant: Mapping[str, NDArray]
    u_bound: NDArray
    design: Mapping[str, NDArray] | None = None

    @property
    def n_runs(self) -> int:
        return int(self.x0.shape[0])

    def take(self, sl: slice) -> Batch:
        """The runs ``sl`` of this batch."""
        design = None if self.design is None else {k: v[sl] for k, v in self.design.items()}
        return replace(
            self,
            x0=self.x0[sl],
            params={k: v[sl] for k, v in self.params.items()},
            plant={k: v[sl] for k, v in self.plant.items()},
            u_bound=self.u_bound[sl],
            design=design,
        )


def make_batch(
    controller: str,
    x0: NDArray,
    n_samples: int,
    *,
    params: Mapping[str, Any] | None = None,
    options: Mapping[str, str] | None = None,
    plant: Mapping[str, Any] | None = None,
    u_bound: Any = np.inf,
    design: Mapping[str, Any] | None = None,
) -> Batch:
    """A :class:`Batch` with every scalar broadcast to one value per run."""
    x0 = np.atleast_2d(np.asarray(x0, dtype=float))
    n = x0.shape[0]

    def per_run(value: Any) -> NDArray:
        return np.broadcast_to(np.asarray(value, dtype=float), (n,)).copy()

    base = PlantSpec().model_dump()
    base.update(plant or {})
    return Batch(
        controller=controller,
        x0=x0,
        n_samples=int(n_samples),
        params={k: per_run(v) for k, v in (params or {}).items()},
        options=dict(options or {}),
        plant={k: per_run(v) for k, v in base.items()},
        u_bound=per_run(u_bound),
        design=None if design is None else {k: per_run(v) for k, v in design.items()},
    )


@dataclass(frozen=True)
class SimChunk:
    """One unit of executor work: a batch slice, its reducer and the simulator to use."""

    batch: Batch
    reduce: Reducer
    simulate_fn: SimulateFn = simulate


def run_chunk(chunk: SimChunk) -> dict[str, NDArray]:
    """Simulate one chunk (one call of the simulator) and reduce it to per-run columns."""
    b = chunk.batch
    traj = chunk.simulate_fn(
        b.controller,
        b.x0,
        b.n_samples,
        params=dict(b.params),
        options=dict(b.options),
        plant=dict(b.plant),
        design=None if b.design is None else dict(b.design),
        u_bound=b.u_bound,
    )
    return chunk.reduce(traj)


def n_chunks(batches: Sequence[Batch], chunk_size: int) -> int:
    """How many chunks :func:`run_batches` maps for ``batches`` (a progress bar's total)."""
    return sum(len(chunks(batch.n_runs, chunk_size)) for batch in batches)


def run_batches(
    batches: Sequence[Batch],
    reduce: Reducer,
    executor: Executor,
    chunk_size: int,
    simulate_fn: SimulateFn = simulate,
    advance: Advance | None = None,
) -> list[dict[str, NDArray]]:
    """Reduce every batch, its runs split into chunks of ``chunk_size``, in one ``map``.

    With ``advance`` (a progress bar's, :mod:`rwp.runs.progress`) the chunks are mapped
    one batch at a time and ``advance(k)`` is called after each batch's ``k`` chunks, so
    the counts reach :func:`n_chunks`; the results are the same either way.

    Returns one dict of per-run columns per batch, in run order.
    """
    items: list[SimChunk] = []
    owner: list[int] = []
    for i, batch in enumerate(batches):
        for sl in chunks(batch.n_runs, chunk_size):
            items.append(SimChunk(batch.take(sl), reduce, simulate_fn))
            owner.append(i)
    if advance is None:
        results = executor.map(run_chunk, items)
    else:
        results = []
        for i in range(len(batches)):
            mine = [item for item, o in zip(items, owner, strict=True) if o == i]
            results += executor.map(run_chunk, mine)
            advance(len(mine))
    out = []
    for i in range(len(batches)):
        parts = [r for r, o in zip(results, owner, strict=True) if o == i]
        out.append({k: np.concatenate([p[k] for p in parts]) for k in parts[0]})
    return out


# ----------------------------------------------------------------------------- classification


class StabilityRule(_Strict):
    """When a run counts as stabilised (see the module docstring for the exact rule)."""

    x1_tol_rad: PositiveFloat = 0.0175
    x2_tol_rad_s: PositiveFloat = 0.1
    hold_s: PositiveFloat = 0.1
    #: Test ``x1`` wrapped to ``[-pi, pi)``: upright at ``2 pi n`` counts as upright.
    wrap_x1: bool = False


def wrap_angle(x: NDArray) -> NDArray:
    """``x`` wrapped to ``[-pi, pi)`` (NaN stays NaN): ``mod(x + pi, 2 pi) - pi``.

    ``mod`` is taken only where ``y = x + pi`` lies outside ``[0, 2 pi)``: inside, ``mod(y,
    2 pi)`` is ``y`` itself (the remainder is exact and ``y = 0`` is ``+0``), so the values
    are those of ``np.mod`` everywhere, bit for bit, at a third of its cost for the bars
    that stay within half a turn.
    """
    y = np.asarray(x, dtype=float) + math.pi
    inside = (y >= 0.0) & (y < 2.0 * math.pi)
    wrapped = np.mod(y, 2.0 * math.pi, out=y.copy(), where=~inside)
    wrapped -= math.pi
    return wrapped


#: Sign patterns of the perturbed initial states (closed under negation).
SENSITIVITY_PATTERNS = ((1.0, 1.0), (-1.0, -1.0), (1.0, -1.0), (-1.0, 1.0))


def perturbed_states(x0: NDArray, rel: float) -> list[NDArray]:
    """``x0 + rel s max(|x0|, 1)`` for every sign pattern ``s`` of the module docstring."""
    scale = rel * np.maximum(np.abs(x0), 1.0)
    return [x0 + scale * np.asarray(s) for s in SENSITIVITY_PATTERNS]


def x2_index(traj: Trajectories, rule: StabilityRule) -> NDArray:
    """First sample from which ``|x2| <= x2_tol`` to the end (``-1``: none)."""
    return settling_index(traj.x2, np.full(traj.n_runs, rule.x2_tol_rad_s))


def capture_index(traj: Trajectories, rule: StabilityRule, k2: NDArray | None = None) -> NDArray:
    """First sample from which both ``|x1| <= x1_tol`` and ``|x2| <= x2_tol`` to the end.

    ``-1`` where there is none (including diverged runs, whose NaN samples count as
    outside). Uses :func:`rwp.metrics.settling_index` with absolute widths on each state;
    ``k2``: :func:`x2_index`, where known already.
    """
    n = traj.n_runs
    x1 = wrap_angle(traj.x1) if rule.wrap_x1 else traj.x1
    k1 = settling_index(x1, np.full(n, rule.x1_tol_rad))
    k2 = x2_index(traj, rule) if k2 is None else k2
    return np.where((k1 >= 0) & (k2 >= 0), np.maximum(k1, k2), -1)


def classify(
    traj: Trajectories, rule: StabilityRule, k2: NDArray | None = None
) -> dict[str, NDArray]:
    """Per run: ``stabilised`` (bool), ``capture_time_s`` (``inf`` if not), ``diverged``;
    ``k2``: :func:`x2_index`, where known already."""
    k = capture_index(traj, rule, k2)
    hold = np.rint(rule.hold_s / traj.Ts).astype(int)
    stabilised = ~traj.diverged & (k >= 0) & (k <= traj.n_samples - hold)
    return {
        "stabilised": stabilised,
        "capture_time_s": np.where(stabilised, k * traj.Ts, np.inf),
        "diverged": traj.diverged.copy(),
    }


def _classify_both(traj: Trajectories, rule: StabilityRule) -> dict[str, NDArray]:
    """:func:`classify` with ``rule``, plus ``stabilised_unwrapped`` (x1 not wrapped); the
    x2 test, the same in both, made once."""
    k2 = x2_index(traj, rule)
    out = classify(traj, rule, k2)
    plain = rule.model_copy(update={"wrap_x1": False})
    out["stabilised_unwrapped"] = (
        classify(traj, plain, k2)["stabilised"] if rule.wrap_x1 else out["stabilised"].copy()
    )
    return out


def holding_limit(plant: PlantSpec, u_bound: float) -> tuple[float, bool]:
    """``(asin(b U / a), all_angles)``: the largest |x1| at which ``|u| <= U`` holds the bar
    (``Plant.holding_limit``), and whether ``b U >= a`` so that every angle can be held."""
    limit = Plant(a=plant.a, b=plant.b, c=plant.c, Ts=plant.Ts).holding_limit(u_bound)
    return limit, bool(plant.b * u_bound >= plant.a)


# ----------------------------------------------------------------------------- config


class Span(_Strict):
    """``num`` evenly spaced values from ``min`` to ``max``; a subclass states ``num``'s range."""

    min: FiniteFloat
    max: FiniteFloat
    num: Annotated[int, Field(ge=2)]

    @model_validator(mode="after")
    def _ordered(self) -> Self:
        if not self.max > self.min:
            raise ValueError("max must be greater than min")
        return self

    def values(self) -> NDArray:
        return np.linspace(self.min, self.max, self.num)


class Axis(Span):
    """``num`` evenly spaced values from ``min`` to ``max`` (rad for x1, rad/s for x2)."""

    num: Annotated[int, Field(ge=2, le=2001)]


class GridSpec(_Strict):
    """The grid of initial states; defaults: x1 in [-pi, pi] rad, x2 in [-20, 20] rad/s.

    20 rad/s exceeds the speed ``2 sqrt(a) = 17.7 rad/s`` the unforced bar reaches at the
    bottom after falling from rest at the top, so the window contains every state with at
    most the upright energy.
    """

    x1: Axis = Axis(min=-math.pi, max=math.pi, num=21)
    x2: Axis = Axis(min=-20.0, max=20.0, num=15)


def check_controllers(entries: Sequence[ControllerSpec]) -> None:
    """Refuse unknown laws, parameters or options, and duplicate labels."""
    labels = [c.label for c in entries]
    if len(set(labels)) != len(labels):
        raise ValueError(f"controller labels must be unique, got {labels}")
    for c in entries:
        definition = controllers.get(c.law) if c.law in controllers.names() else None
        if definition is None:
            raise ValueError(f"unknown law {c.law!r}; known: {', '.join(controllers.names())}")
        definition.resolve_options(c.options)
        definition.resolve_params(c.params, 1)


class LawSetConfig(_Strict):
    """The fields every analysis of a set of laws run in batches shares (``roa``,
    ``robustness``): the laws (checked against the registry), the chunk size of the batches
    and the Bryson's-rule inputs the LQR weights must follow
    (:mod:`rwp.analyses.lqr_weights`, checked by each analysis's own validator)."""

    controllers: Annotated[list[ControllerSpec], Field(min_length=1)]
    chunk_size: Annotated[int, Field(ge=1)] = 4096
    lqr_weights: BrysonWeights = BrysonWeights()

    @field_validator("controllers")
    @classmethod
    def _controllers_known(cls, value: list[ControllerSpec]) -> list[ControllerSpec]:
        check_controllers(value)
        return value


class RoaConfig(LawSetConfig):
    """Config of the ``roa`` analysis.

    ``u_bounds`` entries are positive numbers or ``null`` (unsaturated). With ``symmetric``
    only half the grid is simulated and mirrored: every registered law is odd,
    ``u(-x) = -u(x)``, and so is eq. (4), so the run from ``-x0`` is the negated run from
    ``x0``; this needs a grid symmetric about the origin.
    """

    u_bounds: Annotated[list[PositiveFloat | None], Field(min_length=1)]
    grid: GridSpec = GridSpec()
    n_samples: Annotated[int, Field(ge=2, le=1_000_000)] = 2000
    plant: PlantSpec = PlantSpec()
    rule: StabilityRule = StabilityRule()
    symmetric: bool = True
    #: Relative size of the perturbations that find sensitive states (None: not searched).
    sensitivity_rel: Annotated[float, Field(gt=0, lt=1e-3)] | None = 1e-12
    horizon_checkpoints_s: list[PositiveFloat] = Field(default_factory=lambda: [0.5, 1.0, 1.5])

    @model_validator(mode="after")
    def _consistent(self) -> RoaConfig:
        check_lqr_weights(self.controllers, self.lqr_weights)
        bounds = [math.inf if u is None else u for u in self.u_bounds]
        if len(set(bounds)) != len(bounds):
            raise ValueError("u_bounds must be distinct")
        g = self.grid
        if self.symmetric and not (g.x1.min == -g.x1.max and g.x2.min == -g.x2.max):
            raise ValueError("symmetric: true needs grid ranges symmetric about 0")
        return self

    def bounds(self) -> list[float]:
        """The bounds as floats, ``inf`` for none."""
        return [math.inf if u is None else float(u) for u in self.u_bounds]


# ----------------------------------------------------------------------------- computation


def _symmetric_axis(axis: Axis) -> NDArray:
    """Grid values, made exactly antisymmetric (``v[::-1] == -v``) when the range is."""
    v = axis.values()
    return (v - v[::-1]) / 2.0 if axis.min == -axis.max else v


def state_grid(config: RoaConfig) -> tuple[NDArray, NDArray]:
    """The x1 and x2 axis values of the grid."""
    return _symmetric_axis(config.grid.x1), _symmetric_axis(config.grid.x2)


def bound_label(u: float) -> str:
    """``"10"`` or ``"none"``: how a bound is named in tables and the summary."""
    return "none" if math.isinf(u) else f"{u:g}"


def basin_grid(
    config: RoaConfig,
    executor: Executor,
    simulate_fn: SimulateFn = simulate,
    progress: BarFactory = no_progress,
) -> pd.DataFrame:
    """Classify every grid state for every controller and bound.

    Returns a long table, one row per (controller, bound, grid state): ``controller, law,
    scaling, u_bound, i_x1, i_x2, x1, x2, stabilised`` (in every run of the state),
    ``capture_time_s, diverged`` (nominal run), ``stabilised_nominal``, ``sensitive``,
    ``class`` (``stabilised``, ``not_stabilised`` or ``sensitive``), ``upright_by_wrap``
    (the nominal run is upright only with ``x1`` wrapped: it ends at ``2 pi n``, ``n != 0``).
    ``progress`` (a bar factory, :mod:`rwp.runs.progress`) counts the simulated chunks.
    """
    v1, v2 = state_grid(config)
    n1, n2 = v1.size, v2.size
    X1, X2 = np.meshgrid(v1, v2, indexing="ij")
    flat = np.column_stack([X1.ravel(), X2.ravel()])
    n_full = flat.shape[0]
    if config.symmetric:
        chosen = np.arange((n_full + 1) // 2)  # the mirror of flat f is n_full - 1 - f
    else:
        chosen = np.arange(n_full)
    bounds = config.bounds()
    nb = len(bounds)
    x0 = np.tile(flat[chosen], (nb, 1))
    u = np.repeat(bounds, chosen.size)
    plant = config.plant.model_dump()
    starts = [x0]
    if config.sensitivity_rel is not None:
        starts += perturbed_states(x0, config.sensitivity_rel)
    ns = len(starts)
    batches = [
        make_batch(
            c.law,
            np.concatenate(starts),
            config.n_samples,
            params=c.params,
            options=c.options,
            plant=plant,
            u_bound=np.tile(u, ns),
        )
        for c in config.controllers
    ]
    reduce = partial(_classify_both, rule=config.rule)
    label = "roa (grid chunks, controller by controller)"
    with progress(n_chunks(batches, config.chunk_size), label) as advance:
        raw = run_batches(batches, reduce, executor, config.chunk_size, simulate_fn, advance)
    m = x0.shape[0]
    results = []
    for res in raw:
        stab = res["stabilised"].reshape(ns, m)
        robust, sensitive = stab.all(axis=0), stab.any(axis=0) & ~stab.all(axis=0)
        results.append({
            "stabilised": robust,
            "capture_time_s": np.where(robust, res["capture_time_s"][:m], np.inf),
            "diverged": res["diverged"][:m],
            "stabilised_nominal": stab[0],
            "sensitive": sensitive,
            # upright only because x1 is wrapped (ends at 2 pi n, n != 0), nominal run
            "upright_by_wrap": stab[0] & ~res["stabilised_unwrapped"][:m],
        })  # fmt: skip

    frames = []
    for c, res in zip(config.controllers, results, strict=True):
        for ib, ub in enumerate(bounds):
            part = {k: v[ib * chosen.size : (ib + 1) * chosen.size] for k, v in res.items()}
            full = {}
            for key, val in part.items():
                arr = np.empty(n_full, dtype=val.dtype)
                arr[chosen] = val
                if config.symmetric:
                    arr[n_full - 1 - chosen] = val
                full[key] = arr
            full["class"] = np.where(
                full["sensitive"],
                "sensitive",
                np.where(full["stabilised"], "stabilised", "not_stabilised"),
            )
            frames.append(
                pd.DataFrame(
                    {
                        "controller": c.label,
                        "law": c.law,
                        "scaling": c.options.get("scaling", ""),
                        "u_bound": ub,
                        "i_x1": np.repeat(np.arange(n1), n2),
                        "i_x2": np.tile(np.arange(n2), n1),
                        "x1": flat[:, 0],
                        "x2": flat[:, 1],
                        **full,
                    }
                )
            )
    return pd.concat(frames, ignore_index=True)


def basin_table(grid: pd.DataFrame, config: RoaConfig) -> pd.DataFrame:
    """Basin size per controller and bound: fraction of the grid and area in rad^2/s.

    ``area_rad2_s = fraction * (x1 range) * (x2 range)``, the window area times the fraction
    of grid states stabilised; ``cell_area_rad2_s`` is the area one grid state stands for.
    """
    g = config.grid
    window = (g.x1.max - g.x1.min) * (g.x2.max - g.x2.min)
    cell = window / ((g.x1.num - 1) * (g.x2.num - 1))
    rows = []
    for c in config.controllers:
        for ub in config.bounds():
            sel = grid[(grid["controller"] == c.label) & (grid["u_bound"] == ub)]
            stab = sel["stabilised"].to_numpy()
            limit, all_angles = holding_limit(config.plant, ub)
            times = sel["capture_time_s"].to_numpy()[stab]
            fraction = float(stab.mean())
            sens = sel["sensitive"].to_numpy()
            rows.append(
                {
                    "controller": c.label,
                    "law": c.law,
                    "scaling": c.options.get("scaling", ""),
                    "u_bound": ub,
                    "holding_limit_deg": math.degrees(limit),
                    "all_angles_holdable": all_angles,
                    "n_states": int(stab.size),
                    "n_stabilised": int(stab.sum()),
                    "fraction": fraction,
                    "n_sensitive": int(sens.sum()),
                    "n_upright_by_wrap": int(sel["upright_by_wrap"].to_numpy().sum()),
                    "fraction_sensitive": float(sens.mean()),
                    "fraction_nominal": float(sel["stabilised_nominal"].to_numpy().mean()),
                    "area_rad2_s": fraction * window,
                    "window_area_rad2_s": window,
                    "cell_area_rad2_s": cell,
                    "median_capture_time_s": float(np.median(times)) if times.size else math.inf,
                    "n_samples": config.n_samples,
                }
            )
    return pd.DataFrame(rows)


def horizon_table(grid: pd.DataFrame, config: RoaConfig) -> pd.DataFrame:
    """Fraction of the grid captured by time ``t``: ``capture_time_s + hold_s <= t``.

    The last row per controller and bound (``t`` = run length) is the basin fraction.
    """
    horizon = config.n_samples * config.plant.Ts
    times = sorted({t for t in config.horizon_checkpoints_s if t < horizon} | {horizon})
    rows = []
    for (label, ub), sel in grid.groupby(["controller", "u_bound"], sort=False):
        cap = sel["capture_time_s"].to_numpy()
        for t in times:
            ok = cap + config.rule.hold_s <= t + 1e-12
            rows.append({"controller": label, "u_bound": ub, "t_s": t, "fraction": ok.mean()})
    return pd.DataFrame(rows)


# ----------------------------------------------------------------------------- figures


def map_figure(grid: pd.DataFrame, config: RoaConfig) -> Figure:
    """One panel per controller (rows) and bound (columns): stabilised states in colour,
    the holding limit ``|x1| = asin(b U / a)`` dashed where ``b U < a``."""
    from matplotlib.colors import ListedColormap
    from matplotlib.figure import Figure

    v1, v2 = state_grid(config)
    d1 = (v1[-1] - v1[0]) / max(v1.size - 1, 1)
    d2 = (v2[-1] - v2[0]) / max(v2.size - 1, 1)
    extent = (v1[0] - d1 / 2, v1[-1] + d1 / 2, v2[0] - d2 / 2, v2[-1] + d2 / 2)
    bounds = config.bounds()
    nc, nb = len(config.controllers), len(bounds)
    width, height = 2.3 * nb + 0.8, 1.9 * nc + 0.9
    fig = Figure(figsize=(width, height))
    # A fixed layout: a constrained layout of this many panels costs seconds per save.
    fig.subplots_adjust(
        left=0.9 / width,
        right=1 - 0.15 / width,
        bottom=0.55 / height,
        top=1 - 0.75 / height,
        wspace=0.08,
        hspace=0.12,
    )
    axes = fig.subplots(nc, nb, sharex=True, sharey=True, squeeze=False)
    cmap = ListedColormap(["#f0f0f0", "#2b8cbe", "#fdae61"])
    for r, c in enumerate(config.controllers):
        for col, ub in enumerate(bounds):
            ax = axes[r][col]
            sel = grid[(grid["controller"] == c.label) & (grid["u_bound"] == ub)]
            img = np.zeros((v1.size, v2.size))
            code = sel["stabilised"].to_numpy() + 2 * sel["sensitive"].to_numpy()
            img[sel["i_x1"].to_numpy(), sel["i_x2"].to_numpy()] = code
            ax.imshow(
                img.T,
                origin="lower",
                extent=extent,
                aspect="auto",
                cmap=cmap,
                vmin=0,
                vmax=2,
                interpolation="nearest",
            )
            limit, all_angles = holding_limit(config.plant, ub)
            if not all_angles:
                for s in (-1, 1):
                    ax.axvline(s * limit, color="#d7301f", ls="--", lw=1.0)
            if r == 0:
                ax.set_title(f"U = {bound_label(ub)}", fontsize=9)
            if col == 0:
                ax.set_ylabel(f"{c.label}\nx2(0) [rad/s]", fontsize=8)
            if r == nc - 1:
                ax.set_xlabel("x1(0) [rad]", fontsize=8)
            ax.tick_params(labelsize=7)
    fig.suptitle(
        f"Stabilised within {config.n_samples * config.plant.Ts:g} s (blue), sensitive to "
        "1e-12 perturbations (orange); dashed: holding limit |x1| = asin(bU/a)",
        fontsize=9,
    )
    return fig


def area_figure(table: pd.DataFrame, config: RoaConfig) -> Figure:
    """Basin fraction of the grid against the bound, one line per controller."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.0, 3.6), layout="constrained")
    ax = fig.subplots()
    labels = [bound_label(u) for u in config.bounds()]
    for c in config.controllers:
        sel = table[table["controller"] == c.label]
        ax.plot(labels, sel["fraction"].to_numpy(), marker="o", label=c.label)
    ax.set_xlabel("bound U on |u|")
    ax.set_ylabel("fraction of grid stabilised")
    ax.set_ylim(-0.02, 1.02)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7)
    return fig


# ----------------------------------------------------------------------------- analysis


def run(
    config: RoaConfig, ctx: AnalysisContext, *, simulate_fn: SimulateFn = simulate
) -> AnalysisOutput:
    """The ``roa`` analysis: grid, basin table, horizon table, maps, summary."""
    grid = basin_grid(config, ctx.executor, simulate_fn, ctx.progress)
    table = basin_table(grid, config)
    horizon = horizon_table(grid, config)
    T = config.n_samples * config.plant.Ts
    r = config.rule
    x1_text = "|x1 wrapped to [-pi, pi)|" if r.wrap_x1 else "|x1|"
    rule_text = (
        f"stabilised = never diverged and, from some sample to the end of the {T:g} s run "
        f"(for at least {r.hold_s:g} s), {x1_text} <= {r.x1_tol_rad:g} rad and "
        f"|x2| <= {r.x2_tol_rad_s:g} rad/s"
    )
    if config.sensitivity_rel is not None:
        rule_text += (
            f", in the nominal run and in four runs from initial states perturbed by "
            f"{config.sensitivity_rel:g} relative; a state whose runs disagree is sensitive"
        )
    g = config.grid
    resolution = (
        f"{g.x1.num} x {g.x2.num} grid over x1 in [{g.x1.min:.4g}, {g.x1.max:.4g}] rad, "
        f"x2 in [{g.x2.min:g}, {g.x2.max:g}] rad/s"
    )
    summary = {
        "rule": rule_text,
        "grid": resolution,
        "n_samples": config.n_samples,
        "n_runs_simulated": n_runs_simulated(config),
        "basin_fraction": {
            c.label: {
                bound_label(row.u_bound): float(row.fraction)
                for row in table[table["controller"] == c.label].itertuples()
            }
            for c in config.controllers
        },
        "sensitive_fraction": {
            c.label: {
                bound_label(row.u_bound): float(row.fraction_sensitive)
                for row in table[table["controller"] == c.label].itertuples()
            }
            for c in config.controllers
        },
        "wrap_x1": r.wrap_x1,
        "n_upright_by_wrap": int(table["n_upright_by_wrap"].sum()),
        "lqr_weights": lqr_summary(config.controllers, config.lqr_weights),
        "sensitivity_rel": config.sensitivity_rel,
        "basin_area_rad2_s": {
            c.label: {
                bound_label(row.u_bound): float(row.area_rad2_s)
                for row in table[table["controller"] == c.label].itertuples()
            }
            for c in config.controllers
        },
    }
    captions = {
        "basin_area": (
            f"Basin of attraction per controller and bound U: fraction of the {resolution} "
            f"and area (fraction times window area, rad^2/s); {rule_text}. "
            "Each grid state stands for cell_area_rad2_s. fraction counts the states "
            "stabilised in every perturbed run; fraction_sensitive those whose runs "
            "disagree; fraction_nominal the nominal runs alone."
        ),
        "horizon": (
            "Fraction of the grid captured (in the tolerance box for at least hold_s) by "
            "time t, from the same runs: the basin grows with the run length."
        ),
        "grid": "Classification of every grid state, controller and bound.",
        "roa_maps": (
            f"Region of attraction maps ({resolution}); blue: {rule_text}. "
            "Orange: sensitive states, whose class changes under 1e-12 relative "
            "perturbations of the initial state (chattering or saturation-held loops). "
            "Dashed red: the holding limit |x1| = asin(bU/a), absent where bU >= a."
        ),
        "roa_area": "Fraction of the grid stabilised against the bound U.",
    }
    return AnalysisOutput(
        tables={"basin_area": table, "horizon": horizon, "grid": grid},
        figures={"roa_maps": map_figure(grid, config), "roa_area": area_figure(table, config)},
        summary=summary,
        captions=captions,
    )


def n_runs_simulated(config: RoaConfig) -> int:
    """Runs simulated: laws x bounds x grid states (half if ``symmetric``) x copies."""
    g = config.grid
    states = (g.x1.num * g.x2.num + 1) // 2 if config.symmetric else g.x1.num * g.x2.num
    copies = 1 if config.sensitivity_rel is None else 1 + len(SENSITIVITY_PATTERNS)
    return copies * len(config.controllers) * len(config.u_bounds) * states


def cost(config: RoaConfig, spec_path: Path) -> Cost:
    """Its runs x ``n_samples``; a chunk of runs' trajectories held at once, a row per run."""
    runs, n = n_runs_simulated(config), config.n_samples
    held = min(config.chunk_size, runs) * n * BYTES_PER_HELD_SAMPLE
    return Cost(runs * n, held + runs * BYTES_PER_RESULT_ROW, f"{runs} runs x {n} samples")


ROA = register(
    AnalysisDef(
        name="roa",
        config_model=RoaConfig,
        run=run,
        description="Region of attraction of each controller under |u| <= U",
        cost=cost,
    )
)
