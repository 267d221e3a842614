"""The bodies of the ``rwp`` commands (``rwp.cli`` parses the arguments and is the error
boundary): run, reproduce, check, report, laws, schema, warm, version.

Each ``cmd_*`` takes the parsed arguments and returns the exit status; the messages go to
stderr through :func:`say` (one line each, prefixed ``rwp:``).
"""

from __future__ import annotations

import argparse
import difflib
import json
import os
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

EXIT_OK = 0
EXIT_FAILED = 1
EXIT_BAD_INPUT = 2
EXIT_INTERRUPTED = 130
CHECK_EXIT_CODES = """exit status:
  0  every claim x setup as expected, every replication experiment current
  1  a verdict flipped, a measured value left its tolerance, a published value changed,
     a row appeared or went, or an experiment is stale (spec, code, inputs or packages
     changed since it was computed) or missing; one line per row says which
  2  the check could not run: --out not found (nothing is created), no expected file,
     a malformed spec, claims, manifest or expected file"""


def default_jobs() -> int:
    """Worker processes for independent experiments: the usable cores, at most 2."""
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        cores = os.cpu_count() or 1
    return max(1, min(2, cores))


def say(message: str) -> None:
    """One progress or notice line on stderr (control characters replaced)."""
    text = "".join(c if c.isprintable() else "?" for c in message)
    print(f"rwp: {text}", file=sys.stderr, flush=True)


_progress = say


def _executor(args: argparse.Namespace):
    from rwp.runs.executors import make_executor

    return make_executor(args.executor, args.scheduler)


def _run(
    specs: Sequence[Path],
    args: argparse.Namespace,
    env: Any | None = None,
    announce: Callable[[], None] | None = None,
) -> list[Any]:
    """Run ``specs`` as ``rwp run`` does; ``announce``: called once they are validated,
    before anything is written."""
    from rwp.runs.progress import bars
    from rwp.runs.runner import run_specs

    start = time.perf_counter()
    budget = args.memory_budget
    outcomes = run_specs(
        specs,
        args.out,
        force=args.force,
        executor=_executor(args),
        progress=_progress,
        jobs=args.jobs,
        memory_budget=None if budget is None else int(budget * 2**30),
        sample_budget=getattr(args, "sample_budget", None),
        env=env,
        bars=bars(),
        validated=announce,
        protect=getattr(args, "protect", None),
        formats=_formats(args),
    )
    ran = sum(o.status == "ran" for o in outcomes)
    _progress(
        f"{ran} experiment(s) run, {len(outcomes) - ran} current and kept, "
        f"in {time.perf_counter() - start:.1f} s; results in {args.out}/"
    )
    return outcomes


def print_metrics_tables(outcomes: Sequence[Any], max_rows: int = 20) -> None:
    """The compact metrics table (settling, overshoot, fell) of each simulation run."""
    from rwp.explore import format_table, metrics_table, read_metrics

    for outcome in outcomes:
        metrics = read_metrics(outcome.folder)
        if metrics is None:
            continue
        print(f"{outcome.name} ({outcome.folder}/):")
        print(format_table(metrics_table(metrics), max_rows=max_rows))


def claims_summary(claims: Any) -> str:
    """Counts of verdicts per setup, and in total, of a claims table (claims beyond the
    paper counted apart: :func:`rwp.claims.summary.claims_summary`)."""
    from rwp.claims.summary import claims_summary as summary

    return summary(claims)


def _check(
    args: argparse.Namespace,
    *,
    optional: bool = False,
    key: Any | None = None,
    digest: str | None = None,
) -> str | None:
    """Run the claims check, unless its files are current (:mod:`rwp.runs.derived`: same
    inputs, outputs unchanged); its summary (:func:`claims_summary`), or None where it
    could not run. ``key``: :func:`rwp.runs.derived.environment_key` and ``digest``:
    :func:`rwp.runs.derived.claims_digest`, if taken already."""
    experiments, out = Path(args.experiments), Path(args.out)
    if optional and not (experiments / "claims.yaml").is_file():
        _progress(f"{args.experiments}/claims.yaml not found; claims check skipped")
        return None
    from rwp.runs import derived

    start = time.perf_counter()
    key = key if key is not None else derived.environment_key()
    if digest is None:
        digest = derived.claims_digest(out, experiments, env=key)
    record = derived.current_record(out, derived.CLAIMS_RECORD, digest)
    if record is not None and isinstance(record.get("summary"), str):
        _progress(f"claims current (inputs unchanged), kept: {args.out}/claims.csv")
        return record["summary"]
    from rwp.claims.deviations import MEASURED_FILE
    from rwp.claims.gate import evaluate_replication

    table = evaluate_replication(out, experiments, write=True)
    summary = claims_summary(table)
    outputs = [name for name in ("claims.csv", MEASURED_FILE) if (out / name).is_file()]
    derived.write_record(
        out,
        derived.CLAIMS_RECORD,
        digest,
        outputs,
        summary=summary,
        claims_files=derived.claims_files_digest(experiments, env=key),
    )
    _progress(f"claims checked in {time.perf_counter() - start:.1f} s: {args.out}/claims.csv")
    return summary


def _render_module() -> Any | None:
    """``rwp.report.render``, or None (with a note) where it is not installed."""
    try:
        from rwp.report import render
    except ModuleNotFoundError as exc:
        if exc.name not in ("rwp.report", "rwp.report.render"):
            raise
        _progress("report not available (rwp.report.render is not installed); skipped")
        return None
    return render


def parse_formats(text: str) -> tuple[str, ...]:
    """``--formats``: comma-separated figure formats (``rwp.spec.schema.FIGURE_FORMATS``),
    PNG always among them; an unknown one is refused with the known ones and a hint."""
    from rwp.registry import did_you_mean as hint
    from rwp.spec.schema import FIGURE_FORMATS, figure_formats

    asked = [f.strip().lower() for f in text.split(",") if f.strip()]
    for fmt in asked:
        if fmt not in FIGURE_FORMATS:
            raise argparse.ArgumentTypeError(
                f"unknown figure format {fmt!r}{hint(fmt, FIGURE_FORMATS)}; "
                f"known: {', '.join(FIGURE_FORMATS)}"
            )
    if not asked:
        raise argparse.ArgumentTypeError(f"no format given; known: {', '.join(FIGURE_FORMATS)}")
    return figure_formats(asked)


def _formats(args: argparse.Namespace) -> tuple[str, ...]:
    """The figure formats asked for on the command line (``--formats``, ``--svg``)."""
    from rwp.spec.schema import figure_formats

    return figure_formats(getattr(args, "formats", None) or (),
                          ["svg"] if getattr(args, "svg", False) else [])  # fmt: skip


def _report_current(args: argparse.Namespace, key: Any | None = None) -> bool:
    """Whether the report's files are current (:mod:`rwp.runs.derived`)."""
    from rwp.replication import listed_names
    from rwp.runs import derived

    out, experiments = Path(args.out), Path(args.experiments)
    names = listed_names(experiments)
    digest = derived.report_digest(out, experiments, formats=_formats(args), names=names, env=key)
    record = derived.current_record(out, derived.REPORT_RECORD, digest, derived.REPORT_FOLDERS)
    return record is not None


def _report(
    args: argparse.Namespace,
    pending: Any | None = None,
    key: Any | None = None,
    current: bool | None = None,
) -> bool:
    """Write the report, unless its files are current; ``pending``: its side-by-side
    figures, started earlier; ``key``: :func:`rwp.runs.derived.environment_key`;
    ``current``: :func:`_report_current`, if found already."""
    if args.out is None:
        args.out = "results"
    if current if current is not None else _report_current(args, key):
        _progress(f"report current (inputs unchanged), kept: {args.out}/")
        return True
    render = _render_module()
    if render is None:
        return False
    start = time.perf_counter()
    rendered = pending.result() if pending is not None else None
    written = render.render_report(
        Path(args.out), Path(args.experiments), rendered=rendered, formats=_formats(args), env=key
    )
    names = ", ".join(str(p) for p in written)
    _progress(f"report written in {time.perf_counter() - start:.1f} s: {names}")
    return True


def did_you_mean(name: str, known: Sequence[str]) -> str:
    """``"; did you mean X?"`` for the closest of ``known`` to ``name`` (difflib), or ""."""
    close = difflib.get_close_matches(name, list(known), n=1, cutoff=0.6)
    return f"; did you mean {close[0]!r}?" if close else ""


def _ignored_by_git(folder: str) -> bool | None:
    """Whether git ignores ``folder`` here: True or False inside a git checkout, None
    outside one (or without git)."""
    try:
        done = subprocess.run(
            ["git", "check-ignore", "-q", "--", f"{folder}/"],
            capture_output=True,
            timeout=10,
            check=False,
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return {0: True, 1: False}.get(done.returncode)


def scratch_note(out: str) -> str:
    """Where ``rwp run`` writes a user's own spec, said as it is: git-ignored only where
    git ignores that folder."""
    ignored = _ignored_by_git(out)
    how = {True: "git-ignored", False: "not git-ignored here", None: "a folder of your own runs"}
    return (
        f"not a replication spec (experiments/replication.yaml): writing to {out}/ "
        f"({how[ignored]}; --out to choose)"
    )


def cmd_run(args: argparse.Namespace) -> int:
    from rwp.replication import default_out

    specs = [Path(p) for p in args.specs]
    if not args.replace_replication:  # a user's spec never replaces the replication's results
        args.protect = "experiments"
    announce = None
    if args.out is None:
        args.out = str(default_out(specs))
        if args.out != "results":
            out = args.out
            announce = lambda: say(scratch_note(out))  # noqa: E731 - after validation
    print_metrics_tables(_run(specs, args, announce=announce))
    return 0


def _validate_claims_inputs(experiments: Path, out: Path, key: Any) -> None:
    """Load ``claims.yaml`` and ``deviations.yaml`` (where present) before anything runs, so a
    bad one stops ``reproduce`` before the first result is written; not where the claims
    check's record in ``out`` shows that these same files loaded with this same code."""
    from rwp.runs import derived

    record = derived.read_record(out, derived.CLAIMS_RECORD)
    if record is not None and record.get("claims_files") == derived.claims_files_digest(
        experiments, env=key
    ):
        return
    try:
        from rwp.claims import load_claims
        from rwp.claims.deviations import load_deviations
    except ModuleNotFoundError:  # pragma: no cover - without the claims package
        return
    if (experiments / "claims.yaml").is_file():
        load_claims(experiments / "claims.yaml")
    if (experiments / "deviations.yaml").is_file():
        load_deviations(experiments / "deviations.yaml")


def cmd_reproduce(args: argparse.Namespace) -> int:
    """Run the replication's experiments, the claims check and the report; each stage keeps
    its files where their inputs are unchanged (the experiments: ``rwp.runs.cache``; the
    claims and the report: ``rwp.runs.derived``), so a second call imports and draws
    nothing it does not need."""
    from rwp.replication import MANIFEST, listed_names, split_specs
    from rwp.runs import derived
    from rwp.runs.provenance import environment

    experiments, out = Path(args.experiments), Path(args.out)
    specs, others = split_specs(experiments)
    if not specs:
        print(f"rwp: {args.experiments}: no experiment specs found", file=sys.stderr)
        return EXIT_BAD_INPUT
    env = environment()  # once for every experiment, the claims and the report
    key = derived.environment_key(env)
    _validate_claims_inputs(experiments, out, key)
    for path in others:
        _progress(f"{path}: not listed in {MANIFEST}, not part of the replication; not run")
    _run(specs, args, env)  # every spec is validated before anything runs
    _note_other_folders(out, [p.stem for p in specs])
    pending, report, current = None, True, None
    digest = derived.claims_digest(out, experiments, env=key)
    if (experiments / "claims.yaml").is_file() and derived.current_record(
        out, derived.CLAIMS_RECORD, digest
    ):  # the report's inputs are final: see whether it is current too
        current = _report_current(args, key)
    if not current:
        render = _render_module()
        report = render is not None
        # The report's side-by-side figures render in worker processes during the check.
        if render is not None:
            pending = render.start_comparisons(
                out, args.jobs, experiments, _formats(args), names=listed_names(experiments)
            )
    try:
        summary = _check(args, optional=True, key=key, digest=digest)  # claims.csv first
        if report:
            _report(args, pending, key, current)
    finally:
        if pending is not None:
            pending.close()
    if summary is None:
        _progress("no claims summary: the claims check did not run")
    else:
        print(summary)
    return 0


def _note_other_folders(out: Path, names: Sequence[str]) -> None:
    from rwp.replication import MANIFEST, other_folders

    for folder in other_folders(out, names):
        _progress(f"{folder}/: not in {MANIFEST}; left out of the report and the claims check")


def cmd_check(args: argparse.Namespace) -> int:
    """The claims gate (:mod:`rwp.claims.gate`): reasons, then the summary, printed last."""
    from rwp.claims.gate import default_expected, run_gate, write_junit

    expected = Path(args.expected) if args.expected else default_expected(args.experiments)
    start = time.perf_counter()
    outcome = run_gate(args.out, args.experiments, expected, update_expected=args.update_expected)
    _note_other_folders(Path(args.out), [e.name for e in outcome.experiments])
    _progress(f"claims checked in {time.perf_counter() - start:.1f} s (compared in memory)")
    if args.update_expected:
        if outcome.updated:
            _progress(f"expected file written: {expected}")
        else:
            _progress(f"expected file NOT written ({expected}): results are stale or missing")
    for line in outcome.lines():
        print(line)
    if args.junit_xml:
        write_junit(outcome, args.junit_xml)
        _progress(f"JUnit report written: {args.junit_xml}")
    print(claims_summary(outcome.table))
    print(outcome.summary())
    if args.update_expected and not outcome.updated:
        return EXIT_FAILED
    return outcome.exit_code


def cmd_report(args: argparse.Namespace) -> int:
    if args.target is None:
        return 0 if _report(args) else EXIT_BAD_INPUT
    from rwp.report.single import render_single

    if _formats(args) != ("png",):
        _progress("one experiment's figures are written in the formats of its run "
                  "(rwp run --formats ...); --formats here applies to the replication report")
    target = Path(args.target)
    out = Path(args.out) if args.out else None
    if target.is_dir():  # a results folder: --out is where its report goes
        written = render_single(target, report_dir=out)
    else:  # a spec: --out is the folder it was run into; the report goes beside its folder
        written = render_single(target, out)
    _progress("report written: " + ", ".join(str(p) for p in written))
    return 0


def cmd_laws(args: argparse.Namespace) -> int:
    """Each registered law: name, equation, description, parameters (default, unit), options."""
    from rwp import controllers

    for name in controllers.names():
        law = controllers.get(name)
        units = getattr(law, "units", {}) or {}
        print(f"{name}: {law.equation or '(not in the paper)'}  {law.description}".rstrip())
        for param, default in law.defaults.items():
            unit = units.get(param, "")
            print(f"    {param} = {default:g}" + (f"  [{unit}]" if unit else ""))
        for option, allowed in law.options.items():
            print(f"    {option}: {' | '.join(allowed)} (default {allowed[0]})")
    return 0


def cmd_schema(args: argparse.Namespace) -> int:
    from rwp.spec.json_schema import spec_json_schema

    print(json.dumps(spec_json_schema(), indent=2))
    return 0


def cmd_resolve(args: argparse.Namespace) -> int:
    """Print the merged spec of ``args.spec`` (extends applied) as YAML or JSON."""
    from rwp.spec.load import load_merged
    from rwp.spec.resolve import dump_resolved, resolve_spec
    from rwp.spec.yaml11 import warn_yaml11_strings

    data, chain = resolve_spec(args.spec, check=not args.unchecked)
    warn_yaml11_strings(args.spec, load_merged(args.spec)[1])
    sys.stdout.write(dump_resolved(data, args.spec, chain, "json" if args.json else "yaml"))
    return 0


def cmd_warm(args: argparse.Namespace) -> int:
    from rwp.sim.warm import warm

    start = time.perf_counter()
    if warm():
        _progress(f"compiled kernels ready in {time.perf_counter() - start:.1f} s (cached)")
    else:
        _progress("numba is not installed: the numpy simulators are used; nothing to compile")
    return 0


def cmd_version(args: argparse.Namespace) -> int:
    from rwp import __version__

    print(__version__)
    return 0
