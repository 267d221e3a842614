"""Progress of long steps: a bar with counts and an ETA on a terminal, plain lines in a log.

A step reports through a *bar factory*, ``bar(total, label)``: a context manager that gives
a callable ``advance(n)``. On a terminal (stderr a TTY) the bar is tqdm's, shown only once
the step has taken :data:`DELAY_S` seconds (a quick step prints nothing); elsewhere (a CI
log, a pipe) it is a plain line ``rwp: label: i/total (p %), ETA m:ss`` at most every
:data:`LINE_EVERY_S` seconds, and one at the end if any was printed. :func:`no_progress` is
the factory that reports nothing (the default of ``AnalysisContext.progress``).

tqdm is the bar (a well-kept library); the plain lines are written here because tqdm's
non-terminal output rewrites one line with carriage returns, which a CI log shows as one
long line or not at all.
"""

from __future__ import annotations

import contextlib
import sys
import time
from collections.abc import Callable, Iterator
from typing import Any, Protocol, TextIO

#: Seconds a step runs before its progress is shown (a step shorter than this is silent).
DELAY_S = 5.0
#: Seconds between two plain progress lines.
LINE_EVERY_S = 10.0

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


def _is_terminal(stream: TextIO) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):
        return False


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

    def line(final: bool = False) -> None:
        done = state["done"]
        elapsed = clock() - start
        share = done / total if total else 1.0
        text = f"rwp: {label}: {int(done)}/{total} ({100 * share:.0f} %)"
        if final:
            text += f", done in {_clock(elapsed)}"
        elif 0 < done < total:
            text += f", ETA {_clock(elapsed * (total - done) / done)}"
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


@contextlib.contextmanager
def tqdm_bar(total: int, label: str, *, stream: TextIO | None = None) -> Iterator[Advance]:
    """A tqdm bar on ``stream`` (default stderr), shown after :data:`DELAY_S` seconds."""
    from tqdm import tqdm

    bar: Any = tqdm(
        total=total,
        desc=f"rwp: {_safe_label(label)}",
        file=stream if stream is not None else sys.stderr,
        delay=DELAY_S,
        leave=True,
        dynamic_ncols=True,
    )
    try:
        yield bar.update
    finally:
        bar.close()


def bars(stream: TextIO | None = None, *, terminal: bool | None = None) -> BarFactory:
    """The bar factory for ``stream`` (default stderr): tqdm on a terminal (where tqdm is
    installed), plain lines elsewhere; ``terminal`` overrides the detection."""
    out = stream if stream is not None else sys.stderr
    tty = _is_terminal(out) if terminal is None else terminal
    if tty:
        try:
            import tqdm  # noqa: F401
        except ModuleNotFoundError:  # pragma: no cover - tqdm is a dependency
            tty = False
    if tty:
        return lambda total, label: tqdm_bar(total, label, stream=out)
    return lambda total, label: plain_lines(total, label, stream=out)
