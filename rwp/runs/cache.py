"""Result cache: an experiment is not re-run while what produced it is unchanged.

The key is the spec's SHA-256, the code hash, the hashes of the inputs read from other
experiments, the versions of the output formats (``rwp.runs.tables.OUTPUT_FORMATS``) and the
package versions, all taken from ``provenance.json``. The git commit is
not part of the key: a commit that changes neither the code nor the spec keeps the results.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

#: Fields of ``provenance.json`` that must match for a cached result to be reused.
KEY_FIELDS = ("spec_sha256", "code_hash", "inputs", "output_formats", "packages")


def cache_key(provenance: Mapping[str, Any]) -> dict[str, Any]:
    """The part of a provenance record that decides whether results are current."""
    return {field: provenance.get(field) for field in KEY_FIELDS}


def is_current(folder: Path, provenance: Mapping[str, Any]) -> bool:
    """True if ``folder`` holds complete results whose cache key matches ``provenance``.

    A folder without ``manifest.json`` or with an unreadable ``provenance.json`` is not
    current (it is re-run).
    """
    folder = Path(folder)
    if not (folder / "manifest.json").is_file():
        return False
    try:
        stored = json.loads((folder / "provenance.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return False
    return isinstance(stored, dict) and cache_key(stored) == cache_key(provenance)
