"""Stage 1 of a run, the plan: spec files -> planned experiments, in dependency order, with
the inputs each reads from other experiments and the overrides it takes from them.

:func:`plan` loads every spec first (so a bad spec stops everything before anything is
written), adds the dependencies found beside them, and orders them so every experiment runs
after what it depends on (``depends_on`` and ``reconstructed_from``).
:func:`expected_provenance` is what a run of one planned experiment records now: the cache
(``rwp.runs.cache``), the execute stage (``rwp.runs.execute``) and the claims gate compare it
with the stored one. Nothing here writes a file.
"""

from __future__ import annotations

import difflib
import graphlib
import io
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from rwp.folder import Folder, FolderError
from rwp.runs import store
from rwp.runs.provenance import (
    Environment,
    build_provenance,
    display_path,
    sha256_bytes,
    sha256_file,
)
from rwp.spec.load import SpecError, load_merged, validate_spec
from rwp.spec.schema import (
    AnalysisSpec,
    SimulationSpec,
    check_key_values,
    figure_formats,
    option_names,
)
from rwp.spec.yaml11 import warn_yaml11_strings

Spec = SimulationSpec | AnalysisSpec
RunError = store.RunError  # an experiment cannot run with the inputs it was given


@dataclass(frozen=True)
class Planned:
    """A loaded spec ready to run."""

    name: str
    path: Path
    spec: Spec
    #: The spec files this one ``extends``, nearest first.
    bases: tuple[Path, ...] = ()

    def dependencies(self) -> list[str]:
        deps = list(self.spec.depends_on)
        if isinstance(self.spec, SimulationSpec) and self.spec.reconstructed_from is not None:
            deps.append(self.spec.reconstructed_from.experiment)
        return list(dict.fromkeys(deps))


def with_formats(item: Planned, formats: Sequence[str]) -> Planned:
    """``item`` whose spec also writes its figures in ``formats`` (the command line's
    ``--formats``); ``item`` itself where its spec lists them all already (so the validated
    spec, and the cache key, change only where a format is added)."""
    outputs = item.spec.outputs
    wanted = figure_formats(outputs.figure_formats(), formats)
    if wanted == outputs.figure_formats():
        return item
    spec = item.spec.model_copy(
        update={"outputs": outputs.model_copy(update={"formats": list(wanted)})}
    )
    return replace(item, spec=spec)


def _closest_spec(path: Path) -> str:
    """``"; did you mean X?"`` for the spec file nearest to the missing ``path`` (difflib),
    among the ``*.yaml`` beside it (or in ``experiments/``), or ""."""
    folder = path.parent if path.parent.is_dir() else Path("experiments")
    if not folder.is_dir():
        return ""
    known = {p.name: p for p in sorted(folder.glob("*.yaml"))}
    close = difflib.get_close_matches(path.name, list(known), n=1, cutoff=0.6)
    return f"; did you mean {known[close[0]].as_posix()}?" if close else ""


def plan(paths: Sequence[Path | str]) -> list[Planned]:
    """Load the specs (and their dependencies beside them), ordered by dependency.

    Raises
    ------
    SpecError
        For any invalid spec, a repeated experiment name, or a dependency cycle.
    """
    loaded: dict[str, Planned] = {}
    queue = [Path(p) for p in paths]
    while queue:
        path = queue.pop(0)
        name = path.stem
        if name in loaded:
            if loaded[name].path.resolve() != path.resolve():
                raise SpecError(
                    path,
                    "",
                    f"experiment name {name!r} also given by {display_path(loaded[name].path)}",
                )
            continue
        if not store.valid_name(name):
            raise SpecError(
                path,
                "",
                f"the experiment name {name!r} (the file name) names its results folder: use "
                "ASCII letters, digits, '_', '.' and '-', starting with a letter or digit",
            )
        if store.reserved_name(name):
            raise SpecError(
                path,
                "",
                f"the experiment name {name!r} is reserved for the report, the claims or "
                "the cache in a results folder; rename the spec",
            )
        if not os.path.lexists(path):
            raise SpecError(path, "", f"file not found{_closest_spec(path)}")
        data, root, bases = load_merged(path)
        item = Planned(name, path, validate_spec(data, path, root), tuple(bases))
        warn_yaml11_strings(path, root)  # numbers YAML 1.1 tools read as text
        loaded[name] = item
        for dep in item.dependencies():
            beside = path.parent / f"{dep}.yaml"
            if dep not in loaded and beside.is_file():
                queue.append(beside)
    order = list(loaded)
    sorter: graphlib.TopologicalSorter[str] = graphlib.TopologicalSorter()
    for name in order:
        sorter.add(name, *[d for d in loaded[name].dependencies() if d in loaded])
    try:
        sorter.prepare()
    except graphlib.CycleError as exc:
        cycle = list(exc.args[1])
        raise SpecError(
            loaded[cycle[0]].path, "depends_on", f"dependency cycle: {' -> '.join(cycle)}"
        ) from None
    result = []
    while sorter.is_active():
        ready = sorted(sorter.get_ready(), key=order.index)
        for name in ready:
            result.append(loaded[name])
            sorter.done(name)
    return result


# ----------------------------------------------------------------------------- inputs


def _column_value(key: str, column: str, raw: Any, unit: str) -> Any:
    """A ``ranked.csv`` cell as the value of override ``key`` (unit-converted for x1_0/x2_0)."""
    if key == "u_bound":
        if raw is None or (isinstance(raw, float) and (math.isnan(raw) or math.isinf(raw))):
            return None
        if isinstance(raw, str) and raw.strip().lower() in ("", "inf", "none", "null"):
            return None
    if isinstance(raw, str) and key not in option_names():
        try:
            raw = float(raw)
        except ValueError:
            return raw
    if isinstance(raw, np.generic):
        raw = raw.item()
    if key in ("x1_0", "x2_0") and isinstance(raw, int | float):
        if column.endswith("_deg") and unit == "rad":
            return math.radians(raw)
        if column.endswith("_rad") and unit == "deg":
            return math.degrees(raw)
    return raw


def result_digest(out: Path, relative: str) -> str | None:
    """SHA-256 of the result file ``<out>/<relative>``; None where it is absent or is not a
    regular file rwp could have written (a link, a pipe): then no stored provenance matches
    and the experiment is computed again."""
    try:
        return Folder(out).sha256(relative)
    except FolderError:
        return None


def reconstructed_table(source: Any) -> str:
    """The table a ``reconstructed_from`` entry reads, relative to the output folder."""
    return f"{source.experiment}/ranked.csv"


def reconstructed_overrides(item: Planned, out: Path) -> tuple[dict[str, Any], str, str]:
    """Override values from ``<out>/<experiment>/ranked.csv`` row ``rank``.

    Returns the overrides, the table's relative name and its SHA-256.

    Raises
    ------
    RunError
        If the table, its row or a mapped column is missing, or a value is invalid.
    """
    import pandas as pd

    spec = item.spec
    assert isinstance(spec, SimulationSpec) and spec.reconstructed_from is not None
    source = spec.reconstructed_from
    relative = reconstructed_table(source)
    table_path = out / relative
    where = f"{display_path(item.path)}: reconstructed_from"
    try:
        data = Folder(out).read_bytes(relative)
    except FolderError as exc:
        if exc.missing:
            raise RunError(
                f"{where}: {display_path(table_path)} not found (run the "
                f"{source.experiment!r} experiment first)"
            ) from None
        raise RunError(
            f"{where}: {display_path(table_path)} unreadable ({exc.reason}; rwp "
            "reads only regular files it wrote)"
        ) from None
    try:
        table = pd.read_csv(io.BytesIO(data))
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        raise RunError(
            f"{where}: {display_path(table_path)} unreadable: "
            f"{str(exc).splitlines()[0] if str(exc) else type(exc).__name__}"
        ) from None
    if "rank" in table.columns:
        rows = table[table["rank"] == source.rank]
    else:
        rows = table.iloc[source.rank - 1 : source.rank]
    if rows.empty:
        raise RunError(
            f"{where}.rank: no row with rank {source.rank} in {display_path(table_path)}"
        )
    row = rows.iloc[0]
    laws = [c.law for c in spec.controllers]
    overrides = {}
    for key, column in source.apply.items():
        if column not in table.columns:
            raise RunError(
                f"{where}.apply.{key}: column {column!r} not in "
                f"{display_path(table_path)} (columns: {', '.join(table.columns)})"
            )
        value = _column_value(key, column, row[column], spec.initial_state.unit)
        message = check_key_values(key, [value], laws)
        if message:
            raise RunError(f"{where}.apply.{key}: column {column!r}: {message}")
        overrides[key] = value
    return overrides, relative, sha256_bytes(data)


def dependency_inputs(item: Planned, out: Path) -> dict[str, str | None]:
    """SHA-256 of each dependency's ``provenance.json`` (None where it has no results), and
    of every file an analysis declares it reads (``AnalysisDef.input_files``, relative to
    the spec's folder), so that changing one of them re-runs the experiment."""
    inputs: dict[str, str | None] = {}
    for dep in item.spec.depends_on:
        inputs[f"{dep}/provenance.json"] = result_digest(out, f"{dep}/provenance.json")
    if isinstance(item.spec, AnalysisSpec):
        from rwp.analyses import get as get_analysis

        for name in get_analysis(item.spec.analysis).input_files:
            path = Path(item.path).parent / name
            inputs[name] = sha256_file(path) if path.is_file() else None
    return inputs


def expected_provenance(
    item: Planned,
    out: Path,
    *,
    code: str | None = None,
    env: Environment | None = None,
    read_overrides: bool = True,
) -> tuple[dict[str, Any], dict[str, Any]]:
    """The provenance a run of ``item`` into ``out`` records now, and the overrides it
    reads from another experiment (``reconstructed_from``). The cache (and the claims gate,
    ``rwp check``) compare it with the stored one.

    ``env``: the run's code hash, git state and package versions (taken here where not
    given). With ``read_overrides`` false the ``reconstructed_from`` table is only hashed,
    not read (no overrides returned, no error for a missing table: its hash is then None,
    which no stored provenance holds); enough to decide whether the cache is current, since
    the same table gives the same overrides.

    Raises
    ------
    RunError
        A ``reconstructed_from`` table, row or column is missing (``read_overrides`` only).
    """
    overrides: dict[str, Any] = {}
    inputs = dependency_inputs(item, out)
    spec = item.spec
    if isinstance(spec, SimulationSpec) and spec.reconstructed_from is not None:
        digest: str | None
        if read_overrides:
            overrides, relative, digest = reconstructed_overrides(item, out)
        else:
            relative = reconstructed_table(spec.reconstructed_from)
            digest = result_digest(out, relative)
        inputs[relative] = digest
    provenance = build_provenance(
        item.name,
        item.path,
        inputs,
        code=code,
        spec=item.spec.model_dump(mode="json"),
        extends=item.bases,
        env=env,
    )
    return provenance, overrides
