"""Result cache: an experiment is not re-run while what produced it is unchanged, and what
is served from it is verified first.

The key is the spec's SHA-256 and the spec as validated (so a change in a spec it
``extends`` counts), the code hash, the hashes of the inputs read from other
experiments, the versions of the output formats (``rwp.runs.tables.OUTPUT_FORMATS``) and the
package versions, all taken from ``provenance.json``. The git commit is
not part of the key: a commit that changes neither the code nor the spec keeps the results.
Before a folder is served from the cache, every file listed in its ``manifest.json``
(``files``: relative name -> SHA-256, written by the runner) must be present with that
digest; a deleted, truncated or edited result file makes the experiment run again, and
:func:`cache_status` says which file it was.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from rwp import folder as door
from rwp.folder import FolderError
from rwp.runs.store import read_manifest

#: Fields of ``provenance.json`` that must match for a cached result to be reused.
KEY_FIELDS = ("spec_sha256", "spec", "code_hash", "inputs", "output_formats", "packages")


def cache_key(provenance: Mapping[str, Any]) -> dict[str, Any]:
    """The part of a provenance record that decides whether results are current."""
    return {field: provenance.get(field) for field in KEY_FIELDS}


def cache_status(folder: Path, provenance: Mapping[str, Any]) -> tuple[bool, str | None]:
    """Whether ``folder`` may be served as the results for ``provenance``, and if not and it
    held results, why (None when there was nothing to serve or the inputs changed).

    Current means: ``manifest.json`` and ``provenance.json`` readable, the cache key
    unchanged, and every file of the manifest's ``files`` present with its SHA-256.
    """
    here = door.at(folder)  # the experiment folder itself a link: refused like a file
    manifest = read_manifest(here)
    if manifest is None:
        return False, None
    try:
        stored = json.loads(here.read_bytes("provenance.json").decode("utf-8"))
    except (FolderError, ValueError, RecursionError):
        return False, "provenance.json unreadable (or not a regular file)"
    if not isinstance(stored, dict) or cache_key(stored) != cache_key(provenance):
        return False, None
    files = manifest.get("files")
    if not isinstance(files, dict) or not files:
        return False, "manifest.json lists no file digests (written by an older rwp)"
    for relative, digest in sorted(files.items()):
        if door.confined(relative) is None:
            return False, f"manifest.json lists {relative!r}, not a relative name in the folder"
        try:
            actual = here.sha256(relative)
        except FolderError as exc:
            if exc.missing:
                return False, f"{relative} is missing"
            return False, f"{relative} unreadable ({exc.reason})"
        if actual != digest:
            return False, f"{relative} changed since it was written"
    return True, None


def is_current(folder: Path, provenance: Mapping[str, Any]) -> bool:
    """True if ``folder`` holds complete, verified results for ``provenance``
    (:func:`cache_status`)."""
    return cache_status(folder, provenance)[0]
