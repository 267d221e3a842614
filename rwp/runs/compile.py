"""Compile on demand, visibly: the compiled drivers of the laws a run needs, one line per law.

numba compiles a law's driver the first time it is called and keeps it in its on-disk cache;
nothing is compiled at install. Before the experiments of a run start, :func:`prepare` calls
each needed law's serial drivers once on a tiny batch (in this process, so forked workers
inherit them), and says so where that takes more than :data:`NOTICE_AFTER_S` seconds:
"compiling" where numba compiles (its compile events say so), "loading" where it reads its
on-disk cache (usually well under a second, so silent). Drivers used only by large
batches (the parallel ones) compile when first called, as before.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Iterable, Sequence

from rwp.runs.plan import Planned
from rwp.spec.schema import SimulationSpec

#: Seconds a law's drivers take to load before a line says they are being compiled.
NOTICE_AFTER_S = 1.0


def laws_needed(planned: Sequence[Planned]) -> list[str]:
    """The laws the experiments of ``planned`` simulate: a simulation's controllers, and
    every registered law where an analysis is among them (analyses choose their own)."""
    from rwp import controllers

    if any(not isinstance(item.spec, SimulationSpec) for item in planned):
        return list(controllers.names())
    found = [c.law for item in planned for c in getattr(item.spec, "controllers", [])]
    return list(dict.fromkeys(found))


def _load(law: str) -> None:
    """Call ``law``'s serial compiled drivers once (trajectories and metrics)."""
    import numpy as np

    from rwp import sim
    from rwp.metrics import Band

    x0 = np.array([[0.1, 0.0]])
    sim.simulate(law, x0, 100, u_bound=10.0, backend="numba")
    for x2_band in (Band(), None):
        sim.simulate(law, x0, 100, output="metrics", u_bound=10.0, x2_band=x2_band,
                     backend="numba")  # fmt: skip


class _Compiles:
    """numba's ``numba:compile`` events while a law's drivers load: numba triggers one per
    signature it compiles, none for one it loads from its on-disk cache. ``on_compile`` is
    called at each (in the loading thread)."""

    def __init__(self, on_compile: Callable[[], None]) -> None:
        self.count = 0
        self.on_compile = on_compile

    def __enter__(self) -> _Compiles:
        from numba.core import event

        self._listener = _listener(self)
        event.register("numba:compile", self._listener)
        return self

    def __exit__(self, *exc: object) -> None:
        from numba.core import event

        event.unregister("numba:compile", self._listener)


def _listener(counter: _Compiles) -> object:
    from numba.core import event

    class Listener(event.Listener):
        def on_start(self, ev: object) -> None:
            counter.count += 1
            counter.on_compile()

        def on_end(self, ev: object) -> None:
            pass

    return Listener()


def prepare(
    laws: Iterable[str],
    say: Callable[[str], None] | None,
    load: Callable[[str], None] = _load,
) -> dict[str, float]:
    """Compile (or load from numba's cache) each law's drivers; seconds per law.

    Where a law takes longer than :data:`NOTICE_AFTER_S`, ``say`` gets lines saying what
    numba did, from its compile events: ``"compiling the <law> driver (first use; numba
    keeps it for later runs) ..."`` as soon as it is both late and compiling, then ``"<law>
    driver compiled in <s> s"``; a late law that compiled nothing gets one line at the end,
    ``"<law> driver loaded from numba's cache in <s> s"``. Without numba, nothing is done.
    """
    from rwp.jit import HAVE_NUMBA

    if not HAVE_NUMBA:
        return {}
    seconds: dict[str, float] = {}
    for law in laws:
        state = {"late": False, "compiling": False, "announced": False}
        lock = threading.Lock()

        def announce(key: str, law: str = law, state: dict[str, bool] = state,
                     lock: threading.Lock = lock) -> None:  # fmt: skip
            with lock:
                state[key] = True
                if state["announced"] or not (state["late"] and state["compiling"]):
                    return
                state["announced"] = True
            if say is not None:
                say(f"compiling the {law} driver (first use; numba keeps it for later runs) ...")

        compiles = _Compiles(lambda announce=announce: announce("compiling"))
        timer = threading.Timer(NOTICE_AFTER_S, announce, args=("late",))
        timer.daemon = True
        start = time.perf_counter()
        with compiles:
            timer.start()
            try:
                load(law)
            finally:
                timer.cancel()
                timer.join()
        seconds[law] = time.perf_counter() - start
        if state["late"] and say is not None:
            done = "compiled" if compiles.count else "loaded from numba's cache"
            say(f"{law} driver {done} in {seconds[law]:.1f} s")
    return seconds
