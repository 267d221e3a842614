"""The door's contract, rule by rule, on small folders (rwp.folder): what each method does
with a link, a pipe, a file where a folder is expected, a missing name, a planted temporary
file, and the one-line message it says it with. Fast unit tests: the flows through the
runner and the reports are in tests/test_door.py."""

from __future__ import annotations

import ctypes
import errno
import fcntl
import json
import os
import stat
import subprocess
import sys
import threading
from pathlib import Path, PurePosixPath

import pytest

from rwp import folder as door
from rwp.folder import CACHE_MAGIC, Cache, Folder, FolderError, at, confined, parts_of

LINK = "is a symbolic link; rwp follows none in a results folder"


def message(exc: pytest.ExceptionInfo[FolderError]) -> str:
    return str(exc.value)


@pytest.fixture()
def outside(tmp_path: Path) -> Path:
    """A folder beside the results folder, holding a file nobody may read or change."""
    there = tmp_path / "outside"
    there.mkdir()
    (there / "secret.txt").write_bytes(b"SECRET")
    return there


@pytest.fixture()
def root(tmp_path: Path) -> Path:
    here = tmp_path / "results"
    here.mkdir()
    return here


# ----------------------------------------------------------------------------- names


def test_names_are_normalised_and_refused_with_their_reason():
    assert parts_of("a//b/./c/") == ("a", "b", "c")
    assert parts_of(PurePosixPath("a/b")) == ("a", "b")
    assert parts_of("") == ()
    with pytest.raises(ValueError, match=r"^not a file name: 5$"):
        parts_of(5)
    with pytest.raises(ValueError, match="^a file name holds a NUL character$"):
        parts_of("a\0b")
    with pytest.raises(ValueError, match=r"^'/etc' is not a relative name$"):
        parts_of("/etc")
    with pytest.raises(ValueError, match=r"^'~/x' is not a relative name$"):
        parts_of("~/x")
    with pytest.raises(ValueError, match=r"^'a/../b' leads out of its folder \('..'\)$"):
        parts_of("a/../b")
    assert parts_of("a..b/..c") == ("a..b", "..c")


def test_confined_gives_the_normal_name_or_none():
    assert confined("a/./b//c") == "a/b/c"
    assert confined("x") == "x"
    assert confined(".") is None and confined("") is None
    assert confined("../x") is None and confined("/x") is None


# ----------------------------------------------------------------------------- messages


def test_a_missing_file_is_reported_missing_and_no_folder_is_made(root):
    here = Folder(root)
    with pytest.raises(FolderError) as exc:
        here.read_bytes("a/b/c.txt")
    assert exc.value.missing and exc.value.exit_code == 2
    assert message(exc) == f"{root}/a: not found"
    assert not (root / "a").exists()
    assert here.kind("a/b/c") is None and not (root / "a").exists()
    (root / "a").mkdir()
    with pytest.raises(FolderError, match="not found") as exc:
        here.read_bytes("a/c.txt")
    assert exc.value.missing and exc.value.name == "a/c.txt"


def test_a_link_at_any_depth_is_named_as_a_link(root, outside):
    (root / "a" / "b").mkdir(parents=True)
    (root / "link").symlink_to(outside / "secret.txt")
    (root / "a" / "b" / "deep").symlink_to(outside)
    here = Folder(root)
    for name, label in [("link", "link"), ("a/b/deep/secret.txt", "a/b/deep"),
                        ("a/b/deep", "a/b/deep")]:  # fmt: skip
        with pytest.raises(FolderError) as exc:
            here.read_bytes(name)
        assert message(exc) == f"{root}/{label}: {LINK}"
        assert not exc.value.missing and exc.value.exit_code == 2


def test_a_file_where_a_folder_is_expected_is_named_at_any_depth(root):
    (root / "a" / "b").mkdir(parents=True)
    (root / "a" / "b" / "f").write_bytes(b"x")
    (root / "g").write_bytes(b"x")
    here = Folder(root)
    for name, label in [("a/b/f/x.csv", "a/b/f"), ("g/x.csv", "g")]:
        with pytest.raises(FolderError) as exc:
            here.read_bytes(name)
        assert message(exc) == f"{root}/{label}: is not a folder"
    with pytest.raises(FolderError, match="g: is not a folder"):
        here.entries("g")


def test_a_name_gone_between_the_open_and_the_look_keeps_the_systems_reason(root, monkeypatch):
    """ENOTDIR, then the name cannot be looked at (removed meanwhile): the message is the
    system's, not a guess at what stood there."""
    (root / "g").write_bytes(b"x")
    real = door.os.stat

    def gone(path, *args, dir_fd=None, **kwargs):
        if dir_fd is not None:
            raise FileNotFoundError(errno.ENOENT, "No such file or directory", path)
        return real(path, *args, dir_fd=dir_fd, **kwargs)

    monkeypatch.setattr(door.os, "stat", gone)
    with pytest.raises(FolderError) as exc:
        Folder(root).read_bytes("g/x.csv")
    assert message(exc) == f"{root}/g: Not a directory"


def test_a_folder_or_a_pipe_read_as_a_file_is_refused_with_what_it_is(root):
    (root / "d").mkdir()
    os.mkfifo(root / "p")
    here = Folder(root)
    with pytest.raises(FolderError) as exc:
        here.read_bytes("d")
    assert message(exc) == f"{root}/d: is a folder, not a regular file"
    with pytest.raises(FolderError) as exc:
        here.sha256("p")
    assert message(exc) == f"{root}/p: is a pipe, a device or a socket, not a regular file"


def test_a_pipe_is_never_waited_on(root):
    """Reading a named pipe nobody writes to is refused at once: it is opened without
    blocking (a blocking open would wait for a writer for ever)."""
    os.mkfifo(root / "p")
    errors: list[BaseException] = []

    def read() -> None:
        try:
            Folder(root).read_bytes("p")
        except BaseException as exc:  # noqa: BLE001 - handed to the test
            errors.append(exc)

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    reader.join(timeout=1.0)
    blocked = reader.is_alive()
    if blocked:  # release the open: a writer appears, then goes
        os.close(os.open(root / "p", os.O_WRONLY | os.O_NONBLOCK))
        reader.join(timeout=5.0)
    assert not blocked, "the read of a named pipe waited for a writer"
    assert len(errors) == 1 and isinstance(errors[0], FolderError)


def test_an_empty_name_is_not_a_file(root):
    with pytest.raises(FolderError) as exc:
        Folder(root, "sub").write_bytes("", b"x")
    assert message(exc) == f"{root}/sub: a file name is needed, not the folder"


def test_the_system_reason_is_the_message_and_a_permission_is_bad_input(root, monkeypatch):
    real = door.os.open

    def denied(path, flags, *args, **kwargs):
        if flags & os.O_CREAT:
            raise PermissionError(errno.EACCES, "Permission denied", path)
        return real(path, flags, *args, **kwargs)

    monkeypatch.setattr(door.os, "open", denied)
    with pytest.raises(FolderError) as exc:
        Folder(root).write_bytes("f.txt", b"x")
    assert message(exc) == f"{root}/f.txt: Permission denied"
    assert exc.value.exit_code == 2


def test_a_full_disk_is_a_failure_in_one_line(root, monkeypatch):
    real = door.os.open

    def full(path, flags, *args, **kwargs):
        if flags & os.O_CREAT:
            raise OSError(errno.ENOSPC, "No space left on device", path)
        return real(path, flags, *args, **kwargs)

    monkeypatch.setattr(door.os, "open", full)
    with pytest.raises(FolderError) as exc:
        Folder(root).write_bytes("f.txt", b"x")
    assert message(exc) == f"{root}/f.txt: No space left on device"
    assert exc.value.exit_code == 1


# ----------------------------------------------------------------------------- kinds


def test_kind_names_every_entry_without_following_links(root, outside):
    (root / "a" / "b").mkdir(parents=True)
    (root / "a" / "b" / "f").write_bytes(b"x")
    (root / "a" / "b" / "d").mkdir()
    (root / "a" / "b" / "l").symlink_to(outside / "secret.txt")
    os.mkfifo(root / "a" / "b" / "p")
    (root / "top").write_bytes(b"x")
    here = Folder(root)
    got = {n: here.kind(f"a/b/{n}") for n in ("f", "d", "l", "p", "none")}
    assert got == {"f": "file", "d": "dir", "l": "link", "p": "other", "none": None}
    assert here.kind("top") == "file" and here.kind("a") == "dir" and here.kind("") == "dir"
    assert here.kind("x/y/z") is None
    assert here.is_file("a/b/f") and not here.is_file("a/b/d") and not here.is_file("a/b/l")
    assert here.is_dir("a/b/d") and not here.is_dir("a/b/f") and here.is_dir()
    assert here.entries("a/b") == [("d", "dir"), ("f", "file"), ("l", "link"), ("p", "other")]
    assert here.entries("none") == []


def test_a_link_or_a_file_on_the_way_is_an_error_for_kind_and_false_for_is(root, outside):
    (root / "l").symlink_to(outside)
    (root / "f").write_bytes(b"x")
    here = Folder(root)
    with pytest.raises(FolderError, match="l: is a symbolic link"):
        here.kind("l/secret.txt")
    with pytest.raises(FolderError, match="f: is not a folder"):
        here.kind("f/x")
    assert not here.is_file("l/secret.txt") and not here.is_file("f/x")
    assert not here.is_dir("l/x") and not here.is_dir("f/x")


def test_the_folder_itself_named_as_a_link_missing_or_a_file(tmp_path, outside):
    (tmp_path / "link").symlink_to(outside)
    (tmp_path / "file").write_bytes(b"x")
    assert at(tmp_path / "link").kind() == "link"
    assert at(tmp_path / "nothing").kind() is None
    assert at(tmp_path / "nothing").entries() == []
    with pytest.raises(FolderError, match="file: is not a folder"):
        at(tmp_path / "file").kind()
    assert not Folder(tmp_path / "file").is_dir()
    with pytest.raises(FolderError, match="Not a directory"):
        Folder(tmp_path / "file").entries()
    assert Folder(tmp_path / "nothing").kind() is None


def test_at_walks_the_last_component_and_takes_dot_dot_as_named(tmp_path, outside):
    (tmp_path / "link").symlink_to(outside)
    with pytest.raises(FolderError, match=f"link: {LINK}"):
        at(tmp_path / "link").read_bytes("secret.txt")
    (tmp_path / "f").write_bytes(b"here")
    (tmp_path / "sub").mkdir()
    assert at(tmp_path / "sub" / "..").read_bytes("f") == b"here"
    assert at(tmp_path).read_bytes("f") == b"here"


def test_walk_lists_everything_below_depth_first_and_enters_no_link(root, outside):
    (root / "a" / "b").mkdir(parents=True)
    (root / "a" / "b" / "f").write_bytes(b"x")
    (root / "a" / "l").symlink_to(outside)
    (root / "z").write_bytes(b"x")
    assert list(Folder(root).walk()) == [
        ("a", "dir"), ("a/b", "dir"), ("a/b/f", "file"), ("a/l", "link"), ("z", "file"),
    ]  # fmt: skip
    assert list(Folder(root).walk("a/b")) == [("f", "file")]


# ----------------------------------------------------------------------------- reads


def test_a_size_limit_admits_its_size_and_refuses_one_byte_more(root):
    (root / "f").write_bytes(b"12345")
    here = Folder(root)
    assert here.read_bytes("f", max_bytes=5) == b"12345"
    assert here.read_bytes("f") == b"12345"
    with pytest.raises(FolderError) as exc:
        here.read_bytes("f", max_bytes=4)
    assert message(exc) == f"{root}/f: larger than 4 bytes"


def test_a_digest_admits_the_file_it_was_made_of_only(root):
    (root / "f").write_bytes(b"abc")
    here = Folder(root)
    good = door.sha256_bytes(b"abc")
    assert here.read_bytes("f", digest=good) == b"abc"
    assert here.read_text("f", digest=good) == "abc"
    assert here.sha256("f") == good
    with pytest.raises(FolderError, match="f: changed since it was written"):
        here.read_bytes("f", digest=door.sha256_bytes(b"abd"))


def test_the_digest_of_a_file_larger_than_a_read_block(root):
    data = bytes(range(256)) * 8200  # a little over 2 MiB
    (root / "big").write_bytes(data)
    assert Folder(root).sha256("big") == door.sha256_bytes(data)


def test_open_read_gives_an_ordinary_blocking_file(root):
    """The descriptors opened non-blocking (so that a pipe planted there cannot hang the
    open) are handed out blocking: the flag belongs to the open file, shared by every copy
    of the descriptor, and a reader expects a plain file."""
    (root / "f").write_bytes(b"abc")
    with Folder(root).open_read("f") as handle:
        assert os.get_blocking(handle.fileno())
        assert handle.read() == b"abc"


# ----------------------------------------------------------------------------- writes


def test_writes_make_their_folders_with_their_modes_whatever_the_umask(tmp_path):
    old = os.umask(0o077)
    try:
        here = Folder(tmp_path / "new" / "results")  # the root and its parent absent
        here.write_bytes("a/b/f.txt", b"x")
        here.mkdir("m/n")
        with here.open_write("w/x.bin") as handle:
            handle.write(b"y")
        here.move("a/b/f.txt", "moved/f.txt")
        lock = here.open_lock("locks/l")
        os.close(lock)
    finally:
        os.umask(old)
    base = tmp_path / "new" / "results"
    for name in ("a", "a/b", "m", "m/n", "w", "moved", "locks"):
        assert stat.S_IMODE((base / name).stat().st_mode) == 0o755, name
    for name in ("moved/f.txt", "w/x.bin"):
        assert stat.S_IMODE((base / name).stat().st_mode) == 0o644, name
    assert (base / "moved" / "f.txt").read_bytes() == b"x" and not (base / "a/b/f.txt").exists()
    assert (base / "locks" / "l").is_file()
    Folder(tmp_path / "new" / "results").write_bytes("g", b"again")  # the root exists now
    assert (base / "g").read_bytes() == b"again"


def test_a_link_at_the_name_is_replaced_never_written_through(root, outside):
    (root / "f").symlink_to(outside / "secret.txt")
    Folder(root).write_bytes("f", b"new")
    assert not (root / "f").is_symlink() and (root / "f").read_bytes() == b"new"
    assert (outside / "secret.txt").read_bytes() == b"SECRET"


def test_a_write_over_a_folder_fails_in_one_line_and_leaves_no_temporary(root):
    (root / "d").mkdir()
    (root / "d" / "keep").write_bytes(b"x")
    with pytest.raises(FolderError, match=r"/d: Is a directory$"):
        Folder(root).write_bytes("d", b"x")
    assert sorted(p.name for p in root.iterdir()) == ["d"]


@pytest.fixture()
def planted(monkeypatch):
    """The temporary name of the next write made known (its random part fixed), so a test
    can plant something there first."""
    monkeypatch.setattr(door.secrets, "token_hex", lambda n: "feedbeef")
    return lambda last: f".{last}.{os.getpid()}.feedbeef.tmp"


def test_a_link_planted_at_the_temporary_name_is_refused_not_followed(root, outside, planted):
    victim = outside / "secret.txt"
    absent = outside / "made.txt"
    (root / planted("a.txt")).symlink_to(victim)
    (root / planted("b.txt")).symlink_to(absent)
    here = Folder(root)
    for name in ("a.txt", "b.txt"):
        with pytest.raises(FolderError) as exc:
            here.write_bytes(name, b"through")
        assert exc.value.exit_code == 2
        with pytest.raises(FolderError):
            here.open_write(name)
        assert not (root / name).exists()
    assert victim.read_bytes() == b"SECRET" and not absent.exists()


def test_a_file_planted_at_the_temporary_name_is_never_written_through(root, outside, planted):
    """A hard link to a file outside (or any file) at the temporary name: the write is
    refused (``O_EXCL``), the file keeps its bytes."""
    victim = outside / "secret.txt"
    os.link(victim, root / planted("a.txt"))
    (root / planted("b.txt")).write_bytes(b"someone's")
    here = Folder(root)
    for name in ("a.txt", "b.txt"):
        with pytest.raises(FolderError, match="File exists"):
            here.write_bytes(name, b"XX")
        assert not (root / name).exists()
    assert victim.read_bytes() == b"SECRET"
    assert (root / planted("b.txt")).read_bytes() == b"someone's"


def inherited(fds: list[int]) -> list[int]:
    """The descriptors of ``fds`` a child process started with ``close_fds=False`` holds,
    open on the same file as here."""
    targets = {fd: os.readlink(f"/proc/self/fd/{fd}") for fd in fds}
    code = (
        "import json, os, sys\n"
        "out = []\n"
        "for fd, target in json.loads(sys.argv[1]).items():\n"
        "    try:\n"
        "        same = os.readlink(f'/proc/self/fd/{fd}') == target\n"
        "    except OSError:\n"
        "        same = False\n"
        "    if same:\n"
        "        out.append(int(fd))\n"
        "print(json.dumps(out))\n"
    )
    done = subprocess.run(
        [sys.executable, "-I", "-S", "-c", code, json.dumps(targets)],
        close_fds=False, capture_output=True, text=True, check=True,
    )  # fmt: skip
    return json.loads(done.stdout)


@pytest.mark.skipif(not Path("/proc/self/fd").is_dir(), reason="needs /proc")
def test_no_descriptor_the_door_hands_out_or_holds_reaches_a_child_process(root):
    """A command the caller starts while a write, a read or a lock is open does not inherit
    the door's descriptors: the staged file and its folder, the file read, the lock."""
    (root / "r").write_bytes(b"r")
    here = Folder(root)
    with here.open_write("top.bin") as top, here.open_write("sub/deep.bin") as deep:
        with here.open_read("r") as read:
            lock = here.open_lock("sub/lock")
            try:
                fds = [top.fileno(), top._dir_fd, deep.fileno(), deep._dir_fd, read.fileno(),
                       lock]  # fmt: skip
                for fd in fds:
                    assert fcntl.fcntl(fd, fcntl.F_GETFD) & fcntl.FD_CLOEXEC
                assert inherited(fds) == []
                os.set_inheritable(lock, True)  # the check itself can see an inherited one
                assert inherited(fds) == [lock]
            finally:
                os.close(lock)


def test_open_write_renames_into_place_on_success_only(root):
    here = Folder(root)
    writer = here.open_write("a/ok.bin")
    fd = writer.fileno()
    writer.write(b"ok")
    assert not (root / "a" / "ok.bin").exists()  # staged until closed
    writer.close()
    writer.close()  # a second close does nothing
    assert (root / "a" / "ok.bin").read_bytes() == b"ok"
    with pytest.raises(OSError, match="Bad file descriptor"):
        os.fstat(fd)  # the staged file's descriptor is closed with it
    with pytest.raises(RuntimeError, match="half-way"):
        with here.open_write("a/bad.bin") as handle:
            handle.write(b"half")
            raise RuntimeError("half-way")
    with here.open_write("a/closed.bin") as handle:
        handle.write(b"c")
        handle.close()
    assert (root / "a" / "closed.bin").read_bytes() == b"c"
    assert sorted(p.name for p in (root / "a").iterdir()) == ["closed.bin", "ok.bin"]


# ----------------------------------------------------------------------------- deletion


def test_remove_deletes_a_file_or_a_link_itself_and_says_what_is_missing(root, outside):
    (root / "a").mkdir()
    (root / "a" / "f").write_bytes(b"x")
    (root / "l").symlink_to(outside / "secret.txt")
    (root / "ld").symlink_to(outside)
    here = Folder(root)
    here.remove("a/f")
    here.remove("l")
    assert not (root / "a" / "f").exists() and not (root / "l").is_symlink()
    assert (outside / "secret.txt").read_bytes() == b"SECRET"
    here.remove("a/none")
    here.remove("none/f")
    with pytest.raises(FolderError) as exc:
        here.remove("a/none", missing_ok=False)
    assert message(exc) == f"{root}/a/none: not found" and exc.value.missing
    with pytest.raises(FolderError, match="none: not found"):
        here.remove("none/f", missing_ok=False)
    with pytest.raises(FolderError, match=f"ld: {LINK}"):
        here.remove("ld/secret.txt")
    assert (outside / "secret.txt").exists()


def test_remove_tree_deletes_a_folder_a_file_or_a_link_itself(root, outside):
    (root / "t" / "u").mkdir(parents=True)
    (root / "t" / "u" / "f").write_bytes(b"x")
    (root / "f").write_bytes(b"x")
    (root / "l").symlink_to(outside)
    here = Folder(root)
    here.remove_tree("t")
    here.remove_tree("f")
    here.remove_tree("l")
    assert sorted(root.iterdir()) == []
    assert (outside / "secret.txt").read_bytes() == b"SECRET"
    here.remove_tree("none")
    here.remove_tree("none/deeper")
    (root / "l").symlink_to(outside)
    with pytest.raises(FolderError, match=f"l: {LINK}"):
        here.remove_tree("l/secret.txt")
    assert (outside / "secret.txt").exists()


# ----------------------------------------------------------------------------- renames


def test_rename_and_move_say_what_is_missing(root):
    here = Folder(root)
    with pytest.raises(FolderError, match="x: not found") as exc:
        here.rename("x", "y")
    assert exc.value.missing
    with pytest.raises(FolderError) as exc:
        here.rename("a/x", "b/x")
    assert message(exc) == f"{root}/b/x: not in the folder of a/x"
    with pytest.raises(FolderError, match="x: not found"):
        here.move("x", "new/y")


def renameat2_exchange_works(tmp_path: Path) -> bool:
    """Whether this system swaps two names with ``renameat2(..., RENAME_EXCHANGE)``, asked
    directly (the flag's value from ``<linux/fs.h>``: ``1 << 1``)."""
    try:
        call = ctypes.CDLL(None, use_errno=True).renameat2
    except (OSError, AttributeError):
        return False
    probe = tmp_path / "probe"
    probe.mkdir()
    (probe / "p").write_bytes(b"p")
    (probe / "q").write_bytes(b"q")
    at_cwd = -100  # AT_FDCWD
    done = call(at_cwd, bytes(probe / "p"), at_cwd, bytes(probe / "q"), ctypes.c_uint(1 << 1))
    swapped = done == 0 and (probe / "p").read_bytes() == b"q"
    for name in ("p", "q"):
        (probe / name).unlink()
    probe.rmdir()
    return swapped


def test_exchange_really_swaps_where_the_system_can(root, tmp_path):
    if not renameat2_exchange_works(tmp_path):
        pytest.skip("renameat2(RENAME_EXCHANGE) is not supported here")
    (root / "new").mkdir()
    (root / "new" / "f").write_bytes(b"new")
    (root / "old").mkdir()
    (root / "old" / "f").write_bytes(b"old")
    (root / "a").mkdir()
    (root / "a" / "one").write_bytes(b"1")
    here = Folder(root)
    assert here.exchange("new", "old") is True
    assert (root / "old" / "f").read_bytes() == b"new"
    assert (root / "new" / "f").read_bytes() == b"old"
    assert here.exchange("a/one", "new") is True
    assert (root / "new").read_bytes() == b"1" and (root / "a" / "one" / "f").read_bytes() == b"old"


def test_exchange_with_a_missing_name_says_so(root):
    (root / "a").mkdir()
    ctypes.set_errno(0)
    with pytest.raises(FolderError) as exc:
        Folder(root).exchange("a", "b")
    assert message(exc) == f"{root}/b: not found" and exc.value.missing
    assert (root / "a").is_dir()


class NoRenameat2:
    """A C library whose ``renameat2`` fails with ``ENOSYS`` (an old kernel)."""

    def __init__(self, *args: object, **kwargs: object) -> None:
        def renameat2(*call: object) -> int:
            ctypes.set_errno(errno.ENOSYS)
            return -1

        self.renameat2 = renameat2


class OldLibc:
    """A C library without ``renameat2`` at all."""

    def __init__(self, *args: object, **kwargs: object) -> None:
        pass


@pytest.mark.parametrize("libc", [NoRenameat2, OldLibc])
def test_exchange_where_the_system_cannot_does_nothing(root, monkeypatch, libc):
    (root / "a").write_bytes(b"a")
    (root / "b").write_bytes(b"b")
    monkeypatch.setattr(door.ctypes, "CDLL", libc)
    assert Folder(root).exchange("a", "b") is False
    assert (root / "a").read_bytes() == b"a" and (root / "b").read_bytes() == b"b"


# ----------------------------------------------------------------------------- locks


def test_a_lock_is_a_blocking_descriptor_of_a_regular_file(root):
    fd = Folder(root).open_lock("d/l")
    try:
        assert stat.S_ISREG(os.fstat(fd).st_mode) and os.get_blocking(fd)
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    finally:
        os.close(fd)


def test_a_link_or_a_pipe_at_a_lock_name_is_refused_and_nothing_is_made(root, outside):
    (root / "l").symlink_to(outside / "made.txt")
    os.mkfifo(root / "p")
    here = Folder(root)
    with pytest.raises(FolderError) as exc:
        here.open_lock("l")
    assert message(exc) == f"{root}/l: {LINK}"
    assert not (outside / "made.txt").exists()
    with pytest.raises(FolderError) as exc:
        here.open_lock("p")
    assert message(exc) == f"{root}/p: is not a regular file"


# ----------------------------------------------------------------------------- cache


def test_a_cache_entry_that_is_a_link_is_dropped_and_its_target_kept(root, outside):
    cache = Cache(Folder(root))
    (root / "k.entry").symlink_to(outside / "secret.txt")
    assert cache.get("k") is None
    assert not (root / "k.entry").is_symlink()
    assert (outside / "secret.txt").read_bytes() == b"SECRET"
    assert cache.get("absent") is None


def test_a_cache_entry_without_its_newline_is_dropped(root):
    """The header alone (no newline), its digest that of the empty content: malformed."""
    cache = Cache(Folder(root))
    (root / "k.entry").write_bytes(CACHE_MAGIC + door.sha256_bytes(b"").encode())
    assert cache.get("k") is None
    assert not (root / "k.entry").exists()
    cache.put("e", b"")
    assert cache.get("e") == b""
    assert (root / "e.entry").read_bytes() == CACHE_MAGIC + door.sha256_bytes(b"").encode() + b"\n"


def test_a_lock_name_is_opened_without_waiting(root, monkeypatch):
    """A spy on the open's flags, for a security contract no file here can show: a device
    planted at a lock name (a terminal line waiting for its carrier) would hang a blocking
    open, and Linux opens a named pipe read-write at once either way, so only the flag tells.
    The lock's open must carry ``O_NONBLOCK`` (cleared once ``fstat`` found a regular file)
    and ``O_NOFOLLOW``."""
    real = door.os.open
    seen: list[int] = []

    def spy(path, flags, *args, **kwargs):
        if path == "l":
            seen.append(flags)
        return real(path, flags, *args, **kwargs)

    monkeypatch.setattr(door.os, "open", spy)
    os.close(Folder(root).open_lock("l"))
    assert len(seen) == 1
    assert seen[0] & os.O_NONBLOCK and seen[0] & os.O_NOFOLLOW
