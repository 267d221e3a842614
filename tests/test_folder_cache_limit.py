"""The cache's size limit (rwp.folder.Cache): an entry of 64 MiB is served, one byte more is
not even read but deleted and reported absent (a file planted there cannot make a reader
load any size it likes). The entries hold zeros, written sparse and hashed once."""

from __future__ import annotations

import hashlib
from pathlib import Path

from rwp.folder import CACHE_MAGIC, Cache, Folder

LIMIT = 64 * 2**20
HEAD = len(CACHE_MAGIC) + 64 + 1  # the magic, the hex digest, the newline


def zeros_digests(n: int) -> tuple[str, str]:
    """SHA-256 of ``n`` zero bytes and of ``n + 1``."""
    h = hashlib.sha256()
    block = bytes(2**20)
    for _ in range(n // len(block)):
        h.update(block)
    h.update(bytes(n % len(block)))
    more = h.copy()
    more.update(b"\0")
    return h.hexdigest(), more.hexdigest()


def write_entry(path: Path, digest: str, size: int) -> None:
    """A well-formed entry of ``size`` bytes in all: the header, then zeros (sparse)."""
    with path.open("wb") as handle:
        handle.write(CACHE_MAGIC + digest.encode() + b"\n")
        handle.truncate(size)


def test_an_entry_of_the_limit_is_served_one_byte_more_is_dropped(tmp_path):
    at, over = zeros_digests(LIMIT - HEAD)
    write_entry(tmp_path / "at.entry", at, LIMIT)
    write_entry(tmp_path / "over.entry", over, LIMIT + 1)
    cache = Cache(Folder(tmp_path))
    assert cache.get("over") is None
    assert not (tmp_path / "over.entry").exists()
    got = cache.get("at")
    assert got is not None and len(got) == LIMIT - HEAD and not any(got[:: 2**16])
