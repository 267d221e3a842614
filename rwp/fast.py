"""Fast batch simulator: every registered law in the gain form of ``rwp.fast_gains``,
simulated on the Euler model eq. (4) by a compiled kernel, with a metrics-only mode.

Two entry points:

- :func:`simulate_fast` takes the arguments of ``rwp.simulate.simulate`` and returns the same
  ``Trajectories`` (to rounding: the law is evaluated as ``G1 x1 + G2 x2 + G3 sin x1``, not in
  its printed form).
- :func:`simulate_metrics` returns the columns of ``rwp.metrics.summarise`` without storing
  trajectories (memory independent of the number of samples, a few hundred bytes per run),
  for sweeps of hundreds of thousands of runs; :func:`simulate_metrics_bands` returns them
  for several settling bands from one simulation.

Backends: ``"numba"`` (``rwp.fast_kernels``; compiled on first use and cached on disk next to
the module), ``"numpy"`` (``rwp.fast_numpy``), ``"auto"`` = numba when importable.
Sample convention, divergence rule and NaN after divergence are those of ``rwp.simulate``.
"""

from __future__ import annotations

import inspect
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, fields

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rwp import controllers, metrics
from rwp.fast_gains import GAINS, gains_for
from rwp.fast_numpy import metrics_numpy, trajectories_numpy
from rwp.metrics import Band
from rwp.model import Plant
from rwp.simulate import DIVERGENCE_THRESHOLD, Trajectories, plant_batch

try:  # numba is optional (extra "fast"); without it the numpy path is used.
    from rwp import fast_kernels
except ImportError:  # pragma: no cover - exercised only where numba is missing
    fast_kernels = None

HAVE_NUMBA = fast_kernels is not None

#: ``rwp.metrics`` defaults that ``summarise`` applies (the bar "fell" beyond this |x1|, and
#: the relative tolerance of "at the bound"), read from the functions so they cannot drift.
FELL_LIMIT = float(inspect.signature(metrics.fell).parameters["limit"].default)
AT_BOUND_RTOL = float(inspect.signature(metrics.fraction_at_bound).parameters["rtol"].default)

#: The default settling band of ``rwp.metrics.summarise`` (2 % relative).
DEFAULT_BAND = Band()

__all__ = [
    "GAINS",
    "HAVE_NUMBA",
    "Batch",
    "prepare_batch",
    "simulate_fast",
    "simulate_metrics",
    "simulate_metrics_bands",
    "warm",
]


@dataclass(frozen=True)
class Batch:
    """A validated batch: per-run gains, plant constants, bounds and initial states.

    Every array has shape ``(runs,)`` except ``x0`` ``(runs, 2)``; all float64, contiguous.
    """

    x0: NDArray
    w0: NDArray
    g1: NDArray
    g2: NDArray
    g3: NDArray
    a: NDArray
    b: NDArray
    c: NDArray
    Ts: NDArray
    u_bound: NDArray
    n_samples: int
    threshold: float

    def take(self, index: slice) -> Batch:
        """The sub-batch of runs ``index``."""
        kw = {
            f.name: getattr(self, f.name)[index]
            for f in fields(self)
            if isinstance(getattr(self, f.name), np.ndarray)
        }
        return Batch(**kw, n_samples=self.n_samples, threshold=self.threshold)


def _per_run(value: ArrayLike, n: int, name: str) -> NDArray:
    arr = np.asarray(value, dtype=float)
    try:
        return np.ascontiguousarray(np.broadcast_to(arr, (n,)), dtype=float).copy()
    except ValueError:
        raise ValueError(f"{name}: shape {arr.shape} does not broadcast to {n} runs") from None


def prepare_batch(
    controller: str,
    x0: ArrayLike,
    n_samples: int,
    *,
    params: Mapping[str, ArrayLike] | None = None,
    options: Mapping[str, str] | None = None,
    plant: Plant | Mapping[str, ArrayLike] | None = None,
    design: Mapping[str, ArrayLike] | None = None,
    u_bound: ArrayLike = np.inf,
    wheel_speed0: ArrayLike = 0.0,
    divergence_threshold: float = DIVERGENCE_THRESHOLD,
) -> Batch:
    """Validate the arguments of ``rwp.simulate.simulate`` and reduce the law to its gains."""
    if int(n_samples) != n_samples or n_samples < 1:
        raise ValueError(f"n_samples must be a positive integer, got {n_samples!r}")
    definition = controllers.get(controller)
    gains = gains_for(definition.name)
    opts = definition.resolve_options(options)
    x0 = np.atleast_2d(np.asarray(x0, dtype=float))
    if x0.shape[-1] != 2 or x0.ndim != 2:
        raise ValueError(f"x0 must have shape (runs, 2), got {x0.shape}")
    n = x0.shape[0]
    pl = plant_batch(plant if plant is not None else Plant(), n)
    model = {k: pl[k] for k in ("a", "b", "Ts")}
    for key, value in (design or {}).items():
        if key not in model:
            raise ValueError(f"design: unknown model constant {key!r}; allowed a, b, Ts")
        model[key] = _per_run(value, n, f"design.{key}")
    p = definition.resolve_params(params, n)
    if definition.prepare is not None:
        p = definition.prepare(p, model, **opts)
    bound = _per_run(u_bound, n, "u_bound")
    if np.any(~(bound > 0)):
        raise ValueError("u_bound must be positive (inf for none)")
    g1, g2, g3 = (_per_run(g, n, "gain") for g in gains(p, model, **opts))
    return Batch(
        x0=np.ascontiguousarray(x0, dtype=float).copy(),
        w0=_per_run(wheel_speed0, n, "wheel_speed0"),
        g1=g1,
        g2=g2,
        g3=g3,
        a=_per_run(pl["a"], n, "plant.a"),
        b=_per_run(pl["b"], n, "plant.b"),
        c=_per_run(pl["c"], n, "plant.c"),
        Ts=_per_run(pl["Ts"], n, "plant.Ts"),
        u_bound=bound,
        n_samples=int(n_samples),
        threshold=float(divergence_threshold),
    )


# ----------------------------------------------------------------------------- trajectories


def _constants(batch: Batch, width1: NDArray) -> NDArray:
    return fast_kernels.constants(
        batch.g1, batch.g2, batch.g3, batch.a, batch.b, batch.c, batch.Ts, batch.u_bound,
        batch.w0, width1,
    )  # fmt: skip


def _trajectories_numba(batch: Batch) -> dict[str, NDArray]:
    n, N = batch.x0.shape[0], batch.n_samples
    out = {k: np.empty((n, N)) for k in ("x1", "x2", "u", "wheel_speed")}
    div_at = np.empty(n, dtype=np.int64)
    kernel = (
        fast_kernels.trajectories_kernel_serial
        if n * N < fast_kernels.SERIAL_BELOW
        else fast_kernels.trajectories_kernel
    )
    P = _constants(batch, np.zeros(n))
    kernel(batch.x0, P, batch.threshold, out["x1"], out["x2"], out["u"], out["wheel_speed"], div_at)
    out["diverged_at"] = div_at
    return out


# ----------------------------------------------------------------------------- metrics


def _band_code(band: Band | None) -> tuple[int, float]:
    if band is None:
        return 0, 0.0
    return (1 if band.kind == "relative" else 2), float(band.value)


def _metrics_numba(
    batch: Batch, bands: Sequence[Band], x2_band: Band | None
) -> list[dict[str, NDArray]]:
    """On-the-fly accumulators from the kernel, finished with the formulas of rwp.metrics;
    one simulation, one dict per x1 band."""
    k = fast_kernels
    N, Ts = batch.n_samples, batch.Ts
    scale = np.abs(batch.x0[:, 0])
    widths = np.array([b.width(scale) for b in bands], dtype=float).reshape(len(bands), -1)
    mode2, value2 = _band_code(x2_band)
    serial = batch.x0.shape[0] * N < k.SERIAL_BELOW
    kernel = k.metrics_kernel_serial if serial else k.metrics_kernel
    P = _constants(batch, np.ascontiguousarray(widths[0]))
    W = np.ascontiguousarray(widths[1:])
    f, i, lasts = kernel(
        batch.x0, P, W, batch.threshold, N, mode2, value2, FELL_LIMIT, AT_BOUND_RTOL
    )

    def settling(last: NDArray) -> NDArray:
        idx = last + 1
        return np.where(idx >= N, np.inf, idx * Ts)

    st = settling(i[k.I_LAST1])
    past = np.maximum(f[k.F_PAST], 0.0)
    with np.errstate(invalid="ignore"):
        ise = f[k.F_ISE] * Ts
        iae = f[k.F_IAE] * Ts
    final_x1 = np.abs(f[k.F_FINAL_X1])
    final_w = f[k.F_FINAL_W]
    cols = {
        "settling_time_s": st,
        "settling_samples": np.where(np.isfinite(st), np.rint(st / Ts), -1).astype(int),
        "settled": np.isfinite(st),
        "overshoot_pct": np.where(scale > 0, 100.0 * past / np.where(scale > 0, scale, 1.0), 0.0),
        "x2_settling_time_s": settling(i[k.I_LAST2]),
        "peak_abs_u": f[k.F_PEAK_U],
        "frac_at_bound": i[k.I_NAT_U] / np.maximum(i[k.I_NFIN_U], 1),
        "u_sign_changes_per_s": np.where(
            i[k.I_NFIN_U] > 0, i[k.I_NSIGN_U] / (np.maximum(i[k.I_NFIN_U], 1) * Ts), 0.0
        ),
        "ise_x1": np.where(np.isnan(ise), np.inf, ise),
        "iae_x1": np.where(np.isnan(iae), np.inf, iae),
        "final_abs_x1": np.where(np.isfinite(final_x1), final_x1, np.inf),
        "final_wheel_speed": np.where(np.isfinite(final_w), final_w, np.inf),
        "peak_abs_wheel_speed": f[k.F_PEAK_W],
        "fell": i[k.I_FELL].astype(bool),
        "diverged": i[k.I_DIVERGED_AT] >= 0,
    }
    if x2_band is None:
        del cols["x2_settling_time_s"]
    out = [cols]
    for last in lasts:
        st = settling(last)
        out.append({**{key: val.copy() for key, val in cols.items()}, **_settling_columns(st, Ts)})
    return [metrics.apply_outcome(c) for c in out]


def _settling_columns(st: NDArray, Ts: NDArray) -> dict[str, NDArray]:
    """The band-dependent columns of ``summarise`` from a settling time."""
    return {
        "settling_time_s": st,
        "settling_samples": np.where(np.isfinite(st), np.rint(st / Ts), -1).astype(int),
        "settled": np.isfinite(st),
    }


# ----------------------------------------------------------------------------- backends


@dataclass(frozen=True)
class Backend:
    """A simulation backend: full trajectories and metrics-only."""

    trajectories: Callable[[Batch], dict[str, NDArray]]
    metrics: Callable[[Batch, Sequence[Band], Band | None], list[dict[str, NDArray]]]


BACKENDS: dict[str, Backend] = {"numpy": Backend(trajectories_numpy, metrics_numpy)}
if HAVE_NUMBA:
    BACKENDS["numba"] = Backend(_trajectories_numba, _metrics_numba)


def _backend(name: str) -> Backend:
    key = ("numba" if HAVE_NUMBA else "numpy") if name == "auto" else name
    try:
        return BACKENDS[key]
    except KeyError:
        raise ValueError(
            f"backend {name!r} not available; available: {['auto', *sorted(BACKENDS)]}"
        ) from None


def simulate_fast(
    controller: str,
    x0: ArrayLike,
    n_samples: int,
    *,
    params: Mapping[str, ArrayLike] | None = None,
    options: Mapping[str, str] | None = None,
    plant: Plant | Mapping[str, ArrayLike] | None = None,
    design: Mapping[str, ArrayLike] | None = None,
    u_bound: ArrayLike = np.inf,
    wheel_speed0: ArrayLike = 0.0,
    divergence_threshold: float = DIVERGENCE_THRESHOLD,
    backend: str = "auto",
) -> Trajectories:
    """``rwp.simulate.simulate`` on the fast path: same arguments, same ``Trajectories``.

    Parameters
    ----------
    controller, x0, n_samples, params, options, plant, design, u_bound, wheel_speed0,
    divergence_threshold
        As in ``rwp.simulate.simulate``.
    backend : {"auto", "numba", "numpy"}
        ``auto`` uses numba when it is installed.

    Returns
    -------
    Trajectories
        Equal to ``rwp.simulate.simulate``'s to rounding (the law in gain form).
    """
    batch = prepare_batch(
        controller, x0, n_samples, params=params, options=options, plant=plant,
        design=design, u_bound=u_bound, wheel_speed0=wheel_speed0,
        divergence_threshold=divergence_threshold,
    )  # fmt: skip
    out = _backend(backend).trajectories(batch)
    return Trajectories(
        x1=out["x1"],
        x2=out["x2"],
        u=out["u"],
        wheel_speed=out["wheel_speed"],
        Ts=batch.Ts,
        u_bound=batch.u_bound,
        diverged=out["diverged_at"] >= 0,
        diverged_at=out["diverged_at"].astype(int),
    )


def simulate_metrics(
    controller: str,
    x0: ArrayLike,
    n_samples: int,
    *,
    params: Mapping[str, ArrayLike] | None = None,
    options: Mapping[str, str] | None = None,
    plant: Plant | Mapping[str, ArrayLike] | None = None,
    design: Mapping[str, ArrayLike] | None = None,
    u_bound: ArrayLike = np.inf,
    wheel_speed0: ArrayLike = 0.0,
    divergence_threshold: float = DIVERGENCE_THRESHOLD,
    band: Band = DEFAULT_BAND,
    x2_band: Band | None = DEFAULT_BAND,
    backend: str = "auto",
) -> dict[str, NDArray]:
    """Per-run metrics without trajectories: the columns of ``rwp.metrics.summarise``.

    Parameters
    ----------
    controller, x0, n_samples, params, options, plant, design, u_bound, wheel_speed0,
    divergence_threshold
        As in ``rwp.simulate.simulate``.
    band : Band
        Settling band on x1 (relative to ``|x1(0)|`` or absolute), as ``summarise``'s.
    x2_band : Band or None
        Settling band on x2 (relative to ``max |x2|``); ``None`` skips
        ``x2_settling_time_s`` (slightly faster: no per-thread scratch row).
    backend : {"auto", "numba", "numpy"}

    Returns
    -------
    dict of ndarray, shape (runs,)
        Same keys, order, dtypes and conventions as ``rwp.metrics.summarise(traj, band,
        x2_band)`` on ``simulate(...)`` (without ``x2_settling_time_s`` if ``x2_band`` is
        None).
    """
    return simulate_metrics_bands(
        controller, x0, n_samples, params=params, options=options, plant=plant,
        design=design, u_bound=u_bound, wheel_speed0=wheel_speed0,
        divergence_threshold=divergence_threshold, bands=[band], x2_band=x2_band,
        backend=backend,
    )[0]  # fmt: skip


def simulate_metrics_bands(
    controller: str,
    x0: ArrayLike,
    n_samples: int,
    *,
    params: Mapping[str, ArrayLike] | None = None,
    options: Mapping[str, str] | None = None,
    plant: Plant | Mapping[str, ArrayLike] | None = None,
    design: Mapping[str, ArrayLike] | None = None,
    u_bound: ArrayLike = np.inf,
    wheel_speed0: ArrayLike = 0.0,
    divergence_threshold: float = DIVERGENCE_THRESHOLD,
    bands: Sequence[Band] = (DEFAULT_BAND,),
    x2_band: Band | None = DEFAULT_BAND,
    backend: str = "auto",
) -> list[dict[str, NDArray]]:
    """:func:`simulate_metrics` for several x1 settling bands from one simulation.

    The last sample outside each band is tracked on the fly, so the cost of a band is a
    compare per sample, not a simulation.

    Parameters
    ----------
    bands : sequence of Band
        At least one settling band on x1.
    Other parameters
        As in :func:`simulate_metrics`.

    Returns
    -------
    list of dict
        One dict per band, in the order of ``bands``; each equal to
        ``simulate_metrics(..., band=bands[j], x2_band=x2_band)`` (the columns that do not
        depend on the band are equal in every dict; each dict has its own arrays).
    """
    bands = list(bands)
    if not bands:
        raise ValueError("bands: at least one settling band is needed")
    batch = prepare_batch(
        controller, x0, n_samples, params=params, options=options, plant=plant,
        design=design, u_bound=u_bound, wheel_speed0=wheel_speed0,
        divergence_threshold=divergence_threshold,
    )  # fmt: skip
    return _backend(backend).metrics(batch, bands, x2_band)


def warm() -> bool:
    """Compile every numba kernel (or load it from numba's on-disk cache) with the argument
    types the simulators pass, so that a later process only loads the cache.

    Runs a tiny batch through each kernel: single-thread and ``prange`` variants of the
    trajectory and the metrics kernels (with and without the x2 band), and one interval
    of the continuous reference (``rwp.reference.zoh_interval``'s compiled DOP853).
    Returns False, doing nothing, where numba is not installed.
    """
    if not HAVE_NUMBA:
        return False
    from rwp.reference import zoh_interval  # imports this module

    one = np.ones(1)
    zoh_interval(0.1 * one, 0.0 * one, one, 78.4 * one, 1.08 * one, 1e-3 * one)
    big = max(2, -(-fast_kernels.SERIAL_BELOW // 100))  # runs of 100 samples at the threshold
    for runs in (1, big):
        x0 = np.tile([0.1, 0.0], (runs, 1))
        simulate_fast("ioc", x0, 100, u_bound=10.0, backend="numba")
        for x2_band in (DEFAULT_BAND, None):
            simulate_metrics("ioc", x0, 100, u_bound=10.0, x2_band=x2_band, backend="numba")
    return True
