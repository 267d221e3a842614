"""What every section kind shares: the loaded inputs, the column lists, small helpers.

Every number shown is read from a result file (``metrics.csv``, ``claims.csv``, an
analysis's tables and ``summary.json``, ``provenance.json``) and printed by
:mod:`rwp.report.formatting`; nothing is computed in the sections beyond counting rows.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd

from rwp.report.document import VERDICT_MARKS, Image, Paragraph, slug
from rwp.report.figures import Comparison, RenderedComparison
from rwp.report.names import claim_title, experiment_title
from rwp.report.results import Experiment, ReportInputError

PAPER = (
    'O. D. Montoya, W. Gil-González, F. M. Serra, "Discrete-time inverse optimal control for '
    'a reaction wheel pendulum: a passivity-based control approach", Rev. UIS Ingenierías '
    "19(4), 2020."
)

#: Metrics columns shown per experiment, in this order (present ones only); columns of
#: :data:`SWEEP_COLUMNS` are added after ``controller`` where they vary between runs.
METRICS_COLUMNS = (
    "run_id",
    "controller",
    "q21",
    "x1_0_deg",
    "u_bound",
    "settling_time_s",
    "overshoot_pct",
    "fell",
    "diverged",
)
SWEEP_COLUMNS = (
    "law",
    "f_variant",
    "scaling",
    "q22",
    "k1",
    "k2",
    "j1",
    "alpha",
    "r2",
    "q1",
    "q2",
    "r",
    "x2_0",
    "a",
    "b",
    "c",
    "Ts",
    "band_kind",
    "band_value",
)
REFERENCE_COLUMNS = (
    "settling_time_s",
    "ref_settling_time_s",
    "ref_d_settling_time_s",
    "overshoot_pct",
    "ref_overshoot_pct",
    "ref_d_overshoot_pct",
    "ref_max_abs_dx1",
    "ref_max_abs_dx2",
)
DEVIATION_KEYS = ("id", "where", "paper_says", "other_says", "effect", "experiment")
PROVENANCE_KEYS = ("spec_file", "spec_sha256", "code_hash", "rwp_version", "python")

#: Tables longer than this show their first rows and name the file with all of them.
MAX_ROWS = 60
#: Hex digests longer than this are shortened in the provenance table.
HASH_SHOWN = 12


@dataclass(frozen=True)
class Inputs:
    """Everything the report reads, loaded and validated up front."""

    results_root: Path
    experiments: tuple[Experiment, ...]
    claims: pd.DataFrame | None
    deviations: list[dict[str, Any]] | None
    comparisons: tuple[Comparison | RenderedComparison, ...]
    comparison_dir: str = "figures"
    statements: Mapping[str, str] | None = None


def missing_note(what: str) -> Paragraph:
    return Paragraph(f"Not available: {what}.", style="missing")


def verdict_class(verdict: Any) -> str:
    return "verdict-" + slug(str(verdict))


def capped(frame: pd.DataFrame, where: str) -> str:
    if len(frame) <= MAX_ROWS:
        return ""
    return f" First {MAX_ROWS} of {len(frame)} rows; all rows in {where}."


def _figure_alt(exp: Experiment, entry: Mapping[str, str]) -> str:
    """Short alternative text of a figure: the experiment's title, and the figure's name
    unless it is the figure in the paper's form."""
    stem = Path(entry["file"]).stem
    return exp.title if stem == exp.figure_kind() else f"{exp.title}: {stem.replace('_', ' ')}"


def figure_image(
    exp: Experiment, entry: Mapping[str, str], root: Path, index: int, note: str = ""
) -> Image:
    if not exp.has(entry["file"]):  # a digested output, no link on its way (rwp.folder)
        raise ReportInputError(
            f"{exp.path / 'manifest.json'}: figures[{index}].file {entry['file']!r} not found"
        )
    path = exp.path / entry["file"]
    caption = entry.get("caption", "").rstrip()
    if note:
        caption = f"{caption}{'' if caption.endswith('.') else '.'} {note}"
    spec = exp.manifest.get("spec_file")
    if spec:
        caption = f"{caption}{'' if caption.endswith('.') else '.'} {rebuild_note(str(spec))}"
    return Image(path.relative_to(root).as_posix(), caption, _figure_alt(exp, entry))


def rebuild_note(spec_file: str) -> str:
    """Caption sentence naming a figure's spec and the command that rebuilds it."""
    return f"Spec: {spec_file}; rebuild: rwp run {spec_file}."


def flatten(data: Mapping[str, Any], prefix: str = "") -> Iterable[tuple[str, Any]]:
    for key, value in data.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            yield from flatten(value, name + ".")
        else:
            yield name, value


def mark(verdict: str | None) -> str:
    if verdict is None:
        return ""
    return VERDICT_MARKS.get(verdict, "?")


#: Folder of the report's own files in the results tree (figures and one page per
#: experiment); a name no experiment may take, so the runner never meets these files.
PAGES_DIR = "figures"
#: The page with every row of claims.csv (Markdown; ``claims.html`` beside report.html).
CLAIMS_PAGE = "claims.md"
PROVENANCE_PAGE = "provenance.md"
REPORT_PAGE = "REPORT.md"


def experiment_page(name: str) -> str:
    """Path (relative to the results root) of the page of experiment ``name``."""
    return f"{PAGES_DIR}/{name}.md"


def titles_of(inputs: Inputs) -> dict[str, str]:
    """``{experiment: title}`` of the inputs' experiments."""
    return {exp.name: exp.title for exp in inputs.experiments}


def setup_name(inputs: Inputs, name: str, short: bool = True) -> str:
    """Experiment ``name`` by its title (:func:`rwp.report.names.experiment_title`)."""
    return experiment_title(name, titles_of(inputs), short)


def claim_name(inputs: Inputs, claim_id: str) -> str:
    """Claim ``claim_id`` by its statement (:func:`rwp.report.names.claim_title`)."""
    return claim_title(claim_id, inputs.statements)


#: A compact table has at most this many columns; more setups are split over tables.
MAX_COLUMNS = 10
#: Mark of a verdict that flips under a reasonable change of an arbitrary choice.
FRAGILE_MARK = "⚠"
#: Mark of a verdict that flips when one of the paper's printed parameters changes (Ts/2,
#: Ts/10; claims.csv ``printed_ts_sensitive`` True): a finding about the paper.
PRINTED_MARK = "†"
#: Mark of a claim whose verdict is the same in every experiment where it applies (it does
#: not tell the readings apart; claims.csv ``discriminating`` False).
SAME_EVERYWHERE_MARK = "°"


def is_true(value: Any) -> bool:
    """A boolean cell of a CSV (``True``/``true``/``1``) as a bool; empty or other: False."""
    return str(value).strip().lower() in ("true", "1", "yes")


def beyond_paper(claims: pd.DataFrame) -> pd.Series:
    """Rows of claims.csv that are not the paper's own claims (column ``beyond_paper``;
    none where the column is absent): counted apart in every total."""
    if "beyond_paper" not in claims.columns:
        return pd.Series(False, index=claims.index)
    return claims["beyond_paper"].map(is_true).astype(bool)
