"""Batch closed-loop simulation of the discrete model eq. (4) under a registered law.

Sample convention (Appendix 1, lines 11-25): sample ``k`` is time ``k Ts``; ``x[0] = x0``;
for ``k = 0 .. N-2``: ``u[k] = sat(law(x[k]))`` and ``x[k+1] = f(x[k]) + g u[k]`` (eq. (5)).
The last control ``u[N-1]`` is the law at ``x[N-1]`` (Appendix 1 leaves it at 0 because its
loop stops one sample earlier). The wheel speed follows ``theta'' = c u`` with the same
Euler step, ``w[k+1] = w[k] + Ts c u[k]``.

A run whose state becomes non-finite or exceeds ``divergence_threshold`` is flagged
``diverged`` at that sample; its later samples are NaN in the trajectory arrays and it no
longer contributes to the computation. Metrics treat it explicitly (see ``rwp.metrics``).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rwp import controllers
from rwp.model import Plant

DIVERGENCE_THRESHOLD = 1e6


@dataclass(frozen=True)
class Trajectories:
    """Per-run sampled signals, each of shape ``(runs, N)``, and per-run flags."""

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


def _batch(value: ArrayLike, n: int, name: str) -> NDArray:
    arr = np.asarray(value, dtype=float)
    try:
        return np.broadcast_to(arr, (n,)).astype(float)
    except ValueError:
        raise ValueError(f"{name}: shape {arr.shape} does not broadcast to {n} runs") from None


def plant_batch(plant: Plant | Mapping[str, ArrayLike], n: int) -> dict[str, NDArray]:
    """The plant constants a, b, c, Ts as arrays of shape ``(n,)``.

    Missing constants take the paper's values; unknown names, non-finite values and a
    non-positive ``Ts`` are refused with an error naming the constant.
    """
    if isinstance(plant, Plant):
        plant = {"a": plant.a, "b": plant.b, "c": plant.c, "Ts": plant.Ts}
    names = ("a", "b", "c", "Ts")
    unknown = sorted(set(plant) - set(names))
    if unknown:
        raise ValueError(f"plant: unknown constant(s) {unknown}; allowed a, b, c, Ts")
    defaults = Plant()
    out = {k: _batch(plant.get(k, getattr(defaults, k)), n, f"plant.{k}") for k in names}
    for k, v in out.items():
        if not np.all(np.isfinite(v)):
            raise ValueError(f"plant.{k} must be finite")
    if np.any(out["Ts"] <= 0):
        raise ValueError("plant.Ts must be positive")
    return out


def simulate(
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
) -> Trajectories:
    """Simulate a batch of closed loops of one law.

    Parameters
    ----------
    controller : str
        Registry name (see ``rwp.controllers.names()``).
    x0 : array_like, shape (runs, 2) or (2,)
        Initial states ``(x1, x2)`` in rad and rad/s.
    n_samples : int
        Number of samples N (states ``x[0..N-1]``), as Appendix 1's ``N``.
    params : mapping, optional
        Law parameters, scalars or arrays of shape ``(runs,)``; defaults are the paper's.
    options : mapping, optional
        Categorical options of the law (one value for the whole batch).
    plant : Plant or mapping, optional
        True plant constants ``a, b, c, Ts``, scalars or per-run arrays.
    design : mapping, optional
        The controller's model ``a, b, Ts`` where it differs from the plant's (robustness).
    u_bound : array_like
        Saturation bound per run; ``inf`` for none (Appendix 1: 10).
    wheel_speed0 : array_like
        Initial wheel speed.
    divergence_threshold : float
        A state beyond this magnitude counts as diverged.

    Returns
    -------
    Trajectories
    """
    if int(n_samples) != n_samples or n_samples < 1:
        raise ValueError(f"n_samples must be a positive integer, got {n_samples!r}")
    n_samples = int(n_samples)
    definition = controllers.get(controller)
    opts = definition.resolve_options(options)
    x0 = np.atleast_2d(np.asarray(x0, dtype=float))
    if x0.ndim != 2 or x0.shape[-1] != 2:
        raise ValueError(f"x0 must have shape (runs, 2), got {x0.shape}")
    n = x0.shape[0]
    pl = plant_batch(plant if plant is not None else Plant(), n)
    model = {k: pl[k] for k in ("a", "b", "Ts")}
    for key, value in (design or {}).items():
        if key not in model:
            raise ValueError(f"design: unknown model constant {key!r}; allowed a, b, Ts")
        model[key] = _batch(value, n, f"design.{key}")
        if not np.all(np.isfinite(model[key])):
            raise ValueError(f"design.{key} must be finite")
    p = definition.resolve_params(params, n)
    if definition.prepare is not None:
        p = definition.prepare(p, model, **opts)
    bound = _batch(u_bound, n, "u_bound")
    if np.any(~(bound > 0)):
        raise ValueError("u_bound must be positive (inf for none)")

    x1 = np.full((n, n_samples), np.nan)
    x2 = np.full((n, n_samples), np.nan)
    u = np.full((n, n_samples), np.nan)
    w = np.full((n, n_samples), np.nan)
    x1[:, 0], x2[:, 0] = x0[:, 0], x0[:, 1]
    w[:, 0] = _batch(wheel_speed0, n, "wheel_speed0")
    diverged = ~np.isfinite(x0).all(axis=1)
    diverged_at = np.where(diverged, 0, -1)
    alive = np.flatnonzero(~diverged)
    a, b, c, Ts = pl["a"], pl["b"], pl["c"], pl["Ts"]

    for k in range(n_samples):
        if alive.size == 0:
            break
        s1, s2 = x1[alive, k], x2[alive, k]
        sub_p = {key: val[alive] for key, val in p.items()}
        sub_m = {key: val[alive] for key, val in model.items()}
        with np.errstate(all="ignore"):
            uk = controllers.saturate(definition.law(s1, s2, sub_p, sub_m, **opts), bound[alive])
        u[alive, k] = uk
        if k == n_samples - 1:
            break
        ts, al = Ts[alive], a[alive]
        with np.errstate(all="ignore"):
            n1 = ts * s2 + s1
            n2 = ts * al * np.sin(s1) + s2 - ts * b[alive] * uk
            nw = w[alive, k] + ts * c[alive] * uk
        bad = ~(np.isfinite(n1) & np.isfinite(n2) & np.isfinite(uk))
        bad |= (np.abs(n1) > divergence_threshold) | (np.abs(n2) > divergence_threshold)
        x1[alive, k + 1], x2[alive, k + 1], w[alive, k + 1] = n1, n2, nw
        if bad.any():
            gone = alive[bad]
            diverged[gone] = True
            diverged_at[gone] = k + 1
            x1[gone, k + 1] = x2[gone, k + 1] = w[gone, k + 1] = np.nan
            alive = alive[~bad]
    return Trajectories(
        x1=x1,
        x2=x2,
        u=u,
        wheel_speed=w,
        Ts=Ts.copy(),
        u_bound=bound,
        diverged=diverged,
        diverged_at=diverged_at,
    )
