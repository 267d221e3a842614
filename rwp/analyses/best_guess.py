"""A stated best guess of what the authors ran, found after the fact (best_guess.json).

Every number is computed from the search's tie set (the points at the best score of all
stages, :mod:`rwp.analyses.identifiability`) and from runs of its best point:

- ``q21``: the Fig. 3 q21 of the tie set, against the appendix's 32e6 (Appendix 1, line 9);
- ``comparator_relay``: how often the comparators eqs. (34)-(35) switch sign under the
  printed 1/(Ts b), against the sampling rate 1/Ts;
- ``b_times_U``: the identified b U, with two readings (a larger bound at the printed b,
  or a larger b at the printed |u| <= 10), each with its peak wheel speed
  (``w' = w + Ts c u``, eq. (1)) and its peak |u| against the printed bound. These are
  evidence for one reading over the other, stated as such; they never break a tie;
- ``x1_0_deg``: the identified interval of x1(0).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pandas as pd

from rwp import paper
from rwp.analyses.search_region import json_scalar
from rwp.metrics import Band
from rwp.sim import simulate

RPM_PER_RAD_S = 60.0 / (2.0 * math.pi)
#: The bound on |u| that Section 4 prints (after ref. [5]).
PRINTED_BOUND = 10.0
#: Appendix 1, line 9: Q(2, 1).
APPENDIX_Q21 = paper.APPENDIX_Q[1][0]
NOTE = ("Found after the fact by the reconstruction search, not what the authors ran; "
        "plausibility is evidence, never a tie-break.")  # fmt: skip


def _interval(ident: pd.DataFrame, parameter: str) -> tuple[float | None, float | None]:
    row = ident[ident["parameter"] == parameter]
    if row.empty:
        return None, None
    lo, hi = float(row["lo"].iloc[0]), float(row["hi"].iloc[0])
    return lo, (hi if math.isfinite(hi) else None)


def runs_of(cfg, point: pd.Series, b: float, U: float) -> list[dict[str, Any]]:
    """Peak |u| and peak wheel speed of every run of one setup at plant b and bound U: the
    IOC at each Fig. 2 q21 and the Fig. 3 q21, and both comparators."""
    plant = {**cfg.plant.model_dump(), "a": float(point["a"]), "b": b}
    x0 = np.array([[math.radians(float(point["x1_0_deg"])), 0.0]])
    runs = [("ioc", {"q21": q, "q22": cfg.q22}, {"f_variant": point["f_variant"]})
            for q in sorted({*cfg.q21, float(point["q21"])})]  # fmt: skip
    runs += [(law, dict(params), {"scaling": point["scaling"]})
             for law, params in (("lyapunov", cfg.lyapunov), ("idapbc", cfg.idapbc))]  # fmt: skip
    out = []
    for law, params, options in runs:
        m = simulate(law, x0, cfg.n_samples, output="metrics", params=params, options=options,
                     plant=plant, u_bound=U, bands=(Band(),), x2_band=Band())[0]  # fmt: skip
        out.append({"law": law, "q21": params.get("q21"),
                    "peak_abs_u": float(m["peak_abs_u"][0]),
                    "peak_abs_wheel_speed_rpm": float(m["peak_abs_wheel_speed"][0])
                    * RPM_PER_RAD_S,
                    "u_sign_changes_per_s": float(m["u_sign_changes_per_s"][0]),
                    "frac_at_bound": float(m["frac_at_bound"][0])})  # fmt: skip
    return out


def reading(cfg, point: pd.Series, name: str, statement: str, b: float, U: float):
    """One reading of the identified b U with its physical plausibility."""
    runs = runs_of(cfg, point, b, U)
    u_peak = max(r["peak_abs_u"] for r in runs)
    return {
        "name": name,
        "statement": statement,
        "b": b,
        "u_bound": U,
        "peak_wheel_speed_rpm": max(r["peak_abs_wheel_speed_rpm"] for r in runs),
        "u_peak": u_peak,
        "u_over_printed_bound": u_peak / PRINTED_BOUND,
    }


def relay_rates(cfg, ties: pd.DataFrame) -> pd.DataFrame:
    """Sign changes per second and time at the bound of both comparators (printed scaling)
    at every distinct (x1(0), U, a, b) of the tie set (one batch per law)."""
    pts = ties.drop_duplicates(["x1_0_deg", "U", "a", "b"])
    x0 = np.stack([np.radians(pts["x1_0_deg"].to_numpy(float)), np.zeros(len(pts))], axis=1)
    plant = {**cfg.plant.model_dump(), "a": pts["a"].to_numpy(float),
             "b": pts["b"].to_numpy(float)}  # fmt: skip
    rows = []
    for law, params in (("lyapunov", cfg.lyapunov), ("idapbc", cfg.idapbc)):
        m = simulate(law, x0, cfg.n_samples, output="metrics", params=dict(params),
                     options={"scaling": "printed"}, plant=plant,
                     u_bound=pts["U"].to_numpy(float), bands=(Band(),),
                     x2_band=Band())[0]  # fmt: skip
        rows.append(pd.DataFrame({"law": law, "rate": m["u_sign_changes_per_s"],
                                  "frac_at_bound": m["frac_at_bound"]}))  # fmt: skip
    return pd.concat(rows, ignore_index=True)


def a_point(cfg, free: dict[str, pd.DataFrame], at_a0: dict[str, pd.DataFrame]) -> dict:
    """The printed a against a free a: which scores more, stated, not adopted silently."""
    a0 = cfg.plant.a
    top, top0 = int(free["ties"]["score"].iloc[0]), int(at_a0["ties"]["score"].iloc[0])
    lo, hi = _interval(free["intervals"], "a")
    if top > top0:
        statement = (
            f"a as printed, {a0:g}: this guess keeps it, although a free a of {lo:g}"
            f" to {hi:g} reproduces {top - top0} more of the observables."
        )
    else:
        statement = f"a as printed, {a0:g}: a free a does not reproduce more."
    return {
        "name": "a", "statement": statement, "value": a0, "lo": lo, "hi": hi,
        "unit": "(rad/s)^2",
        "evidence": (f"The best score is {top} of the observables with a free "
                     f"({lo:g} to {hi:g}) and {top0} at the printed a; Section 4 prints a "
                     "as reported in ref. [8]."),
    }  # fmt: skip


def best_guess(
    cfg, ident: pd.DataFrame, ties: pd.DataFrame, free: dict[str, pd.DataFrame] | None = None,
    at_a0: dict[str, pd.DataFrame] | None = None,
) -> dict[str, Any]:  # fmt: skip
    """best_guess.json from the identified intervals and the tie set (best fit first) at the
    printed a; ``free`` and ``at_a0`` (the identified sets with a free and at the printed a)
    add the statement on a."""
    best = ties.iloc[0]
    points = []
    qs = sorted(float(q) for q in ties["q21"].unique())
    q_best = float(best["q21"])
    share = float((ties["q21"] == q_best).mean())
    appendix_in = APPENDIX_Q21 in qs
    points.append({
        "name": "q21",
        "statement": (f"Fig. 3 used q21 = {q_best:.3g}"
                      + (f"; the appendix's {APPENDIX_Q21:.3g} ties as well." if appendix_in
                         else f", not the appendix's {APPENDIX_Q21:.3g}.")),
        "value": q_best, "lo": qs[0], "hi": qs[-1], "unit": "s/rad^2",
        "evidence": (f"{share:.0%} of the {len(ties)} tied setups have q21 = {q_best:.3g}; "
                     f"the tie set holds q21 in {', '.join(f'{q:.3g}' for q in qs)}."),
    })  # fmt: skip
    rates = relay_rates(cfg, ties)
    if not rates.empty:
        fs = 1.0 / cfg.plant.Ts
        printed = best.copy()
        printed["scaling"] = "printed"
        at_best = runs_of(cfg, printed, float(best["b"]), float(best["U"]))[-2:]
        value = float(np.mean([r["u_sign_changes_per_s"] for r in at_best]))
        points.append({
            "name": "comparator_relay",
            "statement": (f"Under the printed 1/(Ts b) the comparators act as relays at the "
                          f"bound, switching about {value:.0f} times per second at a sampling "
                          f"rate of {fs:.0f} per second."),
            "value": value, "lo": float(rates["rate"].min()), "hi": float(rates["rate"].max()),
            "unit": "sign changes per second",
            "evidence": (f"Over the tie set the comparators switch sign {rates['rate'].min():.0f}"
                         f" to {rates['rate'].max():.0f} times per second and sit at the bound "
                         f"on {rates['frac_at_bound'].min():.0%} to "
                         f"{rates['frac_at_bound'].max():.0%} of the samples."),
        })  # fmt: skip
    lo, hi = _interval(ident, "b_times_U")
    bu = float(best["b_times_U"])
    b0 = cfg.plant.b
    if math.isfinite(bu):
        readings = [
            reading(cfg, best, "larger_bound",
                    f"The printed b = {b0:g} with |u| <= {bu / b0:.3g}.", b0, bu / b0),
            reading(cfg, best, "larger_b",
                    f"b = {bu / PRINTED_BOUND:.3g} with the printed |u| <= {PRINTED_BOUND:g}.",
                    bu / PRINTED_BOUND, PRINTED_BOUND),
        ]  # fmt: skip
        r0, r1 = readings
        points.append({
            "name": "b_times_U",
            "statement": (f"Only b U is identified, {lo:.3g} to "
                          + (f"{hi:.3g}" if hi is not None else "unbounded")
                          + f" rad/s^2 (best {bu:.3g}): a larger bound with the printed b, or "
                          f"a larger b with |u| <= {PRINTED_BOUND:g}."),
            "value": bu, "lo": lo, "hi": hi, "unit": "rad/s^2",
            "evidence": (f"The wheel peaks at {r0['peak_wheel_speed_rpm']:,.0f} rpm with "
                         f"|u| up to {r0['u_peak']:.3g} in the first reading, at "
                         f"{r1['peak_wheel_speed_rpm']:,.0f} rpm with |u| up to "
                         f"{r1['u_peak']:.3g} in the second (c = {cfg.plant.c:g} in both)."),
            "readings": readings,
        })  # fmt: skip
    lo, hi = _interval(ident, "x1_0_deg")
    x1 = float(best["x1_0_deg"])
    row = ident[ident["parameter"] == "x1_0_deg"]
    bound = str(row["bound"].iloc[0]) if not row.empty else "grid edge"
    points.append({
        "name": "x1_0_deg",
        "statement": (f"The coarse stages' ties span x1(0) {lo:g} to {hi:g} deg ({bound}); "
                      "identified_set.json gives the measured edges and the ridge."),
        "value": x1, "lo": lo, "hi": hi, "unit": "deg",
        "evidence": (f"{ties['x1_0_deg'].nunique()} distinct x1(0) values tie, "
                     f"{lo:g} to {hi:g} deg; the best fit is at {x1:g} deg."),
    })  # fmt: skip
    if free is not None and at_a0 is not None:
        points.append(a_point(cfg, free, at_a0))
    return {"found_after_the_fact": True, "note": NOTE,
            "points": [{k: json_scalar(v) for k, v in p.items()} for p in points]}  # fmt: skip
