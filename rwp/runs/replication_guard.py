"""A user's spec never replaces a replication experiment's results.

``rwp run my/fig2_as_printed.yaml --out results`` would write ``results/fig2_as_printed/``,
the folder of the replication experiment of that name; its results would be gone (the
report and the gate refuse the folder afterwards, but the data is lost). :func:`refuse_replacing`
stops such a run before anything is written, unless asked to replace them.
"""

from __future__ import annotations

import os
import stat
from collections.abc import Sequence
from pathlib import Path

from rwp.replication import ReplicationError, listed_names
from rwp.runs.plan import Planned
from rwp.runs.provenance import replication_mismatch, sha256_file
from rwp.runs.store import RunError

#: The ``rwp run`` flag that lets a user's spec replace a replication experiment's results.
FLAG = "--replace-replication"


def _same_spec(path: Path, replication_spec: Path) -> bool:
    """Whether ``path`` is the replication's spec file, or a byte-identical copy of it."""
    try:
        if path.resolve() == replication_spec.resolve():
            return True
        return sha256_file(path) == sha256_file(replication_spec)
    except OSError:
        return False


def _holds_results(folder: Path) -> bool:
    """Whether ``folder`` is a real folder (no link) with a provenance record in it."""
    try:
        return stat.S_ISDIR(os.lstat(folder).st_mode) and stat.S_ISREG(
            os.lstat(folder / "provenance.json").st_mode
        )
    except OSError:
        return False


def replaced(planned: Sequence[Planned], out: Path, experiments: Path) -> list[str]:
    """One line per experiment of ``planned`` that is a user's spec (not the replication's
    spec file, or ``setup: exploration``) named like a replication experiment of
    ``experiments`` whose results are in ``out``."""
    try:
        names = set(listed_names(experiments) or ())
    except ReplicationError:
        return []  # no usable manifest: no replication to protect here (the gate says why)
    problems = []
    for item in planned:
        if item.name not in names:
            continue
        official = experiments / f"{item.name}.yaml"
        exploration = getattr(item.spec, "setup", None) == "exploration"
        if _same_spec(item.path, official) and not exploration:
            continue
        folder = out / item.name
        if not _holds_results(folder) or replication_mismatch(folder, official) is not None:
            continue  # nothing of the replication's there to lose
        problems.append(
            f"{item.path}: a spec of your own named like the replication experiment "
            f"{item.name!r} ({official}); running it would replace that experiment's results "
            f"in {folder}/: rename your spec, choose another --out, or pass {FLAG}"
        )
    return problems


def refuse_replacing(planned: Sequence[Planned], out: Path, experiments: Path) -> None:
    """Raise :class:`rwp.runs.store.RunError` (bad input, exit 2) naming the first spec of
    :func:`replaced`; nothing is written."""
    problems = replaced(planned, out, experiments)
    if problems:
        raise RunError(problems[0])
