"""Atomic store: single files, staged experiment folders, recovery, and real interruptions
(SIGKILL and SIGINT of a running ``rwp``) that must leave the previous results intact."""

from __future__ import annotations

import errno
import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from rwp.folder import Folder, FolderError
from rwp.runs import store
from tests.spec_helpers import small_spec

SPEC = small_spec("store test")


def tree(folder: Path) -> dict[str, bytes]:
    return {
        p.relative_to(folder).as_posix(): p.read_bytes()
        for p in sorted(folder.rglob("*"))
        if p.is_file()
    }


def test_write_atomic_replaces_and_cleans_up(tmp_path, monkeypatch):
    target = tmp_path / "sub" / "a.txt"
    store.write_text_atomic(target, "one\n")
    store.write_text_atomic(target, "two\n")
    assert target.read_text() == "two\n"

    def broken(src, dst, **fds):
        raise OSError(errno.ENOSPC, "no space")

    monkeypatch.setattr(store.door.os, "replace", broken)
    with pytest.raises(FolderError, match="no space") as caught:
        store.write_text_atomic(target, "three\n")
    assert caught.value.exit_code == 1  # an input/output failure, not bad input
    assert target.read_text() == "two\n"
    assert [p.name for p in target.parent.iterdir()] == ["a.txt"]


def _stage(root: Path, name: str, content: str) -> Path:
    with store.Staging(root, name) as staging:
        staging.write_text("data.txt", content)
        staging.write_text("nested/more.txt", content * 2)
        manifest = {"name": name, "files": staging.digests()}
        staging.write_text("manifest.json", json.dumps(manifest))
        return staging.commit()


def data_tree(folder: Path) -> dict[str, bytes]:
    return {k: v for k, v in tree(folder).items() if k != "manifest.json"}


@pytest.mark.parametrize("exchange", [True, False], ids=["renameat2", "two-renames"])
def test_staging_swaps_whole_folders(tmp_path, monkeypatch, exchange):
    if not exchange:
        monkeypatch.setattr(store.door, "_exchange_at", lambda *names: False)
    root = tmp_path / "results"
    final = _stage(root, "exp", "old")
    assert data_tree(final) == {"data.txt": b"old", "nested/more.txt": b"oldold"}
    _stage(root, "exp", "new")
    assert data_tree(final) == {"data.txt": b"new", "nested/more.txt": b"newnew"}
    leftovers = [p for p in (root / store.CACHE_DIR).rglob("*") if p.is_file()]
    assert leftovers == []


def test_exchange_is_atomic_on_this_system(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    a.mkdir()
    b.mkdir()
    (a / "f").write_text("a")
    (b / "f").write_text("b")
    if not Folder(tmp_path).exchange("a", "b"):
        pytest.skip("renameat2(RENAME_EXCHANGE) not supported here; two-rename fallback used")
    assert (a / "f").read_text() == "b" and (b / "f").read_text() == "a"


def test_exception_inside_staging_keeps_the_old_folder(tmp_path):
    root = tmp_path / "results"
    final = _stage(root, "exp", "old")
    before = tree(final)
    with pytest.raises(RuntimeError), store.Staging(root, "exp") as staging:
        staging.write_text("data.txt", "half")
        raise RuntimeError("interrupted")
    assert tree(final) == before
    assert list((root / store.CACHE_DIR / "staging").iterdir()) == []


def _dead_pid() -> int:
    child = subprocess.Popen([sys.executable, "-c", "pass"])
    child.wait()
    return child.pid


def test_recover_restores_a_folder_moved_aside_by_a_killed_swap(tmp_path):
    root = tmp_path / "results"
    final = _stage(root, "exp", "old")
    pid = _dead_pid()
    aside = root / store.CACHE_DIR / "old" / f"exp-{pid}-abcd1234"
    aside.parent.mkdir(parents=True)
    os.rename(final, aside)  # the state between the two renames of the fallback swap
    stale = root / store.CACHE_DIR / "staging" / f"exp-{pid}-00ff00ff"
    stale.mkdir(parents=True)
    (stale / "data.txt").write_text("partial")
    store.recover(root)
    assert data_tree(root / "exp") == {"data.txt": b"old", "nested/more.txt": b"oldold"}
    assert not aside.exists() and not stale.exists()


def test_staging_refuses_path_like_names(tmp_path):
    for name in ("../x", "", ".hidden", "a/b"):
        with pytest.raises(ValueError):
            store.Staging(tmp_path, name)


# ----------------------------------------------------------------------------- interruptions

CHILD = """
import sys, time
from pathlib import Path
from rwp.folder import Folder, FolderError
from rwp.runs import store
from rwp import cli

real = store.Staging.write_text
marker = Path(sys.argv[1])

def slow(self, relative, text):
    real(self, relative, text)
    if relative == "manifest.json":  # after the tables, before provenance.json
        marker.write_text("writing")
        time.sleep(60)

store.Staging.write_text = slow
sys.exit(cli.main(["run", sys.argv[2], "--out", sys.argv[3], "--force"]))
"""


OLD_MARK = b"\n# old results\n"


def _mark_old(folder: Path) -> None:
    """Make the previous results differ from what a rerun writes: append a mark to every
    data file (the manifest stays valid JSON, so the folder is still rwp's)."""
    for path in folder.iterdir():
        if path.name != "manifest.json":
            path.write_bytes(path.read_bytes() + OLD_MARK)


def wholly_old_or_new(folder: Path) -> str:
    """``"old"`` if every data file carries the mark, ``"new"`` if none does; else fails."""
    marked = {
        name: data.endswith(OLD_MARK) for name, data in tree(folder).items()
        if name != "manifest.json"
    }  # fmt: skip
    assert len(set(marked.values())) == 1, f"a mix of old and new files: {marked}"
    return "old" if next(iter(marked.values())) else "new"


def _interrupt(tmp_path: Path, sig: int) -> tuple[Path, dict[str, bytes], int, bytes]:
    from rwp.runs.runner import run_specs

    spec = tmp_path / "exp" / "small.yaml"
    spec.parent.mkdir()
    spec.write_text(SPEC)
    out = tmp_path / "results"
    run_specs([spec], out)
    _mark_old(out / "small")
    before = tree(out / "small")
    marker = tmp_path / "marker"
    child = subprocess.Popen(
        [sys.executable, "-c", textwrap.dedent(CHILD), str(marker), str(spec), str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    deadline = time.monotonic() + 60
    while not marker.exists():
        assert child.poll() is None, child.stderr.read().decode()
        assert time.monotonic() < deadline, "the child never reached the write"
        time.sleep(0.02)
    os.kill(child.pid, sig)
    _, err = child.communicate(timeout=60)
    assert wholly_old_or_new(out / "small") == "old"
    assert tree(out / "small") == before  # previous results intact and readable
    assert b"Traceback" not in err
    return spec, before, child.returncode, err


def test_sigkill_mid_write_keeps_previous_results_and_a_rerun_completes(tmp_path):
    from rwp.runs.runner import run_specs

    spec, before, code, _ = _interrupt(tmp_path, signal.SIGKILL)
    assert code == -signal.SIGKILL
    out = tmp_path / "results"
    (outcome,) = run_specs([spec], out, force=True)
    assert outcome.status == "ran"
    assert wholly_old_or_new(out / "small") == "new"
    assert tree(out / "small")["metrics.csv"] + OLD_MARK == before["metrics.csv"]
    assert list((out / store.CACHE_DIR / "staging").iterdir()) == []


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_sigint_and_sigterm_mid_write_exit_130_or_143_and_clean_up(tmp_path, sig):
    _, _, code, err = _interrupt(tmp_path, sig)
    assert code == 128 + sig  # 130 for SIGINT, 143 for SIGTERM
    assert b"interrupted" in err
    assert list((tmp_path / "results" / store.CACHE_DIR / "staging").iterdir()) == []


PARENT = """
import sys, time
from pathlib import Path
from rwp.folder import Folder, FolderError
from rwp.runs import store
from rwp import cli

real = store.Staging.write_text

def slow(self, relative, text):
    real(self, relative, text)
    if relative == "manifest.json":  # after the tables, before provenance.json
        Path(sys.argv[1], f"{self.name}.started").write_text("writing")
        time.sleep(60)
        Path(sys.argv[1], f"{self.name}.went-on").write_text("after the parent died")

store.Staging.write_text = slow
sys.exit(cli.main(["run", *sys.argv[2:4], "--out", sys.argv[4], "--jobs", "2", "--force"]))
"""


def test_workers_end_when_the_parent_is_killed(tmp_path):
    """``kill -9`` of ``rwp run --jobs 2``: both workers end within seconds, write nothing
    more, and the next run cleans their staging folders."""
    import psutil

    folder = tmp_path / "exp"
    folder.mkdir()
    specs = [folder / "one.yaml", folder / "two.yaml"]
    for path in specs:
        path.write_text(SPEC)
    out = tmp_path / "results"
    marks = tmp_path / "marks"
    marks.mkdir()
    parent = subprocess.Popen(
        [sys.executable, "-c", textwrap.dedent(PARENT), str(marks), *map(str, specs), str(out)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    deadline = time.monotonic() + 90
    while len(list(marks.glob("*.started"))) < 2:
        assert parent.poll() is None, parent.stderr.read().decode()
        assert time.monotonic() < deadline, "the workers never reached the write"
        time.sleep(0.05)
    workers = psutil.Process(parent.pid).children()
    assert len(workers) >= 2
    parent.kill()
    parent.wait()
    gone, alive = psutil.wait_procs(workers, timeout=15)
    assert alive == [], f"workers still running after the parent died: {alive}"
    assert not list(marks.glob("*.went-on"))
    assert not (out / "one").exists() and not (out / "two").exists()
    store.recover(out)
    assert list((out / store.CACHE_DIR / "staging").iterdir()) == []


def test_a_worker_told_to_stop_or_orphaned_takes_no_further_experiment(tmp_path):
    """A SIGTERM that lands between two experiments (inside the pool's own code) must not
    let the worker start the next one it was handed."""
    from rwp.runs import parallel, runner

    spec = tmp_path / "exp" / "small.yaml"
    spec.parent.mkdir()
    spec.write_text(SPEC)
    (item,) = runner.plan([spec])
    out = tmp_path / "results"
    for state in ({"stop": True}, {"parent": 1}):
        pid = os.fork()
        if pid == 0:
            parallel._WORKER_STATE.update(state)
            try:
                parallel._run_in_worker(item, out, True, None)
            finally:
                os._exit(0)
        _, status = os.waitpid(pid, 0)
        assert os.waitstatus_to_exitcode(status) == 130, state
        assert not (out / "small").exists()
