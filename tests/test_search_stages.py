"""The reconstruction search's stages (rwp.analyses.search) on small synthetic data: what
each stage computes, checked against independent computations.

- the scoring of one claim on run frames built by hand (which reduction a figure's claim
  sees, the fall rule, a point without runs, the spread over the grid's axes);
- the claims searched, the ``setup_*`` columns, the as-printed point, the fit's cap;
- the simulation stage wired to a made-up simulator (:func:`fake_simulate`, whose metrics
  are closed-form functions of each run's inputs): every run is simulated once with its
  own initial angle, bound, plant and gains, chunked without mixing runs up, its rows
  labelled with the right codes and bands, the comparators' falls and curves paired;
- the whole search on that simulator: the ranked table, the map, the summary and the map
  figure against the scores recomputed here from the closed forms.

Nothing here runs the real simulator: the closed loops are tested elsewhere
(tests/test_search.py compares the search with ``rwp check`` on real runs).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest
import yaml

from rwp.analyses import search
from rwp.analyses.registry import AnalysisContext
from rwp.analyses.search_config import Grid, SearchConfig, build_grid, cost
from rwp.claims.schema import Claim
from rwp.metrics import Band

TS = 1e-3


def claim(cid: str, figure: str | None, measure: dict | None, compare: dict, **extra) -> Claim:
    data = {
        "id": cid, "where": {"section": "s", "quote": "q"}, "statement": "s",
        "source": {"kind": extra.pop("kind", "metrics"),
                   **({"figure": [figure]} if figure else {})},
        "tolerance_note": "n", "compare": compare, **extra,
    }  # fmt: skip
    if measure is not None:
        data["measure"] = measure
    return Claim.model_validate(data)


def select(column: str, where: dict | None = None, aggregate: str = "only") -> dict:
    return {"select": {"column": column, "where": where or {}, "aggregate": aggregate}}


# ----------------------------------------------------------------------------- one claim


def _ioc_frame() -> pd.DataFrame:
    """IOC runs of a (2 x1(0)) x (1 U) x (1 f) x (2 q21) x (1 band) grid: the settling time
    in ms is 100 ix + 10 iq + 300, the first q21 falls at ix = 1."""
    rows = [{"ix": float(ix), "ib": 0.0, "if": 0.0, "iq": float(iq), "iband": 0.0,
             "law": "ioc", "q21": [20e6, 32e6][iq],
             "settling_time_s": (300 + 100 * ix + 10 * iq) * TS,
             "fell": ix == 1 and iq == 0, "settled": True}
            for ix in range(2) for iq in range(2)]  # fmt: skip
    return pd.DataFrame(rows)


SHAPE = (2, 1, 1, 1, 2, 1)
EMPTY_OVERLAP: dict = {"ix": [], "ib": [], "isc": [], "value": [], "n_fell": []}


def test_a_fig2_claim_reduces_over_the_q21_sweep_and_ignores_fig3s_q21():
    """min over the sweep: 300 ms at ix 0, 400 ms at ix 1 (where a run fell: not
    reproduced under the default fall rule), the same at both Fig. 3 q21 values."""
    fastest = claim("f2", "fig2", select("settling_time_s", {"law": "ioc"}, "min"),
                    {"op": "approx", "value": 0.3, "abs": 0.0005}, unit="s")  # fmt: skip
    frame = _ioc_frame()
    ok, value = search.score_claim(fastest, frame, frame.iloc[:0], EMPTY_OVERLAP, SHAPE, TS)
    assert ok.shape == value.shape == SHAPE
    assert value[:, 0, 0, 0, :, 0].tolist() == [[0.3, 0.3], [0.4, 0.4]]
    assert ok[:, 0, 0, 0, :, 0].tolist() == [[True, True], [False, False]]
    ignore = claim("f2i", "fig2", select("settling_time_s", {"law": "ioc"}, "min"),
                   {"op": "approx", "value": 0.4, "abs": 0.0005}, unit="s",
                   fallen_runs="ignore")  # fmt: skip
    ok, _ = search.score_claim(ignore, frame, frame.iloc[:0], EMPTY_OVERLAP, SHAPE, TS)
    assert ok[:, 0, 0, 0, :, 0].tolist() == [[False, False], [True, True]]


def test_a_fig3_claim_sees_each_q21_apart():
    one = claim("f3", "fig3", select("settling_time_s", {"law": "ioc"}),
                {"op": "approx", "value": 0.31, "abs": 0.0005}, unit="s", fallen_runs="ignore")
    frame = _ioc_frame()
    ok, value = search.score_claim(one, frame.iloc[:0], frame, EMPTY_OVERLAP, SHAPE, TS)
    assert value[:, 0, 0, 0, :, 0] == pytest.approx(np.array([[0.3, 0.31], [0.4, 0.41]]))
    assert ok[:, 0, 0, 0, :, 0].tolist() == [[False, True], [False, False]]


def test_a_point_without_runs_is_not_reproduced_and_has_no_value():
    frame = _ioc_frame()
    frame = frame[frame["ix"] == 0]  # no run at the second x1(0)
    anything = claim("f3", "fig3", select("settling_time_s", {"law": "ioc"}),
                     {"op": "ge", "value": 0.0}, unit="s")  # fmt: skip
    ok, value = search.score_claim(anything, frame.iloc[:0], frame, EMPTY_OVERLAP, SHAPE, TS)
    assert ok[0].all() and not ok[1].any()
    assert np.isfinite(value[0]).all() and np.isnan(value[1]).all()


def test_the_fall_rule_counts_only_a_claims_own_runs():
    """The second q21 never falls: a Fig. 3 claim at it passes where the first fell."""
    at_32 = claim("f3", "fig3", select("settling_time_s", {"law": "ioc"}),
                  {"op": "ge", "value": 0.0}, unit="s")  # fmt: skip
    ok, _ = search.score_claim(at_32, _ioc_frame().iloc[:0], _ioc_frame(), EMPTY_OVERLAP,
                               SHAPE, TS)  # fmt: skip
    assert ok[:, 0, 0, 0, :, 0].tolist() == [[True, True], [False, True]]


def test_a_pair_claim_is_judged_on_the_overlap_and_its_falls():
    """The overlap measure per (x1(0), U, scaling), broadcast over f, q21 and band."""
    overlap = {"ix": np.array([0, 1, 0, 1]), "ib": np.zeros(4, int), "isc": np.array([0, 0, 1, 1]),
               "value": np.array([0.001, 0.001, 0.5, 0.001]), "n_fell": np.array([0, 1, 0, 0])}
    pair = claim("pair", "fig3", {"pair": {"left": {"column": "x1", "where": {"law": "lyapunov"}},
                                           "right": {"column": "x1", "where": {"law": "idapbc"}}}},
                 {"op": "le", "value": 0.01}, kind="trajectories")  # fmt: skip
    shape = (2, 1, 2, 2, 3, 2)
    ok, value = search.score_claim(pair, _ioc_frame(), _ioc_frame(), overlap, shape, TS)
    assert ok.shape == shape
    assert ok[:, 0, :, :, :, :].all(axis=(1, 3, 4)).tolist() == [[True, False], [False, True]]
    assert ok[:, 0, :, :, :, :].any(axis=(1, 3, 4)).tolist() == [[True, False], [False, True]]
    assert value[1, 0, 1, 0, 2, 1] == 0.001 and value[0, 0, 0, 1, 0, 0] == 0.5


def test_a_boolean_claim_is_judged_on_its_booleans():
    frame = _ioc_frame()
    frame["settled"] = frame["iq"] == 1
    settled = claim("b3", "fig3", select("settled", {"law": "ioc"}), {"op": "eq", "value": True},
                    fallen_runs="ignore")  # fmt: skip
    ok, value = search.score_claim(settled, frame.iloc[:0], frame, EMPTY_OVERLAP, SHAPE, TS)
    assert ok[:, 0, 0, 0, :, 0].tolist() == [[False, True], [False, True]]
    assert value[:, 0, 0, 0, :, 0].tolist() == [[0.0, 1.0], [0.0, 1.0]]


def test_a_claim_without_a_measure_is_refused():
    summary = Claim.model_validate({
        "id": "s", "where": {"section": "s", "quote": "q"}, "statement": "s",
        "source": {"kind": "summary", "analysis": "x", "key": "k"}, "tolerance_note": "n",
        "setups": ["reconstructed"],
        "compare": {"op": "eq", "value": True},
    })  # fmt: skip
    with pytest.raises(ValueError, match="claim s: a searched claim needs a measure"):
        search.score_claim(summary, _ioc_frame(), _ioc_frame(), EMPTY_OVERLAP, SHAPE, TS)


def test_to_grid_spreads_a_group_column_over_the_axes_it_lacks():
    result = pd.DataFrame({"ix": [0, 1, 1], "iq": [1, 0, 2], "v": [1.0, 2.0, 3.0]})
    shape = (2, 2, 1, 1, 3, 2)
    grid = search._to_grid(result, "v", shape, -1.0)
    assert grid.shape == shape
    expected = np.array([[-1.0, 1.0, -1.0], [2.0, -1.0, 3.0]])
    for ib in range(2):
        for iband in range(2):
            assert grid[:, ib, 0, 0, :, iband].tolist() == expected.tolist()


# ----------------------------------------------------------------------------- claims, setups


def _claims_pool() -> list[Claim]:
    any_ = {"op": "ge", "value": 0.0}
    return [
        claim("m2", "fig2", select("settling_time_s"), any_),
        claim("t3", "fig3", select("x1"), any_, kind="trajectories"),
        claim("m_none", "none", select("settling_time_s"), any_),
        claim("m_nofig", None, select("settling_time_s"), any_),
        Claim.model_validate({
            "id": "tab3", "where": {"section": "s", "quote": "q"}, "statement": "s",
            "source": {"kind": "table", "analysis": "a", "table": "t", "figure": ["fig3"]},
            "tolerance_note": "n", "measure": select("settling_time_s"), "compare": any_,
            "setups": ["reconstructed"],
        }),  # fmt: skip
        claim("m3", "fig3", select("settling_time_s"), any_),
    ]


def test_the_searched_claims_are_the_fig2_and_fig3_run_claims():
    pool = _claims_pool()
    assert [c.id for c in search.search_claims(pool, None)] == ["m2", "t3", "m3"]
    assert [c.id for c in search.search_claims(pool, ["m3", "m2"])] == ["m3", "m2"]
    with pytest.raises(ValueError, match=r"not Fig. 2/Fig. 3 claims: \['tab3', 'nope'\]"):
        search.search_claims(pool, ["m2", "tab3", "nope"])


def _grid() -> Grid:
    return Grid(
        x1_0_deg=np.array([5.0, 76.0, 80.0]), u_bound=np.array([8.0, 11.0, 20.0, math.inf]),
        f_variant=("appendix", "paper"), scaling=("ref8", "printed"),
        q21=np.array([20e6, 30e6, 33e6, 40e6]),
        bands=(Band("absolute", 0.01), Band("relative", 0.02), Band("absolute", 0.02)),
    )  # fmt: skip


def test_setup_columns_name_each_flat_index_by_its_axes_values():
    grid = _grid()
    flat = np.arange(int(np.prod(grid.shape)))
    cols = search.setup_columns(grid, flat)
    expected = [
        (x, u, f, s, q, b.kind, b.value)
        for x in grid.x1_0_deg for u in grid.u_bound for f in grid.f_variant
        for s in grid.scaling for q in grid.q21 for b in grid.bands
    ]  # fmt: skip
    got = list(zip(*(cols[k] for k in (
        "setup_x1_0_deg", "setup_u_bound", "setup_f_variant", "setup_scaling",
        "setup_fig3_q21", "setup_band_kind", "setup_band_value")), strict=True))  # fmt: skip
    assert [tuple(map(str, g)) for g in got] == [tuple(map(str, e)) for e in expected]
    stacked = Grid(np.array([5.0, 6.0]), np.array([1.0]), ("paper",), ("ref8",), np.array([1.0]),
                   (Band("absolute", 0.01),), u_table=np.array([[7.0], [8.0]]))  # fmt: skip
    assert search.setup_columns(stacked, np.array([1, 0]))["setup_u_bound"].tolist() == [8.0, 7.0]


def test_the_as_printed_point_is_76_degrees_u_10_eq_6_printed_q21_32e6_first_band():
    grid = _grid()
    index = np.unravel_index(search._printed_point(grid), grid.shape)
    assert tuple(map(int, index)) == (1, 1, 1, 1, 2, 0)  # 11 and 33e6: the nearest values
    other = Grid(np.array([70.0, 77.0]), np.array([5.0, 12.0, math.inf]), ("appendix",),
                 ("ref8",), np.array([64e6, 33e6]), (Band("absolute", 0.01),) * 2)  # fmt: skip
    assert tuple(map(int, np.unravel_index(search._printed_point(other), other.shape))) == (
        1, 1, 0, 0, 1, 0)  # fmt: skip
    assert search._nearest(np.array([-3.0, 2.5, 4.0]), 3.0) == 1


def test_the_fit_caps_at_ten_tolerances():
    """The search's tie-break (experiments/search.yaml): the fit is capped at 10."""
    c = claim("c", "fig3", select("settling_time_s"), {"op": "approx", "value": 1.0, "abs": 0.1})
    fit = search._fit(c, np.array([1.5, 1.95, 2.5, 100.0]))
    assert fit == pytest.approx([5.0, 9.5, 10.0, 10.0])


def test_outer_edges_are_half_a_gap_beyond_the_end_centres():
    assert search._outer_edges(np.array([2.0])) == (1.5, 2.5)
    assert search._outer_edges(np.array([2.0, 6.0])) == (0.0, 8.0)
    assert search._outer_edges(np.array([1.0, 2.0, 5.0, 11.0])) == (0.5, 14.0)


def test_plain_scalars_for_json():
    assert type(search._plain(np.int64(3))) is int and search._plain(np.int64(3)) == 3
    assert search._plain(np.float64(math.inf)) is None and search._plain(-math.inf) is None
    assert search._plain(np.float64(2.5)) == 2.5 and search._plain("paper") == "paper"
    assert search._plain(np.str_("ref8")) == "ref8" and search._plain(7) == 7
    assert search.labels_u(math.inf) == "none" and search.labels_u(12.5) == "12.5"


def test_region_document_keeps_the_joint_ranges_and_counts():
    region = {"joint": {"n_ties": 4, "n_observables": 5, "best_score": 3,
                        "ranges": {"x1_0_deg": [5.0, 6.0], "u_bound": [10.0, 20.0],
                                   "u_bound_unsaturated_in_ties": True, "band": ["b"]}},
              "fig2": {"n_ties": 7}, "fig3": {"n_ties": 2}}  # fmt: skip
    doc = search.region_document(region)
    assert doc == {"joint_points": 4, "fig2_points": 7, "fig3_points": 2, "observables": 5,
                   "best_score": 3, "u_bound_unsaturated_in_ties": True,
                   "ranges": {"x1_0_deg": [5.0, 6.0], "u_bound": [10.0, 20.0], "band": ["b"]}}


# ----------------------------------------------------------------------------- a made-up simulator


def band_ms(band: Band) -> int:
    """What a settling band adds to the made-up settling time (ms)."""
    return (7 if band.kind == "absolute" else 0) + round(100 * band.value)


def settle_ms(law: str, x1_deg, bu, b, q21, option: str, band, a=78.4):
    """The made-up settling time (whole ms) of a run: a closed form of every input it has."""
    x1_deg, bu, b, a = (np.asarray(v, float) for v in (x1_deg, bu, b, a))
    bu = np.where(np.isfinite(bu), bu, 400.0)
    base = {"ioc": 300.0, "lyapunov": 450.0, "idapbc": 460.0}[law]
    shift = {"paper": 0.0, "appendix": 40.0, "printed": 0.0, "ref8": 20.0}[option]
    q = np.asarray(q21, float) / 1e6 if law == "ioc" else 0.0
    return np.rint(base + shift + 2 * x1_deg + bu / 2 + 10 * np.log2(b) + q + band
                   + 30 * np.log2(a / 78.4))


def overshoot_pct(law: str, q21, x1_deg):
    if law == "ioc":
        return np.asarray(q21, float) / 1e6 - 30.0 + 0 * np.asarray(x1_deg, float)
    return 5.0 + 0 * np.asarray(x1_deg, float)


def falls(law: str, x1_deg, fall_deg: float):
    """IDA-PBC falls 1 deg before the others: the comparators' falls differ."""
    return np.asarray(x1_deg, float) > fall_deg - (1.0 if law == "idapbc" else 0.0)


def decay(law: str, scaling: str) -> float:
    return 0.05 if law == "lyapunov" or scaling == "ref8" else 0.07


class FakeSim:
    """A stand-in for :func:`rwp.sim.simulate`: records every call, refuses a per-run input
    of another length than the chunk's runs."""

    def __init__(self) -> None:
        self.calls: list[dict] = []

    def __call__(self, law, x0, n_samples, *, params=None, options=None, plant=None,
                 u_bound=None, output="trajectories", bands=(), x2_band=None,
                 fall_limit=None):  # fmt: skip
        x0 = np.asarray(x0, float)
        n = len(x0)

        def per_run(v):
            arr = np.asarray(v, float)
            if arr.ndim and arr.shape != (n,):
                raise ValueError(f"an input of shape {arr.shape} for {n} runs")
            return np.broadcast_to(arr, (n,))

        x1 = np.degrees(x0[:, 0])
        U, b, a = per_run(u_bound), per_run(plant["b"]), per_run(plant["a"])
        params = {k: per_run(v) for k, v in (params or {}).items()}
        option = (options or {}).get("f_variant" if law == "ioc" else "scaling")
        self.calls.append({"law": law, "output": output, "runs": n, "option": option,
                           "params": params, "x1": x1, "U": U, "b": b,
                           "fall_limit": fall_limit, "n_samples": n_samples})  # fmt: skip
        if output != "metrics":
            k = np.arange(n_samples)
            return SimpleNamespace(x1=x0[:, :1] * np.exp(-decay(law, option) * k))
        q21 = params.get("q21", np.zeros(n))
        fell = falls(law, x1, math.degrees(fall_limit))
        out = []
        for band in bands:
            t = settle_ms(law, x1, U * b, b, q21, option, band_ms(band), a) * TS
            out.append({"settling_time_s": t, "settled": np.isfinite(t),
                        "overshoot_pct": overshoot_pct(law, q21, x1), "fell": fell,
                        "diverged": np.zeros(n, bool)})  # fmt: skip
        return out


CONFIG = {
    "x1_0_deg": {"start": 5.0, "stop": 7.0, "step": 1.0},
    "u_bound": {"start": 10.0, "stop": 20.0, "step": 10.0},
    "include_unbounded": True,
    "f_variant": ["paper", "appendix"],
    "scaling": ["printed", "ref8"],
    "q21": [20e6, 32e6],
    "q22": 1.5e6,
    "bands": [{"kind": "relative", "value": 0.02}, {"kind": "absolute", "value": 0.01}],
    "n_samples": 30,
    "chunk_size": 4,
    "fall_limit_deg": 6.5,
    "top": 7,
}


@pytest.fixture
def fake(monkeypatch) -> FakeSim:
    sim = FakeSim()
    monkeypatch.setattr(search, "simulate", sim)
    return sim


def _ctx(tmp_path: Path) -> AnalysisContext:
    return AnalysisContext(results_root=tmp_path, spec_path=tmp_path / "search.yaml")


def test_every_run_is_simulated_once_with_its_own_inputs(fake, tmp_path):
    cfg = SearchConfig.model_validate(CONFIG)
    grid = build_grid(cfg)
    ioc, comps, overlap = search.simulate_grid(_ctx(tmp_path), cfg, grid, 1.0)
    nx, nu = len(grid.x1_0_deg), len(grid.u_bound)
    # one metrics run per IOC (x1(0), U, f, q21) and per comparator (x1(0), U, scaling),
    # the x1 curves of the comparators only: what the declared cost counts
    metrics = [c for c in fake.calls if c["output"] == "metrics"]
    curves = [c for c in fake.calls if c["output"] != "metrics"]
    assert sum(c["runs"] for c in metrics if c["law"] == "ioc") == nx * nu * 2 * 2
    assert sum(c["runs"] for c in metrics if c["law"] != "ioc") == nx * nu * 2 * 2
    assert {c["law"] for c in curves} == {"lyapunov", "idapbc"}
    assert sum(c["runs"] for c in curves) == nx * nu * 2 * 2
    assert cost(cfg, tmp_path).samples == sum(c["runs"] for c in fake.calls) * cfg.n_samples
    assert max(c["runs"] for c in fake.calls) == cfg.chunk_size
    assert all(c["fall_limit"] == pytest.approx(math.radians(6.5)) for c in metrics)
    assert len(ioc) == nx * nu * 2 * 2 * 2 and len(comps) == nx * nu * 2 * 2 * 2
    # each row's metrics are those of its own labels
    x1 = grid.x1_0_deg[ioc["ix"].astype(int)]
    u = grid.u_bound[ioc["ib"].astype(int)]
    q21 = grid.q21[ioc["iq"].astype(int)]
    variant = np.array(grid.f_variant)[ioc["if"].astype(int)]
    assert (ioc["q21"] == q21).all() and (ioc["law"] == "ioc").all()
    band_of = np.array([band_ms(band) for band in grid.bands])
    for v in grid.f_variant:
        rows = ioc[variant == v]
        want = settle_ms("ioc", x1[variant == v], u[variant == v] * cfg.plant.b, cfg.plant.b,
                         q21[variant == v], v, band_of[rows["iband"].astype(int)])  # fmt: skip
        assert np.allclose(rows["settling_time_s"], want * TS)
    assert set(ioc["iband"]) == {0.0, 1.0} and set(comps["law"]) == {"lyapunov", "idapbc"}
    for law in ("lyapunov", "idapbc"):
        rows = comps[comps["law"] == law]
        scaling = np.array(grid.scaling)[rows["isc"].astype(int)]
        for s in grid.scaling:
            r = rows[scaling == s]
            want = settle_ms(law, grid.x1_0_deg[r["ix"].astype(int)],
                             grid.u_bound[r["ib"].astype(int)] * cfg.plant.b, cfg.plant.b, 0.0,
                             s, band_of[r["iband"].astype(int)])  # fmt: skip
            assert np.allclose(r["settling_time_s"], want * TS)
            assert "q21" not in r or r["q21"].isna().all()
    # the overlap pairs each comparator cell's two curves and counts both falls
    x1o = grid.x1_0_deg[overlap["ix"]]
    scal = np.array(grid.scaling)[overlap["isc"]]
    k = np.arange(cfg.n_samples)
    for i in range(len(x1o)):
        lyap = np.exp(-decay("lyapunov", scal[i]) * k)
        ida = np.exp(-decay("idapbc", scal[i]) * k)
        assert overlap["value"][i] == pytest.approx(np.abs(lyap - ida).max())
    want_fell = falls("lyapunov", x1o, 6.5).astype(int) + falls("idapbc", x1o, 6.5).astype(int)
    assert overlap["n_fell"].tolist() == want_fell.tolist()
    assert set(want_fell) == {0, 1, 2}


def test_the_iocs_gains_are_rescaled_while_its_labels_stay(fake, tmp_path):
    cfg = SearchConfig.model_validate(CONFIG)
    grid = build_grid(cfg)
    scored = search.score_points(cfg, grid, [], _ctx(tmp_path))
    ioc_calls = [c for c in fake.calls if c["law"] == "ioc"]
    assert {float(q) for c in ioc_calls for q in c["params"]["q21"]} == {20e6, 32e6}
    assert {float(q) for c in ioc_calls for q in c["params"]["q22"]} == {1.5e6}
    assert scored.score_claims.shape == grid.shape and not scored.flags
    fake.calls.clear()
    ioc, _, _ = search.simulate_grid(_ctx(tmp_path), cfg, grid, 0.25)
    ioc_calls = [c for c in fake.calls if c["law"] == "ioc"]
    assert {float(q) for c in ioc_calls for q in c["params"]["q21"]} == {5e6, 8e6}
    assert {float(q) for c in ioc_calls for q in c["params"]["q22"]} == {0.375e6}
    assert set(ioc["q21"]) == {20e6, 32e6}
    comparator = [c for c in fake.calls if c["law"] == "lyapunov"][0]
    assert set(comparator["params"]) == {"k1", "k2"}


def test_one_chunk_is_enough(fake, tmp_path):
    cfg = SearchConfig.model_validate({**CONFIG, "chunk_size": 1000})
    ioc, comps, _ = search.simulate_grid(_ctx(tmp_path), cfg, build_grid(cfg), 1.0)
    assert len({c["runs"] for c in fake.calls}) == 2 and len(ioc) == len(comps) == 72


# ----------------------------------------------------------------------------- scoring a grid


def _fig_claims() -> list[Claim]:
    return [
        claim("f2_fast", "fig2", select("settling_time_s", {"law": "ioc"}, "min"),
              {"op": "approx", "value": 0.36, "abs": 0.04}, unit="s"),
        claim("f2_over", "fig2", select("overshoot_pct", {"law": "ioc", "q21": {"gt": 3e7}},
                                        "min"), {"op": "gt", "value": 1.0}),
        claim("f3_ioc", "fig3", select("settling_time_s", {"law": "ioc"}),
              {"op": "approx", "value": 0.37, "rel": 0.1}, unit="s"),
        claim("f3_lyap", "fig3", select("settling_time_s", {"law": "lyapunov"}),
              {"op": "approx", "value": 0.5, "abs": 0.05}, unit="s"),
        claim("f3_pair", "fig3", {"pair": {"left": {"column": "x1", "where": {"law": "lyapunov"}},
                                           "right": {"column": "x1", "where": {"law": "idapbc"}}}},
              {"op": "le", "value": 0.01}, kind="trajectories"),
        claim("f3_gone", "fig3", select("peak_abs_u", {"law": "ioc"}),
              {"op": "ge", "value": 0.0}),
    ]  # fmt: skip


def world(cfg: SearchConfig, X, U, b, a, fv, sv, Q, B, fall: float | None = None,
          q_scale: float = 1.0) -> dict:
    """Each claim of :func:`_fig_claims` at setups given elementwise (x1(0), U, b, a, f
    variant, scaling, Fig. 3 q21, band index), from the closed forms; ``fall``: the fall
    rule (deg; default the config's); ``q_scale``: the IOC's q21 run at ``q_scale`` times
    its label."""
    fall = cfg.fall_limit_deg if fall is None else fall
    X, U, b, a, fv, sv, Q, B = np.broadcast_arrays(X, U, b, a, fv, sv, Q, B)
    B = np.array([band_ms(Band(x.kind, x.value)) for x in cfg.bands])[B]

    def ioc_ms(q21):
        q21 = q21 * q_scale
        return np.where(fv == "paper", settle_ms("ioc", X, U * b, b, q21, "paper", B, a),
                        settle_ms("ioc", X, U * b, b, q21, "appendix", B, a))  # fmt: skip

    lyap_ms = np.where(sv == "printed", settle_ms("lyapunov", X, U * b, b, 0, "printed", B, a),
                       settle_ms("lyapunov", X, U * b, b, 0, "ref8", B, a))  # fmt: skip
    fast = np.minimum(ioc_ms(20e6), ioc_ms(32e6))
    fallen = falls("ioc", X, fall)
    k = np.arange(cfg.n_samples)
    gap = {s: np.abs(np.exp(-decay("lyapunov", s) * k) - np.exp(-decay("idapbc", s) * k)).max()
           for s in ("printed", "ref8")}  # fmt: skip
    pair_value = np.where(sv == "printed", gap["printed"], gap["ref8"])
    return {
        "f2_fast": (np.abs(fast - 360) <= 40) & ~fallen,
        "f2_over": (32.0 * q_scale - 30.0 > 1.0) & ~fallen,
        "f3_ioc": (np.abs(ioc_ms(Q) - 370) <= 37) & ~fallen,
        "f3_lyap": (np.abs(lyap_ms - 500) <= 50) & ~falls("lyapunov", X, fall),
        "f3_pair": (pair_value <= 0.01) & ~falls("lyapunov", X, fall) & ~falls("idapbc", X, fall),
        "_fits": np.stack([np.minimum(np.abs(fast - 360) / 40, 10),
                           np.minimum(np.abs(ioc_ms(Q) - 370) / 37, 10),
                           np.minimum(np.abs(lyap_ms - 500) / 50, 10)]),  # fmt: skip
        "_fast_ms": fast,
        "_values": {"f3_ioc": ioc_ms(Q) * TS, "f3_lyap": lyap_ms * TS, "f3_pair": pair_value},
    }


def _expected(cfg: SearchConfig, grid: Grid) -> dict:
    """Each claim's pass flags at every grid point, from the closed forms."""
    X, U, F, S, Q, B = np.meshgrid(grid.x1_0_deg, grid.u_bound, np.arange(len(grid.f_variant)),
                                   np.arange(len(grid.scaling)), grid.q21,
                                   np.arange(len(grid.bands)), indexing="ij")  # fmt: skip
    return world(cfg, X, U, cfg.plant.b, cfg.plant.a, np.array(grid.f_variant)[F],
                 np.array(grid.scaling)[S], Q, B)  # fmt: skip


def test_every_point_is_scored_as_the_closed_forms_say(fake, tmp_path):
    cfg = SearchConfig.model_validate(CONFIG)
    grid = build_grid(cfg)
    scored = search.score_points(cfg, grid, _fig_claims(), _ctx(tmp_path))
    want = _expected(cfg, grid)
    assert list(scored.flags) == ["f2_fast", "f2_over", "f3_ioc", "f3_lyap", "f3_pair"]
    assert list(scored.skipped) == ["f3_gone"] and "peak_abs_u" in scored.skipped["f3_gone"]
    for cid, flags in scored.flags.items():
        assert np.array_equal(np.broadcast_to(flags, grid.shape), want[cid]), cid
        assert flags.any() and not flags.all(), cid  # each claim splits the grid
    total = sum(np.broadcast_to(want[c], grid.shape).astype(int) for c in scored.flags)
    assert np.array_equal(scored.score_claims, total)
    assert list(scored.fits) == ["f2_fast", "f3_ioc", "f3_lyap"]  # the approx claims
    assert np.allclose(scored.fit, want["_fits"].mean(axis=0))
    assert np.allclose(scored.values["f3_ioc"][0, 0, 0, 0, :, 0],
                       settle_ms("ioc", 5.0, 10.8, cfg.plant.b, grid.q21, "paper",
                                 band_ms(grid.bands[0])) * TS)
    assert set(scored.comparators["law"]) == {"lyapunov", "idapbc"}


def test_the_fit_is_the_mean_over_the_approx_claims(fake, tmp_path):
    cfg = SearchConfig.model_validate(CONFIG)
    grid = build_grid(cfg)
    claims = _fig_claims()
    one = search.score_points(cfg, grid, [claims[2], claims[1]], _ctx(tmp_path))
    assert np.allclose(one.fit, _expected(cfg, grid)["_fits"][1])
    none = search.score_points(cfg, grid, [claims[1]], _ctx(tmp_path))
    assert np.array_equal(np.broadcast_to(none.fit, grid.shape), np.zeros(grid.shape))


# ----------------------------------------------------------------------------- the whole search


def _run(tmp_path: Path, config: dict, claims: list[Claim], bars=None):
    """The analysis's ``run`` on the made-up simulator; its claims file written beside it."""
    (tmp_path / "claims.yaml").write_text(yaml.safe_dump(
        {"claims": [c.model_dump(mode="json", exclude_unset=True) for c in claims]}))
    cfg = SearchConfig.model_validate(config)
    kwargs = {} if bars is None else {"progress": bars}
    return cfg, search.run(cfg, AnalysisContext(results_root=tmp_path,
                                                spec_path=tmp_path / "search.yaml", **kwargs))


@pytest.fixture(scope="module")
def whole(tmp_path_factory):
    from tests.progress_helpers import RecordingBars

    bars = RecordingBars()
    with pytest.MonkeyPatch.context() as mp:
        sim = FakeSim()
        mp.setattr(search, "simulate", sim)
        config = {**CONFIG, "claims": None, "observables": [["f2_fast", "f3_ioc"]]}
        cfg, out = _run(tmp_path_factory.mktemp("whole"), config, _fig_claims(), bars)
    return SimpleNamespace(cfg=cfg, out=out, bars=bars, sim=sim, grid=build_grid(cfg))


def _joint_score(cfg: SearchConfig, grid: Grid) -> tuple[np.ndarray, np.ndarray]:
    want = _expected(cfg, grid)
    score = ((want["f2_fast"] & want["f3_ioc"]).astype(int) + want["f2_over"]
             + want["f3_lyap"] + want["f3_pair"])  # fmt: skip
    return score, want["_fits"].mean(axis=0)


def test_the_ranked_table_is_score_then_fit_then_grid_order(whole):
    cfg, grid, table = whole.cfg, whole.grid, whole.out.tables["ranked"]
    score, fit = _joint_score(cfg, grid)
    order = sorted(range(score.size), key=lambda i: (-score.ravel()[i], fit.ravel()[i], i))
    top = order[: cfg.top]
    assert list(table.columns[:2]) == ["rank", "setup_x1_0_deg"]
    assert table["rank"].tolist() == list(range(1, cfg.top + 1))
    assert table["score"].tolist() == score.ravel()[top].tolist()
    assert np.allclose(table["fit"], fit.ravel()[top])
    idx = np.unravel_index(top, grid.shape)
    assert table["setup_x1_0_deg"].tolist() == grid.x1_0_deg[idx[0]].tolist()
    assert table["setup_u_bound"].tolist() == grid.u_bound[idx[1]].tolist()
    assert (table["n_observables"] == 4).all() and (table["n_claims"] == 5).all()
    want = _expected(cfg, grid)
    for cid in ("f2_fast", "f2_over", "f3_ioc", "f3_lyap", "f3_pair"):
        assert table[f"pass_{cid}"].tolist() == want[cid].ravel()[top].tolist()
    claims_total = sum(want[c].astype(int) for c in ("f2_fast", "f2_over", "f3_ioc", "f3_lyap",
                                                      "f3_pair"))  # fmt: skip
    assert table["score_claims"].tolist() == claims_total.ravel()[top].tolist()


def test_the_map_is_the_best_over_the_other_axes(whole):
    grid, cfg, map_table = whole.grid, whole.cfg, whole.out.tables["map"]
    score, _ = _joint_score(cfg, grid)
    want = _expected(cfg, grid)
    assert map_table["best_score"].tolist() == score.max(axis=(2, 3, 4, 5)).ravel().tolist()
    assert len(set(map_table["best_score"])) > 1
    for cid in ("f3_lyap", "f3_pair", "f2_fast"):
        assert map_table[f"any_{cid}"].tolist() == want[cid].any(axis=(2, 3, 4, 5)).ravel().tolist()
    assert not map_table["any_f3_lyap"].all() or not map_table["any_f3_pair"].all()
    assert map_table["x1_0_deg"].tolist() == np.repeat(grid.x1_0_deg, 3).tolist()


def test_the_summary_counts_and_names(whole):
    cfg, grid, s = whole.cfg, whole.grid, whole.out.summary
    score, fit = _joint_score(cfg, grid)
    best = int(whole.out.tables["ranked"].index[0])
    ranked = whole.out.tables["ranked"].iloc[best]
    assert s["grid_shape"] == {"x1_0": 3, "u_bound": 3, "f_variant": 2, "scaling": 2,
                               "fig3_q21": 2, "band": 2}  # fmt: skip
    n_runs = sum(c["runs"] for c in whole.sim.calls if c["output"] == "metrics")
    assert s["n_runs_simulated"] == n_runs and s["n_simulations_with_bands"] == 2 * n_runs
    assert s["best_score"] == score.max() == ranked["score"]
    assert s["n_points_with_best_score"] == int((score == score.max()).sum())
    assert s["best_fit"] == pytest.approx(ranked["fit"])
    assert s["rank1_setup"]["setup_x1_0_deg"] == ranked["setup_x1_0_deg"]
    assert s["rank1_setup"]["setup_fig3_q21"] == ranked["setup_fig3_q21"]
    assert s["rank1_setup"]["setup_band_kind"] == ranked["setup_band_kind"]
    assert s["claims"] == ["f2_fast", "f2_over", "f3_ioc", "f3_lyap", "f3_pair"]
    assert list(s["claims_not_scored"]) == ["f3_gone"]
    assert list(s["per_claim"]) == s["claims"]
    want = _expected(cfg, grid)
    for cid, d in s["per_claim"].items():
        assert d["points_reproducing"] == int(want[cid].sum())
        assert d["fraction_reproducing"] == pytest.approx(want[cid].mean())
        assert d["reproduced_by_rank1"] == bool(ranked[f"pass_{cid}"])
    assert s["claims_never_reproduced"] == []
    assert s["statement"].startswith("Every scored claim is reproduced")
    printed = s["as_printed_point"]
    assert (printed["setup_x1_0_deg"], printed["setup_u_bound"]) == (7.0, 10.0)
    assert printed["setup_f_variant"] == "paper" and printed["setup_scaling"] == "printed"
    assert printed["score"] == score[2, 0, 0, 0, 1, 0]
    assert s["n_observables"] == 4 and s["n_claims"] == 5
    json.dumps(s)  # plain scalars only


def test_the_search_says_which_claims_no_point_reproduces(fake, tmp_path):
    claims = _fig_claims()[:2] + [claim("never", "fig3", select("settling_time_s", {"law": "ioc"}),
                                        {"op": "lt", "value": 0.0}, unit="s")]  # fmt: skip
    _, out = _run(tmp_path, {**CONFIG, "top": 3}, claims)
    s = out.summary
    assert s["claims_never_reproduced"] == ["never"]
    assert s["statement"] == "No grid point of the search reproduces: never"
    assert s["per_claim"]["never"]["points_reproducing"] == 0


def test_the_search_reports_one_step_without_stages(whole):
    bar = whole.bars.only()
    assert (bar.total, bar.steps, bar.closed) == (1, [1], True)
    assert set(whole.out.tables) == {"ranked", "map", "ties"}
    assert set(whole.out.documents) == {"region"}
    assert whole.out.documents["region"]["observables"] == 4


def test_the_map_figure_marks_the_printed_and_the_rank_1_points(whole):
    fig = whole.out.figures["search_map"]
    ax = fig.axes[0]
    grid = whole.grid
    assert ax.get_xlim() == (-0.5, len(grid.u_bound) - 0.5)
    assert ax.get_ylim() == (grid.x1_0_deg.min(), grid.x1_0_deg.max())
    image = ax.images[0]
    assert image.get_clim() == (0, 4)
    labels = [line.get_label() for line in ax.lines]
    ranked = whole.out.tables["ranked"].iloc[0]
    u = search.labels_u(ranked["setup_u_bound"])
    assert f"rank 1 ({ranked['setup_x1_0_deg']:g} deg, U = {u})" in labels
    assert "as printed (7 deg, U = 10)" in labels
    star = next(line for line in ax.lines if line.get_label().startswith("rank 1"))
    assert star.get_xdata()[0] == list(grid.u_bound).index(ranked["setup_u_bound"])
    assert star.get_ydata()[0] == ranked["setup_x1_0_deg"]
    assert [t.get_text() for t in ax.get_xticklabels()] == ["10", "20", "none"]


def _map(x1: list[float], n_u: int):
    grid = Grid(np.array(x1), np.append(np.arange(1.0, n_u), math.inf), ("paper",), ("printed",),
                np.array([32e6]), (Band("relative", 0.02),))  # fmt: skip
    best = np.zeros((len(x1), n_u))
    from rwp.model import Plant

    return search._map_figure(grid, best, 3, Plant(), 0, 1).axes[0]


def test_the_map_figures_cells_and_ticks():
    one = _map([40.0], 4)
    assert one.get_ylim() == (39.5, 40.5) and one.get_xlim() == (-0.5, 3.5)
    ticks = [t.get_text() for t in _map([10.0, 20.0], 20).get_xticklabels()]
    assert ticks == [f"{u:g}" for u in range(1, 20, 2)]  # every second of 20 bounds
    assert [t.get_text() for t in _map([10.0, 20.0], 9).get_xticklabels()] == [
        *[f"{u:g}" for u in range(1, 9)], "none"]  # fmt: skip
