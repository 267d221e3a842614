"""rwp never reads or writes through a path it did not make, bounds its work, and ends every
expected failure with one line: one test per class of attack on the runs stages and the
command line (the cache folder, reads, bounded work, the error boundary, the replication's
folders, the memory estimate)."""

from __future__ import annotations

import contextlib
import errno
import io
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from rwp import cli
from rwp.runs import budget, parallel, store
from rwp.runs.provenance import replication_mismatch, replication_problems
from rwp.runs.runner import run_specs
from rwp.spec.load import validate_spec
from tests import spec_helpers
from tests.spec_helpers import small_spec

SPEC = small_spec("hardening test")


def write_spec(folder: Path, name: str = "small", text: str = SPEC) -> Path:
    return spec_helpers.write_spec(folder, name, text)


def run_cli(*argv: str) -> tuple[int, str]:
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = cli.main([*argv])
    return code, err.getvalue()


def error_lines(message: str) -> list[str]:
    return [line for line in message.splitlines() if line.strip() and not line.startswith("rwp: ")]


def assert_one_line(message: str, *needles: str) -> None:
    lines = [line for line in message.splitlines() if line.strip()]
    assert "Traceback" not in message, message
    errors = error_lines(message) or [lines[-1]]
    assert len(errors) == 1, message
    for needle in needles:
        assert needle in errors[0], message


# ----------------------------------------------------------------------------- 1. the cache


@pytest.mark.parametrize("part", ["lock", "staging", "old", ""])
def test_a_linked_cache_folder_or_lock_is_refused_and_its_target_untouched(tmp_path, part):
    """A symbolic link at ``.cache``, ``.cache/lock``, ``.cache/staging`` or ``.cache/old``
    is refused with one line; what it points to is neither truncated, moved nor deleted."""
    outside = tmp_path / "outside"
    outside.mkdir()
    victim = outside / "precious.txt"
    victim.write_text("keep me")
    (outside / "folder").mkdir()
    (outside / "folder" / "small-1-abcd").mkdir()
    out = tmp_path / "results"
    cache = out / store.CACHE_DIR
    if part:
        cache.mkdir(parents=True)
        target = victim if part == "lock" else outside / "folder"
        (cache / part).symlink_to(target)
    else:
        out.mkdir()
        cache.symlink_to(outside / "folder")
    spec = write_spec(tmp_path / "exp")
    code, err = run_cli("run", str(spec), "--out", str(out), "--jobs", "1")
    assert code == 2
    assert_one_line(err, "symbolic link")
    assert victim.read_text() == "keep me"
    assert (outside / "folder" / "small-1-abcd").is_dir()
    assert not (out / "small").exists()


def test_the_lock_is_opened_without_following_a_link(tmp_path, monkeypatch):
    """Even past the check (a link made in between), the lock's open refuses a link."""
    monkeypatch.setattr(store, "cache_problem", lambda root: None)  # the link comes later
    victim = tmp_path / "victim"
    victim.write_text("keep me")
    (tmp_path / store.CACHE_DIR).mkdir()
    (tmp_path / store.CACHE_DIR / "lock").symlink_to(victim)
    lock = store.OutputLock(tmp_path)
    with pytest.raises(store.RunError, match="symbolic link"):
        lock.__enter__()
    assert victim.read_text() == "keep me"


# ----------------------------------------------------------------------------- 2. reads


def test_a_manifest_entry_outside_the_folder_is_never_read_and_the_result_recomputed(tmp_path):
    """An absolute or ``..`` entry in manifest.json, or a result file replaced by a named
    pipe or a link to /dev/zero, makes the experiment run again, without hanging."""
    spec = write_spec(tmp_path / "exp")
    out = tmp_path / "results"
    assert [o.status for o in run_specs([spec], out)] == ["ran"]
    manifest_path = out / "small" / "manifest.json"
    clean = manifest_path.read_text()
    outside = tmp_path / "outside.csv"
    outside.write_text("not a result\n")
    for entry in (str(outside), "../../outside.csv", "/dev/zero"):
        manifest = json.loads(clean)
        manifest["files"][entry] = store.sha256_of(outside)  # its true digest
        manifest_path.write_text(json.dumps(manifest))
        assert [o.status for o in run_specs([spec], out)] == ["ran"], entry
    metrics = out / "small" / "metrics.csv"
    metrics.unlink()
    os.mkfifo(metrics)
    start = time.monotonic()
    code, err = run_cli("run", str(spec), "--out", str(out), "--jobs", "1")
    assert time.monotonic() - start < 60
    assert code == 0, err  # a stale result, computed again: a regular file now
    assert metrics.is_file() and not metrics.is_symlink()
    metrics.unlink()
    metrics.symlink_to("/dev/zero")
    code, err = run_cli("run", str(spec), "--out", str(out), "--jobs", "1")
    assert code == 2  # a link in a folder rwp wrote: one line, the folder left alone
    assert_one_line(err, "small", "files rwp did not write")
    assert metrics.is_symlink()


def test_only_digested_outputs_inside_the_folder_are_embedded(tmp_path):
    """What a report embeds is a digested output of an experiment folder, never a file
    outside it (an absolute name, ``..``, a link) nor one changed since it was written."""
    spec = write_spec(tmp_path / "exp")
    out = tmp_path / "results"
    run_specs([spec], out)
    private = tmp_path / "private.png"
    private.write_bytes(b"secret")
    assert store.digested_file(out / "small", "metrics.csv") == out / "small" / "metrics.csv"
    assert store.embedded_file(out, "small/metrics.csv") == out / "small" / "metrics.csv"
    for name in (str(private), "../../private.png", "small/../../private.png", "small/nope.png"):
        with pytest.raises(store.RunError):
            store.embedded_file(out, name)
    manifest = json.loads((out / "small" / "manifest.json").read_text())
    manifest["files"]["../../private.png"] = store.sha256_of(private)  # listed, true digest
    (out / "small" / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(store.RunError):
        store.digested_file(out / "small", "../../private.png")
    (out / "small" / "fig.png").symlink_to(private)
    manifest["files"]["fig.png"] = store.sha256_of(private)
    (out / "small" / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(store.RunError):
        store.embedded_file(out, "small/fig.png")
    (out / "small" / "metrics.csv").write_text("edited\n")
    with pytest.raises(store.RunError, match="changed"):
        store.digested_file(out / "small", "metrics.csv")


# ----------------------------------------------------------------------------- 3. work


def test_a_tiny_ts_past_the_sample_budget_is_refused_up_front(tmp_path):
    """Runs that may be decided on the 20 s horizon at a tiny Ts are refused with one line
    before anything is written, quickly."""
    text = SPEC.replace("n_samples: 40", "n_samples: 40\nplant: {Ts: 1.0e-6}")  # the least Ts
    spec = write_spec(tmp_path / "exp", text=text)
    assert budget.sample_estimate(validate_spec(_load(spec), spec)) >= 2 * 10**7
    out = tmp_path / "results"
    start = time.monotonic()
    code, err = run_cli("run", str(spec), "--out", str(out), "--jobs", "1",
                        "--sample-budget", "1e7")  # fmt: skip
    assert time.monotonic() - start < 15
    assert code == 2
    assert_one_line(err, "sample budget", "Ts")
    assert not out.exists()


def _load(path: Path):
    import yaml

    return yaml.safe_load(path.read_text())


def test_a_forked_worker_closes_the_inherited_lock(tmp_path):
    """A forked worker closes the results folder's lock descriptor (so a worker left
    behind does not keep later runs out), and is set to die with its parent."""
    with store.OutputLock(tmp_path) as lock:
        (fd,) = lock.descriptors()
        read, write = os.pipe()
        pid = os.fork()
        if pid == 0:
            try:
                os.close(read)
                parallel._init_worker(1, (fd,))
                try:
                    os.fstat(fd)
                    os.write(write, b"open")
                except OSError:
                    os.write(write, b"closed")
            finally:
                os._exit(0)
        os.close(write)
        os.waitpid(pid, 0)
        assert os.read(read, 16) == b"closed"
        os.close(read)
        os.fstat(fd)  # the parent's own descriptor stays open


# ----------------------------------------------------------------------------- 5. boundary


def _raising(exc: BaseException):
    def command(args):
        raise exc

    return command


@pytest.mark.parametrize(
    "exc, code",
    [
        (OSError(errno.ENOSPC, "No space left on device", "results/claims.csv"), 1),
        (OSError(errno.EIO, "Input/output error", "results/x.csv"), 1),
        (UnicodeDecodeError("utf-8", b"\xff", 0, 1, "invalid start byte"), 2),
        (RecursionError("maximum recursion depth exceeded"), 2),
        (KeyError("a bug"), 1),
    ],
    ids=["full disk", "io", "decoding", "recursion", "bug"],
)
def test_every_failure_is_one_line_with_exit_1_or_2(monkeypatch, exc, code):
    monkeypatch.setattr(cli, "cmd_version", _raising(exc))
    got, err = run_cli("version")
    assert got == code
    assert_one_line(err)


def test_a_corrupt_compiled_cache_is_cleared_and_compiled_again_once(monkeypatch):
    """An error raised while numba loads its cache clears rwp's cache files and runs the
    command once more; a second such error is one line, not a loop."""
    scope: dict = {}
    exec(compile("def load():\n    raise EOFError('Ran out of input')\n",
                 "/x/numba/core/caching.py", "exec"), scope)  # fmt: skip
    calls, cleared = [], []

    def command(args):
        calls.append(1)
        if len(calls) == 1:
            scope["load"]()
        return 0

    monkeypatch.setattr(cli, "cmd_version", command)
    monkeypatch.setattr(cli, "clear_compiled_cache", lambda: cleared.append(1) or 3)
    code, err = run_cli("version")
    assert code == 0 and len(calls) == 2 and cleared == [1]
    assert "compiling again" in err
    calls.clear()
    monkeypatch.setattr(cli, "cmd_version", lambda args: scope["load"]())
    code, err = run_cli("version")
    assert code == 1
    assert "Traceback" not in err


def test_an_unencodable_character_on_stdout_is_replaced(tmp_path):
    script = (
        "import sys\nfrom rwp import cli\n"
        "cli.cmd_version = lambda args: print('θ → ü') or 0\n"
        "sys.exit(cli.main(['version']))\n"
    )
    env = {**os.environ, "PYTHONIOENCODING": "ascii:strict"}
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, env=env,
                          timeout=120, check=False)  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert b"?" in done.stdout and b"Traceback" not in done.stderr


# ----------------------------------------------------------------------------- 6. replication


def test_a_users_spec_of_a_replication_name_is_not_the_replication(tmp_path):
    """A user's spec sharing a replication experiment's name, run into the same results
    folder, is refused by the gate's experiment states and the report's check."""
    from rwp.claims.gate import experiment_states

    experiments = tmp_path / "experiments"
    replication = write_spec(experiments, "small")
    (experiments / "replication.yaml").write_text("replication: [small]\n")
    out = tmp_path / "results"
    run_specs([replication], out)
    assert replication_mismatch(out / "small", replication) is None
    assert replication_problems(out, experiments, ["small"]) == []
    own = write_spec(tmp_path / "mine", "small", SPEC.replace("3.0e+7", "4.0e+7"))
    run_specs([own], out, force=True)
    problem = replication_mismatch(out / "small", replication)
    assert problem is not None and "replication spec" in problem
    assert replication_problems(out, experiments, ["small"]) == [problem]
    (state,) = experiment_states([replication], out)
    assert state.state == "stale" and "replication spec" in state.reason


# ----------------------------------------------------------------------------- 7. memory


def test_the_memory_estimate_counts_the_continuous_reference():
    """One run of 10^6 samples with the reference peaked at 0.85 GiB: the estimate covers
    it (the estimate without the reference was 0.64 GiB)."""
    data = _load_text(SPEC.replace("n_samples: 40", "n_samples: 1000000"))
    data["sweep"] = {}
    data["outputs"] = {"trajectories": True}
    data["reference"] = {"enabled": True}
    assert budget.memory_estimate(validate_spec(data, "a.yaml")) >= 0.85 * 2**30


def _load_text(text: str):
    import yaml

    return yaml.safe_load(text)


def test_sigterm_exit_status_is_143():
    """SIGTERM acts as SIGINT (unwinds) and the command ends with 128 + 15."""
    interrupted = parallel.Interrupted(signal.SIGTERM)
    assert isinstance(interrupted, KeyboardInterrupt)
    with contextlib.suppress(AttributeError):
        pass
    original = cli.cmd_version
    try:
        cli.cmd_version = _raising(interrupted)
        code, err = run_cli("version")
    finally:
        cli.cmd_version = original
    assert code == 143 and "interrupted" in err
