"""Expand a simulation spec into its runs: one row per (controller, grid point).

Values are resolved in this order: the paper's defaults (``rwp.model``, the law's
registered defaults), the spec's own values, the ``reconstructed_from`` overrides, then the
sweep's grid point. A key acts only on the controllers it applies to (a law parameter or
option on the laws that have it; ``x1_0``, ``u_bound``, ``a`` ... on every run), and a
controller's grid covers only the sweep keys that act on it, so a controller without a swept
parameter runs once rather than once per value it ignores. Rows are ordered by controller
(spec order), then by grid point (first sweep key slowest).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterator, Mapping
from typing import Any

import numpy as np
import pandas as pd

from rwp import controllers
from rwp.runs.tables import option_columns, param_columns
from rwp.spec.schema import GLOBAL_KEYS, ControllerSpec, SimulationSpec, key_applies


def _routed(key: str, value: Any, law: str) -> tuple[str, Any] | None:
    """Where an override or grid value of ``key`` goes in a run of ``law``: ``("values" |
    "params" | "options", the value converted)``; None where ``key`` does not apply to it."""
    if not key_applies(key, law):
        return None
    if key in GLOBAL_KEYS:
        return "values", math.inf if (key == "u_bound" and value is None) else value
    if key in controllers.get(law).defaults:
        return "params", float(value)
    return "options", str(value)


def holding_limit_deg(a: np.ndarray, b: np.ndarray, u_bound: np.ndarray) -> np.ndarray:
    """Largest |x1| in degrees at which ``|u| <= u_bound`` holds the bar: ``asin(b U / a)``.

    Vectorised form of :meth:`rwp.model.Plant.holding_limit` (90 degrees where ``b U >= a``,
    including the unsaturated case).
    """
    with np.errstate(invalid="ignore"):
        ratio = np.asarray(b, float) * np.asarray(u_bound, float) / np.asarray(a, float)
    return np.degrees(np.where(ratio < 1, np.arcsin(np.minimum(ratio, 1.0)), np.pi / 2))


def _base_values(spec: SimulationSpec) -> dict[str, Any]:
    return {
        "x1_0": spec.initial_state.x1,
        "x2_0": spec.initial_state.x2,
        "u_bound": math.inf if spec.u_bound is None else spec.u_bound,
        "a": spec.plant.a,
        "b": spec.plant.b,
        "c": spec.plant.c,
        "Ts": spec.plant.Ts,
        "band_value": spec.metrics.band.value,
    }


def _rows(
    spec: SimulationSpec, controller: ControllerSpec, overrides: Mapping[str, Any]
) -> Iterator[dict[str, Any]]:
    definition = controllers.get(controller.law)
    for point in spec.grid(controller):
        values = _base_values(spec)
        params = {**definition.defaults, **controller.params}
        options = definition.resolve_options(controller.options)
        parts: dict[str, dict[str, Any]] = {"values": values, "params": params, "options": options}
        for key, value in (*overrides.items(), *point.items()):
            routed = _routed(key, value, controller.law)
            if routed is not None:
                parts[routed[0]][key] = routed[1]
        definition.resolve_options(options)  # re-check values set by overrides
        yield {
            "controller": controller.label,
            "law": controller.law,
            "options": options,
            "params": params,
            **values,
        }


def expand(
    spec: SimulationSpec, name: str, overrides: Mapping[str, Any] | None = None
) -> pd.DataFrame:
    """The runs of a simulation spec as a frame: identification, options, parameters, setup.

    Parameters
    ----------
    spec : SimulationSpec
    name : str
        The experiment name (spec file stem), the ``experiment`` column.
    overrides : mapping, optional
        Key -> value applied before the sweep (from ``reconstructed_from``).

    Returns
    -------
    DataFrame
        Columns ``run_id, experiment, setup, controller, law``, every option and parameter
        column of ``rwp.runs.tables`` (empty where the law lacks it), ``x1_0_rad, x1_0_deg,
        x2_0`` (rad/s), ``u_bound`` (inf = none), ``a, b, c, Ts, n_samples, band_kind,
        band_value, holding_limit_deg``.
    """
    overrides = dict(overrides or {})
    rows = [r for c in spec.controllers for r in _rows(spec, c, overrides)]
    return _frame(spec, name, rows, 0)


def expand_blocks(
    spec: SimulationSpec, name: str, overrides: Mapping[str, Any] | None, size: int
) -> Iterator[pd.DataFrame]:
    """The frame of :func:`expand`, cut into blocks of at most ``size`` consecutive runs.

    The blocks are built one at a time (a sweep's runs are never all in memory); concatenated
    they equal :func:`expand`'s frame.
    """
    if size < 1:
        raise ValueError("block size must be at least 1")
    overrides = dict(overrides or {})
    rows = itertools.chain.from_iterable(_rows(spec, c, overrides) for c in spec.controllers)
    start = 0
    while block := list(itertools.islice(rows, size)):
        yield _frame(spec, name, block, start)
        start += len(block)


def _frame(spec: SimulationSpec, name: str, rows: list[dict[str, Any]], start: int) -> pd.DataFrame:
    """The run table of ``rows`` (from :func:`_rows`), run ids from ``start``."""
    unit = spec.initial_state
    out: dict[str, Any] = {
        "run_id": np.arange(start, start + len(rows)),
        "experiment": [name] * len(rows),
        "setup": [spec.setup] * len(rows),
        "controller": [r["controller"] for r in rows],
        "law": [r["law"] for r in rows],
    }
    for option in option_columns():
        out[option] = [r["options"].get(option) for r in rows]
    for param in param_columns():
        out[param] = np.array([r["params"].get(param, np.nan) for r in rows], dtype=float)
    x1_given = np.array([r["x1_0"] for r in rows], dtype=float)
    out["x1_0_rad"] = np.array([unit.to_rad(v) for v in x1_given], dtype=float)
    out["x1_0_deg"] = x1_given if unit.unit == "deg" else np.degrees(x1_given)
    out["x2_0"] = np.array([unit.to_rad(r["x2_0"]) for r in rows], dtype=float)
    for key in ("u_bound", "a", "b", "c", "Ts"):
        out[key] = np.array([r[key] for r in rows], dtype=float)
    out["n_samples"] = np.full(len(rows), spec.n_samples, dtype=int)
    out["band_kind"] = [spec.metrics.band.kind] * len(rows)
    out["band_value"] = np.array([r["band_value"] for r in rows], dtype=float)
    out["holding_limit_deg"] = holding_limit_deg(out["a"], out["b"], out["u_bound"])
    return pd.DataFrame(out)


def groups(runs: pd.DataFrame) -> list[tuple[str, dict[str, str], np.ndarray]]:
    """Runs that one ``simulate`` call can take: same law and options, in first-seen order.

    Returns ``(law, options, run indices)`` triples.
    """
    keyed: dict[tuple[str, tuple[tuple[str, str], ...]], list[int]] = {}
    option_cols = option_columns()
    for i, row in enumerate(runs[["law", *option_cols]].itertuples(index=False, name=None)):
        law = row[0]
        allowed = controllers.get(law).options
        opts = tuple((k, v) for k, v in zip(option_cols, row[1:], strict=True) if k in allowed)
        keyed.setdefault((law, opts), []).append(i)
    return [(law, dict(opts), np.array(idx)) for (law, opts), idx in keyed.items()]
