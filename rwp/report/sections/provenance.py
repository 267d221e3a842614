"""Provenance: provenance.json of every experiment (provenance.md)."""

from __future__ import annotations

import json
from collections.abc import Mapping
from typing import Any

from rwp.report.document import Block, Heading, Table
from rwp.report.formatting import format_value
from rwp.report.sections.common import (
    HASH_SHOWN,
    PROVENANCE_KEYS,
    Inputs,
    flatten,
    missing_note,
)

# --- provenance ---------------------------------------------------------------------------


def _short(value: Any) -> str:
    text = format_value(value)
    is_hex = len(text) > 16 and all(ch in "0123456789abcdef" for ch in text.lower())
    return text[:HASH_SHOWN] if is_hex else text


def _canonical(value: Any) -> str:
    return json.dumps(value, sort_keys=True, default=str)


def provenance_section(inputs: Inputs) -> list[Block]:
    """``provenance.json`` of every experiment.

    One row per experiment with the scalar fields (spec hash, code hash, ...) and the
    fields of nested records that differ between experiments (dotted names, e.g.
    ``inputs.search/ranked.csv``); nested records equal in every experiment (package
    versions, platform, git commit) are shown once each.
    """
    blocks: list[Block] = [Heading(2, "Provenance", "provenance")]
    records = [(exp.name, exp.provenance()) for exp in inputs.experiments]
    # The validated spec (``spec``) is recorded in full in provenance.json, not tabulated.
    present = [
        (name, {k: v for k, v in p.items() if k != "spec"}) for name, p in records if p is not None
    ]
    if not present:
        return blocks + [missing_note("no provenance.json in any experiment folder")]
    nested = sorted({k for _, p in present for k, v in p.items() if isinstance(v, Mapping)})
    shared = [k for k in nested if len({_canonical(p.get(k)) for _, p in present}) == 1]
    flattened = {
        name: {
            **{k: v for k, v in p.items() if not isinstance(v, Mapping) and k != "experiment"},
            **{
                key: value
                for k in nested
                if k not in shared and isinstance(p.get(k), Mapping)
                for key, value in flatten(p[k], f"{k}.")
            },
        }
        for name, p in present
    }
    keys = {k for row in flattened.values() for k in row}
    ordered = [k for k in PROVENANCE_KEYS if k in keys] + sorted(keys - set(PROVENANCE_KEYS))
    rows = tuple(
        (name, *(_short(flattened[name].get(k)) for k in ordered))
        if name in flattened
        else (name, *(["not available"] * len(ordered)))
        for name, _ in records
    )
    blocks.append(
        Table(
            ("experiment", *ordered),
            rows,
            caption=f"Per experiment; digests shortened to {HASH_SHOWN} characters.",
        )
    )
    for key in shared:
        record = present[0][1].get(key) or {}
        items = tuple((k, _short(v)) for k, v in flatten(record))
        if items:
            blocks.append(
                Table((key, "value"), items, caption=f"{key}: the same in every experiment.")
            )
    return blocks
