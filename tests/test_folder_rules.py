"""The door's smaller rules, each pinned where a slip would pass the flow tests of
tests/test_door.py: the mode of written files, the exit status of an I/O fault, the atomic
exchange, renames within one folder only, a cache key that names no other file, and a file
standing where a folder is expected."""

from __future__ import annotations

import errno
import os
import stat

import pytest

from rwp import folder as door
from rwp.folder import Cache, Folder, FolderError


def test_written_files_are_readable_by_all_writable_by_the_owner(tmp_path):
    here = Folder(tmp_path)
    here.write_bytes("a/b.txt", b"x")
    with here.open_write("c.bin") as handle:
        handle.write(b"y")
    for name in ("a/b.txt", "c.bin"):
        assert stat.S_IMODE((tmp_path / name).stat().st_mode) == 0o644


def test_an_io_fault_is_a_failed_run_and_a_bad_name_bad_input(tmp_path, monkeypatch):
    here = Folder(tmp_path)
    with pytest.raises(FolderError) as bad:
        here.read_bytes("../outside")
    assert bad.value.exit_code == 2
    real = door.os.open

    def full(path, flags, *args, **kwargs):
        if flags & os.O_CREAT:
            raise OSError(errno.ENOSPC, "No space left on device", path)
        return real(path, flags, *args, **kwargs)

    monkeypatch.setattr(door.os, "open", full)
    with pytest.raises(FolderError) as fault:
        here.write_bytes("f.txt", b"x")
    assert fault.value.exit_code == 1
    assert "No space left on device" in str(fault.value)


def test_exchange_swaps_two_names_atomically(tmp_path):
    (tmp_path / "a").mkdir()
    (tmp_path / "a" / "one").write_bytes(b"1")
    (tmp_path / "two").write_bytes(b"2")
    swapped = Folder(tmp_path).exchange("a/one", "two")
    if not swapped:
        pytest.skip("renameat2(RENAME_EXCHANGE) is not supported on this file system")
    assert (tmp_path / "a" / "one").read_bytes() == b"2"
    assert (tmp_path / "two").read_bytes() == b"1"


def test_rename_stays_within_one_folder(tmp_path):
    here = Folder(tmp_path)
    here.write_bytes("a/x", b"x")
    here.mkdir("b")
    with pytest.raises(FolderError, match="not in the folder of"):
        here.rename("a/x", "b/x")
    assert (tmp_path / "a" / "x").read_bytes() == b"x" and not (tmp_path / "b" / "x").exists()
    here.rename("a/x", "a/y")
    assert (tmp_path / "a" / "y").read_bytes() == b"x"


@pytest.mark.parametrize("key", ["../up", "sub/key", "/abs"])
def test_a_cache_key_that_is_not_a_plain_name_stores_and_serves_nothing(tmp_path, key):
    (tmp_path / "cache").mkdir()
    (tmp_path / "sub").mkdir()
    cache = Cache(Folder(tmp_path, "cache"))
    cache.put(key, b"content")
    assert cache.get(key) is None
    written = sorted(p.relative_to(tmp_path).as_posix() for p in tmp_path.rglob("*"))
    assert written == ["cache", "sub"]
    cache.put("plain", b"content")
    assert cache.get("plain") == b"content"


def test_a_file_where_a_folder_is_expected_is_named_so(tmp_path):
    (tmp_path / "exp").write_bytes(b"not a folder")
    with pytest.raises(FolderError, match="is not a folder"):
        Folder(tmp_path).read_bytes("exp/metrics.csv")
