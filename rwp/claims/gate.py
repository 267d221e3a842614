"""The claims gate, ``rwp check``: the published claims' verdicts against an expected file.

The replication's experiments (:mod:`rwp.replication`) are checked first: each must have a
complete results folder (else *missing*) computed from the spec, code, inputs and packages
of now (the result cache's key, :func:`rwp.runs.cache.cache_key`; else *stale*). The claims
of ``claims.yaml`` are then evaluated on exactly those experiments and compared, row by row,
with the expected file (``tests/golden/claims_golden.csv``): the published value and the
verdict exactly, the measured value within :mod:`rwp.claims.tolerances`. Every difference
is one line naming the claim, the setup and the experiment. The gate writes nothing in the
tree: the claims table is compared in memory (``rwp reproduce`` writes
``results/claims.csv``); only ``--update-expected`` writes, the expected file.

Every row of the expected file must be there now (a claim or a setup deleted from
``claims.yaml`` fails), and every replication experiment must be current whether or not a
claim reads it.

The outcome is grouped in :class:`Case` s, one per claim × setup (a JUnit test case each,
:func:`junit_xml`). Exit status (:data:`EXIT_OK`, :data:`EXIT_FAILED`,
:data:`EXIT_BAD_INPUT`): 0 when every case passes, 1 when one fails (a flipped verdict, a
value out of tolerance, a stale or missing experiment), 2 when the gate cannot run (no
results folder, a malformed spec, claims or expected file).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd

from rwp.claims.evaluate import (
    CLAIMS_FILE,
    ClaimsError,
    check,
    discover_specs,
    evaluate,
    load_claims,
    read_claims_csv,
    to_csv_text,
    write_atomic,
)
from rwp.claims.expected import KEY, keyed_records, record_differences
from rwp.claims.tolerances import FRESH_ATOL, rtol_for
from rwp.folder import FolderError
from rwp.replication import MANIFEST, replication_specs
from rwp.runs.store import result_bytes, result_exists

EXIT_OK = 0
EXIT_FAILED = 1
EXIT_BAD_INPUT = 2
#: The expected file, relative to the folder holding the experiments folder.
EXPECTED = Path("tests") / "golden" / "claims_golden.csv"
#: Names of the cache-key fields in a stale experiment's reason.
KEY_NAMES = {
    "spec_sha256": "spec",
    "spec": "spec",
    "code_hash": "code",
    "output_formats": "output formats",
    "inputs": "inputs",
    "packages": "package versions",
}


class GateError(Exception):
    """The gate cannot run with the inputs given (one line; exit :data:`EXIT_BAD_INPUT`)."""


@dataclass(frozen=True)
class ExperimentState:
    """One replication experiment's results: ``current``, ``stale`` or ``missing``."""

    name: str
    state: str
    reason: str = ""

    def line(self) -> str:
        return f"experiment {self.name}: {self.state}: {self.reason}"


@dataclass(frozen=True)
class Case:
    """One claim × setup: the one-line reasons of its failing rows (none: it passes)."""

    claim_id: str
    setup: str
    rows: int
    failures: tuple[str, ...]

    @property
    def passed(self) -> bool:
        return not self.failures


@dataclass(frozen=True)
class GateOutcome:
    """What :func:`run_gate` found."""

    table: pd.DataFrame
    experiments: tuple[ExperimentState, ...]
    cases: tuple[Case, ...]
    updated: bool = False

    @property
    def passed(self) -> bool:
        return all(c.passed for c in self.cases) and not self.problems()

    @property
    def exit_code(self) -> int:
        return EXIT_OK if self.passed else EXIT_FAILED

    def problems(self) -> list[ExperimentState]:
        return [e for e in self.experiments if e.state != "current"]

    def lines(self) -> list[str]:
        """One line per stale or missing experiment, then one per failing row."""
        out = [e.line() for e in self.problems()]
        return out + [line for case in self.cases for line in case.failures]

    def summary(self) -> str:
        """One line: cases passed and failed (and the rows they cover: a case is one claim
        on one setup, whose rows are its experiments), experiments current, stale and
        missing, and the JUnit test cases these make (:func:`junit_xml`: one per case and
        one per experiment)."""
        failed = sum(not c.passed for c in self.cases)
        states = [e.state for e in self.experiments]
        verdict = "passed" if self.passed else "FAILED"
        return (
            f"rwp check {verdict}: {len(self.cases) - failed} of {len(self.cases)} claim x setup "
            f"cases as expected, {failed} failed (covering {len(self.table)} claim x experiment "
            f"rows); experiments: {states.count('current')} current, "
            f"{states.count('stale')} stale, {states.count('missing')} missing; "
            f"{len(self.cases)} + {len(self.experiments)} = "
            f"{len(self.cases) + len(self.experiments)} JUnit test cases"
        )


def default_expected(experiments_dir: Path | str) -> Path:
    """The expected file beside the experiments folder: ``<parent>/tests/golden/...``."""
    return Path(experiments_dir).resolve().parent / EXPECTED


def experiment_states(
    specs: Sequence[Path], results_root: Path, code: str | None = None
) -> list[ExperimentState]:
    """Each spec's results state under ``results_root``, by the runner's cache key.

    The expected provenance is the one a run would record now
    (:func:`rwp.runs.runner.expected_provenance`: the spec's hash, the code hash, the hashes
    of its inputs, the package versions), compared with :func:`rwp.runs.cache.is_current`.
    """
    from rwp.runs.cache import is_current
    from rwp.runs.provenance import code_hash, replication_mismatch
    from rwp.runs.runner import RunError, expected_provenance, plan

    code = code if code is not None else code_hash()
    wanted = {Path(p).stem for p in specs}
    states = []
    for item in plan(list(specs)):
        if item.name not in wanted:
            continue
        folder = Path(results_root) / item.name
        if not result_exists(folder / "manifest.json"):
            states.append(ExperimentState(item.name, "missing", f"no results in {folder}/"))
            continue
        try:
            expected, _ = expected_provenance(item, Path(results_root), code=code)
        except RunError as exc:
            states.append(ExperimentState(item.name, "stale", str(exc)))
            continue
        if is_current(folder, expected):
            states.append(ExperimentState(item.name, "current"))
            continue
        reason = replication_mismatch(folder, item.path) or _stale_reason(folder, expected)
        states.append(ExperimentState(item.name, "stale", reason))
    return states


def _stale_reason(folder: Path, expected: dict[str, Any]) -> str:
    import json

    from rwp.runs.cache import cache_key

    try:
        stored = json.loads(result_bytes(folder / "provenance.json").decode("utf-8"))
    except (FolderError, ValueError, RecursionError):
        return f"{folder}/provenance.json unreadable; re-run it"
    if not isinstance(stored, dict):
        return f"{folder}/provenance.json is not an object; re-run it"
    now, then = cache_key(expected), cache_key(stored)
    changed = list(dict.fromkeys(KEY_NAMES.get(k, k) for k in now if now[k] != then.get(k)))
    what = ", ".join(changed) if changed else "its results files"
    return f"{what} changed since its results were computed; re-run it (rwp reproduce)"


def evaluate_replication(
    results_root: Path | str, experiments_dir: Path | str, *, write: bool = False
) -> pd.DataFrame:
    """The claims table of the replication's experiments only.

    With ``write``, the check's files are written too (``<results_root>/claims.csv``):
    where every spec of the folder is in the replication, by :func:`rwp.claims.check`
    itself (with whatever else it writes); otherwise the table of the listed specs alone.
    """
    experiments_dir = Path(experiments_dir)
    names = {p.stem for p in replication_specs(experiments_dir)}
    found = discover_specs(experiments_dir)
    specs = [s for s in found if s.stem in names]
    others = {s.stem for s in found} - names - {Path(MANIFEST).stem}
    if write and not others:
        return check(results_root, experiments_dir)
    table = evaluate(load_claims(experiments_dir / CLAIMS_FILE), specs, Path(results_root))
    if write:
        write_claims(table, Path(results_root) / "claims.csv")
    return table


def write_claims(table: pd.DataFrame, path: Path | str) -> None:
    """Write a claims table (``results/claims.csv`` or the expected file) atomically."""
    write_atomic(to_csv_text(table), Path(path))


def _pretty(key: tuple[str, ...]) -> str:
    claim_id, setup, experiment = key
    return f"{claim_id} [{setup}] {experiment or '(no experiment)'}"


def row_failures(
    now: pd.DataFrame, expected: pd.DataFrame, problems: dict[str, ExperimentState]
) -> list[str]:
    """One line per difference between the rows of one case and the expected rows: the
    verdict, the measured value and the margin (:func:`~rwp.claims.golden_differences` at
    the claim's tolerance), the robustness marks, the published value, a row added or
    gone, results stale or missing."""
    return _failures(keyed_records(now), keyed_records(expected), problems)


def _failures(
    now_rows: dict[tuple[str, ...], dict[str, Any]],
    then_rows: dict[tuple[str, ...], dict[str, Any]],
    problems: dict[str, ExperimentState],
) -> list[str]:
    """:func:`row_failures` of the records of a case (:func:`keyed_records`)."""
    lines = []
    for key in sorted(now_rows.keys() | then_rows.keys()):
        a = {key: now_rows[key]} if key in now_rows else {}
        b = {key: then_rows[key]} if key in then_rows else {}
        prefix = f"{key}: "
        for line in record_differences(a, b, rtol=rtol_for(key[0]), atol=FRESH_ATOL):
            lines.append(f"{_pretty(key)}: {line.removeprefix(prefix)}")
        if key in now_rows and key in then_rows:
            published, wanted = now_rows[key]["published"], then_rows[key]["published"]
            if str(published) != str(wanted):
                lines.append(f"{_pretty(key)}: published {published!r}, expected {wanted!r}")
        stem = key[2].split(":", 1)[0]
        if key in now_rows and stem in problems:
            state = problems[stem]
            lines.append(f"{_pretty(key)}: results {state.state} ({state.reason})")
    return lines


def _records_by_case(frame: pd.DataFrame) -> dict[tuple[Any, Any], list[dict[str, Any]]]:
    """The records of a claims table (``experiment`` missing: empty) per (claim, setup), in
    the table's order; a value unequal to itself (NaN) is in no case: it equals nothing."""
    out: dict[tuple[Any, Any], list[dict[str, Any]]] = {}
    for record in frame.fillna({"experiment": ""}).to_dict("records"):
        claim_id, setup = record["claim_id"], record["setup"]
        if claim_id == claim_id and setup == setup:
            out.setdefault((claim_id, setup), []).append(record)
    return out


def _keyed(records: list[dict[str, Any]]) -> dict[tuple[str, ...], dict[str, Any]]:
    return {tuple(str(r[k]) for k in KEY): r for r in records}


def compare(
    table: pd.DataFrame, expected: pd.DataFrame, states: Iterable[ExperimentState] = ()
) -> list[Case]:
    """The cases (claim × setup, in the table's order, then the expected file's) with the
    differences of their rows; rows on stale or missing experiments fail too."""
    problems = {s.name: s for s in states if s.state != "current"}
    order = list(
        dict.fromkeys(
            [*zip(table["claim_id"], table["setup"], strict=True)]
            + [*zip(expected["claim_id"], expected["setup"], strict=True)]
        )
    )
    now_cases, then_cases = _records_by_case(table), _records_by_case(expected)
    cases = []
    for claim_id, setup in order:
        now = now_cases.get((claim_id, setup), [])
        then = then_cases.get((claim_id, setup), [])
        failures = _failures(_keyed(now), _keyed(then), problems)
        cases.append(Case(str(claim_id), str(setup), max(len(now), len(then)), tuple(failures)))
    return cases


def run_gate(
    results_root: Path | str,
    experiments_dir: Path | str,
    expected_path: Path | str | None = None,
    *,
    update_expected: bool = False,
    write: bool = False,
) -> GateOutcome:
    """Check the replication's results against the expected claims file.

    Parameters
    ----------
    results_root : path
        The results folder; must exist (nothing is created).
    experiments_dir : path
        The specs, ``claims.yaml`` and ``replication.yaml``.
    expected_path : path, optional
        The expected claims file (default :func:`default_expected`).
    update_expected : bool
        Write the claims table as the new expected file, then compare with it; only where
        every experiment is current (:attr:`GateOutcome.updated` says whether it was).
    write : bool
        Also write ``<results_root>/claims.csv`` (default ``False``: the gate compares the
        table in memory and writes nothing in the tree; ``rwp reproduce`` writes it).

    Returns
    -------
    GateOutcome
        The outcome, with the replication's claims table.

    Raises
    ------
    GateError
        No results folder, no expected file, or a malformed expected file.
    """
    results_root = Path(results_root)
    experiments_dir = Path(experiments_dir)
    if results_root.exists() and not results_root.is_dir():
        raise GateError(f"{results_root}: the results folder (--out) is a file, not a folder")
    if not results_root.is_dir():
        raise GateError(f"{results_root}: results folder not found (run `rwp reproduce` first)")
    expected_path = Path(expected_path) if expected_path else default_expected(experiments_dir)
    specs = replication_specs(experiments_dir)
    states = experiment_states(specs, results_root)
    table = evaluate_replication(results_root, experiments_dir, write=write)
    updated = update_expected and all(s.state == "current" for s in states)
    if updated:
        write_claims(table, expected_path)
    if not expected_path.is_file():
        raise GateError(
            f"{expected_path}: expected claims file not found (write it with "
            "`rwp check --update-expected`)"
        )
    try:
        expected = read_claims_csv(expected_path)
    except (ClaimsError, ValueError, pd.errors.ParserError) as exc:
        raise GateError(f"{expected_path}: unreadable expected file: {exc}") from None
    cases = tuple(compare(table, expected, states))
    return GateOutcome(table, tuple(states), cases, updated)


def junit_xml(outcome: GateOutcome, suite: str = "rwp.claims") -> bytes:
    """A JUnit XML report: one ``testcase`` per claim × setup (a ``failure`` per failing case
    carrying its reasons) and one per replication experiment (failing where it is stale or
    missing), so cases + experiments test cases in all, as :meth:`GateOutcome.summary`
    says."""
    cases = list(outcome.cases)
    problems = outcome.problems()
    failures = sum(not c.passed for c in cases) + len(problems)
    root = ET.Element("testsuites")
    node = ET.SubElement(
        root,
        "testsuite",
        name=suite,
        tests=str(len(cases) + len(outcome.experiments)),
        failures=str(failures),
        errors="0",
        skipped="0",
    )
    for state in outcome.experiments:
        test = ET.SubElement(
            node, "testcase", classname=f"{suite}.experiments", name=state.name, time="0"
        )
        if state.state != "current":
            failure = ET.SubElement(test, "failure", message=state.line(), type=state.state)
            failure.text = state.line()
    for case in cases:
        test = ET.SubElement(
            node,
            "testcase",
            classname=f"{suite}.{case.setup}",
            name=f"{case.claim_id}[{case.setup}]",
            time="0",
        )
        if not case.passed:
            failure = ET.SubElement(test, "failure", message=case.failures[0], type="claim differs")
            failure.text = "\n".join(case.failures)
    ET.indent(root)
    return ET.tostring(root, encoding="utf-8", xml_declaration=True) + b"\n"


def write_junit(outcome: GateOutcome, path: Path | str) -> None:
    """Write :func:`junit_xml` to ``path`` atomically."""
    write_atomic(junit_xml(outcome).decode("utf-8"), Path(path))
