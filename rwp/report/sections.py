"""The report's sections, built from the result files as :mod:`rwp.report.document` blocks.

Every number shown is read from a result file (``metrics.csv``, ``claims.csv``, an
analysis's tables and ``summary.json``, ``provenance.json``) and printed by
:mod:`rwp.report.formatting`; nothing is computed here beyond counting rows.
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd

from rwp.report.document import Block, Fields, Heading, Image, Paragraph, Table, slug
from rwp.report.figures import Comparison, RenderedComparison
from rwp.report.formatting import MISSING, format_value, frame_table
from rwp.report.results import Experiment, ReportInputError, read_csv, read_json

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
CLAIM_COLUMNS = ("claim_id", "setup", "experiment", "published", "measured", "verdict", "reason")
VERDICT_MARKS = {"reproduced": "✓", "not reproduced": "✗", "not applicable": "–"}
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


def _missing(what: str) -> Paragraph:
    return Paragraph(f"Not available: {what}.", style="missing")


def _verdict_class(verdict: Any) -> str:
    return "verdict-" + slug(str(verdict))


def _verdict_text(verdict: Any) -> str:
    text = format_value(verdict)
    mark = VERDICT_MARKS.get(text)
    return f"{mark} {text}" if mark else text


def _capped(frame: pd.DataFrame, where: str) -> str:
    if len(frame) <= MAX_ROWS:
        return ""
    return f" First {MAX_ROWS} of {len(frame)} rows; all rows in {where}."


def _figure_image(exp: Experiment, entry: Mapping[str, str], root: Path, index: int) -> Image:
    path = exp.path / entry["file"]
    if not path.is_file():
        raise ReportInputError(
            f"{exp.path / 'manifest.json'}: figures[{index}].file {entry['file']!r} not found"
        )
    return Image(path.relative_to(root).as_posix(), entry.get("caption", ""))


# --- what was run -------------------------------------------------------------------------


def overview(inputs: Inputs) -> list[Block]:
    """Title, the paper, the claims' verdict counts and the table of experiments."""
    blocks: list[Block] = [
        Heading(
            1,
            "Replication report: discrete-time inverse optimal control for a reaction "
            "wheel pendulum",
            "top",
        ),
        Paragraph(f"Paper: {PAPER}"),
        Paragraph(
            "Every number and figure below is read from the result files next to this report "
            "(results/<experiment>/metrics.csv, trajectories.csv, provenance.json, the analyses' "
            "tables, results/claims.csv) and from experiments/deviations.yaml.",
            style="note",
        ),
    ]
    if inputs.claims is not None and len(inputs.claims):
        counts = inputs.claims["verdict"].astype(str).value_counts()
        parts = [f"{int(counts[v])} {v}" for v in sorted(counts.index)]
        blocks.append(
            Paragraph(
                f"Claims checked: {len(inputs.claims)} evaluations; " + ", ".join(parts) + "."
            )
        )
    blocks.append(Heading(2, "What was run", "what-was-run"))
    if not inputs.experiments:
        blocks.append(_missing("no experiment folder with a manifest.json"))
        return blocks
    rows = tuple(
        (exp.name, exp.kind, exp.setup or MISSING, exp.title, exp.reading or MISSING)
        for exp in inputs.experiments
    )
    blocks.append(Table(("experiment", "kind", "setup", "title", "reading"), rows))
    return blocks


# --- side-by-side figures -----------------------------------------------------------------


def comparison_section(inputs: Inputs) -> list[Block]:
    """Fig. 2 and Fig. 3 side by side across setups (files in ``results/figures/``)."""
    blocks: list[Block] = [Heading(2, "Figures across setups", "figures-across-setups")]
    if not inputs.comparisons:
        return blocks + [_missing("no experiment with a Fig. 2 or Fig. 3 figure and trajectories")]
    for comp in inputs.comparisons:
        blocks.append(Image(f"{inputs.comparison_dir}/{comp.key}.png", comp.caption))
    return blocks


# --- claims -------------------------------------------------------------------------------


def _claims_table(claims: pd.DataFrame, caption: str = "", css_class: str = "claims") -> Table:
    shown = claims.copy()
    shown["verdict"] = [_verdict_text(v) for v in claims["verdict"]]
    return frame_table(
        shown,
        CLAIM_COLUMNS,
        caption=caption,
        row_classes=[_verdict_class(v) for v in claims["verdict"]],
        css_class=css_class,
    )


def claims_section(inputs: Inputs) -> list[Block]:
    """The claims table (``results/claims.csv``), rows coloured by verdict."""
    blocks: list[Block] = [Heading(2, "Claims", "claims")]
    if inputs.claims is None:
        return blocks + [
            _missing("results/claims.csv has not been written (it is written by rwp check)")
        ]
    if not len(inputs.claims):
        return blocks + [_missing("results/claims.csv holds no claims")]
    counts = (
        inputs.claims.assign(verdict=inputs.claims["verdict"].astype(str))
        .groupby(["setup", "verdict"], sort=True)
        .size()
        .unstack(fill_value=0)
    )
    summary = counts.reset_index()
    blocks.append(
        frame_table(summary, caption="Verdicts per setup (counts of rows of claims.csv).")
    )
    blocks.append(_claims_table(inputs.claims, "Published against measured, per claim and setup."))
    return blocks


def _claims_for(inputs: Inputs, name: str) -> list[Block]:
    if inputs.claims is None or "experiment" not in inputs.claims.columns:
        return []
    mine = inputs.claims[inputs.claims["experiment"].astype(str) == name]
    if not len(mine):
        return []
    caption = f"Claims decided by {name} (rows of the claims table)."
    return [_claims_table(mine.reset_index(drop=True), caption, css_class="claims-of-experiment")]


# --- deviations ---------------------------------------------------------------------------


def deviations_section(inputs: Inputs) -> list[Block]:
    """The deviations register (``experiments/deviations.yaml``), every key it has."""
    blocks: list[Block] = [Heading(2, "Deviations register", "deviations")]
    if inputs.deviations is None:
        return blocks + [_missing("experiments/deviations.yaml does not exist")]
    if not inputs.deviations:
        return blocks + [_missing("experiments/deviations.yaml lists no deviations")]
    keys = [k for k in DEVIATION_KEYS if any(k in e for e in inputs.deviations)]
    extra = sorted({str(k) for e in inputs.deviations for k in e} - set(DEVIATION_KEYS))
    header = tuple(keys + extra)
    rows = tuple(tuple(format_value(e.get(k)) for k in header) for e in inputs.deviations)
    blocks.append(
        Table(
            header,
            rows,
            caption="Where the paper's equations, appendix, text and figures "
            "disagree, and the experiment that shows the effect.",
        )
    )
    return blocks


# --- continuous reference -----------------------------------------------------------------


def reference_section(inputs: Inputs) -> list[Block]:
    """Discrete runs against the continuous-time reference (``ref_*`` columns)."""
    blocks: list[Block] = [Heading(2, "Continuous-time reference", "reference")]
    frames = []
    for exp in inputs.experiments:
        metrics = exp.metrics() if exp.kind == "simulation" else None
        if metrics is None or not any(c.startswith("ref_") for c in metrics.columns):
            continue
        frames.append(metrics.assign(experiment=exp.name))
    if not frames:
        return blocks + [_missing("no experiment ran the continuous-time reference")]
    blocks.append(
        Paragraph(
            "Per run: settling time and overshoot of the discrete model and of the continuous "
            "plant under the same sampled controller (ref_*), their differences (ref_d_*), and "
            "the largest state differences max|x1 − x1_ref|, max|x2 − x2_ref|."
        )
    )
    columns = ("experiment", "controller", "q21", "x1_0_deg", "u_bound") + REFERENCE_COLUMNS
    for frame in frames:
        name = str(frame["experiment"].iloc[0])
        blocks.append(
            frame_table(
                frame,
                columns,
                caption=f"{name}." + _capped(frame, f"{name}/metrics.csv"),
                max_rows=MAX_ROWS,
            )
        )
    return blocks


# --- experiments --------------------------------------------------------------------------


def _metrics_columns(metrics: pd.DataFrame) -> list[str]:
    varying = [
        c
        for c in SWEEP_COLUMNS
        if c in metrics.columns and metrics[c].astype(str).nunique(dropna=False) > 1
    ]
    base = list(METRICS_COLUMNS)
    at = base.index("controller") + 1
    refs = [c for c in metrics.columns if c.startswith("ref_")]
    return base[:at] + varying + base[at:] + refs


def _header(exp: Experiment) -> list[Block]:
    items = [("experiment", exp.name), ("kind", exp.kind)]
    if exp.setup:
        items.append(("setup", exp.setup))
    if exp.reading:
        items.append(("reading", exp.reading))
    spec_file = exp.manifest.get("spec_file")
    if spec_file:
        items.append(("spec", str(spec_file)))
    blocks: list[Block] = [Heading(3, exp.title, "exp-" + slug(exp.name)), Fields(tuple(items))]
    for part in exp.description.split("\n\n"):
        if part.strip():
            blocks.append(Paragraph(" ".join(part.split())))
    return blocks


def _figures(exp: Experiment, root: Path) -> list[Block]:
    return [_figure_image(exp, e, root, i) for i, e in enumerate(exp.figures())]


def simulation_section(inputs: Inputs, exp: Experiment) -> list[Block]:
    """One simulation experiment: header, figures, metrics table, claims it decides."""
    blocks = _header(exp) + _figures(exp, inputs.results_root)
    metrics = exp.metrics()
    if metrics is None:
        blocks.append(_missing(f"{exp.name}/metrics.csv"))
    else:
        runs = f"{len(metrics)} run" + ("" if len(metrics) == 1 else "s")
        caption = f"Metrics of {exp.name} ({runs}; settling band as in the spec)." + _capped(
            metrics, f"{exp.name}/metrics.csv"
        )
        blocks.append(
            frame_table(metrics, _metrics_columns(metrics), caption=caption, max_rows=MAX_ROWS)
        )
    return blocks + _claims_for(inputs, exp.name)


def _flatten(data: Mapping[str, Any], prefix: str = "") -> Iterable[tuple[str, Any]]:
    for key, value in data.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            yield from _flatten(value, name + ".")
        else:
            yield name, value


def analysis_section(inputs: Inputs, exp: Experiment) -> list[Block]:
    """One analysis: header, its tables and figures (with captions), summary, claims."""
    blocks = _header(exp)
    for i, entry in enumerate(exp.tables()):
        frame = read_csv(exp.path / entry["file"])
        if frame is None:
            raise ReportInputError(
                f"{exp.path / 'manifest.json'}: tables[{i}].file {entry['file']!r} not found"
            )
        where = f"{exp.name}/{entry['file']}"
        caption = (entry.get("caption") or where) + _capped(frame, where)
        blocks.append(frame_table(frame, caption=caption, max_rows=MAX_ROWS))
    blocks += _figures(exp, inputs.results_root)
    summary = read_json(exp.path / "summary.json", required=False)
    if summary:
        rows = tuple((k, format_value(v, k)) for k, v in _flatten(summary))
        blocks.append(Table(("summary", "value"), rows, caption=f"{exp.name}/summary.json."))
    return blocks + _claims_for(inputs, exp.name)


def experiments_section(inputs: Inputs) -> list[Block]:
    """Every experiment in report order, simulations then analyses."""
    sims = [e for e in inputs.experiments if e.kind == "simulation"]
    others = [e for e in inputs.experiments if e.kind != "simulation"]
    blocks: list[Block] = [Heading(2, "Experiments", "experiments")]
    if not sims:
        blocks.append(_missing("no simulation experiment"))
    for exp in sims:
        blocks += simulation_section(inputs, exp)
    blocks.append(Heading(2, "Analyses", "analyses"))
    if not others:
        blocks.append(_missing("no analysis experiment"))
    for exp in others:
        blocks += analysis_section(inputs, exp)
    return blocks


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
    present = [(name, p) for name, p in records if p is not None]
    if not present:
        return blocks + [_missing("no provenance.json in any experiment folder")]
    nested = sorted({k for _, p in present for k, v in p.items() if isinstance(v, Mapping)})
    shared = [k for k in nested if len({_canonical(p.get(k)) for _, p in present}) == 1]
    flattened = {
        name: {
            **{k: v for k, v in p.items() if not isinstance(v, Mapping) and k != "experiment"},
            **{
                key: value
                for k in nested
                if k not in shared and isinstance(p.get(k), Mapping)
                for key, value in _flatten(p[k], f"{k}.")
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
        items = tuple((k, _short(v)) for k, v in _flatten(record))
        if items:
            blocks.append(
                Table((key, "value"), items, caption=f"{key}: the same in every experiment.")
            )
    return blocks


def build_document(inputs: Inputs) -> list[Block]:
    """All sections in order."""
    builders: Sequence = (
        overview,
        comparison_section,
        claims_section,
        deviations_section,
        reference_section,
        experiments_section,
        provenance_section,
    )
    blocks: list[Block] = []
    for build in builders:
        blocks += build(inputs)
    return blocks
