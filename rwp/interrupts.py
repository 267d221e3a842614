"""SIGINT and SIGTERM as interruptions, whatever runs when they arrive.

A command of rwp ends at SIGINT or SIGTERM by unwinding (every staging folder is removed on
the way out) and exits with 128 + the signal's number: 130 for SIGINT, 143 for SIGTERM.
:func:`handled` installs :func:`interrupt` for both signals for the length of a command
(``rwp.cli.main``, ``rwp.runs.runner.run_specs``); it raises :class:`Interrupted`, a
:class:`KeyboardInterrupt`, where the main thread is.

One place must not see it raised: a Python function that compiled code calls back. A
numba function hands its result to Python through ``numba.core.serialize._numba_unpickle``
(the array's dtype, for instance); Python runs a pending signal's handler at the first
bytecode it executes, and a signal that arrives during a long compiled call is handled
there, at the call's return. An exception raised in that callback is not checked by the
compiled code, which returns its result with the exception still set: Python then reports
``SystemError: CPUDispatcher(...) returned a result with an exception set`` instead of the
interruption. So :func:`interrupt` raises nothing inside such a callback: it sends the same
signal again a moment later (:data:`RESEND_S`), and raises once the main thread runs rwp's
own code again. :func:`signal_of` still finds an interruption wrapped that way (in an
exception's ``__cause__`` or ``__context__``), for the error boundary.

An interruption raised where a library catches ``Exception`` (a ``SystemError`` raised over
it in a C callback and swallowed by an ``except Exception``, as matplotlib does around an
optional import) would otherwise be lost and the command end 0: :func:`interrupt` records
every signal it raises (:data:`_RAISED`), and :func:`handled` raises it again when its body
ends (normally or with another exception) without the interruption passing out of it.
"""

from __future__ import annotations

import contextlib
import signal
import sys
import threading
from collections.abc import Iterator
from types import FrameType
from typing import Any

#: The signals that interrupt a command.
SIGNALS = (signal.SIGINT, signal.SIGTERM)
#: Seconds after which a signal that came during a callback of compiled code is sent again.
RESEND_S = 0.002
#: Modules whose functions compiled code calls back (their frames are never unwound).
CALLBACK_MODULES = ("numba.core.serialize",)


class Interrupted(KeyboardInterrupt):
    """A signal (SIGINT, SIGTERM) that unwinds the command; it then exits with
    128 + :attr:`signum`."""

    def __init__(self, signum: int) -> None:
        super().__init__(f"signal {signum}")
        self.signum = int(signum)


def exit_status(exc: BaseException) -> int:
    """128 + the signal's number of an interruption (130 for a plain KeyboardInterrupt);
    the interruption is then acted on, so :func:`handled` does not raise it again."""
    _RAISED.clear()
    return 128 + int(getattr(exc, "signum", signal.SIGINT))


def signal_of(exc: BaseException | None) -> KeyboardInterrupt | None:
    """The interruption ``exc`` is, or that caused it (its ``__cause__`` or ``__context__``
    chain: a ``SystemError`` raised over an interruption in a callback); None if none."""
    seen: set[int] = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, KeyboardInterrupt):
            return exc
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return None


def _callback_files() -> frozenset[str]:
    files = (getattr(sys.modules.get(name), "__file__", None) for name in CALLBACK_MODULES)
    return frozenset(f for f in files if f)


def in_callback(frame: FrameType | None) -> bool:
    """Whether ``frame`` or a frame below it runs a function compiled code calls back."""
    files = _callback_files()
    while frame is not None and files:
        if frame.f_code.co_filename in files:
            return True
        frame = frame.f_back
    return False


#: The signal deferred in a callback and not yet raised (at most one entry).
_PENDING: list[int] = []
#: The signal raised by :func:`interrupt` and not yet seen leaving a :func:`handled` block
#: (at most one entry): still set when the block ends, it was swallowed on the way.
_RAISED: list[int] = []


def _resend(signum: int) -> None:
    if not _PENDING:  # raised meanwhile
        return
    main = threading.main_thread()
    if main.is_alive() and main.ident is not None:
        with contextlib.suppress(OSError, ProcessLookupError, ValueError):
            signal.pthread_kill(main.ident, signum)


def interrupt(signum: int, frame: FrameType | None) -> None:
    """The handler of SIGINT and SIGTERM: raise :class:`Interrupted`, or, inside a callback
    of compiled code (:func:`in_callback`), send the signal again :data:`RESEND_S` later."""
    if in_callback(frame):
        _PENDING[:] = [signum]
        timer = threading.Timer(RESEND_S, _resend, (signum,))
        timer.daemon = True
        timer.start()
        return
    _PENDING.clear()
    _RAISED[:] = [signum]
    raise Interrupted(signum)


@contextlib.contextmanager
def handled(handler: Any = interrupt) -> Iterator[None]:
    """Within: SIGINT and SIGTERM call ``handler`` (:func:`interrupt`); the previous handlers
    come back after, and a signal still deferred then is raised. A SIGINT that was ignored
    when this began stays ignored (a command started in the background). In the main
    thread only; elsewhere nothing changes."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {}
    for sig in SIGNALS:
        current = signal.getsignal(sig)
        if sig == signal.SIGINT and current == signal.SIG_IGN:
            continue
        previous[sig] = signal.signal(sig, handler)
    try:
        yield
    except BaseException as exc:
        if signal_of(exc) is not None:  # the interruption leaves the block: not swallowed
            _RAISED.clear()
        raise
    finally:
        for sig, before in previous.items():
            signal.signal(sig, before if before is not None else signal.SIG_DFL)
        if _PENDING:  # deferred, and the command ended before it came back: raise it here
            _RAISED.clear()
            raise Interrupted(_PENDING.pop())
        if _RAISED:  # raised, then caught on the way by a library: raise it again here
            raise Interrupted(_RAISED.pop())
