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

The folder is one rwp made (``<results>/.cache/ipopt``, see :func:`open_cache`). Nothing
is followed: a folder or file that is a symbolic link, or a file that is not regular, too
large or not as written, is treated as absent (the solve is recomputed and stored again).
The cache is an optimisation only: a failed read or write never fails a run. Entries of
older code stay until the folder is deleted (a run of ``limits`` stores about 10 MB).

Written here because no library caches CasADi solves; ``joblib.Memory`` would pickle.
"""

from __future__ import annotations

import hashlib
import json
import os
import secrets
import stat
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

#: Sub-folder of the results folder's cache.
FOLDER = "ipopt"
#: Largest cache file read (a 200,000-step NLP's point is 4.8 MB).
MAX_BYTES = 64 * 2**20
_FILE_MODE = 0o644
_DIR_MODE = 0o755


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


def _real_dir(path: Path) -> bool:
    """Create ``path`` if absent; True only when it is a directory and not a link."""
    try:
        os.mkdir(path, _DIR_MODE)
    except FileExistsError:
        pass
    except OSError:
        return False
    try:
        return stat.S_ISDIR(os.lstat(path).st_mode)
    except OSError:
        return False


class SolveCache:
    """Stored solves in one folder (see the module docstring)."""

    def __init__(self, folder: Path) -> None:
        self.folder = Path(folder)

    def load(self, key: str, size: int) -> Stored | None:
        """The stored solve of ``key`` with a point of ``size`` values, or None."""
        path = self.folder / f"{key}.npz"
        try:
            fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK)
        except OSError:
            return None
        try:
            with os.fdopen(fd, "rb") as fh:
                st = os.fstat(fh.fileno())
                if not stat.S_ISREG(st.st_mode) or st.st_size > MAX_BYTES:
                    return None
                with np.load(fh, allow_pickle=False) as z:
                    w = np.array(z["w"], dtype=np.float64)
                    meta = json.loads(str(z["meta"][()]))
            out = Stored(w, str(meta["status"]), int(meta["iterations"]), float(meta["seconds"]))
        except (OSError, ValueError, KeyError, TypeError, EOFError):
            return None
        if out.w.shape != (size,) or meta.get("key") != key:
            return None
        return out

    def store(self, key: str, solve: Stored) -> None:
        """Write ``solve`` under ``key`` atomically (a temporary file, then a rename)."""
        meta = {"key": key, "status": solve.status, "iterations": solve.iterations,
                "seconds": solve.seconds}  # fmt: skip
        tmp = self.folder / f".{key}.{os.getpid()}.{secrets.token_hex(4)}.tmp"
        try:
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW, _FILE_MODE)
            with os.fdopen(fd, "wb") as fh:
                w = np.asarray(solve.w, dtype=np.float64)
                np.savez(fh, w=w, meta=np.array(json.dumps(meta)))
            os.replace(tmp, self.folder / f"{key}.npz")
        except OSError:
            try:
                os.unlink(tmp)
            except OSError:
                pass


def open_cache(cache_dir: Path) -> SolveCache | None:
    """The solve cache under ``cache_dir`` (a results folder's ``.cache``), or None where
    ``cache_dir`` or its ``ipopt`` folder is not a real directory (a link, a file)."""
    folder = Path(cache_dir) / FOLDER
    if not (_real_dir(Path(cache_dir)) and _real_dir(folder)):
        return None
    return SolveCache(folder)
