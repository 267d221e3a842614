"""Reading the numbers of the verdict box and the summary from the result files, each as a
:class:`Fact`: a value read from one result file (a cell of a CSV, a key of a JSON file, or
a count of CSV rows), printed by :mod:`rwp.report.formatting`. The facts travel with the
text, so a test can read each number back from its file.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd

from rwp.report.formatting import format_value
from rwp.report.names import setup_title
from rwp.report.results import source_csv, source_json

CLAIMS_FILE = "claims.csv"


@dataclass(frozen=True)
class Fact:
    """One number (or short measured text) of the verdict box and where it was read.

    Attributes
    ----------
    text : str
        As printed in the box (:func:`rwp.report.formatting.format_value`).
    source : str
        File relative to the results root, e.g. ``claims.csv``, ``roa/summary.json``.
    column : str
        CSV column (a cell or a count), or "" for JSON.
    row : int or None
        CSV row (0-based, header excluded) of a cell; None for a count or JSON.
    key : tuple of str or int
        JSON key path, mapping keys and list indices (JSON facts only).
    where : tuple of (str, tuple of str)
        For a count: rows of ``source`` whose ``column`` values (as text) are in the given
        sets; ``text`` is the number of such rows.
    derived : tuple
        For a number computed from others (:meth:`Reader.derived`): ``(op, operands)``,
        ``op`` one of :data:`DERIVED_OPS` and ``operands`` the facts (cells or JSON keys)
        whose raw values it combines; ``text`` is the result, formatted in ``unit``.
    """

    text: str
    source: str
    column: str = ""
    row: int | None = None
    key: tuple[str | int, ...] = ()
    where: tuple[tuple[str, tuple[str, ...]], ...] = ()
    unit: str | None = None
    derived: tuple[str, tuple[Fact, ...]] | tuple[()] = ()


#: Operations of a derived fact on its operands' raw values: the product, the ratio of the
#: first to the product of the others, seconds in milliseconds, and the number a claim's
#: published text states (``≈ 0.11 s ± 0.01 s`` → 0.11).
DERIVED_OPS = ("product", "ratio", "ms", "published")
_FIRST_NUMBER = re.compile(r"[-+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?")


def combine(op: str, values: Sequence[Any]) -> float:
    """The value of a derived fact (:data:`DERIVED_OPS`) from its operands' raw values."""
    if op == "product":
        return float(math.prod(float(v) for v in values))
    if op == "ratio":
        return float(values[0]) / math.prod(float(v) for v in values[1:])
    if op == "ms":
        return float(values[0]) * 1000
    if op == "published":
        found = _FIRST_NUMBER.search(str(values[0]))
        return float(found.group()) if found else math.nan
    raise ValueError(f"unknown derived operation {op!r}")


class Reader:
    """Reads the values of the verdict box from a results tree and records each as a
    :class:`Fact` (see :meth:`take`)."""

    def __init__(
        self, root: Path, claims: pd.DataFrame | None, titles: Mapping[str, str] | None = None
    ) -> None:
        self.root = Path(root)
        self.titles = dict(titles or {})
        self._json: dict[str, Any] = {}
        self.claims = claims
        self.facts: list[Fact] = []
        self._frames: dict[str, pd.DataFrame | None] = {}
        self.search_stated = False  # the search's setup is spelled out once per box
        self.holding_stated = False  # the holding limit's cause is spelled out once per box

    def take(self) -> tuple[Fact, ...]:
        """The facts read since the last call."""
        out, self.facts = tuple(self.facts), []
        return out

    def _frame(self, source: str) -> pd.DataFrame | None:
        if source == CLAIMS_FILE:
            return self.claims
        if source not in self._frames:
            self._frames[source] = source_csv(self.root, source)
        return self._frames[source]

    def cell(self, source: str, row: int, column: str, unit: str | None = None) -> str:
        """The cell ``column`` of row ``row`` of ``source``, formatted (in ``unit``, e.g.
        ``%`` for a fraction, where given)."""
        frame = self._frame(source)
        assert frame is not None
        text = format_value(parsed(frame[column].iloc[row]), column, unit)
        self.facts.append(Fact(text, source, column, row, unit=unit))
        return text

    def count(self, source: str, **where: Sequence[str]) -> str:
        """The number of rows of ``source`` whose columns take one of the given values."""
        frame = self._frame(source)
        assert frame is not None
        mask = pd.Series(True, index=frame.index)
        for column, values in where.items():
            mask &= frame[column].astype(str).isin([str(v) for v in values])
        text = str(int(mask.sum()))
        pairs = tuple((c, tuple(str(v) for v in vs)) for c, vs in where.items())
        self.facts.append(Fact(text, source, pairs[0][0] if pairs else "", None, (), pairs))
        return text

    def value(self, source: str, *key: str | int) -> Any:
        """The raw value at ``key`` (mapping keys, list indices) of the JSON file ``source``;
        None if absent. Not a fact: use :meth:`json` for a value the box prints."""
        if source not in self._json:
            self._json[source] = source_json(self.root, source)
        data: Any = self._json[source]
        for part in key:
            if isinstance(part, int) and isinstance(data, list) and -len(data) <= part < len(data):
                data = data[part]
            elif isinstance(part, str) and isinstance(data, Mapping) and part in data:
                data = data[part]
            else:
                return None
        return data

    def json(self, source: str, *key: str | int, unit: str | None = None) -> str | None:
        """The value at ``key`` of the JSON file ``source``, formatted (in ``unit`` where
        given); None if absent (or null)."""
        data = self.value(source, *key)
        if data is None:
            return None
        column = next((str(k) for k in reversed(key) if isinstance(k, str)), "")
        text = format_value(data, column, unit)
        self.facts.append(Fact(text, source, key=tuple(key), unit=unit))
        return text

    def raw_cell(self, source: str, row: int, column: str) -> tuple[Any, Fact]:
        """The raw cell ``column`` of row ``row`` of ``source`` and the fact naming it, as
        an operand of :meth:`derived` (not itself a fact of the text)."""
        frame = self._frame(source)
        assert frame is not None
        value = parsed(frame[column].iloc[row])
        return value, Fact(format_value(value, column), source, column, row)

    def raw_json(self, source: str, *key: str | int) -> tuple[Any, Fact]:
        """The raw value at ``key`` of ``source`` and the fact naming it (an operand)."""
        value = self.value(source, *key)
        return value, Fact(format_value(value), source, key=tuple(key))

    def derived(self, op: str, operands: Sequence[tuple[Any, Fact]], unit: str = "") -> str:
        """A number computed from raw values (:func:`combine`), formatted in ``unit`` and
        recorded as a derived :class:`Fact` with its operands."""
        value = combine(op, [v for v, _ in operands])
        text = format_value(value, "", unit)
        source = operands[0][1].source if operands else ""
        self.facts.append(
            Fact(text, source, unit=unit, derived=(op, tuple(f for _, f in operands)))
        )
        return text

    def title(self, experiment: str) -> str:
        """An experiment by its short title (:func:`rwp.report.names.setup_title`)."""
        title = self.titles.get(experiment.split(":", 1)[0])
        return setup_title(title) if title else experiment


def parsed(value: Any) -> Any:
    """A cell read as text (a mixed column of claims.csv) as the number it spells, if any."""
    if isinstance(value, str):
        try:
            return float(value)
        except ValueError:
            return value
    return value
