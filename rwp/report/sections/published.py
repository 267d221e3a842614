"""One section per published result (Appendix 1, Fig. 2, Fig. 3, Lemmas 1-3, stability):
its verdict, the compact table of published against measured (claims as rows, setups as
columns, by their titles), the fragile verdicts, links to the full tables and its figure.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable, Sequence

import pandas as pd

from rwp.report.document import Block, Heading, Image, Links, Paragraph, Table
from rwp.report.formatting import format_value
from rwp.report.names import column_title, names_figure, setup_title, typeset
from rwp.report.results import setup_rank
from rwp.report.sections.common import (
    CLAIMS_PAGE,
    FRAGILE_MARK,
    MAX_COLUMNS,
    PRINTED_MARK,
    SAME_EVERYWHERE_MARK,
    Inputs,
    claim_name,
    experiment_page,
    is_true,
    mark,
    setup_name,
    titles_of,
    verdict_class,
)
from rwp.report.sections.reader import parsed
from rwp.report.sections.verdict import PUBLISHED, Published, VerdictLine, verdict_lines

#: The marks of the result tables, said once above them (:func:`results_sections`).
LEGEND = (
    "Each table compares the published value of every claim with the value measured in "
    "every setup, one evaluation a cell: ✓ reproduced, ✗ not reproduced, – not applicable; "
    f"{FRAGILE_MARK} fragile; {SAME_EVERYWHERE_MARK} non-discriminating (the terms are under "
    "Methods); hover a cell for its reason, a heading for its setup."
)
LEGEND_PLACE = "marks as above the first table"
#: Figures drawn from several experiments shown in a result's section, by result key.
SECTION_FIGURES = {"fig2": "fig2_comparison", "fig3": "fig3_comparison"}
#: The setup columns of a compact table (beside the claim and the published value).
SETUP_COLUMNS = MAX_COLUMNS - 2


def fragile(claims: pd.DataFrame, index: int) -> bool:
    """Whether row ``index`` of claims.csv is flagged as not robust (``robustness`` column
    saying fragile, or a non-empty ``flipped_by``), where those columns exist."""
    row = claims.loc[index]
    robustness = str(row.get("robustness", "") or "").lower()
    flipped = row.get("flipped_by", "")
    flipped = (
        "" if flipped is None or (isinstance(flipped, float) and pd.isna(flipped)) else flipped
    )
    return "fragile" in robustness or bool(str(flipped).strip())


#: Booleans of claims.csv (read back as text) in words.
BOOL_WORDS = re.compile(r"\b(True|False)\b")


def in_words(text: str) -> str:
    """``= True`` → ``= yes``, ``False`` → ``no`` (claims.csv keeps True and False)."""
    return BOOL_WORDS.sub(lambda m: "yes" if m.group(1) == "True" else "no", text)


#: The unit of a claim, read from its published text (``≈ 0.37 s ± 10%`` → ``s``,
#: ``≤ 1 %`` → ``%``, ``≤ 0.01 of |x1(0)|`` → ``of |x1(0)|``).
PUBLISHED_UNIT = re.compile(
    r"^\W*\s*[-−]?[\d.]+(?:e[-+]?\d+)?\s*(m?s\b|%|of .+?)(?:\s*±.*|\s+\(.*)?$"
)


def measured_text(value: object, published: str) -> str:
    """A measured value in its claim's unit (:data:`PUBLISHED_UNIT`): seconds as ``373 ms``,
    a percentage with ``%``, a share ``of |x₁(0)|``; booleans in words."""
    found = PUBLISHED_UNIT.match(str(published))
    unit = found.group(1).strip() if found else ""
    number = isinstance(value, int | float) and not isinstance(value, bool)
    if unit in ("s", "ms") and number:  # claims.csv measures times in seconds
        return format_value(value, "settling_time_s")
    if unit == "%" and number:
        return format_value(value, "", "pct")
    text = in_words(format_value(value))
    if unit.startswith("of ") and number and math.isfinite(float(value)):  # type: ignore[arg-type]
        return f"{text} {typeset(unit)}"
    return text


def _cell_text(claims: pd.DataFrame, index: int) -> str:
    row = claims.loc[index]
    value = measured_text(parsed(row["measured"]), str(row["published"]))
    text = f"{mark(str(row['verdict']))} {value}"
    text = f"{text} {FRAGILE_MARK}" if fragile(claims, index) else text
    return f"{text} {PRINTED_MARK}" if is_true(row.get("printed_ts_sensitive", "")) else text


def experiment_order(inputs: Inputs, names: Iterable[str]) -> list[str]:
    """Experiments (``name`` or ``name:case``) in the report's order: as printed, readings,
    reconstructed, then the order of the results tree."""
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


def _same_everywhere(rows: pd.DataFrame) -> set[str]:
    """Claims whose ``discriminating`` column (where claims.csv has it) is False."""
    if "discriminating" not in rows.columns:
        return set()
    flag = rows["discriminating"].astype(str).str.strip().str.lower()
    return set(rows.loc[flag.isin(("false", "0")), "claim_id"].astype(str))


def _claim_order(inputs: Inputs, ids: Iterable[str]) -> list[str]:
    order = list(inputs.statements or {})
    return sorted(
        dict.fromkeys(ids), key=lambda c: (order.index(c) if c in order else len(order), c)
    )


def _statement(inputs: Inputs, claim_id: str) -> str:
    """A claim by its statement; where none is known, its id in words (the id itself is
    the row's hover text)."""
    name = claim_name(inputs, claim_id)
    return name.replace("_", " ") if name == claim_id else name


def result_tables(inputs: Inputs, result: Published) -> list[Table]:
    """Published against measured per setup for one published result, compact.

    Claims (by their statements, the id as hover text) are rows and setups (by their short
    titles, the stem as hover text) are columns, everywhere; more setups than fit in
    :data:`MAX_COLUMNS` are split over several tables. A cell is the verdict mark and the
    measured value of that row of claims.csv (⚠: fragile), its reason as hover text.
    """
    claims = inputs.claims
    assert claims is not None
    mine = claims[claims["claim_id"].astype(str).map(result.owns)]
    if mine.empty:
        return []
    ids = _claim_order(inputs, mine["claim_id"].astype(str))
    exps = experiment_order(inputs, mine["experiment"].astype(str))
    at = {
        (str(r.claim_id), str(r.experiment)): i
        for i, r in zip(mine.index, mine.itertuples(index=False), strict=True)
    }
    published = {
        cid: in_words(
            typeset(format_value(mine[mine["claim_id"].astype(str) == cid]["published"].iloc[0]))
        )
        for cid in ids
    }
    same = _same_everywhere(mine)
    names = {
        cid: f"{_statement(inputs, cid)} {SAME_EVERYWHERE_MARK}"
        if cid in same
        else _statement(inputs, cid)
        for cid in ids
    }
    caption = f"{result.label}: published against measured, per setup ({LEGEND_PLACE})."
    heads = dict(zip(exps, _headings(inputs, exps), strict=True))
    tables = []
    parts = -(-len(exps) // SETUP_COLUMNS)  # as few tables as fit, of even widths
    width = -(-len(exps) // parts)
    for start in range(0, len(exps), width):
        part = exps[start : start + width]
        rows, classes, hover = [], [], []
        for cid in ids:
            cells = [at.get((cid, e)) for e in part]
            rows.append(
                (
                    names[cid],
                    published[cid],
                    *(_cell_text(claims, i) if i is not None else "" for i in cells),
                )
            )
            classes.append(
                (
                    "",
                    "",
                    *(
                        verdict_class(claims.loc[i, "verdict"]) if i is not None else ""
                        for i in cells
                    ),
                )
            )
            hover.append(
                (
                    cid,
                    "",
                    *(
                        format_value(claims.loc[i, "reason"]) if i is not None else ""
                        for i in cells
                    ),
                )
            )
        header = ("Claim", "Published", *(heads[e] for e in part))
        titles = ("", "", *(f"{setup_name(inputs, e, short=False)} ({e})" for e in part))
        tables.append(
            Table(
                header,
                tuple(rows),
                caption=caption,
                cell_classes=tuple(classes),
                cell_titles=tuple(hover),
                header_titles=titles,
                css_class="result",
            )
        )
        caption = f"{result.label}, continued."
    return tables


def _headings(inputs: Inputs, names: Sequence[str]) -> list[str]:
    """Column headings of setups: the short title within a figure (``|u| ≤ 85``), the
    figure and the short title where short ones would repeat (``Fig. 2 · as printed``
    beside ``Fig. 3 · as printed``), an analysis's case by its name (``theory: unsat``)."""
    titles = titles_of(inputs)
    short = [
        setup_name(inputs, n)
        if names_figure(titles.get(n.split(":")[0], ""))
        else column_title(n, titles)
        for n in names
    ]
    if len(set(short)) < len(short):
        return [column_title(n, titles) for n in names]
    return short


def key_figure_section(inputs: Inputs) -> list[Block]:
    """The key figure under the verdict box (if it could be drawn)."""
    for comp in inputs.comparisons:
        if comp.key == "key_fig3":
            return [Image(f"{inputs.comparison_dir}/{comp.key}.png", comp.caption, comp.title)]
    return []


def _experiment_links(inputs: Inputs, names: Iterable[str]) -> list[tuple[str, str]]:
    titles = {e.name: e.title for e in inputs.experiments}
    bases = dict.fromkeys(n.split(":", 1)[0] for n in names)
    return [(setup_title(titles[b]), experiment_page(b)) for b in bases if b in titles]


def result_section(inputs: Inputs, result: Published, line: VerdictLine | None) -> list[Block]:
    """One published result: its verdict, the compact table, links to the full tables."""
    blocks: list[Block] = [Heading(3, result.label, result.anchor)]
    if line is not None:
        blocks.append(
            Paragraph(
                f"Verdict as printed: {line.verdict}; its measured cause and what reproduces "
                "it are in the verdict box. The table compares published and measured in "
                "every setup."
            )
        )
    blocks += result_tables(inputs, result)
    claims = inputs.claims
    assert claims is not None
    mine = claims[claims["claim_id"].astype(str).map(result.owns)]
    shaky = [i for i in mine.index if fragile(claims, i)]
    if shaky:
        ids = dict.fromkeys(str(claims.loc[i, "claim_id"]) for i in shaky)
        blocks.append(
            Paragraph(
                f"{FRAGILE_MARK} Fragile: {len(shaky)} of {len(mine)} verdicts flip under a "
                "reasonable change of an arbitrary choice, in the claims: "
                + "; ".join(claim_name(inputs, c).rstrip(".") for c in ids)
                + ".",
                style="note",
            )
        )
    links = [("every claim", CLAIMS_PAGE)]
    links += _experiment_links(inputs, mine["experiment"].astype(str))
    blocks.append(Links(tuple(links), "Full tables:", inline=True))
    for comp in inputs.comparisons:
        if comp.key == SECTION_FIGURES.get(result.key):
            blocks.append(
                Image(f"{inputs.comparison_dir}/{comp.key}.png", comp.caption, comp.title)
            )
    blocks += _paper_style_figure(inputs, result)
    return blocks


#: The figure redrawn in the paper's form in a result's section: (result key, setup,
#: figure file, caption).
PAPER_STYLE = (
    (
        "fig2",
        "fig2_reconstructed",
        "fig2.png",
        "Fig. 2 redrawn in the paper's form from the reconstruction: "
        "(a) the angle x₁, (b) its speed x₂ and (c) the input u against the sample, one line "
        "per q21; dashed, the continuous plant under the same input. The printed figure "
        "is not available to compare with (see Limitations).",
    ),
    (
        "fig3",
        "fig3_reconstructed",
        "fig3.png",
        "Fig. 3 redrawn in the paper's form from the reconstruction: "
        "each law's response against the sample, with the LQR baseline the paper does not "
        "have. The printed figure is not available to compare with (see Limitations).",
    ),
)


def _paper_style_figure(inputs: Inputs, result: Published) -> list[Block]:
    """The result's figure in the paper's form (:data:`PAPER_STYLE`), where drawn."""
    by_name = {e.name: e for e in inputs.experiments}
    out: list[Block] = []
    for key, name, file, caption in PAPER_STYLE:
        exp = by_name.get(name)
        if key != result.key or exp is None:
            continue
        digested = exp.manifest.get("files")  # only a digested output is embedded
        if not isinstance(digested, dict) or file not in digested:
            continue
        path = (exp.path / file).relative_to(inputs.results_root).as_posix()
        out.append(Image(path, caption, f"{result.label.split(':')[0]} in the paper's form"))
    return out


def results_sections(inputs: Inputs, lines: Sequence[VerdictLine] | None = None) -> list[Block]:
    """One section per published result of :data:`rwp.report.sections.verdict.PUBLISHED`."""
    if inputs.claims is None or not len(inputs.claims):
        return []
    if lines is None:
        lines = verdict_lines(inputs.results_root, inputs.claims, inputs.experiments)
    by_key = {line.result.key: line for line in lines}
    blocks: list[Block] = [Paragraph(LEGEND)] if by_key else []
    for result in PUBLISHED:
        if result.key in by_key:
            blocks += result_section(inputs, result, by_key[result.key])
    return blocks


def other_figures_section(inputs: Inputs) -> list[Block]:
    """Figures across setups whose result has no section (no claim of it in claims.csv)."""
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
