"""``rwp check``: evaluate every published claim on every experiment it applies to.

For each claim of ``experiments/claims.yaml`` and each experiment spec in the experiments
folder that the claim's :class:`~rwp.claims.schema.Source` selects (and whose setup the
claim lists), the measured value is reduced from ``results/<stem>/`` with
:mod:`rwp.claims.reduce` and compared with the published value. The verdicts go to
``results/claims.csv`` (columns :data:`COLUMNS`), written atomically.

A missing result file, column or key gives ``not applicable`` with the reason, never an
exception; a claim whose premise (``applies_when``) fails is ``not applicable`` with the
premise's sentence; a run whose bar fell is a recorded outcome (``not reproduced: the bar
fell ...``).

Columns of ``claims.csv`` (:data:`COLUMNS`; the contract, also in
``experiments/README.md``):

``claim_id, setup, experiment, published, measured``
    The claim, where it was evaluated, the published value, the measured value
    (``inf`` = did not settle; empty = none).
``verdict``
    ``reproduced`` | ``not reproduced`` | ``not applicable``.
``reason``
    Plain sentences: the measured value against the range the claim allows, or why the
    claim does not apply; notes a chattering law where a comparator claim is judged.
``margin``
    Signed distance of ``measured`` to the threshold the verdict turns on, divided by the
    tolerance ``max(abs, rel |value|)`` (by ``|value|`` where the comparison has no
    tolerance). Positive: inside (the claim holds), negative: outside. For ``approx``:
    ``(tol - |measured - value|) / tol``. Empty where not defined (boolean or exact
    comparisons, infinite values, rows decided by a fallen bar, not applicable rows).
``robustness``
    ``robust`` (no declared perturbation flips the verdict) | ``fragile`` | empty (not
    assessed: analysis claims, not applicable rows).
``flipped_by``
    The perturbations that flip it, ``;``-joined (empty when robust).
``discriminating``
    ``True`` where the claim's verdicts differ between the experiments it applies to,
    ``False`` where they are all the same (or it applies to one experiment only).
"""

from __future__ import annotations

import fnmatch
import io
import json
import math
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import yaml
from numpy.typing import NDArray

from rwp import folder as door
from rwp.claims.deviations import MEASURED_FILE, load_deviations, measured_table
from rwp.claims.expr import parse
from rwp.claims.indexed import IndexedRows, indexed, measure_one
from rwp.claims.marks import ANALYSIS, TABLE, robustness_columns
from rwp.claims.reduce import (
    MissingColumn,
    NoRunMatches,
    SelectionError,
    added_slack,
    edge_distance,
    edge_slack,
    is_missing,
    pair_difference,
    passes,
    selection_values,
)
from rwp.claims.schema import Claim, ClaimsFile, Pair, unknown_column
from rwp.claims.types import (
    BASE_COLUMNS,
    CLAIMS_FILE,
    COLUMNS,
    VERDICTS,
    ClaimsError,
    SpecInfo,
    load_model,
    one_line_validation,
)
from rwp.folder import Folder, FolderError
from rwp.replication import NOT_SPECS  # the data files of the folder, manifest included
from rwp.runs import tables
from rwp.runs.store import experiment_digests, result_bytes, result_exists
from rwp.spec.load import SpecLoader, load_merged_data

__all__ = [
    "BASE_COLUMNS",
    "CLAIMS_FILE",
    "COLUMNS",
    "VERDICTS",
    "ClaimsError",
    "SpecInfo",
    "check",
    "evaluate",
    "load_claims",
    "one_line_validation",
]


def load_yaml(text: str) -> Any:
    """Parse with the specs' safe loader (YAML 1.2 floats such as ``3.0e6``)."""
    return yaml.load(text, Loader=SpecLoader)  # noqa: S506 - SpecLoader is a SafeLoader


def load_claims(path: Path | str) -> ClaimsFile:
    """Load and validate a claims file (safe loader); :class:`ClaimsError` on failure."""
    return load_model(path, ClaimsFile)


def discover_specs(experiments_dir: Path) -> list[SpecInfo]:
    """Every experiment spec (``*.yaml``) of the folder, sorted by stem."""
    specs = []
    for path in sorted(Path(experiments_dir).glob("*.yaml")):
        if path.name in NOT_SPECS:
            continue
        try:
            data = load_merged_data(path, ClaimsError)
        except (OSError, yaml.YAMLError):
            raise ClaimsError(f"{path}: cannot read the spec as YAML") from None
        if not isinstance(data, dict):
            raise ClaimsError(f"{path}: a spec must be a mapping")
        figure = data.get("figure") or {}
        specs.append(
            SpecInfo(
                stem=path.stem,
                kind=str(data.get("kind", "simulation")),
                setup=data.get("setup"),
                figure=str(figure.get("kind", "none")) if isinstance(figure, dict) else "none",
                analysis=data.get("analysis"),
            )
        )
    return specs


def matching_specs(claim: Claim, specs: list[SpecInfo]) -> list[SpecInfo]:
    """The specs a claim's source selects (kind, stem globs, figure, analysis)."""
    src = claim.source
    wanted_kind = "analysis" if src.kind in ("table", "summary") else "simulation"
    out = []
    for spec in specs:
        if spec.kind != wanted_kind:
            continue
        if not any(fnmatch.fnmatchcase(spec.stem, pattern) for pattern in src.experiments):
            continue
        if src.figure is not None and spec.figure not in src.figure:
            continue
        if src.analysis is not None and spec.analysis != src.analysis:
            continue
        out.append(spec)
    return out


# ----------------------------------------------------------------------------- reading results


def _read_csv(path: Path) -> pd.DataFrame:
    return pd.read_csv(io.BytesIO(result_bytes(path)), keep_default_na=True, na_values=[""])


def _read_file(path: Path) -> pd.DataFrame:
    """A result table: metrics and trajectories through the readers of :mod:`rwp.runs.tables`,
    any other (an analysis table) as CSV; through the door, verified where digested."""
    digests = experiment_digests(door.at(path.parent))
    if path.name == tables.METRICS_FILE:
        return tables.read_metrics(path.parent, digests)
    if path.name in (tables.TRAJECTORIES_FILE, tables.LEGACY_TRAJECTORIES_FILE):
        return tables.read_trajectories(path.parent, digests=digests)
    return _read_csv(path)


def trajectories_file(folder: Path) -> Path:
    """Where a result folder keeps its trajectories (it may not exist): the Parquet file of
    :mod:`rwp.runs.tables`, or the CSV of a folder written before it."""
    return tables.trajectories_path(folder) or Path(folder) / tables.TRAJECTORIES_FILE


class ResultFiles:
    """The result tables one evaluation reads: each file read once, or served from frames
    held in memory (``frames``: path -> DataFrame, e.g. perturbed runs never written), and
    each indexed once for the claims (:class:`~rwp.claims.indexed.IndexedRows`). Frames
    handed out are shared: callers do not modify them."""

    def __init__(self, frames: Mapping[Path, pd.DataFrame] | None = None) -> None:
        self._frames = {Path(k): v for k, v in (frames or {}).items()}
        self._cache: dict[tuple[Any, ...], pd.DataFrame] = {}
        self._indexed: dict[tuple[Any, ...], IndexedRows] = {}

    def has(self, path: Path) -> bool:
            return Path(path) in self._frames or result_exists(path)

    def read(self, path: Path) -> pd.DataFrame:
        path = Path(path)
        if path in self._frames:
            return self._frames[path]
        key = ("file", path)
        if key not in self._cache:
            self._cache[key] = _read_file(path)
        return self._cache[key]

    def trajectory_rows(self, folder: Path, columns: frozenset[str] | None = None) -> pd.DataFrame:
        """The trajectories joined with the run's ``metrics.csv`` row on ``run_id``: every
        metrics column, or those of ``columns`` only (the same values, less to copy)."""
        key = ("traj", Path(folder), columns)
        if key not in self._cache:
            frame = self.read(Path(folder) / "metrics.csv")
            traj = self.read(trajectories_file(folder))
            extra = [
                c for c in frame.columns
                if (c not in traj.columns or c == "run_id")
                and (columns is None or c in columns or c == "run_id")
            ]  # fmt: skip
            self._cache[key] = traj.merge(frame[extra], on="run_id", how="left")
        return self._cache[key]

    def table(self, path: Path) -> IndexedRows:
        """The table of :meth:`read`, indexed once."""
        return self._indexed_once(("file", Path(path)), lambda: self.read(path))

    def trajectory_table(self, folder: Path, columns: frozenset[str] | None = None) -> IndexedRows:
        """The rows of :meth:`trajectory_rows`, indexed once."""
        return self._indexed_once(
            ("traj", Path(folder), columns), lambda: self.trajectory_rows(folder, columns)
        )

    def _indexed_once(self, key: tuple[Any, ...], frame: Any) -> IndexedRows:
        if key not in self._indexed:
            self._indexed[key] = IndexedRows(frame())
        return self._indexed[key]


def _load_rows(claim: Claim, folder: Path, files: ResultFiles | None = None) -> IndexedRows:
    """The rows a claim reduces, from one experiment folder (SelectionError if missing)."""
    files = files or ResultFiles()
    kind = claim.source.kind
    metrics = folder / "metrics.csv"
    if kind == "table":
        path = folder / f"{claim.source.table}.csv"
        if not files.has(path):
            raise SelectionError(f"the result file {path} is missing (not run yet?)")
        return files.table(path)
    if not files.has(metrics):
        raise SelectionError(f"the result file {metrics} is missing (not run yet?)")
    if kind == "metrics":
        return files.table(metrics)
    path = trajectories_file(folder)
    if not files.has(path):
        raise SelectionError(f"the result file {path} is missing (not run yet?)")
    return files.trajectory_table(folder, _read_columns(claim))


def _read_columns(claim: Claim) -> frozenset[str]:
    """Every column a claim's selections read: their conditions, columns and expressions,
    with ``run_id``, ``fell`` and the pair's ``align_on``."""
    read = {"run_id", "fell"}
    if claim.measure is not None and claim.measure.pair is not None:
        read.add(claim.measure.pair.align_on)
    for _, sel in claim.selections():
        read.update(sel.where)
        read.update([sel.column] if sel.column is not None else _expr_columns(sel.expr))
    return frozenset(read)


def _header(path: Path) -> list[str]:
    """The column names of a CSV file (empty if unreadable)."""
    try:
            return list(pd.read_csv(io.BytesIO(result_bytes(path)), nrows=0).columns)
    except (OSError, ValueError, FolderError):
        return []


def _pair_value(pair: Pair, rows: IndexedRows) -> tuple[float, int, int]:
    """Measured value, runs and fallen runs of a ``pair`` measure on trajectory rows."""
    signals, n_fell = [], 0
    for side in (pair.left, pair.right):
        mask = rows.where(side.where)
        read = ["run_id", "fell", pair.align_on, side.column, *_expr_columns(side.expr)]
        picked = rows.frame.loc[mask, [c for c in dict.fromkeys(read) if c in rows.columns]]
        if not mask.any():
            raise SelectionError(f"no trajectory matches {side.where}")
        if "run_id" in picked.columns and picked["run_id"].nunique() != 1:
            raise SelectionError(f"expected one run, found {picked['run_id'].nunique()}")
        if "fell" in picked.columns:
            n_fell += int(picked["fell"].astype(str).eq("True").any())
        values = selection_values(picked, side)
        signals.append(pd.Series(values.to_numpy(float), index=picked[pair.align_on].to_numpy()))
    left, right = signals[0].align(signals[1], join="inner")
    if left.empty:
        raise SelectionError(f"the two signals share no {pair.align_on}")
    order = np.argsort(left.index.to_numpy())
    value = pair_difference(left.to_numpy()[order], right.to_numpy()[order], pair.relative)
    return float(value[0]), 2, n_fell


def _expr_columns(expr: str | None) -> tuple[str, ...]:
    """The columns a selection's expression reads (none without one)."""
    return parse(expr).columns if expr else ()


def measured_value(
    claim: Claim, folder: Path, files: ResultFiles | None = None
) -> tuple[Any, int, int]:
    """``(value, n, n_fell)`` of a non-summary claim on one experiment folder (the value
    of :func:`rwp.claims.reduce.reduce_measure`, through :func:`measure_one`)."""
    rows = _load_rows(claim, folder, files)
    if claim.measure is None:
        raise SelectionError("a summary claim has no rows to reduce")
    if claim.measure.pair is not None:
        return _pair_value(claim.measure.pair, rows)
    value, n, n_fell = measure_one(rows, claim.measure)
    if isinstance(value, np.bool_):
        value = bool(value)
    elif isinstance(value, np.number):
        value = float(value)
    return value, n, n_fell


def summary_value(key: str, folder: Path) -> Any:
    """One key of ``summary.json`` (SelectionError if the file or key is missing)."""
    path = folder / "summary.json"
    if not result_exists(path):
        raise SelectionError(f"the result file {path} is missing (not run yet?)")
    try:
        data = json.loads(result_bytes(path).decode("utf-8"))
    except (FolderError, UnicodeDecodeError, json.JSONDecodeError, RecursionError):
        raise SelectionError(f"{path} is not readable JSON") from None
    if key not in data:
        raise SelectionError(f"key {key!r} missing from {path}")
    value = data[key]
    if not isinstance(value, bool | int | float) or value is None:
        raise SelectionError(f"{path}: {key} is not a number or boolean")
    return value if isinstance(value, bool) else float(value)


# ----------------------------------------------------------------------------- verdicts


def format_value(value: Any) -> str:
    """A measured value for the claims table: ``%.10g`` (``inf``, ``-inf`` for the
    infinities), ``True``/``False`` (missing, :func:`is_missing`, NaN included: empty)."""
    if is_missing(value):
        return ""
    if isinstance(value, bool | np.bool_):
        return str(bool(value))
    return f"{float(value):.10g}"


def allowed_range(claim: Claim) -> str:
    """What the claim's comparison allows, in words: ``0.333 to 0.407 s``, ``at most 1 %``."""
    c = claim.compare
    unit = f" {claim.unit}" if claim.unit else ""
    if isinstance(c.value, bool):
        return str(c.value)
    v, tol = float(c.value), c.tolerance
    if c.op == "approx":
        return f"{v - tol:.4g} to {v + tol:.4g}{unit}"
    if c.op == "eq":
        return f"exactly {v:g}{unit}" if tol == 0 else f"{v - tol:.4g} to {v + tol:.4g}{unit}"
    words = {"le": "at most", "lt": "below", "ge": "at least", "gt": "above"}[c.op]
    edge = v + tol if c.op in ("le", "lt") else v - tol
    return f"{words} {edge:.4g}{unit}"


def margin(claim: Claim, value: Any) -> float:
    """Signed distance of ``value`` to the threshold the verdict turns on, over the
    tolerance (over ``|value|`` without tolerance); positive inside, negative outside;
    NaN where not defined (see the module docs). The distance is that of
    :func:`~rwp.claims.reduce.edge_distance`, which :func:`passes` decides on, less its
    slack; a passing value within the slack of the printed edge is on it (0): the sign
    never contradicts the verdict."""
    c = claim.compare
    if isinstance(c.value, bool) or c.op == "eq" or isinstance(value, bool | np.bool_):
        return math.nan
    try:
        m = float(value)
    except (TypeError, ValueError):
        return math.nan
    v, tol = float(c.value), c.tolerance
    scale = tol if tol > 0 else abs(v)
    if not math.isfinite(m) or scale == 0:
        return math.nan
    to_printed_edge = float(edge_distance([m], c)[0]) - added_slack(c)
    if bool(passes([m], c)[0]):
        return 0.0 if to_printed_edge <= edge_slack(c) else to_printed_edge / scale
    return min(to_printed_edge, 0.0) / scale


def fallen_reason(n: int, n_fell: int, n_diverged: int = 0) -> str:
    """Why a run whose bar fell (or that diverged) decides a claim: plain sentences.

    A diverged run (the state grew past every bound, NaN samples after it) is said to
    diverge, not to fall; ``n_diverged`` of the ``n_fell`` did.
    """
    runs = "the selected run" if n == 1 else f"{n_fell} of the {n} selected runs"
    if n_diverged >= n_fell > 0:
        return (
            f"The state diverged (grew without bound) in {runs}, so there is no regulated "
            "response to compare with the claim."
        )
    also = f" ({n_diverged} of them diverged)" if n_diverged > 0 else ""
    return (
        f"The bar fell (passed horizontal) in {runs}{also}, so there is no regulated "
        "response to compare with the claim."
    )


def verdict(
    claim: Claim,
    value: Any,
    n: int = 1,
    n_fell: int = 0,
    n_samples: int | None = None,
    n_diverged: int = 0,
) -> tuple[str, str]:
    """The verdict and its reason (plain sentences) for one measured value."""
    unit = f" {claim.unit}" if claim.unit else ""
    shown = format_value(value)
    if shown and not isinstance(value, bool | np.bool_) and math.isfinite(float(value)):
        shown = f"{float(value):.4g}"
    if claim.fallen_runs == "fail" and n_fell > 0:
        return "not reproduced", fallen_reason(n, n_fell, n_diverged)
    if not shown:  # missing (is_missing): nothing to judge
        return "not applicable", "There is no measured value: every selected value is missing."
    ok = bool(passes(np.array([value], dtype=object), claim.compare)[0])
    allowed = allowed_range(claim)
    if isinstance(value, bool | np.bool_):
        statement = claim.statement.rstrip(".")
        if ok:
            return "reproduced", f"Holds here: {statement}."
        return "not reproduced", (
            f"Does not hold here: {statement} (measured {shown}; the claim needs {allowed})."
        )
    if ok:
        return "reproduced", f"Measured {shown}{unit}, inside what the claim allows ({allowed})."
    if isinstance(value, float) and math.isinf(value):
        within = f"its {n_samples} samples" if n_samples else "the run"
        return "not reproduced", (
            f"Did not settle within {within}: x1 was still outside the settling band at the "
            "last sample (this is a measured time of 'more than the run', not instability)."
        )
    return "not reproduced", f"Measured {shown}{unit}, outside what the claim allows ({allowed})."


#: A law chatters where u switches sign at least this often per sample (one switch every
#: ten samples: 100 per second at Ts = 1 ms); the reason of a ``note_chattering`` claim says so.
CHATTER_SWITCHES_PER_SAMPLE = 0.1


def premise_failure(claim: Claim, metrics: pd.DataFrame | IndexedRows) -> str | None:
    """The sentence of the first premise (``applies_when``) that does not hold, or None."""
    table = indexed(metrics)
    for premise in claim.applies_when:
        mask = table.where(premise.where)
        holds = bool(mask.all() if premise.rows == "all" else mask.any()) and len(table) > 0
        if not holds:
            return premise.otherwise
    return None


def selected_mask(claim: Claim, metrics: pd.DataFrame | IndexedRows) -> NDArray:
    """The metrics rows any of the claim's selections picks (run-level conditions only: a
    condition on ``k`` is left out; a selection naming a missing column picks none)."""
    table = indexed(metrics)
    picked = np.zeros(len(table), dtype=bool)
    for _, sel in claim.selections():
        try:
            picked |= table.where(sel.where, skip=("k",))
        except SelectionError:
            continue
    return picked


def chattering_note(
    claim: Claim, metrics: pd.DataFrame | IndexedRows, picked: NDArray | None = None
) -> str:
    """A sentence naming each selected law that chatters (empty if none or not asked);
    ``picked``: :func:`selected_mask`, if found already."""
    table = indexed(metrics)
    needed = {"u_sign_changes_per_s", "frac_at_bound", "Ts", "controller"}
    if not claim.note_chattering or not needed <= table.columns:
        return ""
    picked = selected_mask(claim, table) if picked is None else picked
    if "diverged" in table.columns:  # a diverged run is unbounded, not a relay
        picked = picked & ~table.truthy("diverged")
    with np.errstate(divide="ignore", invalid="ignore"):
        limit = CHATTER_SWITCHES_PER_SAMPLE / table.numeric("Ts")
        loud = picked & (table.numeric("u_sign_changes_per_s") >= limit)
    if not loud.any():
        return ""
    columns = ["controller", "u_sign_changes_per_s", "frac_at_bound"]
    parts = [
        f"{r.controller} chatters ({r.u_sign_changes_per_s:.0f} sign changes of u per second, "
        f"{100 * r.frac_at_bound:.0f} % of samples at the bound)"
        for r in table.frame.loc[loud, columns].itertuples()
    ]
    return " " + "; ".join(parts) + ": a relay, not a smooth response, is judged here."


def horizon_note(
    claim: Claim, metrics: pd.DataFrame | IndexedRows, picked: NDArray | None = None
) -> str:
    """A sentence naming the selected runs judged on the longer decision horizon (claims
    reading a ``decided_*`` column), or empty; ``picked``: :func:`selected_mask`, if found
    already."""
    table = indexed(metrics)
    reads = {sel.column for _, sel in claim.selections()}
    if not any(str(c).startswith("decided_") for c in reads):
        return ""
    if "horizon_extended" not in table.columns:
        return ""
    picked = selected_mask(claim, table) if picked is None else picked
    longer_mask = picked & table.text_is_true("horizon_extended")
    if not longer_mask.any():
        return " Every selected run decided within its N samples."
    longer = table.frame.loc[longer_mask]
    names = ", ".join(
        f"{r.controller}" + (f" q21 = {r.q21:g}" if "q21" in longer and r.q21 == r.q21 else "")
        + f" ({r.decided_outcome} on {r.decided_horizon_s:g} s)"
        for r in longer.itertuples()
    )  # fmt: skip
    return (
        f" {len(longer)} of the {int(picked.sum())} selected runs did not decide within their "
        f"N samples and were judged on a longer horizon: {names}."
    )


def _row(
    claim: Claim,
    setup: str,
    experiment: str,
    value: Any,
    verdict_: str,
    reason: str,
    margin_: float = math.nan,
) -> dict[str, Any]:
    return {
        "claim_id": claim.id,
        "setup": setup,
        "experiment": experiment,
        "published": claim.published,
        "measured": value,
        "verdict": verdict_,
        "reason": reason,
        "margin": margin_,
        "robustness": "",
        "flipped_by": "",
        "printed_ts_sensitive": "",
        "beyond_paper": claim.beyond_paper,
        "discriminating": "",
    }


def _no_experiment(claim: Claim, setup: str, reason: str) -> dict[str, Any]:
    """The row of a claim that no experiment measures: not applicable, for ``reason``."""
    return _row(claim, setup, "", None, "not applicable", reason)


def judge(
    claim: Claim, folder: Path, files: ResultFiles | None = None
) -> tuple[Any, str, str, float]:
    """``(measured, verdict, reason, margin)`` of a metrics or trajectories claim on one
    experiment folder; premises first (``not applicable`` with their sentence)."""
    files = files or ResultFiles()
    path = folder / "metrics.csv"
    try:
        metrics = files.table(path) if files.has(path) else None
        if metrics is not None:
            failed = premise_failure(claim, metrics)
            if failed is not None:
                return None, "not applicable", failed, math.nan
        value, n, n_fell = measured_value(claim, folder, files)
    except NoRunMatches as exc:
        raise ClaimsError(exc.refusal(claim.id, folder)) from None
    except SelectionError as exc:
        return None, "not applicable", f"{str(exc)[:1].upper()}{str(exc)[1:]}.", math.nan
    n_samples = None
    if metrics is not None and "n_samples" in metrics.columns and len(metrics):
        n_samples = metrics.cached(
            "n_samples_max",
            lambda: int(pd.to_numeric(metrics.frame["n_samples"], errors="coerce").max()),
        )
    fell_decided = claim.fallen_runs == "fail" and n_fell > 0
    n_diverged = 0
    picked = None  # selected_mask, found where needed
    if fell_decided and metrics is not None:
        picked = selected_mask(claim, metrics)
        if "diverged" in metrics.columns:
            n_diverged = int((metrics.truthy("diverged") & picked).sum())
        if claim.measure is not None and claim.measure.pair is not None:
            value = None  # a fallen run has no overlap: no measured value
    verdict_, reason = verdict(claim, value, n, n_fell, n_samples, n_diverged)
    m = math.nan if fell_decided or verdict_ == "not applicable" else margin(claim, value)
    if metrics is not None and verdict_ != "not applicable":
        reason += chattering_note(claim, metrics, picked) + horizon_note(claim, metrics, picked)
    return value, verdict_, reason, m


def evaluate_claim(
    claim: Claim, specs: list[SpecInfo], results_root: Path, files: ResultFiles | None = None
) -> Iterator[dict[str, Any]]:
    """Rows of the claims table for one claim: one per (experiment, setup) it applies to."""
    results_root = Path(results_root)
    files = files or ResultFiles()
    matched = matching_specs(claim, specs)
    if claim.source.kind in ("summary", "table"):
        yield from _evaluate_analysis_claim(claim, matched, results_root, files)
        return
    for setup in claim.setups:
        chosen = [s for s in matched if s.setup == setup]
        if not chosen:
            what = f"figure {'/'.join(claim.source.figure)}" if claim.source.figure else "it"
            yield _no_experiment(claim, setup, f"No {setup} experiment matches {what}.")
        for spec in chosen:
            yield _row(claim, setup, spec.stem, *judge(claim, results_root / spec.stem, files))


def _evaluate_analysis_claim(
    claim: Claim, matched: list[SpecInfo], results_root: Path, files: ResultFiles
) -> Iterator[dict[str, Any]]:
    src = claim.source
    entries: list[tuple[str, str, str]]
    if src.keys is not None:
        entries = [(k.setup, k.key, k.label) for k in src.keys]
    else:
        entries = [(claim.setups[0], src.key or "", "")]
    for setup, key, label in entries:
        if not matched:
            yield _no_experiment(claim, setup, f"No experiment runs the analysis {src.analysis!r}.")
            continue
        for spec in matched:
            folder = results_root / spec.stem
            experiment = f"{spec.stem}:{label}" if label else spec.stem
            try:
                if src.kind == "summary":
                    value, n, n_fell = summary_value(key, folder), 1, 0
                else:
                    value, n, n_fell = measured_value(claim, folder, files)
            except MissingColumn as exc:
                # the table exists and lacks the column: a misspelling in the claims file,
                # never a silent "not applicable"
                table = folder / f"{src.table}.csv"
                raise ClaimsError(
                    f"claim {claim.id!r}: {unknown_column(exc.column, _header(table))} in {table}"
                ) from None
            except NoRunMatches as exc:
                raise ClaimsError(exc.refusal(claim.id, folder / f"{src.table}.csv")) from None
            except SelectionError as exc:
                text = f"{str(exc)[:1].upper()}{str(exc)[1:]}."
                yield _row(claim, setup, experiment, None, "not applicable", text)
                continue
            verdict_, reason = verdict(claim, value, n, n_fell)
            m = math.nan if verdict_ == "not applicable" else margin(claim, value)
            yield _row(claim, setup, experiment, value, verdict_, reason, m)


def discriminating(df: pd.DataFrame) -> pd.Series:
    """Per row: whether its claim's verdict differs between the experiments where it
    applies (False for one verdict everywhere, or a claim applying once)."""
    applicable = df[df["verdict"] != "not applicable"]
    kinds = applicable.groupby("claim_id")["verdict"].nunique()
    return df["claim_id"].map(lambda c: bool(kinds.get(c, 0) > 1))


def evaluate(
    claims: ClaimsFile,
    specs: list[SpecInfo],
    results_root: Path,
    files: ResultFiles | None = None,
) -> pd.DataFrame:
    """The claims table (columns :data:`COLUMNS`), in claims-file order.

    ``files`` serves the result tables (default: read from ``results_root``, once each).
    """
    files = files or ResultFiles()
    rows = [
        row for claim in claims.claims for row in evaluate_claim(claim, specs, results_root, files)
    ]
    df = pd.DataFrame(rows, columns=COLUMNS)
    df["discriminating"] = discriminating(df) if len(df) else pd.Series(dtype=bool)
    perturbed = _perturbed_table(specs, Path(results_root))
    if perturbed is not None and len(df):
        order = list(dict.fromkeys(perturbed["perturbation"]))
        marks = robustness_columns(df.fillna({"experiment": ""}), perturbed, order)
        for column in marks.columns:
            df[column] = marks[column]
    return df


def _perturbed_table(specs: list[SpecInfo], results_root: Path) -> pd.DataFrame | None:
    """The verdicts under perturbation (``rwp.claims.robustness``), where that analysis ran."""
    for spec in specs:
        path = results_root / spec.stem / f"{TABLE}.csv"
        if spec.kind == "analysis" and spec.analysis == ANALYSIS and result_exists(path):
            return pd.read_csv(io.BytesIO(result_bytes(path)), dtype=str, keep_default_na=False)
    return None


# ----------------------------------------------------------------------------- writing

#: Text columns written as they are (missing: empty).
TEXT_COLUMNS = (
    "robustness", "flipped_by", "printed_ts_sensitive", "beyond_paper", "discriminating",
)  # fmt: skip


def to_csv_text(df: pd.DataFrame) -> str:
    """The claims table as CSV text, values formatted by :func:`format_value`."""
    out = df.reindex(columns=COLUMNS).copy()
    out["measured"] = [format_value(v) for v in df["measured"]]
    out["margin"] = [format_value(v) for v in out["margin"]]
    out = out.fillna({c: "" for c in TEXT_COLUMNS})
    return out.to_csv(index=False, lineterminator="\n")


def write_atomic(text: str, path: Path) -> None:
    """Write ``text`` to ``path`` through a temporary file in the same folder and a rename
    (``rwp.runs.store``: the permissions of every result file)."""
    from rwp.runs.store import write_text_atomic

    write_text_atomic(path, text)


def check(
    results_root: Path | str, experiments_dir: Path | str, claims_path: Path | str | None = None
) -> pd.DataFrame:
    """Evaluate every claim and write ``<results_root>/claims.csv`` atomically.

    Parameters
    ----------
    results_root : path
        Folder holding ``<stem>/`` result folders (``results/``).
    experiments_dir : path
        Folder of the experiment specs and ``claims.yaml``.
    claims_path : path, optional
        Another claims file (default ``<experiments_dir>/claims.yaml``).

    Returns
    -------
    DataFrame
        The claims table, columns :data:`COLUMNS`.
    """
    experiments_dir = Path(experiments_dir)
    claims = load_claims(Path(claims_path) if claims_path else experiments_dir / CLAIMS_FILE)
    df = evaluate(claims, discover_specs(experiments_dir), Path(results_root))
    write_atomic(to_csv_text(df), Path(results_root) / "claims.csv")
    register_path = experiments_dir / "deviations.yaml"
    if register_path.is_file():  # the register's measured values, read from the results
        table = measured_table(load_deviations(register_path), results_root)
        table["value"] = [format_value(v) for v in table["value"]]
        write_atomic(
            table.to_csv(index=False, lineterminator="\n"), Path(results_root) / MEASURED_FILE
        )
    return df


def write_golden(df: pd.DataFrame, path: Path | str) -> None:
    """Write the claims table as the expected file the claims gate compares against."""
    write_atomic(to_csv_text(df), Path(path))


def read_claims_csv(path: Path | str) -> pd.DataFrame:
    """Read a claims table (or golden file); ``measured`` back to float, bool or None."""
    data = Folder(Path(path).parent).read_bytes(Path(path).name)  # the door
    df = pd.read_csv(io.BytesIO(data), dtype=str, keep_default_na=False)
    missing = [c for c in BASE_COLUMNS if c not in df.columns]
    if missing:
        raise ClaimsError(f"{path}: missing column(s) {missing}")
    for column in COLUMNS:
        if column not in df.columns:
            df[column] = ""
    df["margin"] = [float(t) if t else math.nan for t in df["margin"]]

    def parse(text: str) -> Any:
        if text in ("True", "False"):
            return text == "True"
        return float(text) if text else None

    df["measured"] = [parse(t) for t in df["measured"]]
    return df[COLUMNS]
