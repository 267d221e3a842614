"""Which experiments are the replication: ``experiments/replication.yaml``.

The replication is an explicit list of experiment stems. ``rwp reproduce`` runs exactly
those, ``rwp check`` (the claims gate) and the report cover exactly those, whatever else lies
in ``results/`` (a folder left by a deleted spec, a run of a user's own spec). A folder of
specs without the manifest (a user's own experiments folder) counts every spec in it.

A spec that is not part of the replication (a file outside the experiments folder, or one
not listed) is a user's own experiment: ``rwp run`` writes it to :data:`SCRATCH` unless
``--out`` says otherwise, so it never enters the committed ``results/``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path

from pydantic import BaseModel, ConfigDict, ValidationError, field_validator

from rwp.spec.safe_yaml import SpecError, load_yaml_file

#: The manifest's file name in the experiments folder.
MANIFEST = "replication.yaml"
#: Files of the experiments folder that are data, not experiment specs.
NOT_SPECS = frozenset({"claims.yaml", "deviations.yaml", MANIFEST})
#: A YAML file whose top level has one of these keys is not an experiment spec.
NOT_SPEC_KEYS = frozenset({"claims", "deviations", "replication"})
#: Where ``rwp run`` writes a spec that is not part of the replication (git-ignored).
SCRATCH = Path("runs")
#: The default results folder, relative to the working directory.
RESULTS = Path("results")


class ReplicationError(ValueError):
    """The manifest cannot be used (the message is one line naming the file and field)."""


class Manifest(BaseModel):
    """``experiments/replication.yaml``: the stems of the replication's experiments."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    replication: tuple[str, ...]

    @field_validator("replication")
    @classmethod
    def _unique(cls, names: tuple[str, ...]) -> tuple[str, ...]:
        if not names:
            raise ValueError("lists no experiment")
        seen: set[str] = set()
        for name in names:
            if name in seen:
                raise ValueError(f"{name!r} listed twice")
            seen.add(name)
        return names


Reader = Callable[[Path], object]


def _reader() -> Reader:
    """A reader of YAML files for one look at a folder: each file parsed once, None where
    it does not parse (the spec loader reports that file's errors)."""
    seen: dict[Path, object] = {}

    def read(path: Path) -> object:
        if path not in seen:
            try:
                seen[path] = load_yaml_file(path)
            except SpecError:
                seen[path] = None
        return seen[path]

    return read


def experiment_specs(experiments_dir: Path | str, read: Reader | None = None) -> list[Path]:
    """Every experiment spec of a folder: ``*.yaml`` except the data files.

    A file is left out by name (:data:`NOT_SPECS`) or by content (a top-level key of
    :data:`NOT_SPEC_KEYS`); a file that does not parse stays in, so its error is reported.
    ``read``: the YAML reader to use (a fresh one where not given).
    """
    read = read or _reader()
    specs = []
    for path in sorted(Path(experiments_dir).glob("*.yaml")):
        if path.name in NOT_SPECS:
            continue
        data = read(path)
        if isinstance(data, dict) and NOT_SPEC_KEYS & set(data):
            continue
        specs.append(path)
    return specs


def load_manifest(experiments_dir: Path | str) -> Manifest | None:
    """The folder's manifest, or None where the folder has none.

    Raises
    ------
    ReplicationError
        The manifest is not valid YAML, has unknown keys, or lists a stem twice.
    """
    path = Path(experiments_dir) / MANIFEST
    if not path.is_file():
        return None
    data = load_yaml_file(path, error=ReplicationError)
    try:
        return Manifest.model_validate(data)
    except ValidationError as exc:
        first = exc.errors()[0]
        loc = ".".join(str(p) for p in first["loc"]) or "(top level)"
        raise ReplicationError(f"{path}: {loc}: {first['msg']}") from None


def replication_specs(experiments_dir: Path | str, read: Reader | None = None) -> list[Path]:
    """The spec files of the replication, in manifest order (every spec without one);
    ``read``: the YAML reader to use (a fresh one where not given).

    Raises
    ------
    ReplicationError
        The manifest is malformed, or names an experiment with no spec in the folder.
    """
    folder = Path(experiments_dir)
    read = read or _reader()
    manifest = load_manifest(folder)
    if manifest is None:
        return experiment_specs(folder, read)
    specs = []
    for i, name in enumerate(manifest.replication):
        path = folder / f"{name}.yaml"
        if not path.is_file() or path.name in NOT_SPECS:
            raise ReplicationError(
                f"{folder / MANIFEST}: replication.{i}: no spec {path.name} in {folder}"
            )
        if _setup(read(path)) == "exploration":
            raise ReplicationError(
                f"{folder / MANIFEST}: replication.{i}: {path.name} has setup: exploration, "
                "a user's own experiment, not part of the replication"
            )
        specs.append(path)
    return specs


def _setup(data: object) -> object:
    """The ``setup`` field of a spec file's data, or None where it could not be read (the
    spec loader reports that file's errors)."""
    return data.get("setup") if isinstance(data, dict) else None


def split_specs(experiments_dir: Path | str) -> tuple[list[Path], list[Path]]:
    """The replication's spec files (:func:`replication_specs`) and the folder's other
    experiment specs (:func:`experiment_specs` not in the replication), each file parsed
    once.

    Raises
    ------
    ReplicationError
        As :func:`replication_specs`.
    """
    read = _reader()
    specs = replication_specs(experiments_dir, read)
    listed = {p.name for p in specs}
    return specs, [p for p in experiment_specs(experiments_dir, read) if p.name not in listed]


def replication_names(experiments_dir: Path | str) -> tuple[str, ...]:
    """The stems of :func:`replication_specs`."""
    return tuple(p.stem for p in replication_specs(experiments_dir))


def is_replication(spec: Path | str) -> bool:
    """Whether ``spec`` is one of the replication's spec files: the folder it is in has a
    manifest (:data:`MANIFEST`) that lists it. A spec elsewhere, even of the same name, is
    a user's own."""
    folder = Path(spec).resolve().parent
    if not (folder / MANIFEST).is_file():
        return False
    try:
        return Path(spec).stem in replication_names(folder)
    except ReplicationError:
        return False


def default_out(specs: Sequence[Path | str]) -> Path:
    """Where ``rwp run`` writes without ``--out``: ``results/`` for replication specs only,
    :data:`SCRATCH` as soon as one spec is a user's own (both in the working directory)."""
    if specs and all(is_replication(s) for s in specs):
        return RESULTS
    return SCRATCH


def listed_names(experiments_dir: Path | str) -> tuple[str, ...] | None:
    """The manifest's stems, or None where the folder has no manifest (then a report
    shows every experiment folder of its results tree, as before manifests existed)."""
    manifest = load_manifest(experiments_dir)
    return None if manifest is None else manifest.replication


def other_folders(results_root: Path | str, names: Sequence[str]) -> list[Path]:
    """Experiment folders of ``results_root`` (with a ``manifest.json``) that are not among
    ``names``: left by a deleted spec or by a run of another spec; never reported."""
    root = Path(results_root)
    return [p.parent for p in sorted(root.glob("*/manifest.json")) if p.parent.name not in names]
