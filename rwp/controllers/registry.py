"""Controller registry: each law is registered by name with its parameters and options.

A law is a pure function ``law(x1, x2, p, model, **options) -> u`` over batch arrays, where
``p`` maps parameter names to arrays broadcastable to the batch and ``model`` maps
``a``, ``b``, ``Ts`` to the controller's *design* model (by default the plant's values).
An optional ``prepare(p, model, **options) -> p`` computes derived quantities once before a
simulation (for example the LQR gain), so the per-step law stays cheap.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

Params = Mapping[str, NDArray]
Law = Callable[..., NDArray]
Prepare = Callable[..., dict[str, NDArray]]


@dataclass(frozen=True)
class ControllerDef:
    """A registered control law.

    Parameters
    ----------
    name : str
        Registry key, used in experiment specs.
    law : callable
        ``law(x1, x2, p, model, **options) -> u``.
    defaults : dict
        Numeric parameters and their default values (the paper's where it gives them).
    options : dict
        Categorical options: name -> allowed values; the first value is the default.
    equation : str
        Where the law stands in the paper, e.g. ``"Eq. (33)"``.
    prepare : callable, optional
        Pre-computation run once per simulation.
    """

    name: str
    law: Law
    defaults: dict[str, float]
    options: dict[str, tuple[str, ...]] = field(default_factory=dict)
    equation: str = ""
    description: str = ""
    prepare: Prepare | None = None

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
