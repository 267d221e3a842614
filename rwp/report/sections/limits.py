"""The physical limits, beyond the paper (``results/limits/``): the verdict box's line and
the section with the time-optimal settling limit beside each law's ratio to it."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import pandas as pd

from rwp.report.document import Block, Heading, Links, Paragraph, Table
from rwp.report.formatting import DID_NOT_SETTLE, format_value
from rwp.report.names import column_title, typeset
from rwp.report.results import result_csv
from rwp.report.sections.common import (
    MAX_COLUMNS,
    Inputs,
    experiment_page,
    titles_of,
)
from rwp.report.sections.reader import Reader
from rwp.report.sections.verdict import Published, VerdictLine

LIMITS = "limits/summary.json"
LIMITS_RESULT = Published("limits", "Physical limits (beyond the paper)", ())
#: Verdict words of the limits line: the printed start is possible only by a swing-up (a
#: time-optimal manoeuvre was found) or not at all (none found up to the horizon).
SWING_UP_ONLY, NOT_POSSIBLE = "possible only by a swing-up", "not possible"


def limits_line(results_root: Path, titles: Mapping[str, str] | None = None) -> VerdictLine | None:
    """The line on the physical limits, from ``results/limits/summary.json`` (the limits
    analysis): the fastest settling found (a local optimum, an upper bound) against the
    paper's law, the states that can be brought upright against those the paper's law
    brings, and whether the printed start (76°, |u| ≤ 10) can be made upright, and with
    what. None without that file."""
    read = Reader(results_root, None, titles)
    src = LIMITS
    if read.value(src) is None:
        return None
    cause = []
    exp = read.value(src, "headline_experiment")
    law = read.value(src, "headline_controller")
    limit = read.json(src, "headline_band_limit_s")
    settle = read.json(src, "headline_settling_s")
    ratio = read.json(src, "headline_ratio_to_band_limit")
    if exp and limit is not None:
        where = read.title(str(exp))
        text = f"fastest entry into the settling band found (a local optimum) in {where}: {limit}"
        if settle is not None and law:
            text += f"; the paper's {law} takes {settle}"
            text += f" ({ratio} times the limit)" if ratio is not None else ""
        cause.append(text)
    lower = read.json(src, "roa_possible_fraction_lower", unit="%")
    paper = read.json(src, "roa_paper_law_fraction", unit="%")
    roa_bound = read.json(src, "roa_u_bound")
    if lower is not None and paper is not None:
        at = f" at |u| ≤ {roa_bound}" if roa_bound is not None else ""
        cause.append(
            f"of the region-of-attraction grid{at}, at least {lower} can be brought "
            f"upright, the paper's law brings {paper}"
        )
    x0 = read.json(src, "printed_x1_0_deg", unit="")
    bound = read.json(src, "printed_u_bound")
    hold = read.json(src, "printed_holding_limit_deg", unit="")
    parts = []
    if x0 is not None and bound is not None:
        head = f"x₁(0) = {x0}° with |u| ≤ {bound}"
        if hold is not None:
            head += f": beyond the holding limit {hold}°, the bar cannot be held still"
        parts.append(head)
    best = read.json(src, "printed_band_limit_s")
    if best is not None:
        text = f"a minimum-time swing-up enters the band in {best}"
        swing_deg = read.json(src, "printed_optimal_max_abs_x1_deg", unit="")
        text += f" (through the hanging position, |x₁| up to {swing_deg}°)" if swing_deg else ""
        parts.append(text)
    upright = read.value(src, "printed_upright_by_admissible_controller")
    if upright:
        swing = read.json(src, "printed_swing_settling_s")
        rpm = read.json(src, "printed_swing_peak_wheel_speed_rpm")
        text = "a swing-up law (energy pumping, then eq. (33)) settles"
        text += f" in {swing}" if swing is not None else ""
        text += f" with the wheel peaking at {rpm}" if rpm is not None else ""
        parts.append(text)
    elif upright is not None:
        parts.append("the swing-up feedback law tried did not settle in its run")
    if not cause and not parts:
        return None
    verdict = SWING_UP_ONLY if best is not None or upright else NOT_POSSIBLE
    return VerdictLine(
        LIMITS_RESULT,
        verdict,
        ("; ".join(cause) + ".") if cause else "no law measured against the limit.",
        ("; ".join(parts) + ".") if parts else "",
        read.take(),
    )


#: Laws in the order of the limits table's columns (others follow in name order).
LIMIT_LAWS = ("IOC", "Lyapunov", "IDA-PBC", "LQR", "NMPC")


def limits_section(inputs: Inputs) -> list[Block]:
    """The physical limits (results/limits/, beyond the paper): the verdict line, and per
    setup the time-optimal settling limit beside each law's ratio to it."""
    line = limits_line(inputs.results_root, titles_of(inputs))
    if line is None:
        return []
    blocks: list[Block] = [
        Heading(3, line.result.label, line.result.anchor),
        Paragraph(f"{line.cause[:1].upper()}{line.cause[1:]}"),
    ]
    if line.reproduces:
        blocks.append(Paragraph(f"The printed start: {line.reproduces}"))
    root = inputs.results_root
    limits = result_csv(root, "limits/limits.csv")
    ratios = result_csv(root, "limits/ratios.csv")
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
                    column_title(str(rec.experiment), titles_of(inputs)),
                    format_value(getattr(rec, "u_bound", None), "u_bound"),
                    format_value(getattr(rec, "band_limit_s", None), "band_limit_s"),
                    *cells,
                )
            )
        blocks.append(
            Table(
                (
                    "Setup",
                    "Bound |u| ≤",
                    "Fastest found",
                    *(f"{law} (× the fastest)" for law in laws),
                ),
                tuple(rows)[: MAX_COLUMNS * 3],
                caption="The fastest entry into the settling band any input within the bound "
                "allows, and each law's settling time as a multiple of it (the best run of a "
                "law where it has several; blank: the law is not run in that setup).",
            )
        )
    exp = next((e for e in inputs.experiments if e.name == "limits"), None)
    if exp is not None:
        blocks.append(
            Links(((typeset(exp.title), experiment_page(exp.name)),), "Full tables:", inline=True)
        )
    return blocks
