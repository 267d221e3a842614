"""The compiled Euler drivers specialised to one registered law, in a module numba can cache.

numba caches a compiled function on disk only if its machine code holds no process-specific
address. A law passed to :mod:`rwp.sim.euler_numba`'s drivers as an argument is such an
address (numba lowers a function value as a pointer to its dispatcher object), so those
drivers are recompiled in every process (about 1 s per law and driver). Here the same source,
``euler_numba.py`` with the ``law`` argument removed, is written once per law into a module
whose global ``law`` is the registered kernel; its drivers call the law by name, which numba
resolves at compile time, and their compiled code is cached beside the written module.

The written module carries a digest of every source its compiled code depends on (the
drivers, the model's equations, the laws, :mod:`rwp.jit`): it is rewritten, and numba's cache
of it invalidated, whenever one of them changes. The folder is ``$RWP_CACHE_DIR/drivers``
or ``$XDG_CACHE_HOME/rwp/drivers`` (default ``~/.cache/rwp/drivers``); where it cannot be
written, the law-argument drivers of :mod:`rwp.sim.euler_numba` are used (same results).
"""

from __future__ import annotations

import functools
import hashlib
import importlib.util
import inspect
import os
import re
import sys
import tempfile
from pathlib import Path
from types import ModuleType
from typing import Any

#: Modules whose source the compiled drivers depend on (the law's module is added).
DEPENDS = ("rwp.sim.euler_numba", "rwp.sim.batch", "rwp.model", "rwp.jit", "rwp.paper")
#: Names of the drivers each written module provides (as in :mod:`rwp.sim.euler_numba`).
DRIVERS = ("trajectories", "trajectories_serial", "metrics", "metrics_serial")
_PACKAGE = "rwp_law_drivers"


def cache_folder() -> Path:
    """Where the per-law driver modules are written."""
    root = os.environ.get("RWP_CACHE_DIR")
    if root:
        return Path(root) / "drivers"
    xdg = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(xdg) / "rwp" / "drivers"


@functools.cache
def _digest(law_module: str) -> str:
    """sha256 over the sources of :data:`DEPENDS`, every law module and ``law_module``."""
    import rwp.controllers  # noqa: F401  (every registered law's module)

    names = set(DEPENDS) | {law_module}
    names |= {m for m in sys.modules if m.startswith("rwp.controllers")}
    h = hashlib.sha256()
    for name in sorted(names):
        h.update(name.encode())
        h.update(inspect.getsource(sys.modules[name]).encode())
    return h.hexdigest()


def source(name: str, law_module: str) -> str:
    """The driver module of registered law ``name``: ``euler_numba``'s source, ``law`` bound
    to ``rwp.controllers.get(name).kernel`` instead of passed."""
    from rwp.sim import euler_numba

    body = re.sub(r"\(law, ", "(", inspect.getsource(euler_numba))
    return (
        f"# Compiled Euler drivers of the law {name!r}, written by rwp.sim.per_law from\n"
        f"# rwp/sim/euler_numba.py. Sources digest: {_digest(law_module)}\n"
        f"{body}\n\n"
        "from rwp.controllers import get as _get_law  # noqa: E402\n\n"
        f"law = _get_law({name!r}).kernel\n"
    )


def _write(path: Path, text: str) -> None:
    """``text`` into ``path`` unless already there (an unchanged file keeps numba's cache)."""
    if path.is_file() and path.read_text() == text:
        return
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name, suffix=".tmp")
    try:
        with os.fdopen(fd, "w") as fh:
            fh.write(text)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


@functools.cache
def _module(name: str) -> ModuleType | None:
    from rwp.controllers import get

    kernel = get(name).kernel
    law_module = getattr(getattr(kernel, "py_func", kernel), "__module__", "")
    if law_module not in sys.modules:
        return None
    path = cache_folder() / f"{re.sub(r'[^0-9A-Za-z_]', '_', name)}.py"
    try:
        _write(path, source(name, law_module))
    except OSError:
        return None
    mod_name = f"{_PACKAGE}.{path.stem}"
    spec = importlib.util.spec_from_file_location(mod_name, path)
    if spec is None or spec.loader is None:  # pragma: no cover
        return None
    module = importlib.util.module_from_spec(spec)
    sys.modules[mod_name] = module
    spec.loader.exec_module(module)
    return module


def drivers(law: Any) -> Any:
    """The drivers (attributes :data:`DRIVERS`, without the ``law`` argument) for a law
    definition: the cached per-law module where ``law`` is registered under its name, else
    ``euler_numba``'s drivers with the kernel bound by ``functools.partial``."""
    from rwp.controllers import get

    try:
        registered = get(law.name) is law
    except KeyError:
        registered = False
    if registered:
        module = _module(law.name)
        if module is not None:
            return module
    return _Bound(law.kernel)


class _Bound:
    """``euler_numba``'s drivers with ``kernel`` passed first (not cached on disk)."""

    def __init__(self, kernel: Any) -> None:
        from rwp.sim import euler_numba

        for fn in DRIVERS:
            setattr(self, fn, functools.partial(getattr(euler_numba, fn), kernel))
