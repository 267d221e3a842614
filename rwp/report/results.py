"""Read a results tree (``results/<experiment>/manifest.json`` and friends) for the report.

Only reads; never writes. Every file is read through the results folder's door
(:mod:`rwp.folder`: confined names, no link followed, regular files only), and a file of an
experiment only if its ``manifest.json`` digests it and it still has that digest
(:func:`result_bytes`): the report renders verified files only. An edited result file is
refused, one line naming it ("changed since it was written ... run the experiment again");
a file the manifest does not list is never read (absent for an optional input). Required
files that are present but malformed raise :class:`ReportInputError` with a one-line
message naming the file and the field. Optional inputs that are absent (no ``claims.csv``
yet, no ``deviations.yaml``) come back as ``None`` so the report can say "not available".
"""

from __future__ import annotations

import io
import json
from collections.abc import Callable, Collection, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd
import yaml

from rwp import folder as door
from rwp.folder import Folder, FolderError
from rwp.runs import tables
from rwp.runs.store import reserved_name
from rwp.spec.safe_yaml import load_yaml_file

#: Order of setups everywhere in the report: as printed first, then readings, then
#: reconstructed setups; anything else last.
SETUP_ORDER = ("as_printed", "reading", "reconstructed")

#: Figure kinds drawn in the paper's form (file stems of the per-experiment figures).
PAPER_FIGURE_KINDS = ("fig2", "fig3")

#: Names a simulation's trajectories file may have (Parquet, or CSV in older trees).
TRAJECTORY_FILES = ("trajectories.parquet", "trajectories.csv")

CLAIMS_COLUMNS = ("claim_id", "setup", "published", "measured", "verdict", "reason")
#: Columns of claims.csv holding names (read as text, an empty cell as "").
ID_COLUMNS = ("claim_id", "setup", "experiment", "verdict")
MANIFEST_KEYS = ("name", "title", "kind")


class ReportInputError(ValueError):
    """A result or experiment file the report reads is malformed (message names file/field)."""


@dataclass(frozen=True)
class Experiment:
    """One experiment folder of a results tree.

    Attributes
    ----------
    name : str
        Folder name (the spec file stem).
    path : Path
        The folder.
    manifest : dict
        Contents of ``manifest.json``.
    """

    name: str
    path: Path
    manifest: dict[str, Any] = field(repr=False)

    @property
    def kind(self) -> str:
        return str(self.manifest.get("kind", "simulation"))

    @property
    def title(self) -> str:
        return str(self.manifest.get("title") or self.name)

    @property
    def setup(self) -> str:
        return str(self.manifest.get("setup") or "")

    @property
    def reading(self) -> str:
        return str(self.manifest.get("reading") or "")

    @property
    def description(self) -> str:
        return str(self.manifest.get("description") or "")

    def figures(self) -> list[dict[str, str]]:
        """Manifest figure entries ``{"file", "svg", "caption"}`` (paths inside the folder)."""
        return _entries(self, "figures")

    def tables(self) -> list[dict[str, str]]:
        """Manifest table entries ``{"file", "caption"}`` (paths inside the folder)."""
        return _entries(self, "tables")

    def figure_kind(self) -> str | None:
        """``fig2`` or ``fig3`` if the experiment has a figure in the paper's form, else None.

        Taken from ``manifest["figure_kind"]`` when present, otherwise from the stem of a
        manifest figure named ``fig2.png`` / ``fig3.png``.
        """
        explicit = self.manifest.get("figure_kind")
        if explicit in PAPER_FIGURE_KINDS:
            return str(explicit)
        stems = {Path(entry["file"]).stem for entry in self.figures()}
        for kind in PAPER_FIGURE_KINDS:
            if kind in stems:
                return kind
        return None

    @property
    def digests(self) -> dict[str, str]:
        """The manifest's ``files`` (name -> SHA-256): the only files the report reads."""
        files = self.manifest.get("files")
        return {str(k): str(v) for k, v in files.items()} if isinstance(files, dict) else {}

    def _read(self, reader: Callable[..., pd.DataFrame], name: str) -> pd.DataFrame | None:
        """``reader(self.path, digests)``, None if ``name`` is not among the digested outputs;
        a bad or changed file is a report error."""
        if name not in self.digests:
            return None
        try:
            return reader(self.path, digests=self.digests)
        except FileNotFoundError:
            raise ReportInputError(f"{self.path / name}: listed in manifest.json, missing; "
                                   "run the experiment again") from None  # fmt: skip
        except tables.ResultFileError as exc:
            raise ReportInputError(str(exc)) from None

    def metrics(self) -> pd.DataFrame | None:
        """``metrics.csv`` as a frame (``rwp.runs.tables.read_metrics``, verified against the
        manifest), or None if absent."""
        return self._read(tables.read_metrics, tables.METRICS_FILE)

    def trajectories(self) -> pd.DataFrame | None:
        """The trajectories as a frame (``rwp.runs.tables.read_trajectories``, verified), or
        None."""
        path = self.trajectories_path()
        return None if path is None else self._read(tables.read_trajectories, path.name)

    def trajectories_path(self) -> Path | None:
        """The trajectories file of the folder (``trajectories.parquet`` or ``.csv``) if the
        manifest digests it, or None; a cheap test, without reading it."""
        for name in TRAJECTORY_FILES:
            if name in self.digests:
                return self.path / name
        return None

    def has(self, name: str) -> bool:
        """Whether ``name`` is among the digested outputs and a regular file; its content is
        verified when read. A link or a pipe there (or on its way) is refused, one line."""
        if door.confined(name) not in self.digests:
            return False
        try:
            kind = door.at(self.path).kind(name)
        except FolderError as exc:
            raise ReportInputError(str(exc)) from None
        if kind in ("link", "other"):
            what = "a symbolic link" if kind == "link" else "not a regular file"
            raise ReportInputError(f"{self.path / name}: is {what}; not read")
        return kind == "file"

    def read_bytes(self, name: str) -> bytes:
        """The bytes of ``name``, verified against the manifest (:func:`result_bytes`)."""
        return result_bytes(self.path.parent, f"{self.path.name}/{name}", self.digests)

    def read_csv(self, name: str) -> pd.DataFrame | None:
        """A CSV of the folder, verified (:func:`result_csv`); None if not digested."""
        return result_csv(self.path.parent, f"{self.path.name}/{name}", self.digests)

    def read_json(self, name: str) -> dict[str, Any] | None:
        """A JSON object of the folder, verified (:func:`result_json`); None if not digested."""
        return result_json(self.path.parent, f"{self.path.name}/{name}", self.digests)

    def provenance(self) -> dict[str, Any] | None:
        """``provenance.json`` as a dict (verified), or None if absent."""
        return self.read_json("provenance.json")


def _entries(exp: Experiment, key: str) -> list[dict[str, str]]:
    raw = exp.manifest.get(key) or []
    where = exp.path / "manifest.json"
    if not isinstance(raw, list):
        raise ReportInputError(f"{where}: field {key!r} must be a list")
    out = []
    for i, entry in enumerate(raw):
        if not isinstance(entry, Mapping) or not isinstance(entry.get("file"), str):
            raise ReportInputError(f"{where}: field {key}[{i}].file must be a string")
        out.append({k: str(v) for k, v in entry.items() if v is not None})
    return out


def _raw(where: Folder, name: str) -> bytes | None:
    """The bytes of ``name`` (not verified: a file with no manifest, as ``claims.csv``),
    None if absent; refused (a link, a pipe, a name leaving the folder) as a report error."""
    try:
        return where.read_bytes(name)
    except FolderError as exc:
        if exc.missing:
            return None
        raise ReportInputError(str(exc)) from None


def _claims_output(results_root: Path, name: str) -> bytes | None:
    """The bytes of ``name``, a file of the results folder itself (``claims.csv``,
    ``deviations_measured.csv``), None if absent. Where the claims check's record
    (:data:`rwp.runs.derived.CLAIMS_RECORD`) lists the file, its bytes must have the
    recorded SHA-256: a table edited after the check wrote it is refused, never shown as a
    verdict. A folder without that record (one made by hand) is read as it is.

    Raises
    ------
    ReportInputError
        The file is refused by the door, or differs from the one the claims check wrote.
    """
    from rwp.runs.derived import CLAIMS_RECORD, read_record
    from rwp.runs.provenance import sha256_bytes

    root = Path(results_root)
    data = _raw(Folder(root), name)
    if data is None:
        return None
    record = read_record(root, CLAIMS_RECORD)
    outputs = record.get("outputs") if isinstance(record, dict) else None
    expected = outputs.get(name) if isinstance(outputs, dict) else None
    if expected is not None and sha256_bytes(data) != expected:
        raise ReportInputError(
            f"{root / name}: not the file the claims check wrote (its SHA-256 differs from "
            f"{CLAIMS_RECORD}); run rwp reproduce to judge the claims again"
        )
    return data


def result_bytes(
    results_root: Path, relative: str, digests: Mapping[str, str] | None = None
) -> bytes:
    """The bytes of ``<experiment>/<name>`` (``relative``) of the results folder, read
    through the door only if the experiment's ``manifest.json`` digests ``name`` and the
    bytes have that digest (``digests``: the manifest's ``files``, read here where not given).

    Raises
    ------
    ReportInputError
        The name leaves the folder, is not among the digested outputs, is a link or a pipe
        (anywhere on its way), is missing, or changed since it was written (one line).
    """
    name = door.confined(relative)
    parts = name.split("/") if name else []
    if len(parts) < 2:
        raise ReportInputError(f"{Path(results_root) / str(relative)}: not a file of an "
                               f"experiment folder of {results_root}")  # fmt: skip
    exp, rest = parts[0], "/".join(parts[1:])
    if digests is None:
        manifest = _manifest(Folder(results_root, exp))
        files = manifest.get("files") if manifest else None
        digests = files if isinstance(files, dict) else {}
    if rest not in digests:
        raise ReportInputError(f"{Path(results_root) / name}: not among the digested outputs "
                               f"of {exp}/manifest.json; not read")  # fmt: skip
    try:
        return Folder(results_root, exp).read_bytes(rest, digest=str(digests[rest]))
    except FolderError as exc:
        raise ReportInputError(str(exc)) from None


def _listed(results_root: Path, relative: str, digests: Mapping[str, str] | None) -> bool:
    name = door.confined(relative)
    if name is None:
        raise ReportInputError(f"{Path(results_root) / str(relative)}: not a relative name "
                               "inside the results folder; not read")  # fmt: skip
    exp, _, rest = name.partition("/")
    if digests is None:
        manifest = _manifest(Folder(results_root, exp))
        files = manifest.get("files") if manifest else None
        digests = files if isinstance(files, dict) else {}
    return rest in digests


def result_csv(
    results_root: Path, relative: str, digests: Mapping[str, str] | None = None
) -> pd.DataFrame | None:
    """A results CSV of an experiment (``inf`` parsed as infinity), verified
    (:func:`result_bytes`); None if the manifest does not list it."""
    if not _listed(results_root, relative, digests):
        return None
    return _csv(result_bytes(results_root, relative, digests), Path(results_root) / relative)


def result_json(
    results_root: Path, relative: str, digests: Mapping[str, str] | None = None
) -> dict[str, Any] | None:
    """A JSON object of an experiment, verified (:func:`result_bytes`); None if the
    manifest does not list it."""
    if not _listed(results_root, relative, digests):
        return None
    return _json(result_bytes(results_root, relative, digests), Path(results_root) / relative)


def _manifest(where: Folder) -> dict[str, Any] | None:
    data = _raw(where, "manifest.json")
    return None if data is None else _json(data, where.path / "manifest.json")


def _json(data: bytes, path: Path) -> dict[str, Any]:
    try:
        parsed = json.loads(data.decode("utf-8"))
    except UnicodeDecodeError:
        raise ReportInputError(f"{path}: not UTF-8 text") from None
    except json.JSONDecodeError as exc:
        raise ReportInputError(f"{path}: invalid JSON at line {exc.lineno}: {exc.msg}") from None
    except RecursionError:
        raise ReportInputError(f"{path}: nested too deeply") from None
    if not isinstance(parsed, dict):
        raise ReportInputError(f"{path}: top level must be a JSON object")
    return parsed


def _csv(data: bytes, path: Path) -> pd.DataFrame:
    try:
        return pd.read_csv(io.BytesIO(data), keep_default_na=True)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        message = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise ReportInputError(f"{path}: unreadable CSV: {message}") from None


def source_csv(results_root: Path, source: str) -> pd.DataFrame | None:
    """A CSV the report quotes, named relative to the results folder: an experiment's
    (``<experiment>/<name>``, verified: :func:`result_csv`) or one of the folder's own
    (``claims.csv``, through the door: :func:`read_csv`)."""
    name = door.confined(source)
    if name is not None and "/" not in name:
        data = _claims_output(results_root, name)
        return None if data is None else _csv(data, Path(results_root) / name)
    return result_csv(results_root, source)


def source_json(results_root: Path, source: str) -> dict[str, Any] | None:
    """A JSON object the report quotes (see :func:`source_csv`); None if absent."""
    name = door.confined(source)
    if name is not None and "/" not in name:
        data = _claims_output(results_root, name)
        return None if data is None else _json(data, Path(results_root) / name)
    return result_json(results_root, source)


def read_json(path: Path, *, required: bool = True) -> dict[str, Any] | None:
    """Read a JSON object through the door (its last component no link, a regular file);
    None if absent and not ``required``. Not verified: for files no manifest digests."""
    path = Path(path)
    data = _raw(Folder(path.parent), path.name)
    if data is None:
        if required:
            raise ReportInputError(f"{path}: file not found")
        return None
    return _json(data, path)


def read_csv(path: Path) -> pd.DataFrame | None:
    """Read a results CSV through the door (``inf`` parsed as infinity); None if absent.
    Not verified: for files no manifest digests (``claims.csv``); an experiment's file is
    read with :func:`result_csv`."""
    path = Path(path)
    data = _raw(Folder(path.parent), path.name)
    return None if data is None else _csv(data, path)


def setup_rank(setup: str) -> int:
    """Position of a setup in :data:`SETUP_ORDER` (unknown setups last)."""
    return SETUP_ORDER.index(setup) if setup in SETUP_ORDER else len(SETUP_ORDER)


def load_experiments(results_root: Path, names: Collection[str] | None = None) -> list[Experiment]:
    """Every ``<results_root>/<name>/manifest.json``, simulations first, then analyses;
    only the experiments ``names`` where given (the replication's, ``rwp.replication``).

    Within a kind, experiments are ordered by setup (:data:`SETUP_ORDER`), then by name.
    """
    results_root = Path(results_root)
    found = []
    for name, kind in Folder(results_root).entries():
        if (names is not None and name not in names) or name.startswith(".") or reserved_name(name):
            continue
        if kind == "link":  # never entered: an experiment folder is one rwp wrote here
            raise ReportInputError(f"{results_root / name}: is a symbolic link; rwp reports "
                                   "no experiment folder through a link")  # fmt: skip
        if kind != "dir":
            continue
        manifest_path = results_root / name / "manifest.json"
        manifest = _manifest(Folder(results_root, name))
        if manifest is None:
            continue
        for key in MANIFEST_KEYS:
            if key not in manifest:
                raise ReportInputError(f"{manifest_path}: missing field {key!r}")
        found.append(Experiment(manifest_path.parent.name, manifest_path.parent, manifest))

    def order(exp: Experiment) -> tuple[int, int, str]:
        return (0 if exp.kind == "simulation" else 1, setup_rank(exp.setup), exp.name)

    return sorted(found, key=order)


def load_claims(results_root: Path) -> pd.DataFrame | None:
    """``results/claims.csv`` (None if absent); refuses a file without the claim columns."""
    path = Path(results_root) / "claims.csv"
    data = _claims_output(results_root, path.name)
    if data is None:
        return None
    claims = _csv(data, path)
    for column in CLAIMS_COLUMNS:
        if column not in claims.columns:
            raise ReportInputError(f"{path}: missing column {column!r}")
    # Names as text, an empty cell as "" (pandas reads it as NaN, and keeps NaN through
    # astype(str)): a claim that applies to no experiment of a setup has no experiment.
    for column in ID_COLUMNS:
        if column in claims.columns:
            claims[column] = claims[column].fillna("").astype(str)
    return claims


def load_deviations(experiments_dir: Path) -> list[dict[str, Any]] | None:
    """Entries of ``experiments/deviations.yaml`` (None if absent), loaded safely.

    The file is a list of mappings, or a mapping with a ``deviations`` list.
    """
    path = Path(experiments_dir) / "deviations.yaml"
    if not path.is_file():
        return None
    try:
        data = load_yaml_file(path, ReportInputError)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        raise ReportInputError(f"{path}: invalid YAML{where}") from None
    if data is None:
        return []
    if isinstance(data, Mapping):
        if "deviations" not in data:
            raise ReportInputError(f"{path}: expected a list or a 'deviations' field")
        data = data["deviations"]
    if not isinstance(data, list):
        raise ReportInputError(f"{path}: field 'deviations' must be a list")
    for i, entry in enumerate(data):
        if not isinstance(entry, Mapping):
            raise ReportInputError(f"{path}: entry {i} must be a mapping")
    return [dict(entry) for entry in data]


def load_claim_statements(experiments_dir: Path) -> dict[str, str] | None:
    """``{claim id: statement}`` of ``experiments/claims.yaml`` in file order (None if absent).

    Read with the claims loader :func:`rwp.claims.load_claims` (safe YAML, validated); a
    malformed file raises :class:`ReportInputError` with its one-line message.
    """
    path = Path(experiments_dir) / "claims.yaml"
    if not path.is_file():
        return None
    from rwp.claims import ClaimsError, load_claims  # only where the report shows claims

    try:
        claims = load_claims(path)
    except ClaimsError as exc:
        raise ReportInputError(str(exc)) from None
    return {claim.id: claim.statement for claim in claims.claims}
