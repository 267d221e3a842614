"""Progress of long steps: a bar with counts and an ETA on a terminal, plain lines in a log.

A step reports through a *bar factory*, ``bar(total, label)``: a context manager that gives
a callable ``advance(n)``. On a terminal (stderr a TTY at least :data:`MIN_COLUMNS` wide)
the bar is tqdm's, shown only once the step has taken :data:`DELAY_S` seconds (a quick step
prints nothing); elsewhere (a CI log, a pipe, a terminal of zero columns) it is a plain line
``rwp: label: i/total (p %), ETA m:ss`` at most every :data:`LINE_EVERY_S` seconds, and one
at the end if any was printed. :func:`no_progress` is the factory that reports nothing (the
default of ``AnalysisContext.progress``).

The ETA is shown only once it can be honest: after :data:`ETA_AFTER_SHARE` of the work,
and (plain lines) from the rate since the first line, so the first seconds (a driver
compiling, a worker starting) do not inflate it. The worker processes of a parallel run
draw their bars on the terminal too, each on a line of its own (``position``).

tqdm is the bar (a well-kept library); the plain lines are written here because tqdm's
non-terminal output rewrites one line with carriage returns, which a CI log shows as one
long line or not at all.
"""

from __future__ import annotations

import contextlib
import io
import os
import sys
import time
from collections.abc import Callable, Iterator
from typing import Any, Protocol, TextIO

#: Seconds a step runs before its progress is shown (a step shorter than this is silent).
DELAY_S = 5.0
#: Seconds between two plain progress lines.
LINE_EVERY_S = 10.0
#: Share of the work done before an ETA is shown.
ETA_AFTER_SHARE = 0.1
#: Narrowest terminal a bar is drawn on; a narrower one (a terminal reporting zero columns)
#: gets plain lines.
MIN_COLUMNS = 20

Advance = Callable[[int], None]


class BarFactory(Protocol):
    """``bar(total, label)``: a context manager giving ``advance(n)``."""

    def __call__(self, total: int, label: str) -> contextlib.AbstractContextManager[Advance]: ...


def _ignore(n: int = 1) -> None:
    """An ``advance`` that reports nothing."""


@contextlib.contextmanager
def no_progress(total: int, label: str) -> Iterator[Advance]:
    """A bar factory that reports nothing."""
    yield _ignore


def _clock(seconds: float) -> str:
    seconds = max(0, int(round(seconds)))
    return f"{seconds // 60}:{seconds % 60:02d}"


def _columns(stream: TextIO) -> int:
    """The width of the terminal ``stream`` writes to (0 where unknown)."""
    try:
        return os.get_terminal_size(stream.fileno()).columns
    except (AttributeError, ValueError, OSError, io.UnsupportedOperation):
        return 0


def is_terminal(stream: TextIO) -> bool:
    """Whether ``stream`` is a terminal a bar can be drawn on: a TTY of at least
    :data:`MIN_COLUMNS` columns."""
    try:
        tty = bool(stream.isatty())
    except (AttributeError, ValueError):
        return False
    return tty and _columns(stream) >= MIN_COLUMNS


def _safe_label(label: str) -> str:
    """``label`` with control characters replaced (it is echoed to the terminal)."""
    return "".join(c if c.isprintable() else "?" for c in label)


@contextlib.contextmanager
def plain_lines(
    total: int,
    label: str,
    *,
    stream: TextIO | None = None,
    delay: float = DELAY_S,
    every: float = LINE_EVERY_S,
    clock: Callable[[], float] = time.monotonic,
) -> Iterator[Advance]:
    """Progress as plain lines on ``stream`` (default stderr): after ``delay`` seconds, then
    at most every ``every`` seconds, and a last line if any was written."""
    out = stream if stream is not None else sys.stderr
    label = _safe_label(label)
    start = clock()
    state = {"done": 0, "last": -1.0}
    first: dict[str, float] = {}  # time and work done at the first line

    def line(final: bool = False) -> None:
        done = state["done"]
        now = clock()
        share = done / total if total else 1.0
        text = f"rwp: {label}: {int(done)}/{total} ({100 * share:.0f} %)"
        if final:
            text += f", done in {_clock(now - start)}"
        elif first and share >= ETA_AFTER_SHARE and done > first["done"] and done < total:
            rate = (done - first["done"]) / (now - first["time"]) if now > first["time"] else 0
            if rate > 0:
                text += f", ETA {_clock((total - done) / rate)}"
        if not first:
            first.update(time=now, done=done)
        print(text, file=out, flush=True)

    def advance(n: int = 1) -> None:
        state["done"] += n
        now = clock()
        if now - start >= delay and (state["last"] < 0 or now - state["last"] >= every):
            state["last"] = now
            line()

    try:
        yield advance
    finally:
        if state["last"] >= 0:
            line(final=True)


#: tqdm's bar without, then with, its ETA (``remaining``): the ETA once
#: :data:`ETA_AFTER_SHARE` of the work is done.
BAR_FORMAT = "{l_bar}{bar}| {n_fmt}/{total_fmt} [{elapsed}]"
BAR_FORMAT_ETA = "{l_bar}{bar}| {n_fmt}/{total_fmt} [{elapsed}, ETA {remaining}]"


@contextlib.contextmanager
def tqdm_bar(
    total: int, label: str, *, stream: TextIO | None = None, position: int | None = None
) -> Iterator[Advance]:
    """A tqdm bar on ``stream`` (default stderr), shown after :data:`DELAY_S` seconds, its
    ETA once :data:`ETA_AFTER_SHARE` of the work is done; ``position``: the line it keeps
    (a worker's bar, beside the other workers'; removed when done)."""
    from tqdm import tqdm

    bar: Any = tqdm(
        total=total,
        desc=f"rwp: {_safe_label(label)}",
        file=stream if stream is not None else sys.stderr,
        delay=DELAY_S,
        leave=position is None,
        position=position,
        dynamic_ncols=True,
        bar_format=BAR_FORMAT,
    )
    eta_from = ETA_AFTER_SHARE * total

    def advance(n: int = 1) -> None:
        if bar.bar_format == BAR_FORMAT and bar.n + n >= eta_from:
            bar.bar_format = BAR_FORMAT_ETA
        bar.update(n)

    advance.bar = bar  # type: ignore[attr-defined]  # (for a look at the bar itself)
    try:
        yield advance
    finally:
        bar.close()


def bars(
    stream: TextIO | None = None, *, terminal: bool | None = None, position: int | None = None
) -> BarFactory:
    """The bar factory for ``stream`` (default stderr): tqdm on a terminal
    (:func:`is_terminal`, where tqdm is installed), plain lines elsewhere; ``terminal``
    overrides the detection; ``position``: the line of a worker's bars (:func:`tqdm_bar`)."""
    out = stream if stream is not None else sys.stderr
    tty = is_terminal(out) if terminal is None else terminal
    if tty:
        try:
            import tqdm  # noqa: F401
        except ModuleNotFoundError:  # pragma: no cover - tqdm is a dependency
            tty = False
    if tty:
        return lambda total, label: tqdm_bar(total, label, stream=out, position=position)
    return lambda total, label: plain_lines(total, label, stream=out)
