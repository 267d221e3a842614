"""Reading only what rwp made (rwp.runs.paths_guard): regular files opened without
following a link, names that stay inside their folder with no link on the way.

Each refusal is checked on a real file system object (a link to a file inside, a link to
a folder inside, a named pipe, a folder), so that dropping ``O_NOFOLLOW`` or ``O_NONBLOCK``,
or accepting a link that happens to stay inside, fails here.
"""

from __future__ import annotations

import errno
import hashlib
import os
from pathlib import Path

import pytest

from rwp.runs import paths_guard
from rwp.runs.paths_guard import inside, open_regular, read_bytes_regular, sha256_of


@pytest.fixture
def folder(tmp_path: Path) -> Path:
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "data.csv").write_bytes(b"a,b\n1,2\n")
    (tmp_path / "top.txt").write_bytes(b"top")
    return tmp_path


def test_a_regular_file_is_read_and_its_digest_is_sha256(folder):
    path = folder / "sub" / "data.csv"
    assert read_bytes_regular(path) == b"a,b\n1,2\n"
    assert sha256_of(path) == hashlib.sha256(b"a,b\n1,2\n").hexdigest()
    big = folder / "big.bin"
    big.write_bytes(os.urandom(3 * (1 << 20) + 17))  # more than one block of the digest
    assert sha256_of(big) == hashlib.sha256(big.read_bytes()).hexdigest()


def test_the_descriptor_is_blocking_read_only_and_closed_on_exec(folder):
    fd = open_regular(folder / "top.txt")
    try:
        assert os.get_blocking(fd)
        assert not os.get_inheritable(fd)
        with pytest.raises(OSError):
            os.write(fd, b"x")
    finally:
        os.close(fd)


def test_the_open_asks_not_to_follow_links_and_not_to_block(folder, monkeypatch):
    seen = []
    real = os.open

    def spy(path, flags, *args):
        seen.append(flags)
        return real(path, flags, *args)

    monkeypatch.setattr(paths_guard.os, "open", spy)
    os.close(open_regular(folder / "top.txt"))
    for flag in (os.O_NOFOLLOW, os.O_NONBLOCK, os.O_CLOEXEC):
        assert seen[0] & flag, flag
    assert seen[0] & (os.O_WRONLY | os.O_RDWR) == 0


def test_a_link_to_a_file_inside_is_refused_not_followed(folder):
    link = folder / "link.csv"
    link.symlink_to(folder / "sub" / "data.csv")
    for read in (read_bytes_regular, sha256_of, open_regular):
        with pytest.raises(OSError) as caught:
            read(link)
        assert caught.value.errno == errno.ELOOP


def test_a_named_pipe_does_not_block_and_is_refused(folder):
    pipe = folder / "pipe"
    os.mkfifo(pipe)
    with pytest.raises(OSError) as caught:
        read_bytes_regular(pipe)
    assert caught.value.errno == errno.EINVAL
    assert "not a regular file" in str(caught.value)


def test_a_folder_is_not_a_regular_file(folder):
    with pytest.raises(OSError) as caught:
        open_regular(folder / "sub")
    assert caught.value.errno in (errno.EINVAL, errno.EISDIR)


def test_the_descriptor_is_closed_when_the_check_refuses(folder, monkeypatch):
    closed = []
    real_close = os.close
    monkeypatch.setattr(paths_guard.os, "close", lambda fd: (closed.append(fd), real_close(fd)))
    with pytest.raises(OSError):
        open_regular(folder / "sub")
    assert len(closed) == 1


def test_inside_accepts_relative_names_that_stay_inside(folder):
    assert inside(folder, "top.txt") == folder / "top.txt"
    assert inside(folder, "sub/data.csv") == folder / "sub" / "data.csv"
    assert inside(str(folder), "sub/missing.csv") == folder / "sub" / "missing.csv"


@pytest.mark.parametrize(
    "name", ["", "/etc/passwd", "../x", "sub/../../x", "~/x", "a\0b", 3, None, b"top.txt"]
)
def test_inside_refuses_names_that_leave_or_are_not_names(folder, name):
    assert inside(folder, name) is None


def test_inside_refuses_a_link_on_the_way_even_one_that_stays_inside(folder):
    (folder / "alias").symlink_to(folder / "sub", target_is_directory=True)
    assert (folder / "alias" / "data.csv").resolve().is_relative_to(folder.resolve())
    assert inside(folder, "alias/data.csv") is None
    (folder / "sub" / "deeper").mkdir()
    (folder / "sub" / "hop").symlink_to(folder / "sub" / "deeper", target_is_directory=True)
    assert inside(folder, "sub/hop/x.csv") is None
    assert inside(folder, "sub/deeper/x.csv") == folder / "sub" / "deeper" / "x.csv"


def test_inside_refuses_a_final_link_that_leaves(folder, tmp_path_factory):
    outside = tmp_path_factory.mktemp("outside") / "secret.txt"
    outside.write_text("s")
    (folder / "sub" / "out.txt").symlink_to(outside)
    assert inside(folder, "sub/out.txt") is None
    (folder / "sub" / "ok.txt").symlink_to(folder / "top.txt")
    # a final link that stays inside is resolved inside; open_regular refuses to follow it
    assert inside(folder, "sub/ok.txt") == folder / "sub" / "ok.txt"


def test_inside_of_a_root_reached_through_a_link(folder, tmp_path_factory):
    """The root itself may be a link (a results folder on another disk): names inside it
    are resolved against the resolved root."""
    alias = tmp_path_factory.mktemp("elsewhere") / "results"
    alias.symlink_to(folder, target_is_directory=True)
    assert inside(alias, "sub/data.csv") == alias / "sub" / "data.csv"


def test_inside_survives_a_link_loop(folder):
    (folder / "loop").symlink_to(folder / "loop")
    assert inside(folder, "loop") is None
