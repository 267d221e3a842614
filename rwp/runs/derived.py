"""Files derived from several experiments (the claims check, the report): made again only
when what they are made from changed.

Each stage records, beside what it wrote, the SHA-256 of its inputs and of every file it
wrote (``<results>/claims.inputs.json`` for the claims check, ``<results>/figures/
report.inputs.json`` for the report, as the report's figures record theirs in
``figures/<key>.inputs.json``). A later run computes the inputs' digest again; where it is
the recorded one and every recorded output is present with its digest, the stage's files
are current and are kept as they are (not rewritten). Any change of an input (a result
file, a spec, ``claims.yaml``, the package's code, a package version, the formats asked
for) or of an output (edited, deleted, an extra figure) makes the stage run again.

The inputs of the claims check are every file of the experiments folder and every file
(but ``run.log``, wall-clock times only) of the results folder of each spec in it; the
report's are those of the experiments it reports plus ``claims.csv`` and
``deviations_measured.csv``. Both include the code hash of the package, the versions of
:data:`PACKAGES` and the Python version. This module imports nothing heavy, so that a run
with nothing to do does not import the libraries that would do it.
"""

from __future__ import annotations

import hashlib
import json
import platform
from collections.abc import Collection, Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

from rwp.folder import Folder, FolderError
from rwp.replication import NOT_SPECS
from rwp.runs import provenance

#: The claims check's record, relative to the results folder.
CLAIMS_RECORD = "claims.inputs.json"
#: The report's record, relative to the results folder.
REPORT_RECORD = "figures/report.inputs.json"
#: Folders whose every file is the report's: a file there that the record does not list
#: (or a listed one that is gone) makes the report run again.
REPORT_FOLDERS = ("figures",)
#: Distributions whose versions enter the digests (the results' packages and the image
#: library the report's page uses).
PACKAGES = (*provenance.PACKAGES, "pillow")
#: Files of an experiment folder that are not inputs of anything derived from it.
NOT_INPUTS = frozenset({"run.log"})


def _files(where: Folder, folder: str, skip: Collection[str] = ()) -> list[str]:
    """Every file under ``folder`` of ``where`` (relative to ``where``, recursively, sorted),
    links and pipes included (never entered), except those named in ``skip`` and byte-code
    caches; none where ``folder`` is a link or not a folder."""
    if not where.is_dir(folder):
        return []
    found = []
    for rel, kind in where.walk(folder):
        if "__pycache__" in rel.split("/") or kind == "dir":
            continue
        if rel.rpartition("/")[2] not in skip:
            found.append(f"{folder}/{rel}" if folder else rel)
    return sorted(found, key=lambda rel: rel.split("/"))  # as paths sort


def _add_file(digest: Any, label: str, where: Folder, rel: str) -> None:
    """Feed ``label`` and the SHA-256 of ``rel`` of ``where`` (or "absent") into ``digest``."""
    try:
        content = where.sha256(rel)
    except FolderError as exc:  # a link, a pipe, a device: never read, but counted
        content = "absent" if exc.missing else f"unreadable {exc.reason}"
    digest.update(f"{label}\0{content}\n".encode())


def environment_key(env: provenance.Environment | None = None) -> dict[str, Any]:
    """The code hash, the versions of :data:`PACKAGES` and the Python version; from ``env``
    (the run's :class:`~rwp.runs.provenance.Environment`) where given."""
    if env is None:
        env = provenance.Environment(provenance.code_hash(), packages={})
    known = dict(env.packages)
    missing = tuple(name for name in PACKAGES if name not in known)
    packages = {**known, **provenance.package_versions(missing)}
    return {
        "code_hash": env.code_hash,
        "packages": {name: packages[name] for name in PACKAGES},
        "python": platform.python_version(),
    }


def inputs_digest(
    results_root: Path,
    experiments_dir: Path,
    *,
    stage: str,
    folders: Iterable[str],
    files: Sequence[str] = (),
    key: Mapping[str, Any] | None = None,
) -> str:
    """SHA-256 of a stage's inputs: ``key`` (JSON), every file of ``experiments_dir``, every
    file of each of ``folders`` of ``results_root`` (but :data:`NOT_INPUTS`) and the
    ``files`` of ``results_root``, each with its relative name."""
    root, specs = Path(results_root), Path(experiments_dir)
    digest = hashlib.sha256()
    digest.update(json.dumps({"stage": stage, **(key or {})}, sort_keys=True).encode() + b"\n")
    spec_folder, results = Folder(specs), Folder(root)
    for rel in _files(spec_folder, ""):
        _add_file(digest, f"experiments/{rel}", spec_folder, rel)
    for name in sorted(set(folders)):
        present = "present" if results.is_dir(name) else "absent"
        digest.update(f"folder {name} {present}\n".encode())
        for rel in _files(results, name, NOT_INPUTS):
            _add_file(digest, f"results/{rel}", results, rel)
    for rel in files:
        _add_file(digest, f"results/{rel}", results, rel)
    return digest.hexdigest()


def spec_stems(experiments_dir: Path) -> list[str]:
    """Stems of the experiments folder's ``*.yaml`` files but its data files (a superset
    of the experiment specs, whose results the claims check may read)."""
    return [p.stem for p in sorted(Path(experiments_dir).glob("*.yaml")) if p.name not in NOT_SPECS]


def claims_digest(
    results_root: Path, experiments_dir: Path, *, env: Mapping[str, Any] | None = None
) -> str:
    """The claims check's :func:`inputs_digest` (``env``: :func:`environment_key`, taken
    here where not given)."""
    return inputs_digest(
        results_root,
        experiments_dir,
        stage="claims",
        folders=spec_stems(experiments_dir),
        key=env if env is not None else environment_key(),
    )


def claims_files_digest(experiments_dir: Path, *, env: Mapping[str, Any] | None = None) -> str:
    """SHA-256 of ``claims.yaml`` and ``deviations.yaml`` with :func:`environment_key`:
    what decides whether those two files load."""
    digest = hashlib.sha256()
    key = env if env is not None else environment_key()
    digest.update(json.dumps(key, sort_keys=True).encode() + b"\n")
    for name in ("claims.yaml", "deviations.yaml"):
        _add_file(digest, name, Folder(experiments_dir), name)
    return digest.hexdigest()


def report_digest(
    results_root: Path,
    experiments_dir: Path,
    *,
    formats: Sequence[str],
    names: Collection[str] | None,
    env: Mapping[str, Any] | None = None,
) -> str:
    """The report's :func:`inputs_digest`: the experiments it reports (``names``, or every
    folder with a ``manifest.json`` where None), ``claims.csv``, ``deviations_measured.csv``,
    the formats of its figures and the names asked for (``env``: :func:`environment_key`)."""
    root = Path(results_root)
    if names is None:
        results = Folder(root)
        folders = [n for n, kind in results.entries() if kind == "dir"
                   and results.is_file(f"{n}/manifest.json")]  # fmt: skip
    else:
        folders = list(names)
    key = {
        **(env if env is not None else environment_key()),
        "formats": list(formats),
        "names": None if names is None else sorted(names),
    }
    return inputs_digest(
        root,
        experiments_dir,
        stage="report",
        folders=folders,
        files=("claims.csv", "deviations_measured.csv"),
        key=key,
    )


def write_record(
    results_root: Path,
    record: str,
    digest: str,
    outputs: Iterable[str],
    **fields: Any,
) -> None:
    """Write the record ``record`` (relative to ``results_root``): the inputs' ``digest``,
    the SHA-256 of each of ``outputs`` (relative names of files now present) and
    ``fields``."""
    where = Folder(results_root)
    written = {rel: where.sha256(rel) for rel in sorted(set(outputs))}
    data = {**fields, "digest": digest, "outputs": written}
    where.write_text(record, json.dumps(data, indent=2, sort_keys=True) + "\n")


def read_record(results_root: Path, record: str) -> dict[str, Any] | None:
    """The record ``record`` (relative to ``results_root``) as written by
    :func:`write_record`, or None where it is missing or unreadable."""
    try:
        data = json.loads(Folder(results_root).read_bytes(record).decode("utf-8"))
    except (FolderError, ValueError, RecursionError):
        return None
    return data if isinstance(data, dict) else None


def current_record(
    results_root: Path,
    record: str,
    digest: str,
    folders: Sequence[str] = (),
) -> dict[str, Any] | None:
    """The record ``record`` if the stage's files are current: it holds ``digest``, every
    output it lists has its recorded SHA-256, and each of ``folders`` holds no file but the
    listed outputs and the record. None otherwise (or where there is no readable record)."""
    root = Path(results_root)
    where = Folder(root)
    data = read_record(root, record)
    if data is None or data.get("digest") != digest:
        return None
    outputs = data.get("outputs")
    if not isinstance(outputs, dict) or not outputs:
        return None
    for rel, expected in outputs.items():
        try:
            if where.sha256(rel) != expected:
                return None
        except FolderError:
            return None
    for folder in folders:
        listed = {rel for rel in outputs if rel.startswith(f"{folder}/")}
        if folder_files(root, folder) - {record} != listed:
            return None
    return data


def folder_files(results_root: Path, folder: str) -> set[str]:
    """Relative names (to ``results_root``) of every file under its ``folder``."""
    return set(_files(Folder(results_root), folder))
