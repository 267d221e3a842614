"""Progress of long steps (``rwp.runs.progress``) and the per-law compile lines
(``rwp.runs.compile``)."""

from __future__ import annotations

import io
import os

import pytest

from rwp.runs import compile as compiling
from rwp.runs import progress


def test_plain_lines_wait_for_the_delay_then_give_counts_an_eta_and_the_end():
    now = [0.0]
    out = io.StringIO()
    with progress.plain_lines(10, "limits", stream=out, delay=5, every=10,
                              clock=lambda: now[0]) as advance:  # fmt: skip
        advance(1)  # at 0 s: quiet
        now[0] = 6.0
        advance(2)  # 3 of 10 after 6 s: the first line, no ETA yet (no rate measured)
        now[0] = 8.0
        advance(1)  # within 10 s of the last line: quiet
        now[0] = 16.0
        advance(1)  # 2 more in the 10 s since the first line: 5 to go at 0.2/s
        now[0] = 20.0
    lines = out.getvalue().splitlines()
    assert lines[0] == "rwp: limits: 3/10 (30 %)"
    assert lines[1] == "rwp: limits: 5/10 (50 %), ETA 0:25"
    assert lines[-1] == "rwp: limits: 5/10 (50 %), done in 0:20"
    assert len(lines) == 3


def test_the_eta_ignores_a_slow_start_and_waits_for_a_share_of_the_work():
    """A first step that compiles for 60 s does not make the ETA: it is measured from the
    first line on, and shown only after ETA_AFTER_SHARE of the work."""
    now = [0.0]
    out = io.StringIO()
    with progress.plain_lines(1000, "sweep", stream=out, delay=5, every=10,
                              clock=lambda: now[0]) as advance:  # fmt: skip
        now[0] = 60.0
        advance(10)  # 1 % after a minute of compiling: a line, no ETA
        for _ in range(9):
            now[0] += 10.0
            advance(50)  # then 5 per second
    lines = out.getvalue().splitlines()
    assert lines[0] == "rwp: sweep: 10/1000 (1 %)"
    assert lines[1] == "rwp: sweep: 60/1000 (6 %)"  # under 10 % done: no ETA yet
    # third line: 110 done at 80 s, 100 in the 20 s since the first line: 890 to go at 5/s
    # (the average since the start, 110 in 80 s, would have said 10:47)
    assert lines[2] == "rwp: sweep: 110/1000 (11 %), ETA 2:58"
    share = [int(line.split("/")[0].split()[-1]) for line in lines if "ETA" in line]
    assert min(share) >= 0.1 * 1000


def test_a_terminal_of_zero_columns_gets_plain_lines(monkeypatch):
    class Tty(io.StringIO):
        def isatty(self):
            return True

        def fileno(self):
            return 2

    monkeypatch.setattr(progress.os, "get_terminal_size", lambda fd: os.terminal_size((0, 0)))
    assert not progress.is_terminal(Tty())
    monkeypatch.setattr(progress.os, "get_terminal_size", lambda fd: os.terminal_size((80, 24)))
    assert progress.is_terminal(Tty())
    assert not progress.is_terminal(io.StringIO())


def test_a_tqdm_bar_shows_its_eta_only_after_a_share_of_the_work():
    pytest.importorskip("tqdm")
    out = io.StringIO()
    with progress.tqdm_bar(100, "x", stream=out, position=1) as advance:
        advance(5)
        bar = advance.bar
        assert bar.bar_format == progress.BAR_FORMAT and "remaining" not in bar.bar_format
        advance(5)
        assert bar.bar_format == progress.BAR_FORMAT_ETA
        assert bar.pos == -1 or abs(bar.pos) == 1  # the worker's own line


def test_a_quick_step_prints_nothing_and_labels_are_made_printable():
    out = io.StringIO()
    with progress.plain_lines(3, "a\x1b[2Jb", stream=out, clock=lambda: 0.0) as advance:
        advance(3)
    assert out.getvalue() == ""
    now = [0.0]
    with progress.plain_lines(1, "a\x1b[2Jb", stream=out, delay=0, clock=lambda: now[0]) as adv:
        adv(1)
    assert "\x1b" not in out.getvalue() and "a?[2Jb" in out.getvalue()


def test_no_progress_and_the_factory_for_a_log():
    with progress.no_progress(5, "x") as advance:
        advance(5)
    factory = progress.bars(io.StringIO())  # not a terminal: plain lines
    with factory(2, "step") as advance:
        advance(2)


def test_a_slow_law_gets_a_compile_line_and_a_quick_one_none(monkeypatch):
    pytest.importorskip("numba")
    monkeypatch.setattr(compiling, "NOTICE_AFTER_S", 0.05)
    said: list[str] = []

    def load(law: str) -> None:
        import time

        from numba.core import event

        if law == "slow":  # compiles: numba triggers its compile event
            with event.trigger_event("numba:compile", data={}):
                time.sleep(0.3)
        if law == "late":  # reads numba's cache index first, then compiles
            time.sleep(0.15)
            with event.trigger_event("numba:compile", data={}):
                time.sleep(0.1)
        if law == "cached":  # a slow load from numba's cache: no compile event
            time.sleep(0.3)

    seconds = compiling.prepare(["quick", "slow", "late", "cached"], said.append, load=load)
    assert set(seconds) == {"quick", "slow", "late", "cached"}
    assert said[0].startswith("compiling the slow driver")
    assert said[1].startswith("slow driver compiled in")
    assert said[2].startswith("compiling the late driver")  # said once it compiles
    assert said[3].startswith("late driver compiled in")
    assert said[4].startswith("cached driver loaded from numba's cache in")
    assert len(said) == 5


def test_a_real_cache_load_is_not_called_compiling(monkeypatch):
    """A driver numba has compiled (or cached) already is not announced as compiling."""
    pytest.importorskip("numba")
    compiling.prepare(["ioc"], None)  # compiled or loaded once in this process
    monkeypatch.setattr(compiling, "NOTICE_AFTER_S", 0.0)
    said: list[str] = []
    compiling.prepare(["ioc"], said.append)
    assert not any("compil" in line for line in said), said


def test_a_large_analysis_table_is_written_in_blocks_with_progress(tmp_path, monkeypatch):
    import contextlib

    import numpy as np
    import pandas as pd

    from rwp.runs import execute, store
    from rwp.runs.tables import csv_text

    monkeypatch.setattr(execute, "TABLE_BLOCK_ROWS", 7)
    frame = pd.DataFrame({"a": np.linspace(0, 1, 30), "b": [f"r{i}" for i in range(30)],
                          "c": [np.inf, np.nan, 0.1] * 10})  # fmt: skip
    seen: list[tuple[int, str, int]] = []

    @contextlib.contextmanager
    def bars(total, label):
        yield lambda n: seen.append((total, label, n))

    with store.Staging(tmp_path, "exp") as staging:
        execute.write_table(staging, "samples.csv", frame, bars)
        written = staging.path("samples.csv").read_text()
        small = frame.iloc[:5]
        execute.write_table(staging, "small.csv", small, bars)
        assert staging.path("small.csv").read_text() == csv_text(small)
    assert written == csv_text(frame)  # the same bytes as one write
    assert [n for *_, n in seen] == [7, 7, 7, 7, 2]  # the small table: no bar
    assert {(t, lab) for t, lab, _ in seen} == {(30, "writing samples.csv")}
