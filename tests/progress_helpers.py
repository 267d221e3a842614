"""A bar factory that records what a step reports (``rwp.runs.progress``), for the tests
of the analyses' progress lines."""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from dataclasses import dataclass, field


@dataclass
class Bar:
    """One bar: its total, its label and every ``advance(n)`` made, in order."""

    total: int
    label: str
    steps: list[int] = field(default_factory=list)
    closed: bool = False


@dataclass
class RecordingBars:
    """``bar(total, label)`` like :func:`rwp.runs.progress.bars`, recording instead of
    printing."""

    bars: list[Bar] = field(default_factory=list)

    @contextlib.contextmanager
    def __call__(self, total: int, label: str) -> Iterator:
        bar = Bar(total, label)
        self.bars.append(bar)

        def advance(n: int = 1) -> None:
            assert not bar.closed, "advanced after the step ended"
            bar.steps.append(n)

        try:
            yield advance
        finally:
            bar.closed = True

    def only(self) -> Bar:
        """The one bar made (fails unless exactly one was)."""
        assert len(self.bars) == 1, [b.label for b in self.bars]
        return self.bars[0]
