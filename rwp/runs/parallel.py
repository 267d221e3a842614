"""Stage 3 of a run, parallel: the planned experiments on worker processes, the signals and
the budgets.

:func:`preflight` checks, before anything is written, that the results folder can be
written and that no experiment exceeds its memory or sample budget (``rwp.runs.budget``);
:func:`run_planned` then runs the experiments that are not current, serially or in ``jobs``
worker processes, each one through :func:`rwp.runs.execute.run_experiment`. SIGTERM acts as
SIGINT (the staging folder is removed, the process ends with 130, or 143 for SIGTERM);
forked workers close the results folder's lock, die with their parent and stop at a signal.
"""

from __future__ import annotations

import concurrent.futures
import contextlib
import multiprocessing
import os
import re
import signal
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rwp import interrupts
from rwp.folder import Folder, FolderError
from rwp.runs import progress as progress_bars
from rwp.runs.compile import laws_needed, prepare
from rwp.runs.execute import (
    Outcome,
    Progress,
    announce,
    current_outcomes,
    optional_module,
    run_experiment,
)
from rwp.runs.executors import (
    Executor,
    SerialExecutor,
    die_with_parent,
    start_method,
    stop_pool,
    usable_cores,
)
from rwp.runs.plan import Planned
from rwp.runs.progress import BarFactory, no_progress
from rwp.runs.provenance import Environment
from rwp.spec.schema import SimulationSpec


def _run_in_worker(
    item: Planned,
    out: Path,
    force: bool,
    executor: Executor | None,
    env: Environment | None = None,
    show_progress: bool | int = False,
) -> Outcome:
    """Worker-process entry point of :func:`_run_parallel` (module level, so picklable).

    An interruption (SIGINT, or SIGTERM from the parent or from the parent's death) unwinds
    the staging folder and then ends the process, rather than taking the next experiment.
    The signal may also arrive between two experiments, where the pool's own code catches
    it; so a worker whose parent is gone, or that was told to stop, ends here instead of
    starting the experiment it was handed.

    ``show_progress``: False for no bars, True for plain lines, an int for tqdm bars on the
    parent's terminal at that line (the worker's slot, so two workers' bars do not overwrite
    each other).
    """
    if _WORKER_STATE.get("stop") or os.getppid() != _WORKER_STATE.get("parent", os.getppid()):
        os._exit(130)
    try:
        if show_progress is False:
            bars: BarFactory = no_progress
        elif show_progress is True:
            bars = progress_bars.bars(terminal=False)
        else:
            bars = progress_bars.bars(terminal=True, position=int(show_progress))
        return run_experiment(item, out, force=force, executor=executor, env=env, bars=bars)
    except KeyboardInterrupt:
        os._exit(130)
    except Exception as exc:
        if interrupts.signal_of(exc) is not None:  # wrapped by a callback of compiled code
            os._exit(130)
        raise


#: Per worker process (set by :func:`_init_worker`): its parent's pid and whether a SIGTERM
#: or SIGINT came; read by :func:`_run_in_worker`. Empty in the main process.
_WORKER_STATE: dict[str, int | bool] = {}


def _worker_interrupt(signum: int, frame: Any) -> None:
    """A worker's SIGTERM/SIGINT handler: remember it, then unwind as SIGINT does
    (:func:`rwp.interrupts.interrupt`)."""
    _WORKER_STATE["stop"] = True
    interrupts.interrupt(signum, frame)


def _init_worker(threads: int, inherited: Sequence[int] = ()) -> None:
    """Set up a worker process of :func:`_run_parallel` to use ``threads`` threads.

    A forked worker first closes ``inherited``, the descriptors of its parent it must not
    keep (the results folder's lock: a worker left behind would otherwise hold it), and is
    killed at once when its parent ends (a compiled call cannot be interrupted, and the
    next run removes the staging folder of a process that is gone: ``rwp.runs.store``).

    The workers already run side by side on the cores, so each one's compiled kernels get
    ``threads`` threads (the cores divided among the workers), and idle OpenMP threads sleep
    instead of spinning (a spinning thread takes the core the other worker needs).
    """
    for fd in inherited:
        with contextlib.suppress(OSError):
            os.close(fd)
    _WORKER_STATE["parent"] = os.getppid()
    signal.signal(signal.SIGTERM, _worker_interrupt)
    signal.signal(signal.SIGINT, _worker_interrupt)
    die_with_parent(signal.SIGKILL)
    os.environ["OMP_WAIT_POLICY"] = "PASSIVE"
    numba = sys.modules.get("numba")
    if numba is not None:  # imported before the fork: its thread count was read already
        # The pool is not launched yet (see start_method); size it as the environment now
        # says, or numba's next configuration reload (at a compilation) refuses the change.
        numba.config.NUMBA_NUM_THREADS = min(threads, numba.config.NUMBA_NUM_THREADS)
        os.environ["NUMBA_NUM_THREADS"] = str(numba.config.NUMBA_NUM_THREADS)
        numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)


#: Seconds assumed for an experiment never run in this folder, by kind (scheduling only).
DEFAULT_COST_S = {"simulation": 0.5, "analysis": 5.0}


def previous_seconds(out: Path, name: str) -> float | None:
    """The ``total:`` seconds of the last run of ``name`` in the results folder ``out``
    (its ``run.log``, a regular file in a folder inside ``out``, neither a link), or None."""
    try:
        text = Folder(out).read_bytes(f"{name}/run.log").decode("utf-8", errors="replace")
    except FolderError:
        return None
    found = re.findall(r"^total: ([0-9.]+) s$", text, flags=re.M)
    return float(found[-1]) if found else None


def expected_seconds(item: Planned, out: Path) -> float:
    """How long ``item`` is expected to take: its last run's time in ``out``, else its
    analysis's declared typical time (``AnalysisDef.typical_s``), else a default by kind."""
    seen = previous_seconds(out, item.name)
    if seen is not None:
        return seen
    if isinstance(item.spec, SimulationSpec):
        return DEFAULT_COST_S["simulation"]
    hint = None
    analyses = optional_module("rwp.analyses")
    if analyses is not None:
        with contextlib.suppress(KeyError, AttributeError):  # unknown: refused elsewhere
            hint = analyses.get(item.spec.analysis).typical_s
    return float(hint) if hint is not None else DEFAULT_COST_S["analysis"]


def _priority(planned: Sequence[Planned], cost: Mapping[str, float]) -> list[Planned]:
    """The submission order of :func:`_run_parallel`: the longest path to the end first.

    An experiment's rank is its expected time (``cost``) plus the largest rank among the
    experiments that depend on it (its critical path); higher ranks are submitted first,
    ties in plan order. So the chain that ends in the longest experiment starts at once
    and the short independent ones fill the other worker.
    """
    dependents: dict[str, list[str]] = {item.name: [] for item in planned}
    for item in planned:
        for d in item.dependencies():
            if d in dependents:
                dependents[d].append(item.name)
    rank: dict[str, float] = {}
    for item in reversed(planned):  # plan order is dependency order: dependents come later
        below = [rank[d] for d in dependents[item.name] if d in rank]
        rank[item.name] = cost.get(item.name, 0.0) + max(below, default=0.0)
    order = sorted(enumerate(planned), key=lambda pair: (-rank[pair[1].name], pair[0]))
    return [item for _, item in order]


@dataclass(frozen=True)
class RunSettings:
    """How :func:`run_planned` runs experiments: ``force`` (re-run current ones too), the
    ``executor`` within an experiment, ``progress`` lines, ``jobs`` worker processes, the
    provenance ``env``, descriptors a forked worker closes (``inherited``) and ``bars``."""

    force: bool = False
    executor: Executor | None = None
    progress: Progress | None = None
    jobs: int = 1
    env: Environment | None = None
    inherited: Sequence[int] = ()
    bars: BarFactory | None = None


def _run_parallel(
    planned: list[Planned], out: Path, how: RunSettings, done: Mapping[str, Outcome]
) -> list[Outcome]:
    """Run independent experiments in ``jobs`` processes, each after its dependencies.

    Every experiment is computed exactly as in a serial run (same code, same chunks), in a
    worker process (:func:`start_method`), so the results do not depend on ``jobs``.
    Ready experiments are submitted in :func:`_priority` order, one per free worker.

    Progress: a line ``started <name> (<k> running)`` when an experiment starts, and
    ``[i/n] <name>: <status> (...)`` when it ends, ``i`` counting the experiments finished
    (the current ones first), so the numbers of the completion lines always go up. On a
    terminal each worker draws its bars on a line of its own (its slot).
    ``done``: outcomes already known (experiments found current), not run again.
    ``inherited``: descriptors a forked worker closes (:func:`_init_worker`).
    """
    progress, bars = how.progress, how.bars
    done = dict(done)
    todo = [item for item in planned if item.name not in done]
    names = {item.name for item in todo}
    order = _priority(todo, {item.name: expected_seconds(item, out) for item in todo})
    waiting = {item.name: {d for d in item.dependencies() if d in names} for item in todo}
    by_name = {item.name: item for item in todo}
    slot: dict[str, int] = {}
    n = len(planned)
    terminal = bars is not None and progress_bars.is_terminal(sys.stderr)
    method = start_method()
    if method == "fork":
        _preload()
    context = multiprocessing.get_context(method)
    threads = max(1, usable_cores() // how.jobs)
    with concurrent.futures.ProcessPoolExecutor(
        max_workers=how.jobs,
        mp_context=context,
        initializer=_init_worker,
        initargs=(threads, tuple(how.inherited) if method == "fork" else ()),
    ) as pool:
        running: dict[concurrent.futures.Future[Outcome], str] = {}

        def submit_ready() -> None:
            # Only as many as there are workers: the pool's own queue is first come, first
            # served, so an experiment that becomes ready later would wait behind all the
            # ones submitted before it, whatever its rank.
            for item in order:
                name = item.name
                if len(running) >= how.jobs:
                    break
                if name in done or name in running.values() or waiting[name] - set(done):
                    continue
                taken = {slot[r] for r in running.values()}
                slot[name] = min(set(range(how.jobs)) - taken)
                if progress is not None:
                    progress(f"started {name} ({len(running) + 1} running)")
                show: bool | int = slot[name] if terminal else bars is not None
                future = pool.submit(
                    _run_in_worker, by_name[name], out, how.force, how.executor, how.env, show
                )  # fmt: skip
                running[future] = name

        submit_ready()
        try:
            while running:
                finished, _ = concurrent.futures.wait(
                    running, return_when=concurrent.futures.FIRST_COMPLETED
                )
                for future in finished:
                    name = running.pop(future)
                    done[name] = future.result()
                    announce(progress, len(done), n, done[name])  # numbered as they end
                submit_ready()
        except BaseException:
            for future in running:
                future.cancel()
            stop_pool(pool)  # each worker cleans its staging folder and exits
            raise
    return [done[item.name] for item in planned]


#: Modules an experiment's run imports (simulation, tables, figures, the analyses' own
#: dependencies): imported once before the workers are forked, so that each forked worker
#: inherits them instead of importing them again. Only speed depends on this list.
WORKER_MODULES = (
    "pandas",
    "matplotlib.pyplot",
    "control",  # the LQR gains of the baselines
    "rwp.runs.streaming",
    "rwp.runs.tables",
    "rwp.report.figures",
    "rwp.analyses",
)


def _preload(modules: Sequence[str] = WORKER_MODULES) -> None:
    """Import ``modules`` (those that are installed) in this process before it forks."""
    for name in modules:
        optional_module(name)


#: A signal that unwinds the command (:class:`rwp.interrupts.Interrupted`).
Interrupted = interrupts.Interrupted


def sigterm_as_interrupt() -> contextlib.AbstractContextManager[None]:
    """Within: SIGTERM, like SIGINT, unwinds (:func:`rwp.interrupts.handled`; main thread
    only; elsewhere unchanged)."""
    return interrupts.handled()


def run_planned(planned: list[Planned], out: Path, how: RunSettings) -> list[Outcome]:
    """Run the experiments of ``planned`` that are not current (all where ``force``).

    The current ones are found first (:func:`rwp.runs.execute.current_outcomes`); the others
    run in plan order, or in ``jobs`` worker processes (:func:`_run_parallel`; with the
    serial executor only: a Dask executor parallelises within an experiment).
    """
    force, executor, progress, env = how.force, how.executor, how.progress, how.env
    done = {} if force else current_outcomes(planned, out, env)
    n = len(planned)
    for i, item in enumerate((item for item in planned if item.name in done), 1):
        announce(progress, i, n, done[item.name])
    todo = [item for item in planned if item.name not in done]
    if todo:  # compiled here once, before any worker is forked (a line per law compiled)
        prepare(laws_needed(todo), progress)
    serial = isinstance(executor or SerialExecutor(), SerialExecutor)
    if todo and how.jobs > 1 and len(planned) > 1 and serial:
        return _run_parallel(planned, out, how, done)
    for i, item in enumerate(todo, len(done) + 1):
        if progress is not None:
            progress(f"[{i}/{n}] {item.name} ...")
        done[item.name] = run_experiment(
            item,
            out,
            force=force,
            executor=executor,
            progress=progress,
            env=env,
            bars=how.bars or no_progress,
        )
        announce(progress, i, n, done[item.name])
    return [done[item.name] for item in planned]
