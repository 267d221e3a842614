"""One table of exit codes for every command (``rwp.cli.EXIT_TABLE``), applied by the one
error boundary: the same fault gets the same status on every path, and no input class ends
as "internal error"."""

from __future__ import annotations

import contextlib
import errno
import io
import json
import os
import shutil
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
import yaml

from rwp import cli, interrupts
from rwp.claims.evaluate import ClaimsError, load_claims
from rwp.claims.expr import ExprError, parse
from rwp.runs.execute import write_error
from rwp.runs.store import RunError
from tests.spec_helpers import write_spec

ROOT = Path(__file__).resolve().parents[1]


def _wrapped(fault: OSError) -> RunError:
    """``fault`` as rwp's writers report it: a one-line error raised over it."""
    try:
        try:
            raise fault
        except OSError as exc:
            raise write_error(Path("results/small"), exc) from None
    except RunError as wrapped:
        return wrapped


@pytest.mark.parametrize(
    "exc, code",
    [
        (OSError(errno.ENOSPC, "No space left on device", "results/claims.csv"), 1),
        (_wrapped(OSError(errno.ENOSPC, "No space left on device")), 1),
        (OSError(errno.EDQUOT, "Disk quota exceeded"), 1),
        (_wrapped(OSError(errno.EFBIG, "File too large")), 1),
        (OSError(errno.EIO, "Input/output error", "results/x.csv"), 1),
        (OSError(errno.ENOENT, "No such file or directory", "my.yaml"), 2),
        (OSError(errno.EACCES, "Permission denied", "results"), 2),
        (_wrapped(OSError(errno.EROFS, "Read-only file system")), 2),
        (RunError("my.yaml: plant.Ts: above the sample budget"), 2),
        (ClaimsError("claims.yaml: claims.0: bad"), 2),
        (MemoryError(), 1),
        (interrupts.Interrupted(signal.SIGTERM), 143),
        (interrupts.Interrupted(signal.SIGINT), 130),
        (KeyError("a bug"), 1),
    ],
    ids=[
        "full-disk", "full-disk-wrapped", "quota", "too-large-wrapped", "io-error", "not-found",
        "permission", "read-only-wrapped", "budget", "claims", "memory", "sigterm", "sigint",
        "bug",
    ],
)  # fmt: skip
def test_the_table_gives_each_class_its_status_on_every_path(monkeypatch, capsys, exc, code):
    def command(args):
        raise exc

    monkeypatch.setattr(cli, "cmd_version", command)
    assert cli.main(["version"]) == code
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert ("internal error" in err[0]) == isinstance(exc, KeyError), err


def test_a_huge_integer_in_a_claim_formula_is_one_bad_input_line(tmp_path):
    with pytest.raises(ExprError, match="351 digits is too large"):
        parse("x < 1" + "0" * 350)
    assert parse("x < 1" + "0" * 300).columns == ("x",)  # within a float's range
    claims = yaml.safe_load((ROOT / "experiments" / "claims.yaml").read_text())
    text = yaml.safe_dump(claims)
    assert "abs(final_wheel_speed) / peak_abs_wheel_speed" in text
    path = tmp_path / "claims.yaml"
    path.write_text(
        text.replace(
            "abs(final_wheel_speed) / peak_abs_wheel_speed",
            "abs(final_wheel_speed) * 1" + "0" * 340,
        )
    )
    with pytest.raises(ClaimsError) as info:
        load_claims(path)
    message = str(info.value)
    assert "\n" not in message and str(path) in message and "too large" in message


#: ``rwp <argv>`` in a forked child whose files may not grow beyond ``limit`` bytes (writes
#: past it fail with EFBIG, as on a full disk), SIGXFSZ ignored; prints the status and the
#: last stderr lines as JSON.
FSIZE = """
import contextlib, io, json, os, resource, signal, sys
from rwp import cli
argv = json.loads(sys.argv[1])
signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
resource.setrlimit(resource.RLIMIT_FSIZE, (0, resource.RLIM_INFINITY))
err = io.StringIO()
with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
    code = cli.main(argv)
resource.setrlimit(resource.RLIMIT_FSIZE, (resource.RLIM_INFINITY, resource.RLIM_INFINITY))
print(json.dumps([code, err.getvalue().strip().splitlines()]))
"""


def _no_room(argv: list[str], cwd: Path) -> tuple[int, list[str]]:
    done = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(FSIZE), json.dumps(argv)],
        cwd=cwd, capture_output=True, text=True, timeout=180, check=False,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
    )  # fmt: skip
    assert done.returncode == 0, done.stderr[-2000:]
    code, err = json.loads(done.stdout.splitlines()[-1])
    return code, err


def _problems(err: list[str]) -> list[str]:
    """The lines of ``err`` that are not progress (an experiment's start, a compilation)."""
    progress = ("rwp: [", "rwp: compiling ", "driver ready in")
    return [line for line in err if not any(p in line for p in progress)]


@pytest.fixture(scope="module")
def checkout(tmp_path_factory):
    """A checkout with a replication of one experiment, run and reported."""
    root = tmp_path_factory.mktemp("checkout")
    write_spec(root / "experiments", "small")
    (root / "experiments" / "replication.yaml").write_text("replication: [small]\n")
    with contextlib.chdir(root), contextlib.redirect_stderr(io.StringIO()):
        assert cli.main(["run", "experiments/small.yaml", "--out", "results", "--jobs", "1"]) == 0
    return root


COMMANDS = {
    "run": ["run", "experiments/small.yaml", "--out", "results", "--force", "--jobs", "1"],
    "run-fresh": ["run", "experiments/small.yaml", "--out", "fresh", "--jobs", "1"],
    "reproduce": ["reproduce", "--out", "results", "--force", "--jobs", "1"],
    "report-one": ["report", "results/small", "--out", "one"],
    "report": ["report", "--out", "results"],
}


@pytest.mark.parametrize("name", list(COMMANDS))
def test_a_full_disk_is_exit_1_with_one_line_on_every_command(checkout, name):
    """Files may not grow (RLIMIT_FSIZE 0: EFBIG, as ENOSPC on a full disk): every command
    that writes ends 1 with one line, never 2 on one path and 1 on another."""
    code, err = _no_room(COMMANDS[name], checkout)
    problems = _problems(err)
    assert code == 1, err
    assert len(problems) == 1 and "File too large" in problems[0], err
    assert "internal error" not in problems[0]


@pytest.mark.skipif(shutil.which("unshare") is None, reason="needs unshare (a private tmpfs)")
def test_a_really_full_tmpfs_gives_the_same_status_on_every_command(checkout, tmp_path):
    """The same commands on a tmpfs of 8 MiB filled to the last byte (ENOSPC)."""
    if subprocess.run(["unshare", "-Urm", "true"], capture_output=True).returncode:
        pytest.skip("no user namespace here for a private tmpfs")
    script = tmp_path / "full.py"
    script.write_text(textwrap.dedent(FULL))
    done = subprocess.run(
        ["unshare", "-Urm", sys.executable, str(script), str(checkout), str(tmp_path / "mnt"),
         json.dumps(COMMANDS)],
        capture_output=True, text=True, timeout=300, check=False,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
    )  # fmt: skip
    if done.returncode == 3:
        pytest.skip("no private mount here: " + done.stderr.strip()[-200:])
    assert done.returncode == 0, done.stderr[-3000:]
    result = json.loads(done.stdout.splitlines()[-1])
    for name, (code, err) in result.items():
        lines = _problems(err)
        assert code == 1, (name, err)
        assert len(lines) == 1 and "No space left on device" in lines[0], (name, err)


FULL = """
import contextlib, io, json, os, shutil, subprocess, sys
from pathlib import Path
checkout, mnt, commands = Path(sys.argv[1]), Path(sys.argv[2]), json.loads(sys.argv[3])
mnt.mkdir()
if subprocess.run(["mount", "-t", "tmpfs", "-o", "size=8m", "tmpfs", str(mnt)]).returncode:
    sys.exit(3)
for name in ("experiments", "results"):
    shutil.copytree(checkout / name, mnt / name, symlinks=True)
os.chdir(mnt)
with contextlib.suppress(OSError), open("filler", "wb") as f:
    with contextlib.suppress(OSError):
        while True:
            f.write(bytes(65536))
            f.flush()
    while True:
        f.write(b"0")
        f.flush()
out = {}
for name, argv in commands.items():  # each in its own process, as from a shell
    one = "import sys; from rwp import cli; sys.exit(cli.main(sys.argv[1:]))"
    done = subprocess.run([sys.executable, "-c", one, *argv], capture_output=True, text=True)
    out[name] = [done.returncode, done.stderr.strip().splitlines()]
print(json.dumps(out))
"""


def test_the_readme_states_the_table():
    """Each status of ``EXIT_TABLE`` is a row of the table in the README's "Command line"."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    section = text.split("## Command line", 1)[1].split("\n## ", 1)[0]
    rows = {
        line.split("|")[1].strip(" `") for line in section.splitlines() if line.startswith("| `")
    }
    assert rows == {str(code) for code, _ in cli.EXIT_TABLE}
