"""The times the paper prints for its figures, read from ``experiments/claims.yaml``, and
how they are marked on a figure."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from matplotlib.axes import Axes

from rwp.style import TEXT_PT

#: Laws by the names the published Fig. 3 times give them (their claims select by law).
LAW_NAMES = {"ioc": "IOC", "lyapunov": "Lyapunov", "idapbc": "IDA-PBC", "lqr": "LQR"}
#: Line style of a published settling time.
PUBLISHED_STYLE: dict[str, Any] = {"color": "black", "ls": "-.", "lw": 0.9}


@dataclass(frozen=True)
class PublishedTime:
    """A settling time printed in the paper for Fig. 3 (from ``experiments/claims.yaml``)."""

    seconds: float
    laws: tuple[str, ...]
    where: str


#: Published times drawn on a figure's panels: figure kind -> ((signal, metric column), ...).
PUBLISHED_PANELS = {
    "fig2": (("x1", "settling_time_s"), ("x2", "x2_settling_time_s")),
    "fig3": (("x1", "settling_time_s"),),
}


def published_times(
    experiments_dir: Path | None, figure: str = "fig3", column: str = "settling_time_s"
) -> list[PublishedTime]:
    """The times the paper prints for a figure, one per distinct value, read from the claims:
    ``source.figure`` lists ``figure``, the measure selects ``column`` (of every run or of
    one law), the comparison is ``approx`` or ``ge`` (about / at least), and the quote is from
    a section on that figure (not the conclusions').

    Empty if ``experiments_dir`` or its ``claims.yaml`` is missing.
    """
    path = Path(experiments_dir) / "claims.yaml" if experiments_dir is not None else None
    if path is None or not path.is_file():
        return []
    from rwp.claims import ClaimsError, load_claims
    from rwp.report.results import ReportInputError

    try:
        claims = load_claims(path).claims
    except ClaimsError as exc:
        raise ReportInputError(str(exc)) from None
    label = f"Fig. {figure.removeprefix('fig')}"
    found: dict[float, tuple[list[str], list[str]]] = {}
    for claim in claims:
        select = getattr(claim.measure, "select", None)
        figures = claim.source.figure or []
        if select is None or figure not in figures or claim.compare.op not in ("approx", "ge"):
            continue
        law = select.where.get("law", "")
        if select.column != column or not isinstance(law, str):
            continue
        if label not in claim.where.section:
            continue
        laws, wheres = found.setdefault(float(claim.compare.value), ([], []))
        if law and law not in laws:
            laws.append(law)
        wheres.append(claim.where.section)
    return [
        PublishedTime(value, tuple(laws), "; ".join(dict.fromkeys(wheres)))
        for value, (laws, wheres) in sorted(found.items())
    ]


def describe(mark: PublishedTime) -> str:
    """``370 ms (IOC)``: a published time and the laws it is printed for."""
    names = ", ".join(LAW_NAMES.get(law, law) for law in mark.laws)
    return f"{mark.seconds * 1e3:.0f} ms" + (f" ({names})" if names else "")


def legend_text(marks: Sequence[PublishedTime]) -> str:
    """The legend entry of the published times, e.g. ``printed: 370 ms (IOC), 470 ms
    (Lyapunov, IDA-PBC)``."""
    return "printed: " + ", ".join(describe(m) for m in marks) if marks else "printed time"


def mark_published(ax: Axes, marks: Sequence[PublishedTime], scale: float) -> None:
    """Vertical dash-dotted lines at the published times (``seconds * scale`` on the x axis:
    1e3 for ms, 1/Ts for samples), labelled above the axes (never over the data): the
    first right-aligned to its line, the others left-aligned, so neighbours stay apart."""
    for i, mark in enumerate(marks):
        x = mark.seconds * scale
        ax.axvline(x, **PUBLISHED_STYLE, label="_nolegend_")
        ax.text(
            x,
            1.0,
            f"{mark.seconds * 1e3:.0f} ms ",
            transform=ax.get_xaxis_transform(),
            va="bottom",
            ha="right" if i == 0 and len(marks) > 1 else "left",
            fontsize=TEXT_PT,
        )
