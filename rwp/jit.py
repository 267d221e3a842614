"""Compilation of the scalar equations: numba where it is installed, plain Python otherwise.

Every equation of the model and every control law is written once as a scalar function over
floats that uses only arithmetic and ``np.sin``. :func:`scalar` compiles it with numba
(``fastmath`` off, so every operation rounds as numpy rounds it); the compiled function is
called by the compiled drivers, and :func:`python` gives back the same source, callable by
the numpy backend on arrays (where ``np.sin`` broadcasts).
"""

from __future__ import annotations

import functools
import types
from collections.abc import Callable
from typing import Any

import numpy as np

numba: Any
try:
    import numba
except ImportError:  # pragma: no cover - exercised only where numba is missing
    numba = None

HAVE_NUMBA = numba is not None


def scalar(fn: Callable[..., Any]) -> Any:
    """Compile ``fn`` for the compiled drivers (``result.py_func`` is ``fn`` itself)."""
    if numba is None:  # pragma: no cover
        return fn
    return numba.njit(cache=True, fastmath=False, inline="always")(fn)


def _clip_scalar(u, lo, hi):
    """``u`` clipped to ``[lo, hi]``, NaN passed through (compiled form of :func:`clip`)."""
    if u > hi:
        return hi
    if u < lo:
        return lo
    return u


#: A primitive, like ``np.sin``: clipping compiles to two predicted branches (no rounding),
#: and runs as ``np.clip`` on arrays (the same values, NaN passed through).
clip = scalar(_clip_scalar) if numba is not None else np.clip
_PRIMITIVES = {id(clip): np.clip}


def is_compiled(fn: Any) -> bool:
    """Whether ``fn`` is a numba-compiled function."""
    return numba is not None and isinstance(fn, numba.core.registry.CPUDispatcher)


@functools.cache
def python(fn: Any) -> Callable[..., Any]:
    """The Python source of a :func:`scalar` function, callable on numpy arrays.

    ``fn.py_func`` with the compiled functions it calls (by global name) replaced by their
    own Python sources, so that an equation calling another runs on arrays through numpy
    alone, never through a compiled array specialisation. Built once per function.
    """
    return _python(fn, {})


def _python(fn: Any, done: dict[int, Callable[..., Any]]) -> Callable[..., Any]:
    if id(fn) in _PRIMITIVES:
        return _PRIMITIVES[id(fn)]
    if not is_compiled(fn):
        return fn
    if id(fn) in done:
        return done[id(fn)]
    src = fn.py_func
    scope = dict(src.__globals__)
    out = types.FunctionType(src.__code__, scope, src.__name__, src.__defaults__, src.__closure__)
    out.__doc__ = src.__doc__
    done[id(fn)] = out
    for name in src.__code__.co_names:
        if is_compiled(scope.get(name)):
            scope[name] = _python(scope[name], done)
    return out
