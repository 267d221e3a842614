"""A validated batch of closed-loop runs: the law's ``P`` and the plant constants per run.

Every simulator of :mod:`rwp.sim` (any method, any backend) takes a :class:`Batch`; the
arguments are checked here, once, and reduced to two float arrays: ``P`` ``(runs, k)`` from
the law's ``prepare`` and ``K`` ``(runs, 7)`` with the plant's per-run constants (see the
``K_*`` columns). Products such as ``Ts a`` are formed here once; the step eq. (4) forms the
same products, so the rounding is that of the plain expressions.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rwp import controllers, paper
from rwp.controllers.registry import ControllerDef
from rwp.model import DIVERGENCE_THRESHOLD, MAX_ABS_X1, Plant


@dataclass(frozen=True, repr=False)
class Trajectories:
    """Per-run sampled signals, each of shape ``(runs, N)``, and per-run flags.

    Row ``i`` is run ``i`` (the order of ``x0``), column ``k`` is sample ``k`` (time
    ``k Ts``, :meth:`time`); ``n_runs`` and ``n_samples`` give the shape.

    Attributes
    ----------
    x1 : ndarray, shape (runs, N)
        Bar angle from the upright vertical, rad (the paper's ``x1 = phi``, Eq. (2)).
    x2 : ndarray, shape (runs, N)
        Bar angular rate, rad/s (``x2 = dphi/dt``).
    u : ndarray, shape (runs, N)
        Control input applied over sample ``k``, after saturation. The paper gives u no
        unit (Eq. (2) uses it through ``b u`` in rad/s^2).
    wheel_speed : ndarray, shape (runs, N)
        Reaction wheel speed, rad/s (``theta' = c u`` integrated by Euler, Eq. (1) second
        row), starting at ``wheel_speed0``.
    Ts : ndarray, shape (runs,)
        Sampling time of each run, s.
    u_bound : ndarray, shape (runs,)
        Saturation bound ``U`` of ``|u| <= U`` per run (``inf``: none), unit of u.
    diverged : ndarray of bool, shape (runs,)
        Whether a state left the divergence threshold (or became non-finite).
    diverged_at : ndarray of int, shape (runs,)
        First sample at which it did, ``-1`` where it did not; samples from there on are
        NaN.
    """

    def __repr__(self) -> str:
        """A one-line summary (the arrays are not printed: a sweep holds millions of samples)."""
        fell = int(np.count_nonzero(np.nanmax(np.abs(self.x1), axis=1, initial=0.0) > np.pi / 2))
        return (
            f"Trajectories({self.n_runs} runs x {self.n_samples} samples, "
            f"Ts = {np.unique(self.Ts).tolist()} s, |u| <= {np.unique(self.u_bound).tolist()}, "
            f"{int(np.count_nonzero(self.diverged))} diverged, {fell} past horizontal)"
        )

    x1: NDArray
    x2: NDArray
    u: NDArray
    wheel_speed: NDArray
    Ts: NDArray
    u_bound: NDArray
    diverged: NDArray
    diverged_at: NDArray

    @property
    def n_runs(self) -> int:
        return self.x1.shape[0]

    @property
    def n_samples(self) -> int:
        return self.x1.shape[1]

    def time(self) -> NDArray:
        """Sample times ``k Ts`` per run, shape ``(runs, N)``."""
        return np.arange(self.n_samples)[None, :] * self.Ts[:, None]


#: Columns of ``K``: Ts, Ts a, Ts b, Ts c, |u| bound, initial wheel speed, a, b, c.
K_TS, K_TA, K_TB, K_TC, K_U, K_W0, K_A, K_B, K_C = range(9)
N_K = 9
#: The largest finite float: the divergence rule needs a finite threshold.
_BIG = float(np.finfo(float).max)
#: The paper's plant (a frozen dataclass): the defaults of :func:`plant_batch`.
_PAPER_PLANT = Plant()


def per_run(value: ArrayLike, n: int, name: str) -> NDArray:
    """``value`` broadcast to ``(n,)`` float64 (a copy), or an error naming ``name``."""
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        return np.full(n, arr)
    try:
        return np.broadcast_to(arr, (n,)).astype(float)
    except ValueError:
        raise ValueError(f"{name}: shape {arr.shape} does not broadcast to {n} runs") from None


def plant_batch(plant: Plant | Mapping[str, ArrayLike] | None, n: int) -> dict[str, NDArray]:
    """The plant constants a, b, c, Ts as arrays of shape ``(n,)``.

    Missing constants take the paper's values; unknown names, non-finite values and a
    non-positive ``Ts`` are refused with an error naming the constant.
    """
    if plant is None:
        plant = _PAPER_PLANT
    if isinstance(plant, Plant):
        plant = {"a": plant.a, "b": plant.b, "c": plant.c, "Ts": plant.Ts}
    names = ("a", "b", "c", "Ts")
    unknown = sorted(set(plant) - set(names))
    if unknown:
        raise ValueError(f"plant: unknown constant(s) {unknown}; allowed a, b, c, Ts")
    out = {k: per_run(plant.get(k, getattr(_PAPER_PLANT, k)), n, f"plant.{k}") for k in names}
    for k, v in out.items():
        if not np.isfinite(v).all():
            raise ValueError(f"plant.{k} must be finite")
    if np.any(out["Ts"] <= 0):
        raise ValueError("plant.Ts must be positive")
    return out


def design_model(
    pl: Mapping[str, NDArray], design: Mapping[str, ArrayLike] | None, n: int
) -> dict[str, NDArray]:
    """The controller's model ``a, b, Ts``: the plant's, with ``design`` overriding."""
    model = {k: pl[k] for k in ("a", "b", "Ts")}
    for key, value in (design or {}).items():
        if key not in model:
            raise ValueError(f"design: unknown model constant {key!r}; allowed a, b, Ts")
        model[key] = per_run(value, n, f"design.{key}")
        if not np.isfinite(model[key]).all():
            raise ValueError(f"design.{key} must be finite")
    return model


def check_n(n_samples: Any) -> int:
    """``n_samples`` as a positive int, or a clear error."""
    if int(n_samples) != n_samples or n_samples < 1:
        raise ValueError(f"n_samples must be a positive integer, got {n_samples!r}")
    return int(n_samples)


def x0_batch(x0: ArrayLike) -> NDArray:
    """Initial states as a C-contiguous ``(runs, 2)`` float64 copy.

    Refused, as the spec loader refuses them: a non-finite state, and an angle ``x1(0)``
    beyond one turn (:data:`rwp.model.MAX_ABS_X1`, in rad; 76 for 76 degrees is the usual
    slip, ``np.deg2rad`` converts).
    """
    x0 = np.atleast_2d(np.asarray(x0, dtype=float))
    if x0.ndim != 2 or x0.shape[-1] != 2:
        raise ValueError(f"x0 must have shape (runs, 2), got {x0.shape}")
    finite = np.isfinite(x0)
    if not finite.all():
        run, col = np.argwhere(~finite)[0]
        raise ValueError(f"x0[{run}, {col}] = {float(x0[run, col])!r} is not finite")
    beyond = np.abs(x0[:, 0]) > MAX_ABS_X1
    if beyond.any():
        run = int(np.flatnonzero(beyond)[0])
        x1 = float(x0[run, 0])
        raise ValueError(
            f"x0[{run}, 0] = {x1!r} rad is beyond one turn (|x1(0)| <= {MAX_ABS_X1:.6g} "
            f"rad); the state is in rad and rad/s: degrees given as radians? "
            f"(np.deg2rad({x1!r}) = {np.deg2rad(x1):.6g} rad)"
        )
    return np.ascontiguousarray(x0).copy()


def bound_batch(u_bound: ArrayLike | None, n: int) -> NDArray:
    """The saturation bound per run (``None`` or ``inf`` for none); refuses a non-positive
    bound."""
    bound = per_run(np.inf if u_bound is None else u_bound, n, "u_bound")
    if not (bound > 0).all():
        raise ValueError("u_bound must be positive (inf for none)")
    return bound


@dataclass(frozen=True)
class Batch:
    """A validated batch: the law, its ``P`` per run, the plant constants ``K`` per run.

    ``x0`` ``(runs, 2)``, ``P`` ``(runs, k)``, ``K`` ``(runs, N_K)``; float64, C-contiguous.
    """

    law: ControllerDef
    x0: NDArray
    P: NDArray
    K: NDArray
    n_samples: int
    threshold: float

    @property
    def n_runs(self) -> int:
        return int(self.x0.shape[0])

    @property
    def Ts(self) -> NDArray:
        return self.K[:, K_TS].copy()

    @property
    def u_bound(self) -> NDArray:
        return self.K[:, K_U].copy()

    def take(self, index: slice | NDArray) -> Batch:
        """The sub-batch of runs ``index``."""
        arrays = {f.name: np.ascontiguousarray(getattr(self, f.name)[index])
                  for f in fields(self) if f.name in ("x0", "P", "K")}  # fmt: skip
        return Batch(self.law, **arrays, n_samples=self.n_samples, threshold=self.threshold)


def prepare(
    law: str | ControllerDef,
    x0: ArrayLike,
    n_samples: int,
    *,
    params: Mapping[str, ArrayLike] | None = None,
    options: Mapping[str, str] | None = None,
    plant: Plant | Mapping[str, ArrayLike] | None = None,
    design: Mapping[str, ArrayLike] | None = None,
    u_bound: ArrayLike | None = paper.U_BOUND,
    wheel_speed0: ArrayLike = 0.0,
    divergence_threshold: float = DIVERGENCE_THRESHOLD,
) -> Batch:
    """Validate the arguments of :func:`rwp.sim.simulate` into a :class:`Batch`.

    Defaults: the paper's plant (``rwp.paper``: a = 78.4, b = 1.08, Ts = 1 ms, Section 4),
    the law's registered parameters and first option values, the design model equal to the
    plant, the paper's input bound ``|u| <= 10`` (Appendix 1, lines 18-22; the specs'
    default too; ``u_bound=None`` or ``inf`` for none), the wheel at rest, and the
    divergence threshold :data:`DIVERGENCE_THRESHOLD`.
    """
    n_samples = check_n(n_samples)
    definition = law if isinstance(law, ControllerDef) else controllers.get(law)
    opts = definition.resolve_options(options)
    x0 = x0_batch(x0)
    n = x0.shape[0]
    pl = plant_batch(plant, n)
    model = design_model(pl, design, n)
    P = definition.pack(definition.resolve_params(params, n), model, opts).reshape(n, -1)
    a, b, c, Ts = pl["a"], pl["b"], pl["c"], pl["Ts"]
    w0 = per_run(wheel_speed0, n, "wheel_speed0")
    if not np.isfinite(w0).all():
        raise ValueError("wheel_speed0 must be finite")
    K = np.stack([Ts, Ts * a, Ts * b, Ts * c, bound_batch(u_bound, n), w0, a, b, c], axis=1)
    thr = float(divergence_threshold)
    if not thr > 0:
        raise ValueError(f"divergence_threshold must be positive, got {divergence_threshold!r}")
    return Batch(definition, x0, P, np.ascontiguousarray(K), n_samples, min(thr, _BIG))
