"""Command-line interface: ``rwp`` / ``python -m rwp``.

``rwp run SPEC...``     run experiment specs into ``<out>/<spec stem>/`` (``results/`` for
                        the replication's specs, ``runs/`` for a spec of your own)
``rwp reproduce``       run the replication (``experiments/replication.yaml``), check the
                        claims, write the report
``rwp check``           the claims gate: verdicts against the expected file (exit 0/1/2)
``rwp report [SPEC]``   write the replication report, or a small one for one experiment
``rwp laws``            list the control laws, their parameters with units and equations
``rwp schema``          print the JSON Schema of a spec file
``rwp resolve SPEC``    print a spec merged with what it ``extends`` (YAML, or ``--json``)
``rwp warm``            compile the numba kernels into their on-disk cache (run at install)
``rwp version``         print the package version (also ``rwp --version``)

Bad input (a spec, claims or results file that cannot be used) prints one line on stderr
and exits with status 2, writing nothing for the experiment concerned.
"""

from __future__ import annotations

import argparse
import contextlib
import errno
import os
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from rwp import interrupts
from rwp.commands import (  # noqa: F401 - claims_summary, experiment_specs re-exported
    CHECK_EXIT_CODES,
    EXIT_BAD_INPUT,
    EXIT_FAILED,
    EXIT_INTERRUPTED,
    EXIT_OK,
    claims_summary,
    cmd_check,
    cmd_laws,
    cmd_report,
    cmd_reproduce,
    cmd_resolve,
    cmd_run,
    cmd_schema,
    cmd_version,
    cmd_warm,
    default_jobs,
    did_you_mean,
    parse_formats,
)
from rwp.replication import NOT_SPEC_KEYS, NOT_SPECS, experiment_specs  # noqa: F401


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="rwp",
        description="Replication of discrete-time inverse optimal control for a reaction "
        "wheel pendulum (Montoya, Gil-Gonzalez, Serra 2020).",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {_version()}")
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
            help="Dask scheduler address (default: $DASK_SCHEDULER_ADDRESS, else a local "
            "cluster started once per process)",
        )
        p.add_argument(
            "--jobs",
            type=int,
            default=default_jobs(),
            metavar="N",
            help=f"experiments run at once in worker processes (default: {default_jobs()}, "
            "the usable cores up to 2)",
        )
        p.add_argument(
            "--memory-budget",
            type=float,
            default=None,
            metavar="GIB",
            help="refuse an experiment estimated to need more memory (GiB; default: half "
            "the machine's memory, at most 8)",
        )
        p.add_argument(
            "--sample-budget",
            type=_positive_int,
            default=None,
            metavar="N",
            help="refuse an experiment that may simulate more samples (its runs times the "
            "decided horizon over Ts; default: 2e10)",
        )

    commands: dict[str, tuple[Callable[[argparse.Namespace], int], str]] = {
        "run": (cmd_run, "run experiment specs"),
        "reproduce": (cmd_reproduce, "run every spec, check the claims, write the report"),
        "check": (cmd_check, "the claims gate: verdicts against the expected file"),
        "report": (cmd_report, "write the Markdown and HTML report"),
        "laws": (cmd_laws, "list the control laws, their parameters and equations"),
        "schema": (cmd_schema, "print the JSON Schema of a spec"),
        "resolve": (cmd_resolve, "print a spec merged with what it extends, as it will run"),
        "warm": (cmd_warm, "compile the numba kernels into their on-disk cache"),
        "version": (cmd_version, "print the version"),
    }
    parsers = {}
    for name, (func, help_text) in commands.items():
        extra: dict[str, Any] = {}
        if name == "check":
            extra = {"epilog": CHECK_EXIT_CODES, "formatter_class": argparse.RawTextHelpFormatter}
        parsers[name] = sub.add_parser(name, help=help_text, description=help_text, **extra)
        parsers[name].set_defaults(func=func)
    run = parsers["run"]
    run.add_argument("specs", nargs="+", metavar="SPEC", help="spec files (YAML)")
    run.add_argument(
        "--out",
        default=None,
        help="results folder (default: results for the replication's specs, "
        "runs for any other spec)",
    )
    running(run)
    run.add_argument(
        "--replace-replication",
        action="store_true",
        help="let a spec of your own replace the results of the replication experiment of "
        "the same name in --out (refused otherwise)",
    )
    common(parsers["reproduce"])
    running(parsers["reproduce"])
    check = parsers["check"]
    common(check)
    check.add_argument(
        "--expected",
        default=None,
        metavar="FILE",
        help="the expected claims file (default: tests/golden/claims_golden.csv beside "
        "the experiments folder)",
    )
    check.add_argument(
        "--update-expected",
        action="store_true",
        help="rewrite the expected file from these results (only if every one is current)",
    )
    check.add_argument(
        "--junit-xml",
        default=None,
        metavar="PATH",
        help="also write a JUnit XML report (one test case per claim x setup and one per "
        "replication experiment)",
    )
    report = parsers["report"]
    report.add_argument(
        "target",
        nargs="?",
        default=None,
        metavar="SPEC_OR_DIR",
        help="one experiment: its spec or its results folder (default: the replication)",
    )
    report.add_argument(
        "--out",
        default=None,
        help="results folder (default: results); with a SPEC, the folder it was run into; "
        "with a results DIR, where its report goes (default: beside it)",
    )
    report.add_argument(
        "--experiments",
        default="experiments",
        help="folder of the specs and claims (default: experiments)",
    )
    resolve = parsers["resolve"]
    resolve.add_argument("spec", metavar="SPEC", help="a spec file (YAML)")
    resolve.add_argument("--json", action="store_true", help="print JSON instead of YAML")
    resolve.add_argument(
        "--unchecked",
        action="store_true",
        help="print the merge without validating it (for an outside JSON Schema validator)",
    )
    for name in ("run", "reproduce", "report"):
        parsers[name].add_argument(
            "--formats",
            type=parse_formats,
            default=None,
            metavar="LIST",
            help="figure files to write, comma-separated from png, svg, pdf (default: png; "
            "png is always written; added to the formats a spec's outputs list)",
        )
    for name in ("reproduce", "report"):
        parsers[name].add_argument(
            "--svg", action="store_true", help="the same as --formats png,svg (older spelling)"
        )
    return parser


def _version() -> str:
    from rwp import __version__

    return __version__


#: Exception types meaning "bad input" (exit 2): the module that defines each, its name.
BAD_INPUT = (
    ("rwp.spec.safe_yaml", "SpecError"),
    ("rwp.runs.store", "RunError"),
    ("rwp.runs.tables", "ResultFileError"),
    ("rwp.claims.evaluate", "ClaimsError"),
    ("rwp.claims.gate", "GateError"),
    ("rwp.replication", "ReplicationError"),
    ("rwp.report.results", "ReportInputError"),
)


def _bad_input_errors() -> tuple[type[BaseException], ...]:
    """Exception types meaning "bad input" (exit 2) among the modules imported so far (an
    exception can only come from an imported module; none is imported for this)."""
    found = []
    for module, name in BAD_INPUT:
        error = getattr(sys.modules.get(module), name, None)
        if isinstance(error, type) and issubclass(error, BaseException):
            found.append(error)
    return tuple(found)


#: Errors of a numba cache that cannot be loaded (a corrupt index or data file); recognised
#: by the module the exception comes from.
_NUMBA_CACHE_MODULE = "numba/core/caching.py"
#: ``errno`` values of a fault of the machine's I/O (a full disk or quota, a file too large,
#: an I/O error): exit 1, the run failed, wherever it surfaces (raw, or wrapped in a
#: one-line error of rwp, which keeps it as its context). Any other ``OSError`` is about a
#: path that cannot be used as named (not found, a link, no permission, a read-only file
#: system): bad input, exit 2.
IO_FAULTS = frozenset({errno.ENOSPC, errno.EDQUOT, errno.EFBIG, errno.EIO})

#: The exit statuses of every command, applied by :func:`main` (README, "Command line").
EXIT_TABLE = (
    (EXIT_OK, "done (rwp check: every claim as expected)"),
    (
        EXIT_FAILED,
        "a run that failed: a fault of the machine's I/O (full disk or quota, file too "
        "large, I/O error), out of memory, or an internal error (a bug); rwp check: a "
        "verdict or value changed, or an experiment is stale or missing",
    ),
    (
        EXIT_BAD_INPUT,
        "bad input: a spec, claims, manifest, results file or argument that cannot be used, "
        "a path that cannot be used as named (not found, a link, no permission, read-only), "
        "a budget exceeded, a replication experiment's results a spec would replace",
    ),
    (128 + 2, "SIGINT: interrupted, the staging folder removed, results written before kept"),
    (128 + 15, "SIGTERM: as SIGINT"),
)


def _one_line(text: str) -> str:
    """``text`` as one line of printable characters."""
    return "".join(c if c.isprintable() else "?" for c in " ".join(str(text).split()))


def _from_numba_cache(exc: BaseException) -> bool:
    """Whether ``exc`` was raised while numba loaded a cached compiled function."""
    tb = exc.__traceback__
    while tb is not None:
        if tb.tb_frame.f_code.co_filename.replace("\\", "/").endswith(_NUMBA_CACHE_MODULE):
            return True
        tb = tb.tb_next
    return False


def clear_compiled_cache() -> int:
    """Remove numba's cache files of rwp's own functions (``*.nbi``, ``*.nbc`` in the
    package's ``__pycache__`` folders, in the per-law drivers' folder, or under
    ``NUMBA_CACHE_DIR``); how many were removed."""
    import rwp

    package = Path(rwp.__file__).resolve().parent
    roots = [package]
    try:  # the per-law driver modules and their numba cache (rwp.sim.per_law)
        from rwp.sim.per_law import cache_folder

        roots.append(cache_folder())
    except ImportError:  # pragma: no cover - without the per-law drivers
        pass
    if os.environ.get("NUMBA_CACHE_DIR"):
        roots.append(Path(os.environ["NUMBA_CACHE_DIR"]))
    removed = 0
    for root in roots:
        for pattern in ("*.nbi", "*.nbc"):
            for path in root.rglob(pattern):
                if (
                    path.is_file()
                    and not path.is_symlink()
                    and (root != package or "__pycache__" in path.parts)
                ):
                    path.unlink(missing_ok=True)
                    removed += 1
    return removed


def _io_fault(exc: BaseException) -> OSError | None:
    """The I/O fault (:data:`IO_FAULTS`) ``exc`` is or wraps (its cause or context)."""
    seen: set[int] = set()
    current: BaseException | None = exc
    while current is not None and id(current) not in seen:
        if isinstance(current, OSError) and current.errno in IO_FAULTS:
            return current
        seen.add(id(current))
        current = current.__cause__ or current.__context__
    return None


def _failure(exc: BaseException) -> tuple[str, int] | None:
    """The one-line message and exit status of an expected failure (:data:`EXIT_TABLE`),
    None for a bug."""
    fault = _io_fault(exc)
    if fault is not None:  # the same status on every path, raw or wrapped
        reason = fault.strerror or str(fault) or type(fault).__name__
        if fault is exc:
            where = f"{exc.filename}: " if exc.filename else ""
            return _one_line(f"rwp: {where}{reason}"), EXIT_FAILED
        text = str(exc)
        return _one_line(text if reason in text else f"{text} ({reason})"), EXIT_FAILED
    folder_error = getattr(sys.modules.get("rwp.folder"), "FolderError", None)
    if folder_error is not None and isinstance(exc, folder_error):  # the results folder's door
        return _one_line(str(exc)), int(exc.exit_code)
    if isinstance(exc, _bad_input_errors()):  # looked up now: what was imported
        return _one_line(str(exc)), EXIT_BAD_INPUT
    if isinstance(exc, OSError):
        where = f"{exc.filename}: " if exc.filename else ""
        reason = exc.strerror or str(exc) or type(exc).__name__
        return _one_line(f"rwp: {where}{reason}"), EXIT_BAD_INPUT
    if isinstance(exc, UnicodeError):
        return _one_line(f"rwp: a file is not valid UTF-8 text: {exc}"), EXIT_BAD_INPUT
    if isinstance(exc, RecursionError):
        return "rwp: an input file is nested too deeply to read", EXIT_BAD_INPUT
    if isinstance(exc, MemoryError):
        return "rwp: out of memory; use fewer runs or samples", EXIT_FAILED
    return None


def _quiet_output() -> None:
    """Make stdout and stderr replace a character the terminal cannot encode (not fail)."""
    for stream in (sys.stdout, sys.stderr):
        reconfigure = getattr(stream, "reconfigure", None)
        if reconfigure is not None:
            with contextlib.suppress(ValueError, OSError):
                reconfigure(errors="replace")


def _positive_int(text: str) -> int:
    """An argument that is a positive whole number (``2e10`` accepted)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not (value >= 1 and value == int(value)):
        raise argparse.ArgumentTypeError(f"not a positive whole number: {text!r}")
    return int(value)


def _unknown_command(parser: argparse.ArgumentParser, argv: Sequence[str]) -> str | None:
    """One line for an unknown command, with the closest known one (difflib); None if the
    first argument is a known command or an option."""
    if not argv or argv[0].startswith("-"):
        return None
    known = [name for action in parser._subparsers._group_actions for name in action.choices]  # type: ignore[union-attr]
    if argv[0] in known:
        return None
    return _one_line(
        f"rwp: unknown command {argv[0]!r}{did_you_mean(argv[0], known)} "
        f"(commands: {', '.join(known)})"
    )


def main(argv: list[str] | None = None) -> int:
    """Parse the arguments, run the command, and turn every failure into one line.

    Exit 0 on success, 1 for a run that failed (or a gate that found a change), 2 for bad
    input, 130 for SIGINT and 143 for SIGTERM. A numba cache that cannot be loaded is
    cleared and the command run once more (it then compiles). A failure that is none of
    these (a bug) is one line too; ``RWP_TRACEBACK=1`` shows its traceback.
    """
    try:
        with interrupts.handled():  # SIGINT and SIGTERM unwind the command from here on
            _quiet_output()
            parser = build_parser()
            unknown = _unknown_command(parser, sys.argv[1:] if argv is None else argv)
            if unknown:
                print(unknown, file=sys.stderr)
                return EXIT_BAD_INPUT
            args = parser.parse_args(argv)
            return _boundary(args)
    except KeyboardInterrupt as exc:  # one that came before or after the command ran
        return _interrupted(exc)


def _interrupted(exc: BaseException) -> int:
    print(
        "rwp: interrupted; results written before kept, the current one left as it was",
        file=sys.stderr,
    )
    return interrupts.exit_status(exc)


def _boundary(args: argparse.Namespace) -> int:
    """Run the command of ``args``; every failure as one line and its exit status."""
    retried = False
    while True:
        try:
            return int(args.func(args))
        except KeyboardInterrupt as exc:
            return _interrupted(exc)
        except SystemExit:
            raise
        except Exception as exc:
            signalled = interrupts.signal_of(exc)  # a signal wrapped by a compiled call
            if signalled is not None:
                return _interrupted(signalled)
            if _from_numba_cache(exc) and not retried:
                retried = True
                n = clear_compiled_cache()
                print(
                    f"rwp: numba's cache of the compiled drivers could not be read "
                    f"({type(exc).__name__}); removed {n} cache file(s), compiling again",
                    file=sys.stderr,
                )
                continue
            failure = _failure(exc)
            if failure is None:
                if os.environ.get("RWP_TRACEBACK"):
                    raise
                failure = (
                    _one_line(
                        f"rwp: internal error: {type(exc).__name__}: {exc} "
                        "(RWP_TRACEBACK=1 shows where)"
                    ),
                    EXIT_FAILED,
                )
            message, code = failure
            print(message, file=sys.stderr)
            return code


if __name__ == "__main__":
    sys.exit(main())
