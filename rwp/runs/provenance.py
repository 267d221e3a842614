"""Provenance of an experiment's results: what produced them, recorded deterministically.

``provenance.json`` holds the spec's SHA-256, the spec as validated (after ``extends``
merging, with every default filled in) and the files it extends with their SHA-256, a hash
of the package's code, the hashes of the inputs read from other experiments, the git commit
and dirty flag, package versions, platform and Python. It holds no wall-clock time (the
run's wall times go to ``run.log``), so an unchanged rerun writes it byte for byte again.
"""

from __future__ import annotations

import errno
import hashlib
import importlib.metadata
import json
import os
import platform
import stat
import subprocess
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import rwp
from rwp import folder as door
from rwp.folder import FolderError
from rwp.runs.tables import OUTPUT_FORMATS

#: Distributions whose versions are recorded (absent ones are recorded as null).
PACKAGES = (
    "numpy",
    "scipy",
    "control",
    "pandas",
    "matplotlib",
    "pydantic",
    "PyYAML",
    "numba",
    "dask",
    "distributed",
    "pyarrow",
)

#: Paths of the repository whose uncommitted changes make the results "dirty".
TRACKED_PATHS = ("rwp", "experiments", "pyproject.toml", "requirements.lock")

PACKAGE_DIR = Path(rwp.__file__).resolve().parent
REPO_DIR = PACKAGE_DIR.parent


def sha256_bytes(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def sha256_file(path: Path | str) -> str:
    """SHA-256 of a spec or data file of the experiments folder: a regular file (a named
    pipe or a device is refused with OSError, never read until it ends)."""
    fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | os.O_CLOEXEC)
    with os.fdopen(fd, "rb") as handle:
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            raise OSError(errno.EINVAL, "not a regular file", str(path))
        os.set_blocking(fd, True)
        return sha256_bytes(handle.read())


def code_hash(package_dir: Path = PACKAGE_DIR) -> str:
    """SHA-256 over every ``*.py`` file of the package: relative path and content, sorted."""
    digest = hashlib.sha256()
    for path in sorted(package_dir.rglob("*.py")):
        if "__pycache__" in path.parts:
            continue
        digest.update(path.relative_to(package_dir).as_posix().encode() + b"\0")
        digest.update(path.read_bytes() + b"\0")
    return digest.hexdigest()


def package_versions(names: tuple[str, ...] = PACKAGES) -> dict[str, str | None]:
    """Installed version of each distribution, None where not installed."""
    out: dict[str, str | None] = {}
    for name in names:
        try:
            out[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            out[name] = None
    return out


def _git(args: list[str], cwd: Path) -> str | None:
    try:
        done = subprocess.run(
            ["git", *args], cwd=cwd, capture_output=True, text=True, timeout=10, check=False
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return done.stdout if done.returncode == 0 else None


def git_state(repo: Path = REPO_DIR) -> dict[str, Any]:
    """``{"commit": sha or None, "dirty": bool or None}``.

    Dirty means uncommitted or untracked changes under :data:`TRACKED_PATHS` (the code and
    the specs; the results folder itself does not count). None outside a git checkout.
    """
    commit = _git(["rev-parse", "HEAD"], repo)
    if commit is None:
        return {"commit": None, "dirty": None}
    status = _git(["status", "--porcelain", "--", *TRACKED_PATHS], repo)
    return {"commit": commit.strip(), "dirty": None if status is None else bool(status.strip())}


@dataclass(frozen=True)
class Environment:
    """What a run's provenance records of its surroundings, the same for every experiment
    of one run: the code hash, the git state and the package versions. Taken once per run
    (:func:`environment`) instead of once per experiment (a ``git status`` and a package
    metadata scan each)."""

    code_hash: str
    git: Mapping[str, Any] = field(default_factory=dict)
    packages: Mapping[str, str | None] = field(default_factory=dict)


def environment(package_dir: Path = PACKAGE_DIR, repo: Path = REPO_DIR) -> Environment:
    """The :class:`Environment` now: :func:`code_hash`, :func:`git_state`,
    :func:`package_versions`."""
    return Environment(code_hash(package_dir), git_state(repo), package_versions())


def platform_info() -> dict[str, str]:
    """Operating system, machine and Python implementation (no host name, no time)."""
    return {
        "system": platform.system(),
        "release": platform.release(),
        "machine": platform.machine(),
        "python_implementation": platform.python_implementation(),
    }


def display_path(path: Path | str) -> str:
    """A stable way to name a spec file: relative to the current folder when inside it."""
    path = Path(path)
    try:
        return path.resolve().relative_to(Path.cwd().resolve()).as_posix()
    except ValueError:
        return path.resolve().as_posix()


def build_provenance(
    name: str,
    spec_path: Path | str,
    inputs: Mapping[str, str | None],
    *,
    code: str | None = None,
    spec: Mapping[str, Any] | None = None,
    extends: Sequence[Path | str] = (),
    env: Environment | None = None,
) -> dict[str, Any]:
    """The provenance record of experiment ``name`` run from ``spec_path``.

    ``inputs`` maps files read from other experiments (``"search/ranked.csv"``) to their
    SHA-256 (None where absent); ``spec`` is the validated spec (``model_dump(mode="json")``)
    and ``extends`` the spec files it extends (nearest first) with their SHA-256. ``env``:
    the code hash, git state and package versions taken once for the run (taken here where
    not given); ``code`` overrides its code hash.
    """
    if code is None and env is not None:
        code = env.code_hash
    return {
        "experiment": name,
        "spec_file": display_path(spec_path),
        "spec_sha256": sha256_file(spec_path),
        "spec": dict(spec) if spec is not None else None,
        "extends": {display_path(p): sha256_file(p) for p in extends},
        "code_hash": code if code is not None else code_hash(),
        "inputs": dict(sorted(inputs.items())),
        "output_formats": dict(OUTPUT_FORMATS),
        "rwp_version": rwp.__version__,
        "git": dict(env.git) if env is not None else git_state(),
        "python": platform.python_version(),
        "platform": platform_info(),
        "packages": dict(env.packages) if env is not None else package_versions(),
    }


def replication_mismatch(folder: Path | str, spec_path: Path | str) -> str | None:
    """Why the results in ``folder`` are not those of the replication spec ``spec_path``, or
    None where they may be (a stale result is the cache's and the gate's business).

    The folder's ``provenance.json`` must name that spec file (or the file of that folder
    name and file name, in another copy of the checkout), or hold that spec's SHA-256 (an
    identical copy run from elsewhere is the same experiment), and must not be a user's own
    experiment (``setup: exploration``). A user's spec that shares a replication
    experiment's name and was run with ``--out results`` fails this: its folder is not the
    replication.
    """
    folder, spec_path = Path(folder), Path(spec_path)
    record = folder / "provenance.json"
    try:
        stored = json.loads(door.at(folder).read_bytes("provenance.json").decode("utf-8"))
    except FolderError as exc:
        if exc.missing:
            return None  # no results: "missing", not someone else's
        return f"{record}: {exc.reason}; run rwp reproduce"
    except (ValueError, RecursionError):
        return f"{record}: unreadable; run rwp reproduce"
    if not isinstance(stored, dict):
        return f"{record}: not a provenance record; run rwp reproduce"
    spec = stored.get("spec")
    if isinstance(spec, dict) and spec.get("setup") == "exploration":
        return (
            f"{folder}/: made by a user's own experiment (setup: exploration), not by the "
            f"replication spec {display_path(spec_path)}; run rwp reproduce"
        )
    try:
        same_content = stored.get("spec_sha256") == sha256_file(spec_path)
    except OSError:
        same_content = False
    named = stored.get("spec_file")
    same_file = False
    if isinstance(named, str) and named:
        try:
            stored_path, here = Path(named).resolve(), spec_path.resolve()
        except (OSError, RuntimeError, ValueError):
            stored_path = here = Path()
        # the same file, or the same place in another copy of the checkout (its folder and
        # name: ``experiments/<name>.yaml``); an edited replication spec is only stale
        same_file = stored_path != Path() and (
            stored_path == here or stored_path.parts[-2:] == here.parts[-2:]
        )
    if same_content or same_file:
        return None
    return (
        f"{folder}/: made from {named!r}, not from the replication spec "
        f"{display_path(spec_path)}: a user's own spec of the same name; run rwp reproduce "
        "(or run your spec with --out runs)"
    )


def replication_problems(
    results_root: Path | str, experiments_dir: Path | str, names: Sequence[str] | None = None
) -> list[str]:
    """:func:`replication_mismatch` for each experiment of the replication (``names``, or
    every ``*.yaml`` spec of ``experiments_dir``) that has results in ``results_root``."""
    root, specs = Path(results_root), Path(experiments_dir)
    stems = list(names) if names is not None else [p.stem for p in sorted(specs.glob("*.yaml"))]
    problems = []
    for name in stems:
        spec = specs / f"{name}.yaml"
        if not spec.is_file() or door.Folder(root).kind(name) not in ("dir", "link"):
            continue
        problem = replication_mismatch(root / name, spec)
        if problem:
            problems.append(problem)
    return problems
