"""Shared pieces of the batch-analysis tests (roa, robustness, gains): controller entries
and an executor that runs chunks out of order."""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

IOC = {"label": "IOC", "law": "ioc", "params": {"q21": 32.0e6, "q22": 1.2e6}}
LQR = {"label": "LQR", "law": "lqr"}
LYAP = {"label": "Lyapunov", "law": "lyapunov", "options": {"scaling": "ref8"}}
IDA = {"label": "IDA-PBC", "law": "idapbc", "options": {"scaling": "ref8"}}


class ThreadExecutor:
    """In-process executor: chunks on threads, submitted in reverse, results reordered."""

    def map(self, fn, items):
        items = list(items)
        with ThreadPoolExecutor(max_workers=3) as pool:
            futures = [pool.submit(fn, item) for item in reversed(items)]
            results = [f.result() for f in futures]
        return results[::-1]


def assert_same_output(a, b) -> None:
    """Two AnalysisOutputs with equal tables (frame by frame) and equal summaries."""
    import pandas as pd

    assert set(a.tables) == set(b.tables)
    for key in a.tables:
        pd.testing.assert_frame_equal(a.tables[key], b.tables[key])
    assert a.summary == b.summary
