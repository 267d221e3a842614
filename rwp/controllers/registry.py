"""Law registry: each law is registered by name with its parameters, units and options.

A law is written once as a scalar function ``u = kernel(x1, x2, P)`` (``rwp.jit.scalar``:
compiled by numba, and callable on numpy arrays through ``rwp.jit.python``), where ``P`` is
a short vector of floats. ``prepare(p, model, **options) -> tuple`` computes ``P`` once per
run from the named parameters ``p`` (arrays over the batch) and the controller's *design*
model ``a, b, Ts`` (by default the plant's values): options such as the f variant or the
scaling, and per-run constants such as eq. (33)'s denominator or the LQR gain, are resolved
there, so that the per-sample cost stays a few multiply-adds and one ``sin``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from rwp.jit import python

#: Length of ``P``: the compiled drivers pass it to the law as a tuple of this many floats
#: (a value, kept in registers, with no reference counting per sample).
N_P = 8

Params = Mapping[str, NDArray]
Law = Callable[..., NDArray]
Prepare = Callable[..., tuple[NDArray, ...]]


@dataclass(frozen=True)
class ControllerDef:
    """A registered control law.

    Parameters
    ----------
    name : str
        Registry key, used in experiment specs.
    kernel : callable
        The scalar law ``u = kernel(x1, x2, P)`` (``rwp.jit.scalar``).
    prepare : callable
        ``prepare(p, model, **options) -> tuple`` of the entries of ``P`` (arrays over the
        batch), run once per simulation.
    defaults : dict
        Numeric parameters and their default values (the paper's where it gives them).
    units : dict
        Unit of each numeric parameter (``"1"`` for dimensionless).
    options : dict
        Categorical options: name -> allowed values; the first value is the default.
    equation : str
        Where the law stands in the paper, e.g. ``"Eq. (33)"``.
    """

    name: str
    kernel: Law
    prepare: Prepare
    defaults: dict[str, float]
    units: dict[str, str] = field(default_factory=dict)
    options: dict[str, tuple[str, ...]] = field(default_factory=dict)
    equation: str = ""
    description: str = ""

    def pack(self, p: Params, model: Params, options: Mapping[str, str]) -> NDArray:
        """``P`` of every run, shape ``(..., N_P)`` (C-contiguous float64, zero-padded)."""
        cols = [np.asarray(c, dtype=float) for c in self.prepare(p, model, **options)]
        if len(cols) > N_P:
            raise ValueError(f"law {self.name!r}: prepare gives {len(cols)} constants; "
                             f"at most {N_P} are supported")  # fmt: skip
        cols = list(np.broadcast_arrays(*cols))
        cols += [np.zeros_like(cols[0])] * (N_P - len(cols))
        return np.ascontiguousarray(np.stack(cols, axis=-1), dtype=float)

    def law(self, x1: NDArray, x2: NDArray, p: Params, model: Params, **options: str) -> NDArray:
        """The law on arrays: ``kernel``'s Python source with ``P`` from ``prepare``."""
        P = np.moveaxis(self.pack(p, model, self.resolve_options(options)), -1, 0)
        return python(self.kernel)(x1, x2, P)

    def resolve_options(self, options: Mapping[str, str] | None) -> dict[str, str]:
        """Fill defaults and check every option against its allowed values."""
        given = dict(options or {})
        unknown = set(given) - set(self.options)
        if unknown:
            raise ValueError(
                f"controller {self.name!r}: unknown option(s) {sorted(unknown)}; "
                f"allowed: {sorted(self.options)}"
            )
        out = {}
        for key, allowed in self.options.items():
            value = given.get(key, allowed[0])
            if value not in allowed:
                raise ValueError(
                    f"controller {self.name!r}: option {key}={value!r} not in {list(allowed)}"
                )
            out[key] = value
        return out

    def resolve_params(self, params: Mapping[str, object] | None, batch: int) -> dict[str, NDArray]:
        """Fill defaults, refuse unknown names, broadcast every parameter to ``(batch,)``."""
        given = dict(params or {})
        unknown = set(given) - set(self.defaults)
        if unknown:
            raise ValueError(
                f"controller {self.name!r}: unknown parameter(s) {sorted(unknown)}; "
                f"allowed: {sorted(self.defaults)}"
            )
        out = {}
        for key, default in self.defaults.items():
            value = np.asarray(given.get(key, default), dtype=float)
            try:
                out[key] = np.broadcast_to(value, (batch,)).astype(float)
            except ValueError:
                raise ValueError(
                    f"controller {self.name!r}: parameter {key!r} has shape {value.shape}, "
                    f"which does not broadcast to {batch} runs"
                ) from None
        return out


_REGISTRY: dict[str, ControllerDef] = {}


def register(definition: ControllerDef) -> ControllerDef:
    """Add a law to the registry (module import time only); refuses duplicate names."""
    if definition.name in _REGISTRY:
        raise ValueError(f"controller {definition.name!r} is already registered")
    _REGISTRY[definition.name] = definition
    return definition


def get(name: str) -> ControllerDef:
    """Look a law up by name, with a clear error listing the known names."""
    try:
        return _REGISTRY[name]
    except KeyError:
        raise KeyError(f"unknown controller {name!r}; known: {sorted(_REGISTRY)}") from None


def names() -> list[str]:
    """Sorted names of all registered laws."""
    return sorted(_REGISTRY)
