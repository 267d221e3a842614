"""Command-line interface: ``rwp`` / ``python -m rwp``.

``rwp run SPEC...``     run experiment specs into ``<out>/<spec stem>/``
``rwp reproduce``       run every committed spec, check the claims, write the report
``rwp check``           evaluate the published claims into ``<out>/claims.csv``
``rwp report``          write ``<out>/REPORT.md`` and ``<out>/report.html``
``rwp schema``          print the JSON Schema of a spec file
``rwp warm``            compile the numba kernels into their on-disk cache (run at install)
``rwp version``         print the package version

Bad input (a spec, claims or results file that cannot be used) prints one line on stderr
and exits with status 2, writing nothing for the experiment concerned.
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import yaml

EXIT_BAD_INPUT = 2
EXIT_INTERRUPTED = 130
#: Files of the experiments folder that are data for the claims check, not experiment specs.
NOT_SPECS = frozenset({"claims.yaml", "deviations.yaml"})
#: A YAML file whose top level has one of these keys is not an experiment spec.
NOT_SPEC_KEYS = frozenset({"claims", "deviations"})


def default_jobs() -> int:
    """Worker processes for independent experiments: the usable cores, at most 2."""
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        cores = os.cpu_count() or 1
    return max(1, min(2, cores))


def _progress(message: str) -> None:
    print(f"rwp: {message}", file=sys.stderr, flush=True)


def _bad_input_errors() -> tuple[type[BaseException], ...]:
    """Exception types meaning "bad input" (exit 2), from whichever modules are present."""
    from rwp.runs.runner import RunError
    from rwp.spec.load import SpecError

    found: list[type[BaseException]] = [SpecError, RunError]
    for module, name in (
        ("rwp.claims", "ClaimsError"),
        ("rwp.report.results", "ReportInputError"),
    ):
        try:
            found.append(getattr(importlib.import_module(module), name))
        except (ImportError, AttributeError):
            continue
    return tuple(found)


def experiment_specs(experiments_dir: Path) -> list[Path]:
    """The experiment specs of a folder: ``*.yaml`` except the claims and deviations data.

    A file is left out by name (:data:`NOT_SPECS`) or by content (a top-level ``claims``
    or ``deviations`` key); a file that does not parse stays in, so its error is reported.
    """
    specs = []
    for path in sorted(Path(experiments_dir).glob("*.yaml")):
        if path.name in NOT_SPECS:
            continue
        try:
            data = yaml.safe_load(path.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, yaml.YAMLError):
            data = None
        if isinstance(data, dict) and NOT_SPEC_KEYS & set(data):
            continue
        specs.append(path)
    return specs


def _executor(args: argparse.Namespace):
    from rwp.runs.executors import make_executor

    return make_executor(args.executor, args.scheduler)


def _run(specs: Sequence[Path], args: argparse.Namespace) -> None:
    from rwp.runs.runner import run_specs

    start = time.perf_counter()
    outcomes = run_specs(
        specs,
        args.out,
        force=args.force,
        executor=_executor(args),
        progress=_progress,
        jobs=args.jobs,
    )
    ran = sum(o.status == "ran" for o in outcomes)
    _progress(
        f"{ran} experiment(s) run, {len(outcomes) - ran} current and kept, "
        f"in {time.perf_counter() - start:.1f} s; results in {args.out}/"
    )


def claims_summary(claims: Any) -> str:
    """Counts of verdicts per setup, and in total, of a claims table."""
    lines = ["claims summary (verdicts per setup):"]
    table = claims.groupby(["setup", "verdict"]).size().unstack(fill_value=0)
    for setup, row in table.iterrows():
        counts = ", ".join(f"{int(row[v])} {v}" for v in table.columns if row[v])
        lines.append(f"  {setup}: {counts}")
    totals = claims["verdict"].value_counts()
    lines.append("  total: " + ", ".join(f"{int(n)} {v}" for v, n in totals.items()))
    return "\n".join(lines)


def _check(args: argparse.Namespace, *, optional: bool = False) -> Any | None:
    """Run the claims check; the claims table, or None where it could not run."""
    if optional and not (Path(args.experiments) / "claims.yaml").is_file():
        _progress(f"{args.experiments}/claims.yaml not found; claims check skipped")
        return None
    try:
        from rwp import claims
    except ModuleNotFoundError as exc:
        if exc.name not in ("rwp.claims",):
            raise
        _progress("claims check not available (rwp.claims is not installed); skipped")
        return None
    start = time.perf_counter()
    table = claims.check(args.out, args.experiments)
    _progress(f"claims checked in {time.perf_counter() - start:.1f} s: {args.out}/claims.csv")
    if getattr(args, "write_golden", None):
        claims.write_golden(table, args.write_golden)
        _progress(f"golden file written: {args.write_golden}")
    return table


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


def _report(args: argparse.Namespace, pending: Any | None = None) -> bool:
    """Write the report; ``pending``: its side-by-side figures, started earlier."""
    render = _render_module()
    if render is None:
        return False
    start = time.perf_counter()
    rendered = pending.result() if pending is not None else None
    formats = ("png", "svg") if getattr(args, "svg", False) else ("png",)
    written = render.render_report(
        Path(args.out), Path(args.experiments), rendered=rendered, formats=formats
    )
    names = ", ".join(str(p) for p in written)
    _progress(f"report written in {time.perf_counter() - start:.1f} s: {names}")
    return True


def cmd_run(args: argparse.Namespace) -> int:
    _run([Path(p) for p in args.specs], args)
    return 0


def cmd_reproduce(args: argparse.Namespace) -> int:
    specs = experiment_specs(Path(args.experiments))
    if not specs:
        print(f"rwp: {args.experiments}: no experiment specs found", file=sys.stderr)
        return EXIT_BAD_INPUT
    _run(specs, args)  # every spec is validated before anything runs
    render = _render_module()
    # The report's side-by-side figures render in worker processes during the claims check.
    pending = (
        render.start_comparisons(
            Path(args.out),
            args.jobs,
            Path(args.experiments),
            ("png", "svg") if args.svg else ("png",),
        )
        if render
        else None
    )
    try:
        table = _check(args, optional=True)  # before the report, which shows claims.csv
        if render is not None:
            _report(args, pending)
    finally:
        if pending is not None:
            pending.close()
    if table is None:
        _progress("no claims summary: the claims check did not run")
    else:
        print(claims_summary(table))
    return 0


def cmd_check(args: argparse.Namespace) -> int:
    table = _check(args)
    if table is None:
        return EXIT_BAD_INPUT
    print(claims_summary(table))
    return 0


def cmd_report(args: argparse.Namespace) -> int:
    return 0 if _report(args) else EXIT_BAD_INPUT


def cmd_schema(args: argparse.Namespace) -> int:
    from rwp.spec.schema import json_schema

    print(json.dumps(json_schema(), indent=2))
    return 0


def cmd_warm(args: argparse.Namespace) -> int:
    from rwp import fast

    start = time.perf_counter()
    if fast.warm():
        _progress(f"compiled kernels ready in {time.perf_counter() - start:.1f} s (cached)")
    else:
        _progress("numba is not installed: the numpy simulators are used; nothing to compile")
    return 0


def cmd_version(args: argparse.Namespace) -> int:
    from rwp import __version__

    print(__version__)
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="rwp",
        description="Replication of discrete-time inverse optimal control for a reaction "
        "wheel pendulum (Montoya, Gil-Gonzalez, Serra 2020).",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    def common(p: argparse.ArgumentParser, *, experiments: bool = True) -> None:
        p.add_argument("--out", default="results", help="results folder (default: results)")
        if experiments:
            p.add_argument(
                "--experiments",
                default="experiments",
                help="folder of the specs and claims (default: experiments)",
            )

    def running(p: argparse.ArgumentParser) -> None:
        p.add_argument("--force", action="store_true", help="re-run even if results are current")
        p.add_argument("--executor", choices=("serial", "dask"), default="serial")
        p.add_argument(
            "--scheduler",
            default=None,
            metavar="ADDR",
            help="Dask scheduler address (default: a local cluster)",
        )
        p.add_argument(
            "--jobs",
            type=int,
            default=default_jobs(),
            metavar="N",
            help=f"experiments run at once in worker processes (default: {default_jobs()}, "
            "the usable cores up to 2)",
        )

    commands: dict[str, tuple[Callable[[argparse.Namespace], int], str]] = {
        "run": (cmd_run, "run experiment specs"),
        "reproduce": (cmd_reproduce, "run every spec, check the claims, write the report"),
        "check": (cmd_check, "evaluate the published claims"),
        "report": (cmd_report, "write the Markdown and HTML report"),
        "schema": (cmd_schema, "print the JSON Schema of a spec"),
        "warm": (cmd_warm, "compile the numba kernels into their on-disk cache"),
        "version": (cmd_version, "print the version"),
    }
    parsers = {}
    for name, (func, help_text) in commands.items():
        parsers[name] = sub.add_parser(name, help=help_text, description=help_text)
        parsers[name].set_defaults(func=func)
    parsers["run"].add_argument("specs", nargs="+", metavar="SPEC", help="spec files (YAML)")
    common(parsers["run"], experiments=False)
    running(parsers["run"])
    common(parsers["reproduce"])
    running(parsers["reproduce"])
    common(parsers["check"])
    parsers["check"].add_argument(
        "--write-golden", default=None, metavar="FILE", help="also write the claims table to FILE"
    )
    common(parsers["report"])
    for name in ("reproduce", "report"):
        parsers[name].add_argument(
            "--svg", action="store_true", help="also write the report's figures as SVG"
        )
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    errors = _bad_input_errors()
    try:
        return args.func(args)
    except errors as exc:
        print(" ".join(str(exc).split()), file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print(
            "rwp: interrupted; results written before kept, the current one left as it was",
            file=sys.stderr,
        )
        return EXIT_INTERRUPTED


if __name__ == "__main__":
    sys.exit(main())
