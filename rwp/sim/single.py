"""One run at a time, validated once: the latency path (notebook sliders, interactive use).

- :func:`runner` checks the law, options, plant, design, bound and horizon once and returns a
  :class:`Runner`; each call simulates one run from a new initial state (and, optionally, new
  law parameters) on the Euler model eq. (4), with the same drivers and results as
  :func:`rwp.sim.simulate`, without repeating the argument checks per call.
- :func:`memo_trajectories` is the same idea inside :func:`rwp.sim.simulate` itself: the
  validated setup of a call whose arguments are all scalars (law by name, scalar
  parameters, plant, design, bound, wheel speed, threshold) is kept in a bounded
  least-recently-used memo (:func:`validated_setup`, a ``functools.lru_cache`` of
  :data:`MEMO_SIZE` entries; ``validated_setup.cache_clear()`` empties it), keyed on the law
  (its name and registered definition), the exact float64 value of every scalar, the
  horizon, the number of runs and the requested backend. Beside the compiled-kernel cache
  of :func:`runner`, it is the only state of this module. A later call with the same
  arguments checks only its initial states and runs the driver on the memo's ``P`` and
  ``K``, which are exactly :func:`rwp.sim.batch.prepare`'s (they do not depend on the
  initial states) and are never handed out, so the results are bit for bit those of the
  full path. Anything else (an array-valued argument, a law object, an invalid argument)
  takes the full path, whose errors are unchanged.
"""

from __future__ import annotations

import functools
import struct
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rwp import controllers
from rwp.controllers.registry import N_P
from rwp.model import Plant
from rwp.sim import chunked, euler_numpy
from rwp.sim.batch import (
    K_TS,
    K_U,
    Batch,
    Trajectories,
    design_model,
    plant_batch,
    prepare,
    x0_batch,
)
from rwp.sim.stream import to_trajectories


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
            b.law.check_params(params)
            cols = b.law.prepare({**self._params, **params}, self._model, **self._options)
            P = np.zeros((1, N_P))
            P[0, : len(cols)] = [float(c) for c in cols]
        x0 = x0_batch([[x1_0, x2_0]])
        if not self._compiled:
            run = Batch(b.law, x0, P, b.K, b.n_samples, b.threshold)
            return to_trajectories(run, euler_numpy.trajectories(run))
        return compiled_run(self._kernel, x0, P, b.K, b.threshold, b.n_samples)


def compiled_run(driver: Any, x0: NDArray, P: NDArray, K: NDArray, threshold: float,
                 n_samples: int) -> Trajectories:  # fmt: skip
    """A compiled trajectory driver's runs from validated arrays (as in a :class:`Batch`) as
    :class:`Trajectories`, every array new (as ``rwp.sim.stream.to_trajectories``)."""
    n, N = x0.shape[0], n_samples
    x1, x2, u, w = np.empty((n, N)), np.empty((n, N)), np.empty((n, N)), np.empty((n, N))
    div_at = np.empty(n, dtype=np.int64)
    chunked.trajectories(driver, x0, P, K, threshold, x1, x2, u, w, div_at)
    return Trajectories(x1, x2, u, w, K[:, K_TS].copy(), K[:, K_U].copy(), div_at >= 0,
                        div_at.astype(int))  # fmt: skip


def runner(law: Any, n_samples: int, *, backend: str = "auto", **setup: Any) -> Runner:
    """A :class:`Runner` for one law and setup, validated here once.

    ``setup``: the keyword arguments of :func:`rwp.sim.batch.prepare` (``params``,
    ``options``, ``plant``, ``design``, ``u_bound``, ``wheel_speed0``,
    ``divergence_threshold``), each a scalar.
    """
    from rwp.sim.backends import resolve_backend

    compiled = resolve_backend(backend) == "numba"
    batch = prepare(law, [[0.0, 0.0]], n_samples, **setup)
    definition = batch.law
    opts = definition.resolve_options(setup.get("options"))
    values = {k: float(v[0]) for k, v in definition.resolve_params(setup.get("params"), 1).items()}
    pl = plant_batch(setup.get("plant"), 1)
    model = {k: float(v[0]) for k, v in design_model(pl, setup.get("design"), 1).items()}
    return Runner(batch, opts, model, values, compiled)


#: Validated setups kept by :func:`validated_setup` (the least recently used is dropped).
MEMO_SIZE = 256

_FLOAT64 = struct.Struct("<d")
_SCALAR_TYPES = (float, int)


class NotMemoised(Exception):
    """An argument the memo does not key (an array, a mapping subclass, a law object)."""


def _bits(value: Any) -> bytes:
    """The exact float64 of a scalar as 8 bytes (``0.0`` and ``-0.0``, NaN payloads apart),
    as ``np.asarray(value, dtype=float)`` gives it."""
    if type(value) in _SCALAR_TYPES or isinstance(value, (np.floating, np.integer)):
        return _FLOAT64.pack(float(value))
    raise NotMemoised


def _text(value: Any) -> str:
    if type(value) is str:
        return value
    raise NotMemoised


def _items(mapping: Any, key_of: Any) -> tuple | None:
    """A mapping as a hashable tuple of ``(name, key_of(value))``, in its own order."""
    if mapping is None:
        return None
    if type(mapping) is not dict:
        raise NotMemoised
    return tuple([(k, key_of(v)) for k, v in mapping.items()])


def _plant_items(plant: Any) -> tuple | None:
    if type(plant) is Plant:
        return tuple([(k, _bits(getattr(plant, k))) for k in ("a", "b", "c", "Ts")])
    return _items(plant, _bits)


def _mapping(items: tuple | None, of_key: Any) -> dict | None:
    return None if items is None else {k: of_key(v) for k, v in items}


def _float(bits: bytes) -> float:
    return _FLOAT64.unpack(bits)[0]


@dataclass(frozen=True)
class Setup:
    """A validated setup: :func:`rwp.sim.batch.prepare`'s batch for ``runs`` zero initial
    states, the backend ``simulate`` resolves for it, and the compiled driver (``None``:
    numpy)."""

    template: Batch
    backend: str
    driver: Any

    def run(self, x0: NDArray) -> Trajectories:
        """The trajectories from ``x0``, a validated ``(runs, 2)`` array
        (:func:`rwp.sim.batch.x0_batch`)."""
        t = self.template
        if self.driver is None:
            batch = Batch(t.law, x0, t.P, t.K, t.n_samples, t.threshold)
            return to_trajectories(batch, euler_numpy.trajectories(batch))
        return compiled_run(self.driver, x0, t.P, t.K, t.threshold, t.n_samples)


@functools.lru_cache(maxsize=MEMO_SIZE)
def validated_setup(key: tuple) -> Setup:
    """The :class:`Setup` of a memo key (see :func:`memo_trajectories`); raises
    :func:`rwp.sim.batch.prepare`'s errors (which are not memoised)."""
    from rwp.sim.backends import auto_backend, resolve_backend, trajectory_driver

    name, ident, n_samples, runs, params, options, plant, design, u_bound, w0, thr, backend = key
    definition = controllers.get(name)
    if id(definition) != ident:
        raise NotMemoised
    template = prepare(
        definition, np.zeros((runs, 2)), n_samples, params=_mapping(params, _float),
        options=_mapping(options, str), plant=_mapping(plant, _float),
        design=_mapping(design, _float), u_bound=_float(u_bound), wheel_speed0=_float(w0),
        divergence_threshold=_float(thr),
    )  # fmt: skip
    be = auto_backend(template, "trajectories") if backend == "auto" else resolve_backend(backend)
    return Setup(template, be, trajectory_driver(template) if be == "numba" else None)


def memo_trajectories(
    law: Any,
    x0: ArrayLike,
    n_samples: Any,
    *,
    params: Any,
    options: Any,
    plant: Any,
    design: Any,
    u_bound: Any,
    wheel_speed0: Any,
    divergence_threshold: Any,
    backend: str,
) -> Trajectories | None:
    """``rwp.sim.simulate(..., method="euler", output="trajectories")`` through the memo of
    validated setups, or ``None`` where the full path must run: an argument the memo does
    not key (law not a name, a non-scalar value) or an invalid argument (the full path
    raises its error). ``backend`` has been checked by ``rwp.sim.resolve_backend``."""
    try:
        if type(law) is not str or not isinstance(n_samples, (int, np.integer)):
            raise NotMemoised
        definition = controllers.get(law)
        x0 = x0_batch(x0)
        key = (
            law, id(definition), int(n_samples), x0.shape[0], _items(params, _bits),
            _items(options, _text), _plant_items(plant), _items(design, _bits),
            _bits(np.inf if u_bound is None else u_bound),
            _bits(wheel_speed0), _bits(divergence_threshold), backend,
        )  # fmt: skip
        setup = validated_setup(key)
    except Exception:
        return None
    return setup.run(x0)
