"""Law registry: each law is registered by name with its parameters, units, domains and options.

A law is written once as a scalar function ``u = kernel(x1, x2, P)`` (``rwp.jit.scalar``:
compiled by numba, and callable on numpy arrays through ``rwp.jit.python``), where ``P`` is
a short vector of floats. ``prepare(p, model, **options) -> tuple`` computes ``P`` once per
run from the named parameters ``p`` (arrays over the batch) and the controller's *design*
model ``a, b, Ts`` (by default the plant's values): options such as the f variant or the
scaling, and per-run constants such as eq. (33)'s denominator or the LQR gain, are resolved
there, so that the per-sample cost stays a few multiply-adds and one ``sin``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from typing import TypeVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rwp.jit import python
from rwp.registry import Registry

_V = TypeVar("_V")

#: Length of ``P``: the compiled drivers pass it to the law as a tuple of this many floats
#: (a value, kept in registers, with no reference counting per sample).
N_P = 8

Params = Mapping[str, NDArray]

#: Largest magnitude of a weight or gain: beyond any law's useful range (the paper's largest,
#: q21 = 3.2e7, times Ts b = 1.08e-3 stays near 3.5e4) and beyond the weights the search's
#: readings need (the invariance (b, U, q) -> (λb, U/λ, q/λ²) takes q21 = 3e7 to about
#: 1.3e15 where a search point's b = 1e4 is read at the printed b = 1.08), yet far below the
#: float64 range, so products with states and Ts stay finite.
MAX_GAIN = 1.0e20


@dataclass(frozen=True)
class Domain:
    """The values a numeric parameter may take: ``low .. high``, each end open or closed.

    Parameters
    ----------
    low, high : float
        The ends of the interval (finite).
    low_open, high_open : bool
        Whether the end itself is excluded.
    why : str
        The reason for the interval, shown in the error of a value outside it.
    """

    low: float = -MAX_GAIN
    high: float = MAX_GAIN
    low_open: bool = False
    high_open: bool = False
    why: str = ""

    def contains(self, value: float) -> bool:
        """Whether the finite number ``value`` lies in the interval."""
        if not math.isfinite(value):
            return False
        above = value > self.low if self.low_open else value >= self.low
        below = value < self.high if self.high_open else value <= self.high
        return above and below

    def describe(self) -> str:
        """The interval in the usual notation, e.g. ``(0, 1e+20]``."""
        return (
            f"{'(' if self.low_open else '['}{self.low:g}, "
            f"{self.high:g}{')' if self.high_open else ']'}"
        )

    def problem(self, name: str, value: float) -> str | None:
        """Why ``value`` cannot be parameter ``name``, or None."""
        if self.contains(value):
            return None
        why = f" ({self.why})" if self.why else ""
        return f"{name} = {value!r} is outside its domain {self.describe()}{why}"

    def json_schema(self) -> dict[str, float | str]:
        """The interval as JSON Schema keywords of a number."""
        out: dict[str, float | str] = {"type": "number"}
        out["exclusiveMinimum" if self.low_open else "minimum"] = self.low
        out["exclusiveMaximum" if self.high_open else "maximum"] = self.high
        return out


#: A finite weight or gain of any sign.
ANY = Domain(why="a finite weight or gain")
#: Q's diagonal entry q22 of Eqs. (8)-(11), (33): ``Q = Q^T > 0`` needs ``q22 > 0``, which keeps
#: Eq. (33)'s denominator ``1 + q22 (Ts b)^2 / 2`` above 1.
Q22 = Domain(0.0, MAX_GAIN, low_open=True, why="Q > 0 of Eq. (8) needs q22 > 0")

#: Domains of the laws' parameters, beside their units (law -> parameter -> domain);
#: :func:`register` gives a law without its own domains the ones listed here.
PARAM_DOMAINS: dict[str, dict[str, Domain]] = {
    "ioc": {"q21": ANY, "q22": Q22},
    "ioc_general": {"q11": ANY, "q12": ANY, "q21": ANY, "q22": Q22},
    "lyapunov": {"k1": ANY, "k2": ANY},
    "idapbc": {"j1": ANY, "alpha": ANY, "r2": ANY},
    "lqr": {
        "q1": Domain(0.0, 1.0e12, low_open=True, why="the LQR state weight Q > 0"),
        "q2": Domain(0.0, 1.0e12, why="the LQR state weight Q > 0 needs q2 >= 0"),
        "r": Domain(1.0e-9, 1.0e12, why="the LQR input weight R > 0 (dlqr)"),
    },
    "swing_ioc": {
        "k_energy": Domain(0.0, 1.0e6, why="an energy-pumping gain, >= 0"),
        "theta_catch": Domain(0.0, math.pi, low_open=True, why="a catch angle within half a turn"),
        "omega_catch": Domain(0.0, 1.0e4, low_open=True, why="a catch rate > 0"),
        "q21": ANY,
        "q22": Q22,
    },
}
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
    domains : dict
        The values each numeric parameter may take (:class:`Domain`), checked when a spec
        is validated; by default :data:`PARAM_DOMAINS`, else a finite number (:data:`ANY`).
    """

    name: str
    kernel: Law
    prepare: Prepare
    defaults: dict[str, float]
    units: dict[str, str] = field(default_factory=dict)
    options: dict[str, tuple[str, ...]] = field(default_factory=dict)
    equation: str = ""
    description: str = ""
    domains: dict[str, Domain] = field(default_factory=dict)

    def domain(self, name: str) -> Domain:
        """The domain of parameter ``name`` (:data:`ANY` where none is declared)."""
        return self.domains.get(name, ANY)

    def param_problem(self, name: str, value: float) -> str | None:
        """Why ``value`` cannot be this law's parameter ``name``, or None."""
        return self.domain(name).problem(name, value)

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

    def _known(
        self, given: Mapping[str, _V] | None, allowed: Mapping[str, object], what: str
    ) -> dict[str, _V]:
        """``given`` as a dict; a ValueError naming every key not in ``allowed``."""
        out = dict(given or {})
        unknown = set(out) - set(allowed)
        if unknown:
            raise ValueError(
                f"controller {self.name!r}: unknown {what} {sorted(unknown)}; "
                f"allowed: {sorted(allowed)}"
            )
        return out

    def resolve_options(self, options: Mapping[str, str] | None) -> dict[str, str]:
        """Fill defaults and check every option against its allowed values."""
        given = self._known(options, self.options, "option(s)")
        out = {}
        for key, allowed in self.options.items():
            value = given.get(key, allowed[0])
            if value not in allowed:
                raise ValueError(
                    f"controller {self.name!r}: option {key}={value!r} not in {list(allowed)}"
                )
            out[key] = value
        return out

    def check_params(self, params: Mapping[str, ArrayLike]) -> None:
        """Refuse a parameter value outside its domain (:meth:`domain`, the spec loader's
        :data:`PARAM_DOMAINS`), NaN and inf included: a ``ValueError`` naming the law, the
        parameter, the first bad value (and its run, for an array) and the domain."""
        for key, value in params.items():
            values = np.asarray(value, dtype=float)
            domain = self.domain(key)
            low, high = domain.low, domain.high
            inside = np.isfinite(values)
            inside &= (values > low) if domain.low_open else (values >= low)
            inside &= (values < high) if domain.high_open else (values <= high)
            if inside.all():
                continue
            where = np.flatnonzero(~inside.ravel())[0]
            bad = float(values.ravel()[where])
            run = f" (run {where})" if values.ndim else ""
            raise ValueError(f"controller {self.name!r}: {domain.problem(key, bad)}{run}")

    def resolve_params(self, params: Mapping[str, object] | None, batch: int) -> dict[str, NDArray]:
        """Fill defaults, refuse unknown names and values outside their domains
        (:meth:`check_params`), broadcast every parameter to ``(batch,)``."""
        given = self._known(params, self.defaults, "parameter(s)")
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
        self.check_params(given)
        return out


_REGISTRY: Registry[ControllerDef] = Registry("controller")


def register(definition: ControllerDef) -> ControllerDef:
    """Add a law to the registry (module import time only); refuses duplicate names."""
    if not definition.domains and definition.name in PARAM_DOMAINS:
        definition = replace(definition, domains=dict(PARAM_DOMAINS[definition.name]))
    return _REGISTRY.add(definition)


#: Look a law up by name: ``rwp.registry.UnknownNameError`` (a ``KeyError``) naming the
#: closest registered name and listing them all.
get = _REGISTRY.look_up
#: Sorted names of all registered laws.
names = _REGISTRY.names
