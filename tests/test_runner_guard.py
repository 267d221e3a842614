"""What the runner refuses before it writes, and what it verifies before it serves: reserved
names and folders rwp did not write, the results folder itself (a file, read-only, full,
locked), the memory budget, the cache's digests, one permission policy, and figures that do
not depend on the working directory or the hash seed."""

from __future__ import annotations

import contextlib
import errno
import io
import json
import os
import stat
import subprocess
import sys
from pathlib import Path

import pytest

from rwp import cli
from rwp.runs import execute, parallel, runner, store
from rwp.runs.runner import plan, preflight, run_specs
from tests import spec_helpers
from tests.spec_helpers import small_spec

ROOT = Path(__file__).resolve().parents[1]

SPEC = small_spec("guard test")


def write_spec(folder: Path, name: str = "small", text: str = SPEC) -> Path:
    return spec_helpers.write_spec(folder, name, text)


def tree(folder: Path) -> dict[str, bytes]:
    return {
        p.relative_to(folder).as_posix(): p.read_bytes()
        for p in sorted(folder.rglob("*"))
        if p.is_file() and not p.is_symlink()
    }


def run_cli(*argv: str) -> tuple[int, str]:
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = cli.main([*argv, "--jobs", "1"])
    return code, err.getvalue()


def assert_one_line(message: str, *needles: str) -> None:
    """One line of error besides the ``rwp:`` progress lines, holding every needle."""
    errors = [line for line in message.splitlines() if not line.startswith("rwp: ")]
    assert len(errors) == 1 and "Traceback" not in message, message
    for needle in needles:
        assert needle in errors[0], message


# ----------------------------------------------------------------------------- names


@pytest.mark.parametrize("name", ["figures", "REPORT.md", "claims.csv", "report.html", "Figures"])
def test_reserved_names_are_refused_and_nothing_is_touched(tmp_path, name):
    out = tmp_path / "results"
    (out / "figures").mkdir(parents=True)
    (out / "figures" / "fig.png").write_bytes(b"figure")
    (out / "REPORT.md").write_text("report")
    (out / "claims.csv").write_text("claims")
    before = tree(out)
    spec = write_spec(tmp_path / "exp", name)
    code, err = run_cli("run", str(spec), "--out", str(out))
    assert code == 2
    assert_one_line(err, "reserved")
    assert tree(out) == before
    assert not (out / store.CACHE_DIR).exists()


@pytest.mark.parametrize("name", ["with space", "àccént", "-dash"])
def test_file_names_that_cannot_name_a_folder_are_one_line_errors(tmp_path, name):
    out = tmp_path / "results"
    code, err = run_cli("run", "--out", str(out), "--", str(write_spec(tmp_path / "exp", name)))
    assert code == 2
    assert_one_line(err, f"the experiment name {name!r}")
    assert not out.exists()


def test_a_folder_rwp_did_not_write_is_never_replaced(tmp_path):
    out = tmp_path / "O"
    (out / "base").mkdir(parents=True)
    (out / "base" / "thesis.tex").write_text("my thesis")
    spec = write_spec(tmp_path / "exp", "base")
    code, err = run_cli("run", str(spec), "--out", str(out))
    assert code == 2
    assert_one_line(err, "not an experiment folder written by rwp")
    assert (out / "base" / "thesis.tex").read_text() == "my thesis"
    assert sorted(p.name for p in out.iterdir()) == ["base"]


def test_a_foreign_file_inside_an_experiment_folder_is_kept(tmp_path):
    out = tmp_path / "results"
    spec = write_spec(tmp_path / "exp")
    run_specs([spec], out)
    (out / "small" / "notes.txt").write_text("mine")
    before = tree(out / "small")
    code, err = run_cli("run", str(spec), "--out", str(out), "--force")
    assert code == 2
    assert_one_line(err, "holds files rwp did not write (notes.txt)")
    assert tree(out / "small") == before


def test_a_symlinked_experiment_folder_is_refused(tmp_path):
    out = tmp_path / "results"
    elsewhere = tmp_path / "elsewhere"
    spec = write_spec(tmp_path / "exp")
    run_specs([spec], elsewhere)
    before = tree(elsewhere / "small")
    out.mkdir()
    (out / "small").symlink_to(elsewhere / "small")
    code, err = run_cli("run", str(spec), "--out", str(out), "--force")
    assert code == 2
    assert_one_line(err, "symbolic link")
    assert tree(elsewhere / "small") == before


def test_a_folder_written_by_rwp_is_replaced(tmp_path):
    out = tmp_path / "results"
    spec = write_spec(tmp_path / "exp")
    run_specs([spec], out)
    (outcome,) = run_specs([spec], out, force=True)
    assert outcome.status == "ran"


# ----------------------------------------------------------------------------- the folder


def test_out_pointing_at_a_file(tmp_path):
    out = tmp_path / "results.txt"
    out.write_text("keep")
    code, err = run_cli("run", str(write_spec(tmp_path / "exp")), "--out", str(out))
    assert code == 2
    assert_one_line(err, "is a file, not a folder")
    assert out.read_text() == "keep"


def test_read_only_results_folder(tmp_path, monkeypatch):
    out = tmp_path / "results"
    out.mkdir()
    real = os.access
    monkeypatch.setattr(os, "access", lambda p, m: False if Path(p) == out else real(p, m))
    code, err = run_cli("run", str(write_spec(tmp_path / "exp")), "--out", str(out))
    assert code == 2
    assert_one_line(err, "read-only file system or no permission")
    assert list(out.iterdir()) == []


def test_full_disk_mid_write_is_one_line_and_keeps_the_old_results(tmp_path, monkeypatch):
    out = tmp_path / "results"
    spec = write_spec(tmp_path / "exp")
    run_specs([spec], out)
    before = tree(out / "small")
    real = store.door.os.replace

    def full(src, dst, **fds):
        if dst == "manifest.json":  # after the tables, streamed in place
            raise OSError(errno.ENOSPC, "No space left on device", dst)
        real(src, dst, **fds)

    monkeypatch.setattr(store.door.os, "replace", full)
    code, err = run_cli("run", str(spec), "--out", str(out), "--force")
    assert code == 1  # a full disk: a failed run, on every command (rwp.cli.EXIT_TABLE)
    assert_one_line(err, "No space left on device")
    assert tree(out / "small") == before
    assert list((out / store.CACHE_DIR / "staging").iterdir()) == []


def test_a_second_run_into_a_locked_folder_fails_at_once(tmp_path):
    out = tmp_path / "results"
    spec = write_spec(tmp_path / "exp")
    out.mkdir()
    holder = subprocess.Popen(
        [sys.executable, "-c",
         "import sys, time\nfrom rwp.runs import store\n"
         "with store.OutputLock(sys.argv[1]):\n    print('locked', flush=True)\n"
         "    time.sleep(60)\n", str(out)],
        stdout=subprocess.PIPE, env={**os.environ, "PYTHONPATH": str(ROOT)},
    )  # fmt: skip
    try:
        assert holder.stdout.readline().strip() == b"locked"
        code, err = run_cli("run", str(spec), "--out", str(out))
    finally:
        holder.kill()
        holder.wait()
    assert code == 2
    assert_one_line(err, f"another rwp run (pid {holder.pid}) is writing there")
    assert not (out / "small").exists()
    (outcome,) = run_specs([spec], out)  # the lock went with the process
    assert outcome.status == "ran"


def test_one_permission_policy_whatever_the_umask(tmp_path):
    out = tmp_path / "results"
    old = os.umask(0o077)
    try:
        run_specs([write_spec(tmp_path / "exp")], out)
        from rwp.claims.evaluate import write_atomic

        write_atomic("a,b\n", out / "claims.csv")
    finally:
        os.umask(old)
    modes = {p.name: stat.S_IMODE(p.stat().st_mode) for p in out.rglob("*") if p.is_file()}
    modes.pop("lock", None)  # the lock file is rwp's own, under .cache
    assert set(modes.values()) == {store.FILE_MODE}, modes
    assert stat.S_IMODE((out / "small").stat().st_mode) == store.DIR_MODE


# ----------------------------------------------------------------------------- validation


def test_reproduce_validates_claims_before_the_first_write(tmp_path):
    folder = tmp_path / "exp"
    write_spec(folder, "small")
    (folder / "claims.yaml").write_bytes(b"claims:\n  - \x00binary")
    out = tmp_path / "results"
    code, err = run_cli("reproduce", "--out", str(out), "--experiments", str(folder))
    assert code == 2
    assert_one_line(err, "claims.yaml", "binary file")
    assert not out.exists()


def test_memory_budget_is_checked_before_running(tmp_path):
    big = SPEC.replace("n_samples: 40", "n_samples: 1000000").replace(
        "outputs: {trajectories: false}", "outputs: {trajectories: true}"
    )
    spec = write_spec(tmp_path / "exp", "big", big)
    out = tmp_path / "results"
    code, err = run_cli("run", str(spec), "--out", str(out), "--memory-budget", "0.25")
    assert code == 2
    assert_one_line(err, "2 runs x 1000000 samples", "memory budget of 0.2 GiB", "--memory-budget")
    assert not out.exists()
    planned = plan([spec])
    preflight(planned, out, memory_budget=2**40)  # a raised budget lets it through
    metrics_only = plan([write_spec(tmp_path / "exp", "lean", big.replace(
        "outputs: {trajectories: true}", "outputs: {trajectories: false}"))])  # fmt: skip
    preflight(metrics_only, out, memory_budget=runner.BASE_BYTES + 10**6)


def test_memory_estimate_grows_with_kept_samples():
    import yaml

    from rwp.spec.load import validate_spec

    data = yaml.safe_load(SPEC)
    lean = runner.memory_estimate(validate_spec(data, "a.yaml"))
    data["outputs"] = {"trajectories": True}
    data["n_samples"] = 100_000
    kept = runner.memory_estimate(validate_spec(data, "a.yaml"))
    assert kept - lean >= 2 * 100_000 * runner.BYTES_PER_TRAJECTORY_SAMPLE - 2 * 10**6


# ----------------------------------------------------------------------------- the cache


@pytest.mark.parametrize(
    ("damage", "reason"),
    [
        (lambda f: (f / "metrics.csv").unlink(), "metrics.csv is missing"),
        (lambda f: (f / "metrics.csv").write_text("run_id\n"), "metrics.csv changed"),
        (
            lambda f: (f / "metrics.csv").write_text(
                (f / "metrics.csv").read_text().replace(",", ";", 1)
            ),
            "metrics.csv changed",
        ),
        (
            lambda f: (f / "manifest.json").write_text(
                json.dumps({k: v for k, v in json.loads(
                    (f / "manifest.json").read_text()).items() if k != "files"})  # fmt: skip
            ),
            "lists no file digests",
        ),
    ],
    ids=["deleted", "truncated", "edited", "no-digests"],
)
def test_cache_verifies_what_it_serves(tmp_path, damage, reason):
    out = tmp_path / "results"
    spec = write_spec(tmp_path / "exp")
    run_specs([spec], out)
    good = tree(out / "small")
    damage(out / "small")
    messages: list[str] = []
    (outcome,) = run_specs([spec], out, progress=messages.append)
    assert outcome.status == "ran"
    assert any(reason in m for m in messages), messages
    assert {k: v for k, v in tree(out / "small").items() if k != "run.log"} == {
        k: v for k, v in good.items() if k != "run.log"
    }
    (again,) = run_specs([spec], out)
    assert again.status == "cached"


def test_manifest_lists_a_digest_of_every_output(tmp_path):
    out = tmp_path / "results"
    run_specs([write_spec(tmp_path / "exp")], out)
    folder = out / "small"
    files = json.loads((folder / "manifest.json").read_text())["files"]
    on_disk = {p.name for p in folder.iterdir()} - set(store.UNLISTED)
    assert set(files) == on_disk
    assert all(store.sha256_of(folder / name) == digest for name, digest in files.items())


# ----------------------------------------------------------------------------- determinism

FIGURE_SPEC = SPEC.replace("outputs: {trajectories: false}", "figure: {kind: fig3}")


def _run_in_process(spec: Path, out: Path, cwd: Path, env: dict[str, str]) -> None:
    done = subprocess.run(
        [sys.executable, "-m", "rwp", "run", str(spec), "--out", str(out), "--jobs", "1"],
        cwd=cwd, env={**os.environ, "PYTHONPATH": str(ROOT), **env},
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr


def test_two_processes_with_different_hash_seeds_and_folders_write_the_same_bytes(tmp_path):
    """Different PYTHONHASHSEED, working folder and Matplotlib configuration (a
    ``matplotlibrc`` in the working folder, ``$MATPLOTLIBRC`` elsewhere): same files."""
    spec = write_spec(tmp_path / "exp", "small", FIGURE_SPEC)
    here = tmp_path / "here"
    here.mkdir()
    (here / "matplotlibrc").write_text("figure.dpi: 50\nsavefig.dpi: 50\nfont.size: 20\n")
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    _run_in_process(spec, tmp_path / "a", here, {"PYTHONHASHSEED": "1", "MATPLOTLIBRC": ""})
    _run_in_process(
        spec,
        tmp_path / "b",
        elsewhere,
        {"PYTHONHASHSEED": "2", "MATPLOTLIBRC": str(ROOT / "matplotlibrc")},
    )
    a, b = tree(tmp_path / "a" / "small"), tree(tmp_path / "b" / "small")
    a.pop("run.log"), b.pop("run.log")
    assert "fig3.png" in a
    assert a.keys() == b.keys()
    differing = sorted(k for k in a if a[k] != b[k] and k != "provenance.json")
    assert differing == []
    pa, pb = (json.loads((tmp_path / x / "small" / "provenance.json").read_text()) for x in "ab")
    assert pa == pb


def _compile_in_worker(value: float) -> float:
    import numba

    @numba.njit(cache=False)
    def twice(x):
        return 2.0 * x

    return twice(value)


def test_a_forked_worker_can_compile_a_kernel():
    """A worker sized to fewer numba threads than the parent read at import must still be
    able to compile (a cold kernel cache compiles in the workers)."""
    import concurrent.futures
    import multiprocessing

    numba = pytest.importorskip("numba")
    assert numba.config.NUMBA_NUM_THREADS >= 1
    if runner.start_method() != "fork":
        pytest.skip("workers are spawned here")
    with concurrent.futures.ProcessPoolExecutor(
        1,
        mp_context=multiprocessing.get_context("fork"),
        initializer=parallel._init_worker,
        initargs=(max(1, numba.config.NUMBA_NUM_THREADS - 1),),
    ) as pool:
        assert pool.submit(_compile_in_worker, 1.5).result(timeout=120) == 3.0


def test_a_failed_write_is_one_line_naming_the_folder_and_the_file(tmp_path, monkeypatch):
    """A write that fails with an OS error (disk full; not producible by permissions as
    root) stops with one line naming the experiment's folder, the reason and the file."""

    def full_disk(*_args, **_kwargs):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), "metrics.csv")

    monkeypatch.setattr(execute, "_write_experiment", full_disk)
    spec = write_spec(tmp_path / "exp")
    code, err = run_cli("run", str(spec), "--out", str(tmp_path / "O"))
    assert code == 1  # a full disk: a failed run (rwp.cli.EXIT_TABLE)
    assert_one_line(err, "small: cannot write the results", os.strerror(errno.ENOSPC),
                    "(metrics.csv)")  # fmt: skip
