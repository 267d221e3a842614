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

from rwp.runs.store import inside, read_bytes_regular, read_manifest, sha256_of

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
    folder = Path(folder)
    manifest = read_manifest(folder)
    if manifest is None:
        return False, None
    try:
        stored = json.loads(read_bytes_regular(folder / "provenance.json").decode("utf-8"))
    except (OSError, ValueError, RecursionError):
        return False, "provenance.json unreadable (or not a regular file)"
    if not isinstance(stored, dict) or cache_key(stored) != cache_key(provenance):
        return False, None
    files = manifest.get("files")
    if not isinstance(files, dict) or not files:
        return False, "manifest.json lists no file digests (written by an older rwp)"
    for relative, digest in sorted(files.items()):
        path = inside(folder, relative)
        if path is None:
            return False, f"manifest.json lists {relative!r}, not a relative name in the folder"
        try:
            actual = sha256_of(path)
        except FileNotFoundError:
            return False, f"{relative} is missing"
        except OSError as exc:
            return False, f"{relative} unreadable ({exc.strerror or exc})"
        if actual != digest:
            return False, f"{relative} changed since it was written"
    return True, None


def is_current(folder: Path, provenance: Mapping[str, Any]) -> bool:
    """True if ``folder`` holds complete, verified results for ``provenance``
    (:func:`cache_status`)."""
    return cache_status(folder, provenance)[0]
