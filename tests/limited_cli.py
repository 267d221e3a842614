"""``rwp`` run in a forked child with a wall-time limit (and optionally an address-space
limit), for the property tests that feed the command line hostile input."""

from __future__ import annotations

import contextlib
import io
import os
import resource
import signal
import time
from pathlib import Path

from rwp import cli


def vm_bytes() -> int:
    """This process's address space (``VmSize``), 0 where unknown."""
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmSize:"):
            return int(line.split()[1]) * 1024
    return 0


def run_limited(
    argv: list[str], err_file: Path, seconds: float, extra_bytes: int | None = None
) -> tuple[int, float]:
    """``rwp argv`` in a forked child, killed after ``seconds`` of wall time, with at most
    ``extra_bytes`` of address space beyond this process's (None: no limit); its stderr
    goes to ``err_file``. Returns (exit status, seconds); status -1: killed at the limit,
    70 or 71: an exception escaped (its name written to ``err_file``)."""
    start = time.monotonic()
    pid = os.fork()
    if pid == 0:  # the child: never returns into pytest
        code = 70
        try:
            if extra_bytes is not None:
                limit = vm_bytes() + extra_bytes
                resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
            with open(err_file, "w") as sink, contextlib.redirect_stderr(sink):
                with contextlib.redirect_stdout(io.StringIO()):
                    code = cli.main(argv)
        except BaseException as exc:  # noqa: BLE001 - anything escaping is a failure
            with open(err_file, "a") as sink:
                sink.write(f"Traceback: {type(exc).__name__}: {exc}\n")
            code = 71
        finally:
            os._exit(code)
    while time.monotonic() - start < seconds:
        done, status = os.waitpid(pid, os.WNOHANG)
        if done:
            return os.waitstatus_to_exitcode(status), time.monotonic() - start
        time.sleep(0.005)
    os.kill(pid, signal.SIGKILL)
    os.waitpid(pid, 0)
    return -1, time.monotonic() - start
