"""IPOPT solves stored by the digest of their inputs, so that a repeated run skips them.

A time-optimal solve (:meth:`rwp.limits.timeopt.TimeOptimal.solve`) is a deterministic
function of its inputs: the NLP (its case, horizon and problem, IPOPT's options, the
CasADi version and the sources that build the graph: :mod:`rwp.limits.timeopt`,
:mod:`rwp.limits.symbolic`, :mod:`rwp.model`, :mod:`rwp.jit`), the variable bounds and the
starting point. :func:`solve_key` digests exactly these (SHA-256); the point IPOPT
returns, its status, its iteration count and the wall time of the solve are stored under
that key, one ``.npz`` file each (numpy, no pickle). A hit returns what IPOPT returned
then, so results are the same bit for bit; the stored ``seconds`` are those of the solve
that computed it.

The folder is one rwp made (``<results>/.cache/ipopt``, see :func:`open_cache`) and is
reached through the results folder's door (:class:`rwp.folder.Cache`): nothing is
followed, and each entry carries the SHA-256 of its content, so an entry that is a link,
not a regular file, too large, truncated, edited or with one flipped bit is deleted and
treated as absent (the solve is recomputed and stored again), never served and never
fatal. Entries of older code stay until the folder is deleted (a run of ``limits`` stores
about 10 MB).

Written here because no library caches CasADi solves; ``joblib.Memory`` would pickle.
"""

from __future__ import annotations

import hashlib
import io
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from rwp.folder import Cache, Folder, FolderError

#: Sub-folder of the results folder's cache.
FOLDER = "ipopt"
#: Largest cache file read (a 200,000-step NLP's point is 4.8 MB).
MAX_BYTES = 64 * 2**20
#: Name ending of an entry (the door's cache format: a digest header, then the ``.npz``).
SUFFIX = ".npz.entry"


@dataclass(frozen=True)
class Stored:
    """What IPOPT returned for one solve."""

    w: NDArray
    status: str
    iterations: int
    seconds: float


def solve_key(problem_digest: str, *arrays: NDArray) -> str:
    """SHA-256 of the problem's digest and the solve's arrays (bounds, starting point)."""
    h = hashlib.sha256(problem_digest.encode())
    for a in arrays:
        a = np.ascontiguousarray(a, dtype=np.float64)
        h.update(str(a.shape).encode())
        h.update(a.tobytes())
    return h.hexdigest()


class SolveCache:
    """Stored solves in one folder of a results folder (see the module docstring)."""

    def __init__(self, folder: Folder) -> None:
        self.folder = folder
        self._entries = Cache(folder, SUFFIX, MAX_BYTES)

    def load(self, key: str, size: int) -> Stored | None:
        """The stored solve of ``key`` with a point of ``size`` values, or None."""
        content = self._entries.get(key)
        if content is None:
            return None
        try:
            with np.load(io.BytesIO(content), allow_pickle=False) as z:
                w = np.array(z["w"], dtype=np.float64)
                meta = json.loads(str(z["meta"][()]))
            out = Stored(w, str(meta["status"]), int(meta["iterations"]), float(meta["seconds"]))
        except Exception:  # noqa: BLE001 - any malformed entry (zip, npy, JSON): recomputed
            return None
        if out.w.shape != (size,) or meta.get("key") != key:
            return None
        return out

    def store(self, key: str, solve: Stored) -> None:
        """Store ``solve`` under ``key`` (staged and renamed by the door; never fatal)."""
        meta = {"key": key, "status": solve.status, "iterations": solve.iterations,
                "seconds": solve.seconds}  # fmt: skip
        buffer = io.BytesIO()
        np.savez(buffer, w=np.asarray(solve.w, dtype=np.float64), meta=np.array(json.dumps(meta)))
        self._entries.put(key, buffer.getvalue())


def open_cache(cache_dir: Path) -> SolveCache | None:
    """The solve cache under ``cache_dir`` (a results folder's ``.cache``), or None where
    ``cache_dir`` or its ``ipopt`` folder cannot be made a real folder (a link, a file)."""
    cache_dir = Path(cache_dir)
    folder = Folder(cache_dir.parent, f"{cache_dir.name}/{FOLDER}")
    try:
        folder.mkdir("")
    except FolderError:
        return None
    return SolveCache(folder)
