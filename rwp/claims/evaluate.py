"""``rwp check``: evaluate every published claim on every experiment it applies to.

For each claim of ``experiments/claims.yaml`` and each experiment spec in the experiments
folder that the claim's :class:`~rwp.claims.schema.Source` selects (and whose setup the
claim lists), the measured value is reduced from ``results/<stem>/`` with
:mod:`rwp.claims.reduce` and compared with the published value. The verdicts go to
``results/claims.csv`` (columns :data:`COLUMNS`), written atomically.

A missing result file, column or key gives ``not applicable`` with the reason, never an
exception; a run whose bar fell is a recorded outcome (``not reproduced: the bar fell ...``).
"""

from __future__ import annotations

import fnmatch
import json
import math
import os
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import yaml
from pydantic import ValidationError

from rwp.claims.reduce import (
    SelectionError,
    pair_difference,
    passes,
    reduce_measure,
    select_rows,
    selection_values,
)
from rwp.claims.schema import Claim, ClaimsFile
from rwp.runs import tables
from rwp.spec.load import SpecLoader

COLUMNS = ["claim_id", "setup", "experiment", "published", "measured", "verdict", "reason"]
VERDICTS = ("reproduced", "not reproduced", "not applicable")
CLAIMS_FILE = "claims.yaml"
#: Files of the experiments folder that are not experiment specs.
NOT_SPECS = frozenset({"claims.yaml", "deviations.yaml"})


class ClaimsError(Exception):
    """A claims file or spec file that cannot be read; the message is one line."""


@dataclass(frozen=True)
class SpecInfo:
    """What the claims check needs to know of one experiment spec."""

    stem: str
    kind: str
    setup: str | None
    figure: str
    analysis: str | None


def one_line_validation(path: Path, exc: ValidationError) -> str:
    first = exc.errors()[0]
    loc = ".".join(str(p) for p in first["loc"]) or "(top level)"
    return f"{path}: {loc}: {first['msg']}"


def load_yaml(text: str) -> Any:
    """Parse with the specs' safe loader (YAML 1.2 floats such as ``3.0e6``)."""
    return yaml.load(text, Loader=SpecLoader)  # noqa: S506 - SpecLoader is a SafeLoader


def load_claims(path: Path) -> ClaimsFile:
    """Load and validate a claims file (safe loader); :class:`ClaimsError` on failure."""
    path = Path(path)
    try:
        data = load_yaml(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ClaimsError(f"{path}: cannot read: {exc.strerror}") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" line {mark.line + 1}" if mark is not None else ""
        raise ClaimsError(f"{path}:{where} invalid YAML") from None
    try:
        return ClaimsFile.model_validate(data)
    except ValidationError as exc:
        raise ClaimsError(one_line_validation(path, exc)) from None


def discover_specs(experiments_dir: Path) -> list[SpecInfo]:
    """Every experiment spec (``*.yaml``) of the folder, sorted by stem."""
    specs = []
    for path in sorted(Path(experiments_dir).glob("*.yaml")):
        if path.name in NOT_SPECS:
            continue
        try:
            data = load_yaml(path.read_text(encoding="utf-8"))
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
    return pd.read_csv(path, keep_default_na=True, na_values=[""])


def _load_rows(claim: Claim, folder: Path) -> pd.DataFrame:
    """The rows a claim reduces, from one experiment folder (SelectionError if missing)."""
    kind = claim.source.kind
    metrics = folder / "metrics.csv"
    if kind == "table":
        path = folder / f"{claim.source.table}.csv"
        if not path.is_file():
            raise SelectionError(f"{path} missing")
        return _read_csv(path)
    if not metrics.is_file():
        raise SelectionError(f"{metrics} missing")
    frame = tables.read_metrics(folder)
    if kind == "metrics":
        return frame
    if tables.trajectories_path(folder) is None:
        raise SelectionError(f"{folder / tables.TRAJECTORIES_FILE} missing")
    traj = tables.read_trajectories(folder)
    extra = [c for c in frame.columns if c not in traj.columns or c == "run_id"]
    return traj.merge(frame[extra], on="run_id", how="left")


def _pair_value(claim: Claim, rows: pd.DataFrame) -> tuple[float, int, int]:
    """Measured value, runs and fallen runs of a ``pair`` measure on trajectory rows."""
    pair = claim.measure.pair
    signals, n_fell = [], 0
    for side in (pair.left, pair.right):
        picked = select_rows(rows, side.where)
        if picked.empty:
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


def measured_value(claim: Claim, folder: Path) -> tuple[Any, int, int]:
    """``(value, n, n_fell)`` of a non-summary claim on one experiment folder."""
    rows = _load_rows(claim, folder)
    if claim.measure.pair is not None:
        return _pair_value(claim, rows)
    out = reduce_measure(rows, claim.measure)
    value = out["value"].iloc[0]
    if isinstance(value, np.bool_):
        value = bool(value)
    elif isinstance(value, np.number):
        value = float(value)
    return value, int(out["n"].iloc[0]), int(out["n_fell"].iloc[0])


def summary_value(key: str, folder: Path) -> Any:
    """One key of ``summary.json`` (SelectionError if the file or key is missing)."""
    path = folder / "summary.json"
    if not path.is_file():
        raise SelectionError(f"{path} missing")
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError):
        raise SelectionError(f"{path} is not readable JSON") from None
    if key not in data:
        raise SelectionError(f"key {key!r} missing from {path}")
    value = data[key]
    if not isinstance(value, bool | int | float) or value is None:
        raise SelectionError(f"{path}: {key} is not a number or boolean")
    return value if isinstance(value, bool) else float(value)


# ----------------------------------------------------------------------------- verdicts


def format_value(value: Any) -> str:
    """A measured value for the claims table: ``%.10g``, ``inf``, ``True``/``False``."""
    if value is None:
        return ""
    if isinstance(value, bool | np.bool_):
        return str(bool(value))
    number = float(value)
    if math.isnan(number):
        return ""
    if math.isinf(number):
        return "inf" if number > 0 else "-inf"
    return f"{number:.10g}"


def verdict(claim: Claim, value: Any, n: int = 1, n_fell: int = 0) -> tuple[str, str]:
    """The verdict and its reason for one measured value."""
    unit = f" {claim.unit}" if claim.unit else ""
    shown = format_value(value)
    if shown and not isinstance(value, bool | np.bool_) and math.isfinite(float(value)):
        shown = f"{float(value):.4g}"
    if claim.fallen_runs == "fail" and n_fell > 0:
        return "not reproduced", f"the bar fell in {n_fell} of {n} selected runs"
    if not shown:
        return "not applicable", "no measured value (every selected value is missing)"
    ok = bool(passes(np.array([value], dtype=object), claim.compare)[0])
    if ok:
        return "reproduced", f"measured {shown}{unit}, within {claim.published}"
    if isinstance(value, float) and math.isinf(value):
        return "not reproduced", f"measured {shown}: did not settle within the run"
    return "not reproduced", f"measured {shown}{unit}, outside {claim.published}"


def _row(claim: Claim, setup: str, experiment: str, value: Any, verdict_: str, reason: str):
    return {
        "claim_id": claim.id,
        "setup": setup,
        "experiment": experiment,
        "published": claim.published,
        "measured": value,
        "verdict": verdict_,
        "reason": reason,
    }


def evaluate_claim(
    claim: Claim, specs: list[SpecInfo], results_root: Path
) -> Iterator[dict[str, Any]]:
    """Rows of the claims table for one claim: one per (experiment, setup) it applies to."""
    results_root = Path(results_root)
    matched = matching_specs(claim, specs)
    if claim.source.kind in ("summary", "table"):
        yield from _evaluate_analysis_claim(claim, matched, results_root)
        return
    for setup in claim.setups:
        chosen = [s for s in matched if s.setup == setup]
        if not chosen:
            what = f"figure {'/'.join(claim.source.figure)}" if claim.source.figure else "it"
            yield _row(
                claim, setup, "", None, "not applicable", f"no {setup} experiment matches {what}"
            )
        for spec in chosen:
            try:
                value, n, n_fell = measured_value(claim, results_root / spec.stem)
            except SelectionError as exc:
                yield _row(claim, setup, spec.stem, None, "not applicable", str(exc))
                continue
            yield _row(claim, setup, spec.stem, value, *verdict(claim, value, n, n_fell))


def _evaluate_analysis_claim(
    claim: Claim, matched: list[SpecInfo], results_root: Path
) -> Iterator[dict[str, Any]]:
    src = claim.source
    if src.keys is not None:
        entries = [(k.setup, k.key, k.label) for k in src.keys]
    else:
        entries = [(claim.setups[0], src.key, "")]
    for setup, key, label in entries:
        if not matched:
            yield _row(
                claim,
                setup,
                "",
                None,
                "not applicable",
                f"no experiment runs analysis {src.analysis!r}",
            )
            continue
        for spec in matched:
            folder = results_root / spec.stem
            experiment = f"{spec.stem}:{label}" if label else spec.stem
            try:
                if src.kind == "summary":
                    value, n, n_fell = summary_value(key, folder), 1, 0
                else:
                    value, n, n_fell = measured_value(claim, folder)
            except SelectionError as exc:
                yield _row(claim, setup, experiment, None, "not applicable", str(exc))
                continue
            yield _row(claim, setup, experiment, value, *verdict(claim, value, n, n_fell))


def evaluate(claims: ClaimsFile, specs: list[SpecInfo], results_root: Path) -> pd.DataFrame:
    """The claims table (columns :data:`COLUMNS`), in claims-file order."""
    rows = [row for claim in claims.claims for row in evaluate_claim(claim, specs, results_root)]
    return pd.DataFrame(rows, columns=COLUMNS)


# ----------------------------------------------------------------------------- writing


def to_csv_text(df: pd.DataFrame) -> str:
    """The claims table as CSV text, values formatted by :func:`format_value`."""
    out = df[COLUMNS].copy()
    out["measured"] = [format_value(v) for v in df["measured"]]
    return out.to_csv(index=False, lineterminator="\n")


def write_atomic(text: str, path: Path) -> None:
    """Write ``text`` to ``path`` through a temporary file in the same folder and a rename."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="") as handle:
            handle.write(text)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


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
    return df


def write_golden(df: pd.DataFrame, path: Path | str) -> None:
    """Write the claims table as the golden file the CI check compares against."""
    write_atomic(to_csv_text(df), Path(path))


def read_claims_csv(path: Path | str) -> pd.DataFrame:
    """Read a claims table (or golden file); ``measured`` back to float, bool or None."""
    df = pd.read_csv(path, dtype=str, keep_default_na=False)
    missing = [c for c in COLUMNS if c not in df.columns]
    if missing:
        raise ClaimsError(f"{path}: missing column(s) {missing}")

    def parse(text: str) -> Any:
        if text in ("True", "False"):
            return text == "True"
        return float(text) if text else None

    df["measured"] = [parse(t) for t in df["measured"]]
    return df[COLUMNS]


def golden_differences(
    df: pd.DataFrame, golden: pd.DataFrame, rtol: float = 1e-6, atol: float = 1e-9
) -> list[str]:
    """Differences between a claims table and the golden one, one line each.

    Rows are matched on ``(claim_id, setup, experiment)``; verdicts must be equal, measured
    values equal within ``rtol``/``atol`` (booleans and ``inf`` exactly).
    """
    key = ["claim_id", "setup", "experiment"]

    def index(frame: pd.DataFrame) -> dict[tuple, dict]:
        return {
            tuple(str(r[k]) for k in key): r
            for r in frame.fillna({"experiment": ""}).to_dict("records")
        }

    now, then = index(df), index(golden)
    out = [f"{k}: new row, not in the golden file" for k in now if k not in then]
    out += [f"{k}: in the golden file, missing now" for k in then if k not in now]
    for k in now.keys() & then.keys():
        a, b = now[k], then[k]
        if a["verdict"] != b["verdict"]:
            out.append(f"{k}: verdict {a['verdict']!r}, golden {b['verdict']!r}")
        if not _close(a["measured"], b["measured"], rtol, atol):
            out.append(f"{k}: measured {a['measured']!r}, golden {b['measured']!r}")
    return sorted(out)


def _close(a: Any, b: Any, rtol: float, atol: float) -> bool:
    missing_a = a is None or (isinstance(a, float) and math.isnan(a))
    missing_b = b is None or (isinstance(b, float) and math.isnan(b))
    if missing_a or missing_b:
        return missing_a and missing_b
    if isinstance(a, bool | np.bool_) or isinstance(b, bool | np.bool_):
        return isinstance(a, bool | np.bool_) and isinstance(b, bool | np.bool_) and a == b
    a, b = float(a), float(b)
    if math.isinf(a) or math.isinf(b):
        return a == b
    return abs(a - b) <= atol + rtol * abs(b)
