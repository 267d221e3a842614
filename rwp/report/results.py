"""Read a results tree (``results/<experiment>/manifest.json`` and friends) for the report.

Only reads; never writes. Required files that are present but malformed raise
:class:`ReportInputError` with a one-line message naming the file and the field. Optional
inputs that are absent (no ``claims.csv`` yet, no ``deviations.yaml``) come back as ``None``
so the report can say "not available".
"""

from __future__ import annotations

import json
from collections.abc import Callable, Collection, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd
import yaml

from rwp.runs import tables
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

    def _read(self, reader: Callable[[Path], pd.DataFrame]) -> pd.DataFrame | None:
        """``reader(self.path)``, None if its file is absent; a bad file is a report error."""
        try:
            return reader(self.path)
        except FileNotFoundError:
            return None
        except tables.ResultFileError as exc:
            raise ReportInputError(str(exc)) from None

    def metrics(self) -> pd.DataFrame | None:
        """``metrics.csv`` as a frame (``rwp.runs.tables.read_metrics``), or None if absent."""
        return self._read(tables.read_metrics)

    def trajectories(self) -> pd.DataFrame | None:
        """The trajectories as a frame (``rwp.runs.tables.read_trajectories``), or None."""
        return self._read(tables.read_trajectories)

    def trajectories_path(self) -> Path | None:
        """The trajectories file of the folder (``trajectories.parquet`` or ``.csv``), or
        None; a cheap test, without reading it."""
        for name in TRAJECTORY_FILES:
            if (self.path / name).is_file():
                return self.path / name
        return None

    def provenance(self) -> dict[str, Any] | None:
        """``provenance.json`` as a dict, or None if absent."""
        return read_json(self.path / "provenance.json", required=False)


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


def read_json(path: Path, *, required: bool = True) -> dict[str, Any] | None:
    """Read a JSON object; None if absent and not ``required``."""
    if not path.is_file():
        if required:
            raise ReportInputError(f"{path}: file not found")
        return None
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        raise ReportInputError(f"{path}: invalid JSON at line {exc.lineno}: {exc.msg}") from None
    if not isinstance(data, dict):
        raise ReportInputError(f"{path}: top level must be a JSON object")
    return data


def read_csv(path: Path) -> pd.DataFrame | None:
    """Read a results CSV (``inf`` parsed as infinity); None if absent."""
    if not path.is_file():
        return None
    try:
        return pd.read_csv(path, keep_default_na=True)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        message = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise ReportInputError(f"{path}: unreadable CSV: {message}") from None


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
    for manifest_path in sorted(results_root.glob("*/manifest.json")):
        if names is not None and manifest_path.parent.name not in names:
            continue
        manifest = read_json(manifest_path)
        assert manifest is not None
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
    claims = read_csv(path)
    if claims is None:
        return None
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
