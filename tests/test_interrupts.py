"""SIGINT and SIGTERM at any moment of ``rwp run``: exit 130 or 143, one line, the staging
folder removed and the previous results kept, every time (``rwp.interrupts``)."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import textwrap
import threading
import time

import pytest

from rwp import cli, interrupts

#: A run of about a second and a half of compiled calls (8 runs of 1e6 samples, metrics).
LONG_SPEC = """\
title: "long compiled run"
setup: exploration
n_samples: 1000000
initial_state: {x1: 0.12, unit: rad}
controllers:
  - {label: IOC, law: ioc}
sweep:
  q21: [1.0e+7, 1.5e+7, 2.0e+7, 2.5e+7, 3.0e+7, 3.5e+7, 4.0e+7, 4.5e+7]
outputs: {trajectories: false}
"""

#: Runs in its own interpreter: one full run, then ``tries`` runs each sent SIGINT or SIGTERM
#: after a random delay within the full run's duration. Each run is a fork of this process
#: (modules and the law's serial drivers loaded once; no compiled thread pool started here).
DRIVER = """
import json, os, random, signal, sys, time
from pathlib import Path
from rwp import cli
from rwp.runs import store
from rwp.runs.compile import prepare

tmp, tries, seed = Path(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3])
prepare(["ioc"], None)
for sig in (signal.SIGINT, signal.SIGTERM):  # a child's own handlers end with its command
    signal.signal(sig, signal.SIG_DFL)
out = tmp / "out"
argv = ["run", str(tmp / "long.yaml"), "--out", str(out), "--force", "--jobs", "1"]

def start(err):
    done = Path(f"{err}.returned")
    done.unlink(missing_ok=True)
    pid = os.fork()
    if pid == 0:
        code = 70
        try:
            fd = os.open(err, os.O_WRONLY | os.O_CREAT | os.O_TRUNC)
            os.dup2(fd, 2)
            null = os.open(os.devnull, os.O_WRONLY)
            os.dup2(null, 1)
            code = cli.main(argv)
            done.write_text(repr(time.monotonic()))  # when the command had ended
        except BaseException as exc:
            os.write(2, f"escaped: {type(exc).__name__}\\n".encode())
            code = 71
        finally:
            os._exit(code)
    return pid

def wait(pid, seconds=60):
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        done, st = os.waitpid(pid, os.WNOHANG)
        if done:
            return os.waitstatus_to_exitcode(st)
        time.sleep(0.005)
    os.kill(pid, signal.SIGKILL)
    os.waitpid(pid, 0)
    return "hung"

for _ in range(2):  # the second run's time: the first one loads the parallel kernels
    t0 = time.monotonic()
    full_code = wait(start(tmp / "full.err"))
    full = time.monotonic() - t0
kept = (out / "long" / "metrics.csv").read_bytes()
rng = random.Random(seed)
records = []
for i in range(tries):
    sig = rng.choice([signal.SIGINT, signal.SIGTERM])
    delay = rng.uniform(0.01, full)
    err = tmp / f"{i}.err"
    pid = start(err)
    time.sleep(delay)
    done, st = os.waitpid(pid, os.WNOHANG)
    code = os.waitstatus_to_exitcode(st) if done else None
    sent = None
    if not done:
        sent = time.monotonic()
        os.kill(pid, sig)
        code = wait(pid)
    returned = Path(f"{err}.returned")
    returned = float(returned.read_text()) if returned.is_file() else None
    staging = out / store.CACHE_DIR / "staging"
    records.append({
        "signal": int(sig), "delay": round(delay, 3), "signalled": not done,
        "after_the_end": sent is not None and returned is not None and returned < sent,
        "code": code, "err": err.read_text(errors="replace"),
        "staging": sorted(p.name for p in staging.iterdir()) if staging.is_dir() else [],
        "kept": (out / "long" / "metrics.csv").read_bytes() == kept,
    })
print(json.dumps({"full_code": full_code, "full_s": full,
                  "records": records}))
"""

TRIES = 16


def test_sigint_and_sigterm_at_random_moments_of_a_compiled_run(tmp_path):
    """16 runs, each signalled at a random moment of a run of long compiled calls: every
    one ends 130 (SIGINT) or 143 (SIGTERM) with one line, no staging folder left, the
    previous results unchanged (never the SystemError of a compiled call)."""
    (tmp_path / "long.yaml").write_text(LONG_SPEC)
    seed = time.time_ns() % 10_000
    done = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(DRIVER), str(tmp_path), str(TRIES), str(seed)],
        capture_output=True,
        text=True,
        timeout=240,
        check=False,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    result = json.loads(done.stdout.splitlines()[-1])
    assert result["full_code"] == 0, (tmp_path / "full.err").read_text()
    # a signal sent after the command had ended (the process exiting) finds nothing to stop
    signalled = [r for r in result["records"] if r["signalled"] and not r["after_the_end"]]
    assert len(signalled) >= TRIES // 2, result  # most land while the run goes on
    for r in signalled:
        context = f"seed {seed}: {r}"
        assert r["code"] == 128 + r["signal"], context
        lines = [line for line in r["err"].splitlines() if "interrupted" in line]
        assert len(lines) == 1, context
        assert "internal error" not in r["err"] and "Traceback" not in r["err"], context
        assert r["staging"] == [], context
        assert r["kept"], context
    for r in result["records"]:
        if r not in signalled:
            assert r["code"] == 0, f"seed {seed}: {r}"


def test_an_interruption_wrapped_by_a_compiled_call_is_found():
    """``SystemError`` raised over an interruption (as a compiled call reports one raised in
    its callback) is that interruption; a plain error is not one."""
    try:
        try:
            raise interrupts.Interrupted(signal.SIGTERM)
        except KeyboardInterrupt as inner:
            raise SystemError("returned a result with an exception set") from inner
    except SystemError as exc:
        found = interrupts.signal_of(exc)
    assert isinstance(found, interrupts.Interrupted) and found.signum == signal.SIGTERM
    assert interrupts.exit_status(found) == 143
    assert interrupts.signal_of(ValueError("x")) is None


def test_the_boundary_exits_143_for_a_wrapped_sigterm(monkeypatch, capsys):
    from rwp import commands

    def wrapped(args):
        try:
            raise interrupts.Interrupted(signal.SIGTERM)
        except KeyboardInterrupt as inner:
            raise SystemError("CPUDispatcher(...) returned a result with an exception set") from (
                inner
            )

    monkeypatch.setattr(commands, "cmd_laws", wrapped)
    monkeypatch.setattr(cli, "cmd_laws", wrapped)
    assert cli.main(["laws"]) == 143
    err = capsys.readouterr().err
    assert "interrupted" in err and "internal error" not in err


def _callback_code(name: str = "callback"):
    """A function whose code runs in numba's callback module (as compiled code calls it)."""
    pytest.importorskip("numba")
    from numba.core import serialize

    namespace: dict = {}
    source = f"def {name}(action):\n    return action()\n"
    exec(compile(source, serialize.__file__, "exec"), namespace)  # noqa: S102 - test-made code
    return namespace[name]


def test_the_handler_defers_inside_a_callback_of_compiled_code_and_raises_after():
    """Inside a callback of compiled code the handler raises nothing; the signal comes back
    moments later and is raised in rwp's own code."""
    callback = _callback_code()
    caught = []

    def inside():
        try:
            with interrupts.handled():
                callback(lambda: signal.raise_signal(signal.SIGTERM))  # raised in the callback
                caught.append("returned from the callback")
                deadline = time.monotonic() + 5
                while time.monotonic() < deadline:
                    time.sleep(0.001)
        except interrupts.Interrupted as exc:
            caught.append(exc.signum)

    assert threading.current_thread() is threading.main_thread()
    inside()
    assert caught == ["returned from the callback", signal.SIGTERM]


def test_an_ignored_sigint_stays_ignored_inside():
    """A command started in the background (SIGINT ignored) is not made interruptible by
    rwp; SIGTERM is handled all the same."""
    before = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        with interrupts.handled():
            assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
            assert signal.getsignal(signal.SIGTERM) is interrupts.interrupt
        assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
    finally:
        signal.signal(signal.SIGINT, before)


def test_the_handler_raises_at_once_outside_a_callback():
    with pytest.raises(interrupts.Interrupted) as info, interrupts.handled():
        signal.raise_signal(signal.SIGINT)
    assert info.value.signum == signal.SIGINT
    assert signal.getsignal(signal.SIGINT) is not interrupts.interrupt  # restored after


def test_a_signal_deferred_at_the_very_end_is_raised_when_the_command_ends(monkeypatch):
    """A signal deferred in a callback whose resend would come after the command ended is
    raised as the command ends (not lost, not the default action later)."""
    callback = _callback_code("late")
    monkeypatch.setattr(interrupts, "RESEND_S", 0.5)
    with pytest.raises(interrupts.Interrupted) as info, interrupts.handled():
        callback(lambda: signal.raise_signal(signal.SIGTERM))
    assert info.value.signum == signal.SIGTERM
    assert interrupts._PENDING == []
    time.sleep(0.7)  # the resend finds nothing pending: this process goes on


def test_an_interruption_a_library_swallows_still_ends_the_block():
    """An interruption raised inside the block and caught there by an ``except Exception``
    around a wrapping ``SystemError`` (as a C callback reports it) is raised again when the
    block ends: the command does not end 0."""
    def swallowing_library():
        try:
            try:
                interrupts.interrupt(signal.SIGTERM, None)
            except KeyboardInterrupt as inner:
                raise SystemError("returned a result with an exception set") from inner
        except Exception:  # noqa: BLE001 - what the library does
            pass

    with pytest.raises(interrupts.Interrupted) as caught, interrupts.handled():
        swallowing_library()
    assert caught.value.signum == signal.SIGTERM
    with interrupts.handled():  # nothing left over for the next block
        pass


def test_an_interruption_that_leaves_the_block_is_raised_once():
    with pytest.raises(interrupts.Interrupted), interrupts.handled():
        interrupts.interrupt(signal.SIGINT, None)
    with interrupts.handled():
        pass
