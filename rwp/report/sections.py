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

from rwp.report.document import Block, Fields, Heading, Image, Links, Paragraph, Table, slug
from rwp.report.figures import Comparison, RenderedComparison
from rwp.report.formatting import DID_NOT_SETTLE, MISSING, format_value, frame_table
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
CLAIM_COLUMNS = (
    "claim_id",
    "setup",
    "experiment",
    "published",
    "measured",
    "verdict",
    "margin",
    "robustness",
    "flipped_by",
    "reason",
)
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
    statements: Mapping[str, str] | None = None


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


def _figure_alt(exp: Experiment, entry: Mapping[str, str]) -> str:
    """Short alternative text of a figure: the experiment's title, and the figure's name
    unless it is the figure in the paper's form."""
    stem = Path(entry["file"]).stem
    return exp.title if stem == exp.figure_kind() else f"{exp.title}: {stem.replace('_', ' ')}"


def _figure_image(
    exp: Experiment, entry: Mapping[str, str], root: Path, index: int, note: str = ""
) -> Image:
    path = exp.path / entry["file"]
    if not path.is_file():
        raise ReportInputError(
            f"{exp.path / 'manifest.json'}: figures[{index}].file {entry['file']!r} not found"
        )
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
            "(results/<experiment>/metrics.csv, trajectories.parquet, provenance.json, the "
            "analyses' tables, results/claims.csv) and from experiments/deviations.yaml.",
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


# --- which setup reproduces which claim -----------------------------------------------

#: Column groups of the claims matrix: (key, heading, name in the summary sentences).
MATRIX_GROUPS = (
    ("printed", "printed", "As printed"),
    ("readings", "readings", "Readings"),
    ("reconstructed", "reconstructed", "Reconstructed, found after the fact by the search"),
    ("analyses", "analyses", "Analyses"),
    ("other", "other", "Other setups"),
)
#: Group of a simulation's column, by the setup of its claims.csv rows.
GROUP_OF_SETUP = {"as_printed": "printed", "reading": "readings", "reconstructed": "reconstructed"}
#: Verdicts in the order the summary counts them; others follow in sorted order.
VERDICT_ORDER = ("reproduced", "not reproduced", "not applicable")
MATRIX_LEGEND = (
    "✓ reproduced · ✗ not reproduced · – not applicable · blank: not evaluated there. "
    "Columns are experiments (results/<experiment>/), grouped by setup; a column "
    "<analysis>:<case> is one case of an analysis. Every cell is a row of results/claims.csv."
)


@dataclass(frozen=True)
class ClaimsMatrix:
    """Verdicts of ``claims.csv`` as claims (rows) by experiments (columns).

    Attributes
    ----------
    claims : tuple of (str, str)
        ``(claim id, statement)`` per row; claims.yaml's order, then claims only in the CSV.
    columns : tuple of str
        Experiment per column (``claims.csv``'s ``experiment``), grouped as :attr:`groups`.
    groups : tuple of (str, int)
        ``(group key, number of columns)`` in :data:`MATRIX_GROUPS` order, non-empty only.
    verdicts : dict
        ``(claim id, experiment) -> verdict`` (absent: not evaluated).
    reasons : dict
        ``(claim id, experiment) -> reason``.
    """

    claims: tuple[tuple[str, str], ...]
    columns: tuple[str, ...]
    groups: tuple[tuple[str, int], ...]
    verdicts: dict[tuple[str, str], str]
    reasons: dict[tuple[str, str], str]

    def group_columns(self) -> dict[str, tuple[str, ...]]:
        """The columns of each group."""
        out, start = {}, 0
        for key, span in self.groups:
            out[key] = self.columns[start : start + span]
            start += span
        return out


def _column_group(experiment: str, setups: set[str], kinds: Mapping[str, str]) -> str:
    base = experiment.split(":", 1)[0]
    if kinds.get(base, "simulation") != "simulation":
        return "analyses"
    groups = {GROUP_OF_SETUP.get(setup, "other") for setup in setups}
    return groups.pop() if len(groups) == 1 else "other"


def claims_matrix(
    claims: pd.DataFrame,
    statements: Mapping[str, str] | None = None,
    kinds: Mapping[str, str] | None = None,
    order: Sequence[str] = (),
) -> ClaimsMatrix:
    """Build the matrix of verdicts from the rows of ``claims.csv``.

    Parameters
    ----------
    claims : DataFrame
        ``claims.csv`` (``claim_id``, ``setup``, ``experiment``, ``verdict``, ``reason``).
    statements : mapping, optional
        ``{claim id: statement}`` from ``experiments/claims.yaml``, in its order.
    kinds : mapping, optional
        ``{experiment folder: manifest kind}``; an experiment ``name:case`` whose folder is
        an analysis goes to the ``analyses`` group, simulations to the group of their setup.
    order : sequence of str
        Experiment folders in the report's order (columns follow it within a group).
    """
    statements, kinds = dict(statements or {}), dict(kinds or {})
    ids = [str(c) for c in claims["claim_id"]]
    exps = [str(e) for e in claims["experiment"]]
    setups: dict[str, set[str]] = {}
    for exp, setup in zip(exps, claims["setup"].astype(str), strict=True):
        setups.setdefault(exp, set()).add(setup)
    verdicts: dict[tuple[str, str], str] = {}
    reasons: dict[tuple[str, str], str] = {}
    for cid, exp, verdict, reason in zip(
        ids, exps, claims["verdict"].astype(str), claims["reason"], strict=True
    ):
        key = (cid, exp)
        # a pair listed twice keeps both verdicts, joined, rather than hiding one
        verdicts[key] = verdict if verdicts.get(key, verdict) == verdict else "mixed"
        reasons[key] = "; ".join(r for r in (reasons.get(key), format_value(reason)) if r)
    rank = {name: i for i, name in enumerate(order)}
    group_rank = {key: i for i, (key, _, _) in enumerate(MATRIX_GROUPS)}
    group_of = {exp: _column_group(exp, s, kinds) for exp, s in setups.items()}

    def column_key(exp: str) -> tuple[int, int, str]:
        base = exp.split(":", 1)[0]
        return (group_rank[group_of[exp]], rank.get(base, len(rank)), exp)

    columns = tuple(sorted(setups, key=column_key))
    groups = []
    for key, _, _ in MATRIX_GROUPS:
        span = sum(1 for exp in columns if group_of[exp] == key)
        if span:
            groups.append((key, span))
    listed = list(statements) + [cid for cid in dict.fromkeys(ids) if cid not in statements]
    rows = tuple((cid, statements.get(cid, "")) for cid in listed)
    return ClaimsMatrix(rows, columns, tuple(groups), verdicts, reasons)


def _mark(verdict: str | None) -> str:
    if verdict is None:
        return ""
    return VERDICT_MARKS.get(verdict, "?")


def _count_phrase(counts: Mapping[str, int]) -> str:
    """``"3 reproduced, 2 not reproduced"``: reproduced always, other verdicts where any."""
    ordered = ["reproduced"] + [v for v in VERDICT_ORDER[1:] if counts.get(v)]
    ordered += sorted(v for v in counts if v not in VERDICT_ORDER and counts[v])
    return ", ".join(f"{counts.get(v, 0)} {v}" for v in ordered)


def matrix_sentences(matrix: ClaimsMatrix) -> list[str]:
    """One sentence per column group with its counts, and one on the claims no
    experiment reproduces (every number counted from the matrix, i.e. claims.csv)."""
    names = {key: name for key, _, name in MATRIX_GROUPS}
    out = []
    for key, cols in matrix.group_columns().items():
        cells = [(cid, exp) for cid, _ in matrix.claims for exp in cols]
        verdicts = [matrix.verdicts[c] for c in cells if c in matrix.verdicts]
        counts = {v: verdicts.count(v) for v in dict.fromkeys(verdicts)}
        evaluated = {cid for cid, exp in cells if (cid, exp) in matrix.verdicts}
        held = {cid for cid, exp in cells if matrix.verdicts.get((cid, exp)) == "reproduced"}
        n_exp = f"{len(cols)} experiment{'s' if len(cols) != 1 else ''}"
        out.append(
            f"{names[key]} ({n_exp}): of {len(verdicts)} evaluations, {_count_phrase(counts)}; "
            f"{len(held)} of the {len(evaluated)} claims evaluated there are reproduced by at "
            "least one experiment of the group."
        )
    evaluated = {cid for cid, _ in matrix.verdicts}
    nowhere = [
        cid
        for cid, _ in matrix.claims
        if cid in evaluated
        and not any(matrix.verdicts.get((cid, exp)) == "reproduced" for exp in matrix.columns)
    ]
    if nowhere:
        out.append(
            f"Reproduced by no setup ({len(nowhere)} of {len(evaluated)} claims evaluated): "
            + ", ".join(nowhere)
            + "."
        )
    else:
        out.append(f"Each of the {len(evaluated)} claims evaluated is reproduced somewhere.")
    return out


def matrix_section(inputs: Inputs) -> list[Block]:
    """Which setup reproduces which claim: the verdicts of claims.csv as a matrix, a
    legend, and a sentence of counts per group of setups."""
    blocks: list[Block] = [Heading(2, "Which setup reproduces which claim", "claims-matrix")]
    if inputs.claims is None or not len(inputs.claims):
        return blocks + [_missing("results/claims.csv (written by rwp check)")]
    kinds = {exp.name: exp.kind for exp in inputs.experiments}
    titles = {exp.name: exp.title for exp in inputs.experiments}
    matrix = claims_matrix(
        inputs.claims, inputs.statements, kinds, [e.name for e in inputs.experiments]
    )
    headings = {key: heading for key, heading, _ in MATRIX_GROUPS}
    rows, classes, hover = [], [], []
    for cid, statement in matrix.claims:
        verdicts = [matrix.verdicts.get((cid, exp)) for exp in matrix.columns]
        rows.append((cid, statement or MISSING, *(_mark(v) for v in verdicts)))
        classes.append(("", "", *(_verdict_class(v) if v else "" for v in verdicts)))
        hover.append(
            (
                "",
                "",
                *(
                    f"{exp}: {v} — {matrix.reasons.get((cid, exp), '')}" if v else ""
                    for exp, v in zip(matrix.columns, verdicts, strict=True)
                ),
            )
        )
    header_titles = ("", "", *(titles.get(exp.split(":", 1)[0], exp) for exp in matrix.columns))
    blocks.append(
        Table(
            ("claim", "statement", *matrix.columns),
            tuple(rows),
            caption="Verdict per claim (rows) and experiment (columns), from results/claims.csv.",
            css_class="claims-matrix",
            groups=(("", 2), *((headings[k], n) for k, n in matrix.groups)),
            cell_classes=tuple(classes),
            cell_titles=tuple(hover),
            header_titles=header_titles,
        )
    )
    blocks.append(Paragraph(MATRIX_LEGEND, style="note"))
    blocks += [Paragraph(text) for text in matrix_sentences(matrix)]
    return blocks


# --- side-by-side figures -----------------------------------------------------------------


def comparison_section(inputs: Inputs) -> list[Block]:
    """Fig. 2 and Fig. 3 side by side across setups (files in ``results/figures/``)."""
    blocks: list[Block] = [Heading(2, "Figures across setups", "figures-across-setups")]
    if not inputs.comparisons:
        return blocks + [_missing("no experiment with a Fig. 2 or Fig. 3 figure and trajectories")]
    for comp in inputs.comparisons:
        path = f"{inputs.comparison_dir}/{comp.key}.png"
        blocks.append(Image(path, comp.caption, comp.title))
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


def _figures(exp: Experiment, root: Path, note: str = "") -> list[Block]:
    return [_figure_image(exp, e, root, i, note) for i, e in enumerate(exp.figures())]


def _diverged_note(metrics: pd.DataFrame | None) -> str:
    """Caption note on the y-range of a simulation's figures (see
    :func:`rwp.report.figures.y_range`): diverged runs, counted from ``metrics.csv``."""
    if metrics is None or "diverged" not in metrics.columns or not len(metrics):
        return ""
    diverged = int(metrics["diverged"].astype(str).str.lower().isin(("true", "1")).sum())
    if not diverged or diverged == len(metrics):
        return ""
    return (
        f"{diverged} of {len(metrics)} runs diverged; the y-range is set by the runs that did "
        "not diverge, so the diverged ones leave the axes where they grow beyond it."
    )


def simulation_section(
    inputs: Inputs, exp: Experiment, metrics: pd.DataFrame | None = None
) -> list[Block]:
    """One simulation experiment: header, figures, metrics table, claims it decides
    (``metrics``: its metrics.csv, read here when not given)."""
    metrics = exp.metrics() if metrics is None else metrics
    blocks = _header(exp) + _figures(exp, inputs.results_root, _diverged_note(metrics))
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
    # The validated spec (``spec``) is recorded in full in provenance.json, not tabulated.
    present = [
        (name, {k: v for k, v in p.items() if k != "spec"}) for name, p in records if p is not None
    ]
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
        matrix_section,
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


# --- the report a person reads: verdict box, key figure, one section per result -----------

#: The key figure's file (relative to the results root) and its caption's lead.
KEY_FIGURE = "figures/key_fig3.png"
#: A compact table has at most this many columns; more setups are split over tables.
MAX_COLUMNS = 10
#: Mark of a verdict that flips under a reasonable change of an arbitrary choice.
FRAGILE_MARK = "⚠"
#: Mark of a claim whose verdict is the same in every experiment where it applies (it does
#: not tell the readings apart; claims.csv ``discriminating`` False).
SAME_EVERYWHERE_MARK = "°"
VERDICT_NOTE = (
    "Verdict as printed: on the paper's own numbers (x₁(0), |u| bound, gains and equations as "
    "printed); reproduced only if every claim of the result holds there. Every number in this "
    "box is read from the result files (claims.csv, <experiment>/metrics.csv, the analyses' "
    "summary.json); each result's section below compares published and measured per setup."
)


def _fragile(claims: pd.DataFrame, index: int) -> bool:
    """Whether row ``index`` of claims.csv is flagged as not robust (``robustness`` column
    saying fragile, or a non-empty ``flipped_by``), where those columns exist."""
    row = claims.loc[index]
    robustness = str(row.get("robustness", "") or "").lower()
    flipped = row.get("flipped_by", "")
    flipped = (
        "" if flipped is None or (isinstance(flipped, float) and pd.isna(flipped)) else flipped
    )
    return "fragile" in robustness or bool(str(flipped).strip())


def _cell_text(claims: pd.DataFrame, index: int) -> str:
    from rwp.report.verdict import parsed

    row = claims.loc[index]
    text = f"{_mark(str(row['verdict']))} {format_value(parsed(row['measured']))}"
    return f"{text} {FRAGILE_MARK}" if _fragile(claims, index) else text


def _experiment_order(inputs: Inputs, names: Iterable[str]) -> list[str]:
    from rwp.report.results import setup_rank

    setups = {e.name: e.setup for e in inputs.experiments}
    rank = {e.name: i for i, e in enumerate(inputs.experiments)}
    claims = inputs.claims
    assert claims is not None
    claim_setup = dict(
        zip(claims["experiment"].astype(str), claims["setup"].astype(str), strict=False)
    )

    def key(name: str) -> tuple[int, int, str]:
        base = name.split(":", 1)[0]
        setup = setups.get(base) or claim_setup.get(name, "")
        return (setup_rank(setup), rank.get(base, len(rank)), name)

    return sorted(dict.fromkeys(names), key=key)


def result_tables(inputs: Inputs, result: Any) -> list[Table]:
    """Published against measured per setup for one published result, compact.

    Claims as rows and setups (experiments) as columns when they fit in
    :data:`MAX_COLUMNS`; otherwise setups as rows if the claims fit; otherwise claims as rows
    with the setups split over several tables. A cell is the verdict mark and the measured
    value of that row of claims.csv (⚠: fragile).
    """
    claims = inputs.claims
    assert claims is not None
    mine = claims[claims["claim_id"].astype(str).map(result.owns)]
    if mine.empty:
        return []
    order = list(inputs.statements or {})
    ids = sorted(
        dict.fromkeys(mine["claim_id"].astype(str)),
        key=lambda c: (order.index(c) if c in order else len(order), c),
    )
    exps = _experiment_order(inputs, mine["experiment"].astype(str))
    at = {
        (str(r.claim_id), str(r.experiment)): i
        for i, r in zip(mine.index, mine.itertuples(index=False), strict=True)
    }
    published = {
        cid: format_value(mine[mine["claim_id"].astype(str) == cid]["published"].iloc[0])
        for cid in ids
    }

    def cell(cid: str, exp: str) -> str:
        return _cell_text(claims, at[(cid, exp)]) if (cid, exp) in at else ""

    same = _same_everywhere(mine)
    names = {cid: f"{cid} {SAME_EVERYWHERE_MARK}" if cid in same else cid for cid in ids}

    caption = (
        f"{result.label}: published against measured (✓ reproduced, ✗ not reproduced, – not "
        f"applicable; {FRAGILE_MARK} fragile; {SAME_EVERYWHERE_MARK} the same verdict in every "
        "setup, so it does not tell them apart), one row of claims.csv per cell."
    )
    if len(exps) + 2 <= MAX_COLUMNS or len(ids) + 1 > MAX_COLUMNS:
        tables = []
        width = MAX_COLUMNS - 2
        for start in range(0, len(exps), width):
            part = exps[start : start + width]
            rows = tuple((names[cid], published[cid], *(cell(cid, e) for e in part)) for cid in ids)
            tables.append(Table(("claim", "published", *part), rows, caption=caption))
            caption = f"{result.label}, continued."
        return tables
    rows = tuple((exp, *(cell(cid, exp) for cid in ids)) for exp in exps)
    rows = (("published", *(published[c] for c in ids)),) + rows
    return [Table(("setup", *(names[c] for c in ids)), rows, caption=caption)]


def _same_everywhere(rows: pd.DataFrame) -> set[str]:
    """Claims whose ``discriminating`` column (where claims.csv has it) is False."""
    if "discriminating" not in rows.columns:
        return set()
    flag = rows["discriminating"].astype(str).str.strip().str.lower()
    return set(rows.loc[flag.isin(("false", "0")), "claim_id"].astype(str))


def verdict_section(inputs: Inputs) -> list[Block]:
    """The verdict box, read from the result files by :mod:`rwp.report.verdict`."""
    from rwp.report.document import VerdictBox
    from rwp.report.verdict import limits_line, verdict_lines

    lines = verdict_lines(inputs.results_root, inputs.claims, inputs.experiments)
    limits = limits_line(inputs.results_root)
    extra = [limits] if limits is not None else []
    if not lines and not extra:
        return [_missing("results/claims.csv (written by rwp check): no verdict to show")]
    rows = tuple(
        (line.result.label, line.result.anchor, line.verdict, line.cause, line.reproduces)
        for line in [*lines, *extra]
    )
    return [VerdictBox(rows, VERDICT_NOTE)]


def key_figure_section(inputs: Inputs) -> list[Block]:
    """The key figure under the verdict box (if it could be drawn)."""
    for comp in inputs.comparisons:
        if comp.key == "key_fig3":
            return [Image(f"{inputs.comparison_dir}/{comp.key}.png", comp.caption, comp.title)]
    return []


def _experiment_links(inputs: Inputs, names: Iterable[str]) -> list[tuple[str, str]]:
    known = {e.name for e in inputs.experiments}
    bases = dict.fromkeys(n.split(":", 1)[0] for n in names)
    return [(b, experiment_page(b)) for b in bases if b in known]


#: Folder of the report's own files in the results tree (figures and one page per
#: experiment); a name no experiment may take, so the runner never meets these files.
PAGES_DIR = "figures"


def experiment_page(name: str) -> str:
    """Path (relative to the results root) of the page of experiment ``name``."""
    return f"{PAGES_DIR}/{name}.md"


#: Figures drawn from several experiments shown in a result's section, by result key.
SECTION_FIGURES = {"fig2": "fig2_comparison", "fig3": "fig3_comparison"}


def result_section(inputs: Inputs, result: Any, line: Any | None) -> list[Block]:
    """One published result: its verdict, the compact table, links to the full tables."""
    blocks: list[Block] = [Heading(2, result.label, result.anchor)]
    if line is not None:
        blocks.append(Paragraph(f"Verdict as printed: {line.verdict}. Cause: {line.cause}"))
        blocks.append(Paragraph(f"What reproduces it: {line.reproduces}"))
    tables = result_tables(inputs, result)
    blocks += tables
    claims = inputs.claims
    assert claims is not None
    mine = claims[claims["claim_id"].astype(str).map(result.owns)]
    fragile = [i for i in mine.index if _fragile(claims, i)]
    if fragile:
        ids = ", ".join(dict.fromkeys(str(claims.loc[i, "claim_id"]) for i in fragile))
        blocks.append(
            Paragraph(
                f"{FRAGILE_MARK} Fragile: {len(fragile)} of {len(mine)} verdicts flip under a "
                f"reasonable change of an arbitrary choice (claims.csv flipped_by): {ids}.",
                style="note",
            )
        )
    links = [("claims.md", "claims.md")] + _experiment_links(inputs, mine["experiment"].astype(str))
    blocks.append(Links(tuple(links), "Full tables:", inline=True))
    for comp in inputs.comparisons:
        if comp.key == SECTION_FIGURES.get(result.key):
            blocks.append(
                Image(f"{inputs.comparison_dir}/{comp.key}.png", comp.caption, comp.title)
            )
    return blocks


def results_sections(inputs: Inputs) -> list[Block]:
    """One section per published result of :data:`rwp.report.verdict.PUBLISHED`."""
    from rwp.report.verdict import PUBLISHED, verdict_lines

    if inputs.claims is None or not len(inputs.claims):
        return []
    lines = {
        line.result.key: line
        for line in verdict_lines(inputs.results_root, inputs.claims, inputs.experiments)
    }
    blocks: list[Block] = []
    for result in PUBLISHED:
        if result.key in lines:
            blocks += result_section(inputs, result, lines[result.key])
    return blocks


#: Laws in the order of the limits table's columns (others follow in name order).
LIMIT_LAWS = ("IOC", "Lyapunov", "IDA-PBC", "LQR", "NMPC")


def limits_section(inputs: Inputs) -> list[Block]:
    """The physical limits (results/limits/, beyond the paper): the verdict line, and per
    setup the time-optimal settling limit beside each law's ratio to it."""
    from rwp.report.verdict import limits_line

    line = limits_line(inputs.results_root)
    if line is None:
        return []
    blocks: list[Block] = [
        Heading(2, line.result.label, line.result.anchor),
        Paragraph(f"{line.cause[:1].upper()}{line.cause[1:]}"),
        Paragraph(f"The printed start: {line.reproduces}") if line.reproduces else None,
    ]
    blocks = [b for b in blocks if b is not None]
    root = inputs.results_root / "limits"
    limits, ratios = read_csv(root / "limits.csv"), read_csv(root / "ratios.csv")
    if (
        limits is not None
        and ratios is not None
        and {"experiment", "controller"} <= set(ratios.columns)
    ):
        laws = [c for c in LIMIT_LAWS if c in set(ratios["controller"].astype(str))]
        laws += sorted(set(ratios["controller"].astype(str)) - set(laws))
        rows = []
        for rec in limits.itertuples(index=False):
            mine = ratios[ratios["experiment"].astype(str) == str(rec.experiment)]
            cells = []
            for law in laws:
                vals = mine.loc[mine["controller"].astype(str) == law, "ratio_to_band_limit"]
                finite = pd.to_numeric(vals, errors="coerce").dropna()
                if len(finite):
                    cells.append(format_value(float(finite.min())))
                else:  # no run of the law here (blank), or none that settled
                    cells.append(DID_NOT_SETTLE if len(vals) else "")
            rows.append(
                (
                    str(rec.experiment),
                    format_value(getattr(rec, "u_bound", None), "u_bound"),
                    format_value(getattr(rec, "band_limit_s", None)),
                    *cells,
                )
            )
        blocks.append(
            Table(
                ("setup", "u_bound", "fastest possible [s]", *(f"{law} ×" for law in laws)),
                tuple(rows)[: MAX_COLUMNS * 3],
                caption="Time-optimal entry into the settling band (limits/limits.csv) and each "
                "law's settling time as a multiple of it (limits/ratios.csv; the best run of a "
                "law where it has several; blank: the law is not run in that setup).",
            )
        )
    exp = next((e for e in inputs.experiments if e.name == "limits"), None)
    if exp is not None:
        blocks.append(Links(((exp.name, experiment_page(exp.name)),), "Full tables:", inline=True))
    return blocks


def other_figures_section(inputs: Inputs) -> list[Block]:
    """Figures across setups whose result has no section (no claim of it in claims.csv)."""
    from rwp.report.verdict import PUBLISHED

    shown = set()
    if inputs.claims is not None and len(inputs.claims):
        ids = inputs.claims["claim_id"].astype(str)
        shown = {
            SECTION_FIGURES[r.key]
            for r in PUBLISHED
            if r.key in SECTION_FIGURES and ids.map(r.owns).any()
        }
    rest = [c for c in inputs.comparisons if c.key not in shown and c.key != "key_fig3"]
    if not rest:
        return []
    blocks: list[Block] = [Heading(2, "Figures across setups", "figures-across-setups")]
    for comp in rest:
        blocks.append(Image(f"{inputs.comparison_dir}/{comp.key}.png", comp.caption, comp.title))
    return blocks


def deviations_summary(inputs: Inputs) -> list[Block]:
    """The deviations register, compact: id, where, effect, experiment (all keys in
    claims.md)."""
    blocks: list[Block] = [Heading(2, "Deviations found", "deviations")]
    if not inputs.deviations:
        return blocks + [_missing("experiments/deviations.yaml lists no deviations")]
    keys = ("id", "where", "effect", "experiment")
    rows = tuple(tuple(format_value(e.get(k)) for k in keys) for e in inputs.deviations)
    blocks.append(
        Table(
            keys,
            rows,
            caption="Where the paper's equations, appendix, text and figures disagree "
            "(experiments/deviations.yaml; every field in claims.md).",
        )
    )
    return blocks


def files_section(inputs: Inputs) -> list[Block]:
    """Links to every full table: claims, each experiment's page, provenance."""
    blocks: list[Block] = [Heading(2, "Full tables and files", "files")]
    items = [("claims.md: every row of claims.csv, the matrix, the deviations", "claims.md")]
    if inputs.claims is not None:
        items.append(("claims.csv", "claims.csv"))
    items.append(("provenance.md: spec and code hashes, versions", "provenance.md"))
    for exp in inputs.experiments:
        items.append((f"{exp.name}: {exp.title}", experiment_page(exp.name)))
    blocks.append(Links(tuple(items)))
    return blocks


def header_blocks() -> list[Block]:
    return [
        Heading(
            1,
            "Replication report: discrete-time inverse optimal control for a reaction "
            "wheel pendulum",
            "top",
        ),
        Paragraph(f"Paper: {PAPER}", style="note"),
    ]


def build_report(inputs: Inputs) -> list[Block]:
    """REPORT.md and report.html: verdict box, key figure, one section per published
    result, the figures across setups, the deviations and links to the full tables."""
    return (
        header_blocks()
        + verdict_section(inputs)
        + key_figure_section(inputs)
        + results_sections(inputs)
        + limits_section(inputs)
        + other_figures_section(inputs)
        + deviations_summary(inputs)
        + files_section(inputs)
    )


def build_claims_document(inputs: Inputs) -> list[Block]:
    """claims.md: the claims matrix, the full claims table and the deviations register."""
    head: list[Block] = [
        Heading(1, "Claims: every evaluation", "claims-top"),
        Links((("back to the report", "REPORT.md"),)),
    ]
    return head + matrix_section(inputs) + claims_section(inputs) + deviations_section(inputs)


def build_provenance_document(inputs: Inputs) -> list[Block]:
    """provenance.md."""
    head: list[Block] = [
        Heading(1, "Provenance", "provenance-top"),
        Links((("back to the report", "REPORT.md"),)),
    ]
    return head + provenance_section(inputs)


def build_experiment_document(inputs: Inputs, exp: Experiment) -> list[Block]:
    """The experiment's page (:func:`experiment_page`): header, figures, full metrics,
    reference, claims."""
    head: list[Block] = [Links((("back to the report", "REPORT.md"),))]
    if exp.kind != "simulation":
        return head + analysis_section(inputs, exp)
    metrics = exp.metrics()
    blocks = head + simulation_section(inputs, exp, metrics)
    if metrics is not None and any(c.startswith("ref_") for c in metrics.columns):
        cols = ("run_id", "controller", "q21", "x1_0_deg", "u_bound") + REFERENCE_COLUMNS
        blocks.append(Heading(4, "Continuous-time reference", "reference"))
        blocks.append(
            frame_table(
                metrics,
                cols,
                caption="Discrete run against the continuous plant under the same sampled "
                "controller (ref_*), differences (ref_d_*) and max state differences."
                + _capped(metrics, f"{exp.name}/metrics.csv"),
                max_rows=MAX_ROWS,
            )
        )
    return blocks
