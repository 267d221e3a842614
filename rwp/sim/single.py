"""One run at a time, validated once: the latency path (notebook sliders, interactive use).

:func:`runner` checks the law, options, plant, design, bound and horizon once and returns a
:class:`Runner`; each call simulates one run from a new initial state (and, optionally, new
law parameters) on the Euler model eq. (4), with the same drivers and results as
:func:`rwp.sim.simulate`, without repeating the argument checks per call.
"""

from __future__ import annotations

import functools
from typing import Any

import numpy as np

from rwp.controllers.registry import N_P
from rwp.sim import euler_numpy
from rwp.sim.batch import Batch, Trajectories, design_model, plant_batch, prepare


@functools.cache
def _bound_kernel(law: Any) -> Any:
    """``euler_numba.trajectories_serial`` with ``law`` bound at compile time: passing a
    compiled function as an argument from Python costs about 4 us per call (its type is
    resolved at each call); bound, the law is a constant of one specialisation per law."""
    import numba

    from rwp.sim.euler_numba import trajectories_serial

    @numba.njit(fastmath=False)
    def kernel(x0, P, K, thr, x1, x2, u, w, div_at):  # pragma: no cover - compiled
        trajectories_serial(law, x0, P, K, thr, x1, x2, u, w, div_at)

    return kernel


def _kernel(definition: Any) -> Any:
    """The single-thread trajectory driver of a law: its cached per-law specialisation
    (``rwp.sim.per_law``), else :func:`_bound_kernel`."""
    from types import ModuleType

    from rwp.sim.per_law import drivers

    d = drivers(definition)
    if isinstance(d, ModuleType):
        return d.trajectories_serial
    return _bound_kernel(definition.kernel)


class Runner:
    """A validated single-run simulator; see :func:`runner`."""

    def __init__(self, batch: Batch, options: dict[str, str], model: dict[str, float],
                 params: dict[str, float], compiled: bool) -> None:  # fmt: skip
        self._batch = batch
        self._options = options
        self._model = model
        self._params = params
        self._compiled = compiled
        if compiled:
            self._kernel = _kernel(batch.law)

    def __call__(self, x1_0: float, x2_0: float = 0.0, **params: float) -> Trajectories:
        """The run from ``(x1_0, x2_0)``; keyword arguments change law parameters."""
        b = self._batch
        P = b.P
        if params:
            unknown = set(params) - set(self._params)
            if unknown:
                raise ValueError(f"unknown parameter(s) {sorted(unknown)}; "
                                 f"allowed: {sorted(self._params)}")  # fmt: skip
            cols = b.law.prepare({**self._params, **params}, self._model, **self._options)
            P = np.zeros((1, N_P))
            P[0, : len(cols)] = [float(c) for c in cols]
        x0 = np.array([[x1_0, x2_0]], dtype=float)
        if not self._compiled:
            run = Batch(b.law, x0, P, b.K, b.n_samples, b.threshold)
            out = euler_numpy.trajectories(run)
            x1, x2, u, w, div_at = (out[k] for k in ("x1", "x2", "u", "wheel_speed",
                                                      "diverged_at"))  # fmt: skip
        else:
            N = b.n_samples
            x1, x2, u, w = np.empty((1, N)), np.empty((1, N)), np.empty((1, N)), np.empty((1, N))
            div_at = np.empty(1, dtype=np.int64)
            self._kernel(x0, P, b.K, b.threshold, x1, x2, u, w, div_at)
        return Trajectories(x1, x2, u, w, b.K[:, 0].copy(), b.K[:, 4].copy(), div_at >= 0,
                            div_at.astype(int))  # fmt: skip


def runner(law: Any, n_samples: int, *, backend: str = "auto", **setup: Any) -> Runner:
    """A :class:`Runner` for one law and setup, validated here once.

    ``setup``: the keyword arguments of :func:`rwp.sim.batch.prepare` (``params``,
    ``options``, ``plant``, ``design``, ``u_bound``, ``wheel_speed0``,
    ``divergence_threshold``), each a scalar.
    """
    from rwp.sim import resolve_backend

    compiled = resolve_backend(backend) == "numba"
    batch = prepare(law, [[0.0, 0.0]], n_samples, **setup)
    definition = batch.law
    opts = definition.resolve_options(setup.get("options"))
    values = {k: float(v[0]) for k, v in definition.resolve_params(setup.get("params"), 1).items()}
    pl = plant_batch(setup.get("plant"), 1)
    model = {k: float(v[0]) for k, v in design_model(pl, setup.get("design"), 1).items()}
    return Runner(batch, opts, model, values, compiled)
