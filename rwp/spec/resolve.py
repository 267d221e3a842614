"""The merged spec of a file, as it will run: ``rwp resolve FILE``.

A spec with ``extends:`` states only how it differs from its base, so a JSON Schema validator
sees a partial spec and cannot judge the fields it inherits (a label-only controller carries
no law). :func:`resolve_spec` applies the ``extends`` chain (:func:`rwp.spec.load.load_merged`,
inherited prose marked) and, unless told not to, validates the merged spec as ``rwp run``
does, with errors pointing into the file itself; :func:`dump_resolved` writes it as YAML or
JSON, a full spec that ``rwp schema``'s JSON Schema checks as it is::

    rwp resolve my.yaml --json > my.resolved.json
    rwp schema > spec.schema.json
    check-jsonschema --schemafile spec.schema.json my.resolved.json
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any, Literal

import yaml

from rwp.spec.load import load_merged, validate_spec

__all__ = ["dump_resolved", "resolve_spec"]


def resolve_spec(path: Path | str, check: bool = True) -> tuple[dict[str, Any], list[Path]]:
    """The merged data of the spec file ``path`` (without ``extends``) and the files it
    extends, nearest first.

    Parameters
    ----------
    path
        The spec file.
    check
        Validate the merged spec as ``rwp run`` does (default); ``False`` returns the merge
        as it is, for an outside validator to judge.

    Raises
    ------
    rwp.spec.safe_yaml.SpecError
        One line naming ``path``, the field and its line in that file: an unreadable file, a
        bad ``extends``, or (with ``check``) a merged spec that does not validate.
    """
    path = Path(path)
    data, root, chain = load_merged(path)
    if check:
        validate_spec(data, path, root)
    return data, chain


def _finite(value: Any) -> Any:
    """``value`` with inf and nan as the strings JSON cannot hold them as (JSON has none)."""
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_finite(v) for v in value]
    return value


def dump_resolved(
    data: dict[str, Any], path: Path | str, chain: list[Path], form: Literal["yaml", "json"]
) -> str:
    """The merged spec as text: YAML headed by a comment naming the files merged (numbers
    written so YAML 1.1 and 1.2 readers agree), or JSON (indented, keys in spec order)."""
    if form == "json":
        return json.dumps(_finite(data), indent=2, ensure_ascii=False) + "\n"
    files = " <- ".join(str(p) for p in [Path(path), *chain])
    head = f"# {Path(path).name} resolved (extends applied): {files}\n" if chain else ""
    return head + yaml.safe_dump(data, sort_keys=False, allow_unicode=True, width=100)
