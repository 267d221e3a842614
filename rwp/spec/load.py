"""Load an experiment spec from YAML, safely, with one-line errors.

Every failure — unreadable file, YAML syntax, a YAML tag that would construct an object
(``!!python/object`` and friends are refused by the safe loader), a duplicate key, a field
that fails validation — raises :class:`SpecError`, whose message is one line:
``<file>: <field path> (line N): <message>``, the line given wherever the YAML has one.

A spec may state only how it differs from another: ``extends: fig3_as_printed.yaml`` or
``extends: fig3_as_printed`` (the spec file of that stem beside this one, else the
replication's spec of that stem, from anywhere: a replication spec copied out of
``experiments/`` runs as it is) plus the changed fields. The two
are deep-merged (:func:`deep_merge`: mappings field by field, the ``controllers`` list by
label, anything else — other lists, numbers, text — replaced whole), a chain of at most
:data:`MAX_EXTENDS` files is followed, and only the merged spec is validated
(:func:`load_merged`). A name with a folder in it (``../x.yaml``, ``/etc/x``) is refused.

Prose describes the spec that wrote it, not its variants: a ``title``, ``description`` or
figure title the spec does not restate is kept marked ``[inherited from <base>.yaml]``
(so a report or figure shows it as the base's words), and a base's ``reading`` is dropped
from a spec whose setup has no reading (``as_printed``, ``exploration``) and marked
elsewhere (:func:`mark_inherited_prose`).
"""

from __future__ import annotations

import re
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import yaml
from pydantic import ValidationError

from rwp.spec.safe_yaml import (
    SafeLoader12,
    SpecError,
    load_yaml_file,
    parse_yaml_text,
    preview,
    read_text_file,
)
from rwp.spec.schema import (
    MAX_LINE,
    SPEC_ADAPTER,
    AnalysisSpec,
    SimulationSpec,
    SpecFieldError,
    did_you_mean,
)

__all__ = [
    "SpecError",
    "SpecLoader",
    "deep_merge",
    "load_merged",
    "load_merged_data",
    "load_spec",
    "parse_yaml",
    "validate_spec",
]

_UNION_TAGS = ("simulation", "analysis")
_SWEEP_TAGS = ("list", "linspace", "range")

#: The loader of every spec (kept under this name for the modules that import it).
SpecLoader = SafeLoader12
#: Longest chain of ``extends`` (a spec extending one that extends another ...).
MAX_EXTENDS = 8
EXTENDS = "extends"
#: The list merged by label under ``extends`` (a reading states only the controller it
#: changes).
BY_LABEL = "controllers"
#: The replication's experiments folder, where ``extends: <stem>`` finds a replication spec
#: from anywhere (the checkout this package is in).
REPLICATION_DIR = Path(__file__).resolve().parents[2] / "experiments"
#: The manifest listing the replication's stems (see :mod:`rwp.replication`).
MANIFEST = "replication.yaml"
_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_-]*$")
#: The prose fields of a spec (paths into its mapping): they describe the spec that states
#: them, so a variant that does not restate one gets it marked as inherited.
PROSE_FIELDS = (("title",), ("reading",), ("description",), ("figure", "title"))
#: The setups that carry a ``reading`` (an inherited one is dropped from any other).
SETUPS_WITH_READING = ("reading", "reconstructed")


def merge_by_label(base: list[Any], override: list[Any]) -> list[Any]:
    """Controllers of ``override`` on those of ``base``: an entry whose ``label`` is a base
    entry's is deep-merged onto it (in the base's place), any other is appended."""
    merged = list(base)
    where = {
        c.get("label"): i for i, c in enumerate(base) if isinstance(c, dict) and "label" in c
    }
    for entry in override:
        label = entry.get("label") if isinstance(entry, dict) else None
        if label is not None and label in where:
            merged[where[label]] = deep_merge(merged[where[label]], entry)
        else:
            merged.append(entry)
    return merged


def deep_merge(base: Any, override: Any, top: bool = True) -> Any:
    """``override`` on top of ``base``: mappings merged key by key (recursively); the
    top-level ``controllers`` lists merged by label (:func:`merge_by_label`); any other
    value (a list, a number, text, null) of ``override`` replaces the base's whole."""
    if isinstance(base, dict) and isinstance(override, dict):
        merged = dict(base)
        for key, value in override.items():
            if key not in base:
                merged[key] = value
            elif top and key == BY_LABEL and isinstance(base[key], list) and isinstance(
                value, list
            ):
                merged[key] = merge_by_label(base[key], value)
            else:
                merged[key] = deep_merge(base[key], value, top=False)
        return merged
    return override


def replication_stems(folder: Path = REPLICATION_DIR) -> list[str]:
    """The stems the replication's manifest lists (none where it cannot be read)."""
    try:
        data = load_yaml_file(folder / MANIFEST)
    except SpecError:
        return []
    names = data.get("replication") if isinstance(data, dict) else None
    return [n for n in names if isinstance(n, str)] if isinstance(names, list) else []


def resolve_extends(spec: Path, target: Any, line: int | None) -> Path:
    """The file ``extends: target`` of ``spec`` names.

    ``name`` and ``name.yaml`` are the spec file ``name.yaml`` beside ``spec`` where it
    exists, else the replication's spec ``name`` (:data:`REPLICATION_DIR`, listed in its
    manifest): a replication spec copied out of ``experiments/`` keeps working. Anything
    with a folder, a leading dot or another suffix is refused, as is a symbolic link.

    Raises
    ------
    SpecError
        One line naming ``spec`` and ``extends``, and the fix where one is known.
    """
    stem = target[:-5] if isinstance(target, str) and target.endswith(".yaml") else target
    if not isinstance(stem, str) or not _NAME.match(stem):
        raise SpecError(
            spec,
            EXTENDS,
            "must name a spec file in the same folder (fig3_as_printed.yaml) or a "
            f"replication spec (fig3_as_printed), not a path; got {preview(target)}",
            line,
        )
    beside = spec.parent / f"{stem}.yaml"
    if beside.is_symlink():
        raise SpecError(spec, EXTENDS, f"{beside.name} is a symbolic link; not read", line)
    if beside.is_file():
        return beside
    stems = replication_stems()
    if stem in stems:
        base = REPLICATION_DIR / f"{stem}.yaml"
        if base.is_symlink():
            raise SpecError(spec, EXTENDS, f"{base} is a symbolic link; not read", line)
        if base.is_file():
            return base
        raise SpecError(
            spec, EXTENDS, f"{stem} is listed by the replication but {base} is missing", line
        )
    hint = did_you_mean(stem, [p.stem for p in spec.parent.glob("*.yaml")] + stems)
    fix = (
        f"; name a spec beside this one or a replication spec by its stem (e.g. "
        f"{'fig3_as_printed' if 'fig3_as_printed' in stems else stems[0]}; "
        f"{REPLICATION_DIR / MANIFEST} lists them)"
        if not hint and stems
        else ""
    )
    raise SpecError(
        spec, EXTENDS, f"{target} not found beside this spec nor in the replication{hint}{fix}",
        line,
    )


def load_merged(path: Path | str) -> tuple[Any, yaml.Node | None, list[Path]]:
    """Read a spec file and, where it ``extends`` another, merge it onto that one.

    Returns the merged data (without ``extends``), the node tree of ``path`` itself (for
    line numbers) and the files it extends, nearest first.

    Raises
    ------
    SpecError
        For an unreadable or invalid file, an ``extends`` that is not a spec file name of
        the same folder, a missing file, a cycle or a chain longer than :data:`MAX_EXTENDS`.
    """
    path = Path(path)
    data, root = parse_yaml(read_text_file(path), path)
    chain: list[Path] = []
    layers = [data]
    current, current_root, current_data = path, root, data
    while isinstance(current_data, dict) and EXTENDS in current_data:
        target = current_data[EXTENDS]
        line = _node_line(current_root, (EXTENDS,))
        base = resolve_extends(current, target, line)
        if base.resolve() in {p.resolve() for p in [path, *chain]}:
            names = " -> ".join(p.name for p in [path, *chain, base])
            raise SpecError(current, EXTENDS, f"extends itself: {names}", line)
        if len(chain) >= MAX_EXTENDS:
            raise SpecError(path, EXTENDS, f"a chain of more than {MAX_EXTENDS} extends", line)
        chain.append(base)
        current = base
        current_data, current_root = parse_yaml(read_text_file(base), base)
        if not isinstance(current_data, dict):
            raise SpecError(base, "", "an extended spec must be a mapping of fields")
        layers.append(current_data)
    merged = layers[-1]
    for layer in reversed(layers[:-1]):
        merged = deep_merge(merged, layer)
    if isinstance(merged, dict):
        merged = {k: v for k, v in merged.items() if k != EXTENDS}
        if chain:
            merged = mark_inherited_prose(merged, layers, chain)
    return merged, root, chain


def _get(data: Any, where: tuple[str, ...]) -> Any:
    for key in where:
        if not isinstance(data, dict) or key not in data:
            return None
        data = data[key]
    return data


def mark_inherited_prose(
    merged: dict[str, Any], layers: list[Any], chain: list[Path]
) -> dict[str, Any]:
    """``merged`` with the prose (:data:`PROSE_FIELDS`) the spec (``layers[0]``) does not
    state itself marked ``[inherited from <file>]`` (the file of the nearest layer that
    states it, ``chain[i - 1]`` for ``layers[i]``); an inherited ``reading`` is dropped
    where the merged setup has none (:data:`SETUPS_WITH_READING`). Not modified in place."""
    out = {**merged}
    if isinstance(out.get("figure"), dict):
        out["figure"] = {**out["figure"]}
    for where in PROSE_FIELDS:
        value = _get(out, where)
        if not isinstance(value, str) or not value or _get(layers[0], where) is not None:
            continue
        source = next(
            i for i, layer in enumerate(layers) if _get(layer, where) is not None
        )
        parent = out if len(where) == 1 else out[where[0]]
        if where == ("reading",) and out.get("setup") not in SETUPS_WITH_READING:
            del parent[where[-1]]
            continue
        mark = f"[inherited from {chain[source - 1].name}] "
        limit = MAX_LINE if where != ("description",) else None
        text = mark + value
        if limit is not None and len(text) > limit:
            text = text[: limit - 1] + "\u2026"
        parent[where[-1]] = text
    return out


def format_loc(loc: tuple[Any, ...]) -> str:
    """``("controllers", 0, "params", "q21")`` -> ``controllers[0].params.q21``."""
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += f".{part}" if out else str(part)
    return out


def _clean_loc(loc: tuple[Any, ...]) -> tuple[Any, ...]:
    """Drop the tags pydantic inserts for tagged unions (spec kind, sweep form)."""
    parts = list(loc)
    if parts and parts[0] in _UNION_TAGS:
        parts = parts[1:]
    if len(parts) >= 3 and parts[0] == "sweep" and parts[2] in _SWEEP_TAGS:
        del parts[2]
    return tuple(parts)


def _node_line(root: yaml.Node | None, loc: tuple[Any, ...]) -> int | None:
    """1-based line of the deepest YAML node on the path ``loc`` (None if none)."""
    node = root
    line = None if node is None else node.start_mark.line + 1
    for part in loc:
        child = None
        if isinstance(node, yaml.MappingNode):
            for key_node, value_node in node.value:
                if isinstance(key_node, yaml.ScalarNode) and key_node.value == str(part):
                    child = value_node
                    break
        elif isinstance(node, yaml.SequenceNode) and isinstance(part, int):
            if 0 <= part < len(node.value):
                child = node.value[part]
        if child is None:
            break
        node = child
        line = node.start_mark.line + 1
    return line


def _own_labels(root: yaml.Node | None) -> list[Any]:
    """The ``label`` of each entry of the ``controllers`` list of the file ``root`` is the
    node tree of (None for an entry without one)."""
    if not isinstance(root, yaml.MappingNode):
        return []
    for key, value in root.value:
        if isinstance(key, yaml.ScalarNode) and key.value == BY_LABEL:
            if not isinstance(value, yaml.SequenceNode):
                return []
            labels: list[Any] = []
            for entry in value.value:
                label = None
                if isinstance(entry, yaml.MappingNode):
                    for k, v in entry.value:
                        if isinstance(k, yaml.ScalarNode) and k.value == "label":
                            label = v.value if isinstance(v, yaml.ScalarNode) else None
                labels.append(label)
            return labels
    return []


def in_own_file(
    loc: tuple[Any, ...], data: Any, root: yaml.Node | None
) -> tuple[tuple[Any, ...], str, int | None]:
    """``loc`` of an error in the merged spec ``data`` as a place of the spec's own file
    (``root``), a note for the message and the line of the file to name.

    Under ``extends`` the controllers are merged by label, so the merged index of a
    controller need not be its index in the file: ``controllers[4]`` of the merged list is
    the file's ``controllers[0]`` when that entry's label matched no base controller (a
    wrong-case label, say), and the note then says so with the nearest base label. An entry
    the file does not state is named as inherited (with the line of the file's
    ``controllers``, if any). Any other ``loc`` is returned as it is.
    """
    if (
        len(loc) < 2
        or loc[0] != BY_LABEL
        or not isinstance(loc[1], int)
        or not isinstance(data, dict)
        or not isinstance(data.get(BY_LABEL), list)
        or not 0 <= loc[1] < len(data[BY_LABEL])
    ):
        return loc, "", _node_line(root, loc)
    merged = data[BY_LABEL]
    entry = merged[loc[1]]
    label = entry.get("label") if isinstance(entry, dict) else None
    own = _own_labels(root)
    if not isinstance(label, str) or not own:
        return loc, "", _node_line(root, loc)
    if label not in own:
        note = f" (in the controller labelled {label!r}, inherited from the base spec)"
        return loc, note, _node_line(root, (BY_LABEL,))
    index = own.index(label)
    note = ""
    others = [
        c.get("label") for c in merged if isinstance(c, dict) and c.get("label") not in own
    ]
    if loc[2:] == ("law",) and others:
        hint = did_you_mean(str(label), [str(o) for o in others])
        lowered = [o for o in others if str(o).lower() == str(label).lower()]
        if lowered:
            hint = f" (did you mean {lowered[0]!r}? labels are case-sensitive)"
        note = (
            f"; label {label!r} matches no controller of the base spec, so this entry is a "
            f"new controller and needs a law{hint}"
        )
    own_loc = (BY_LABEL, index, *loc[2:])
    return own_loc, note, _node_line(root, own_loc)


def _short(value: Any, limit: int = 60) -> str:
    return preview(value, limit)


def _message(error: Mapping[str, Any], loc: tuple[Any, ...] = ()) -> str:
    kind = error.get("type", "")
    if kind == "extra_forbidden":
        from rwp.spec.json_schema import spec_json_schema
        from rwp.spec.schema_keys import keys_at

        hint = did_you_mean(loc[-1], keys_at(spec_json_schema(), loc[:-1])) if loc else ""
        return f"unknown field{hint} (see `rwp schema` for the allowed ones)"
    if kind == "missing":
        return "field required"
    message = str(error.get("msg", "invalid"))
    message = message.removeprefix("Value error, ").removeprefix("Assertion failed, ")
    if "input" in error and kind not in ("sweep_values", "spec_kind"):
        message += f", got {_short(error['input'])}"
    return message


def parse_yaml(text: str, path: Path | str) -> tuple[Any, yaml.Node | None]:
    """Parse with :class:`~rwp.spec.safe_yaml.SafeLoader12`: the data and its node tree."""
    return parse_yaml_text(text, path)


def validate_spec(data: Any, path: Path | str, root: yaml.Node | None = None):
    """Validate parsed YAML data as a spec; raises :class:`SpecError` (one line)."""
    path = Path(path)
    if data is None:
        raise SpecError(path, "", "the spec is empty")
    if not isinstance(data, dict):
        raise SpecError(
            path, "", f"top level must be a mapping of fields, got {type(data).__name__}"
        )
    for key in data:
        if not isinstance(key, str):
            raise SpecError(
                path, "spec", f"field names must be strings, got {key!r}", _node_line(root, ())
            )
    try:
        spec = SPEC_ADAPTER.validate_python(data)
    except ValidationError as exc:
        errors = exc.errors()
        first = errors[0]
        loc = _clean_loc(tuple(first["loc"]))
        message = _message(first, loc)
        loc, note, line = in_own_file(loc, data, root)
        field = format_loc(loc) or ("kind" if first.get("type") == "spec_kind" else "spec")
        message += note
        if len(errors) > 1:
            message += f" (and {len(errors) - 1} more)"
        raise SpecError(path, field, message, line) from None
    except SpecFieldError as exc:
        loc, note, line = in_own_file(exc.loc, data, root)
        raise SpecError(path, format_loc(loc), exc.message + note, line) from None
    stem = path.stem
    if stem in spec.depends_on:
        raise SpecError(
            path,
            "depends_on",
            "an experiment cannot depend on itself",
            _node_line(root, ("depends_on",)),
        )
    if isinstance(spec, SimulationSpec) and spec.reconstructed_from is not None:
        if spec.reconstructed_from.experiment == stem:
            raise SpecError(
                path,
                "reconstructed_from.experiment",
                "an experiment cannot be reconstructed from itself",
                _node_line(root, ("reconstructed_from", "experiment")),
            )
    return spec


def load_merged_data(path: Path | str, error: Callable[[str], Exception] | None = None) -> Any:
    """The merged data of a spec file (:func:`load_merged`), not validated; for readers that
    need a few fields. ``error(message)`` is raised instead of :class:`SpecError` if given."""
    try:
        return load_merged(path)[0]
    except SpecError as exc:
        if error is None:
            raise
        raise error(str(exc)) from None


def load_spec(path: Path | str) -> SimulationSpec | AnalysisSpec:
    """Read, parse and validate one spec file.

    Raises
    ------
    SpecError
        On any failure, with a one-line message ``<file>: <field> (line N): <message>``.
    """
    path = Path(path)
    data, root, _ = load_merged(path)
    return validate_spec(data, path, root)
