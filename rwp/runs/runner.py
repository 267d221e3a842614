"""Run experiment specs into ``<out>/<spec stem>/``: the entry of the run stages.

A run goes through the stages once each, in this order, and none of them calls back:

1. :mod:`rwp.runs.plan`: the specs are loaded and ordered by dependency (a bad spec stops
   everything before anything is written);
2. :mod:`rwp.runs.budget`: the results folder, the folders to be replaced, the memory and
   sample budgets are checked, still before anything is written;
3. :mod:`rwp.runs.parallel`: under the results folder's lock, the experiments that are not
   current run, serially or in worker processes;
4. :mod:`rwp.runs.execute`: one experiment is built in a staging folder and swapped in by
   :mod:`rwp.runs.store`, with its manifest and provenance.

The names other modules import from here (``run_specs``, ``plan``, ``RunError``,
``expected_provenance``, ``start_method``, ``reference_available``) are re-exported from
their stages.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path

from rwp.runs import store
from rwp.runs.budget import (  # noqa: F401 - re-exported
    BASE_BYTES,
    BYTES_PER_REFERENCE_SAMPLE,
    BYTES_PER_RUN,
    BYTES_PER_TRAJECTORY_SAMPLE,
    SAMPLE_BUDGET,
    memory_estimate,
    preflight,
    sample_estimate,
)
from rwp.runs.execute import (  # noqa: F401 - re-exported
    FIGURE_MAX_RUNS,
    RESERVED,
    Outcome,
    Progress,
    current_outcomes,
    reference_available,
    run_experiment,
    save_figures,
    write_error,
)
from rwp.runs.executors import Executor
from rwp.runs.parallel import (  # noqa: F401
    RunSettings,
    run_planned,
    sigterm_as_interrupt,
    start_method,
)
from rwp.runs.plan import (  # noqa: F401 - re-exported
    Planned,
    RunError,
    Spec,
    dependency_inputs,
    expected_provenance,
    plan,
    reconstructed_overrides,
    reconstructed_table,
    with_formats,
)
from rwp.runs.progress import BarFactory
from rwp.runs.provenance import Environment, environment
from rwp.runs.replication_guard import refuse_replacing


def run_specs(
    paths: Sequence[Path | str],
    out: Path | str = "results",
    *,
    force: bool = False,
    executor: Executor | None = None,
    progress: Progress | None = None,
    jobs: int = 1,
    memory_budget: int | None = None,
    sample_budget: int | None = None,
    env: Environment | None = None,
    bars: BarFactory | None = None,
    validated: Callable[[], None] | None = None,
    protect: Path | str | None = None,
    formats: Sequence[str] = (),
) -> list[Outcome]:
    """Plan and run specs in dependency order (module docs).

    Every spec is loaded (:func:`rwp.runs.plan.plan`) and every output checked
    (:func:`rwp.runs.budget.preflight`) before anything is written; the results folder is
    then locked (:class:`rwp.runs.store.OutputLock`) while experiments are written, and
    SIGTERM acts as SIGINT. Unless forced, the experiments whose results are current are
    kept (:func:`rwp.runs.execute.current_outcomes`); only the others are run. ``jobs > 1``
    runs independent experiments in that many worker processes (with the default serial
    executor only; a Dask executor parallelises within an experiment); they end when this
    process does. ``env``: the run's code hash, git state and package versions
    (:func:`rwp.runs.provenance.environment`, taken here if not given); ``bars``: the
    progress bars of long steps (:func:`rwp.runs.progress.bars`; None: none);
    ``validated``: called once every spec and output is checked, before anything is written.
    ``protect``: an experiments folder whose replication's results a user's spec of the same
    name must not replace (:func:`rwp.runs.replication_guard.refuse_replacing`; ``rwp run``).
    ``validated``: called once every spec and output is checked, before anything is written;
    ``formats``: figure formats written besides those each spec's ``outputs`` lists (the
    command line's ``--formats``; part of the validated spec, so of the cache key).
    """
    planned = [with_formats(item, formats) for item in plan(paths)]
    out = Path(out)
    if protect is not None:
        refuse_replacing(planned, out, Path(protect))
    preflight(planned, out, memory_budget, sample_budget)
    if validated is not None:
        validated()
    env = env if env is not None else environment()
    try:
        with sigterm_as_interrupt(), store.OutputLock(out) as lock:
            how = RunSettings(force, executor, progress, jobs, env, lock.descriptors(), bars)
            return run_planned(planned, out, how)
    except OSError as exc:
        raise write_error(out, exc) from None
