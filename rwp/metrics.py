"""Per-run response metrics over batches of sampled signals.

All functions take arrays of shape ``(runs, N)`` (sample ``k`` at time ``k Ts``, ``k = 0`` at
``t = 0``) and return arrays of shape ``(runs,)``. NaN samples (after a divergence, see
``rwp.sim.simulate``) are treated explicitly: a run with NaN samples never counts as settled.

Outcome of a run (column ``outcome`` of :func:`summarise`, :data:`OUTCOMES`), in this
order of precedence:

- ``diverged``: the state left the divergence threshold (NaN samples after it);
- ``fell``: ``|x1|`` passed :func:`fell`'s limit (the bar passed horizontal) at some sample;
- ``settled``: x1 entered the settling band and stayed in it to the last sample;
- ``not settled within N``: none of the above within the run's ``N`` samples. This is not
  "unstable": a longer run may settle.

``settled`` and ``fell`` are exclusive: a run that fell never counts as settled (its
settling times are ``inf``, like every run that did not settle). "Did not settle" is the
explicit value ``inf``. Metrics that are not defined for a run are NaN, never a number
that looks measured: ``overshoot_pct`` of a run that fell or diverged is NaN (an excursion
past zero of a falling bar is not an overshoot). NaN is written as an empty field in
``metrics.csv``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

#: Settling band kinds: ``relative`` to |x1(0)| (default 2 %) or ``absolute`` in rad.
BAND_KINDS = ("relative", "absolute")
DID_NOT_SETTLE = np.inf
#: A metric that is not defined for a run (e.g. the overshoot of a run that fell).
NOT_DEFINED = np.nan
#: Run outcomes of the ``outcome`` column, in order of precedence (see the module docs).
OUTCOMES = ("diverged", "fell", "settled", "not settled within N")

#: The columns :func:`summarise` returns, in its order (the metric columns of metrics.csv).
SUMMARY_COLUMNS = (
    "settling_time_s",
    "settling_samples",
    "settled",
    "overshoot_pct",
    "x2_settling_time_s",
    "peak_abs_u",
    "frac_at_bound",
    "u_sign_changes_per_s",
    "ise_x1",
    "iae_x1",
    "final_abs_x1",
    "final_wheel_speed",
    "peak_abs_wheel_speed",
    "fell",
    "diverged",
    "outcome",
)


#: The paper gives the input u no unit (Eq. (2) uses it only through ``b u``, rad/s^2, and
#: ``c u``): every quantity in u is stated "in the unit of u".
U_UNIT = "unit of u (the paper gives none)"

#: Unit of each column of :data:`SUMMARY_COLUMNS` ("1": a pure number; "-": a flag or a
#: label). The wheel speed is ``theta'`` of Eq. (1) in rad/s.
METRIC_UNITS: dict[str, str] = {
    "settling_time_s": "s",
    "settling_samples": "samples",
    "settled": "-",
    "overshoot_pct": "% of |x1(0)|",
    "x2_settling_time_s": "s",
    "peak_abs_u": U_UNIT,
    "frac_at_bound": "1 (fraction of samples)",
    "u_sign_changes_per_s": "1/s",
    "ise_x1": "rad^2 s",
    "iae_x1": "rad s",
    "final_abs_x1": "rad",
    "final_wheel_speed": "rad/s",
    "peak_abs_wheel_speed": "rad/s",
    "fell": "-",
    "diverged": "-",
    "outcome": "-",
}


@dataclass(frozen=True)
class Band:
    """A settling band: ``relative`` (fraction of the reference magnitude) or ``absolute``."""

    kind: str = "relative"
    value: float = 0.02

    def __post_init__(self) -> None:
        if self.kind not in BAND_KINDS:
            raise ValueError(f"band kind must be one of {BAND_KINDS}, got {self.kind!r}")
        if not (np.isfinite(self.value) and self.value > 0):
            raise ValueError(f"band value must be positive and finite, got {self.value!r}")

    def width(self, reference: NDArray) -> NDArray:
        """Half-width of the band per run, given the reference magnitude per run."""
        if self.kind == "relative":
            return self.value * np.abs(reference)
        return np.full(np.shape(reference), float(self.value))


def settling_index(signal: ArrayLike, width: ArrayLike) -> NDArray:
    """Earliest sample after which ``|signal| <= width`` for the rest of the run.

    Returns an integer index per run, or ``-1`` where the signal is outside the band at the
    last sample or contains NaN (did not settle). Written here because python-control's
    ``step_info`` measures settling relative to a final value reached from a step, not a
    response regulated to zero from an initial condition.
    """
    s = np.asarray(signal, dtype=float)
    w = np.asarray(width, dtype=float)[:, None]
    outside = ~(np.abs(s) <= w)  # NaN counts as outside
    n = s.shape[1]
    any_out = outside.any(axis=1)
    last_out = n - 1 - np.argmax(outside[:, ::-1], axis=1)
    idx = np.where(any_out, last_out + 1, 0)
    return np.where(idx >= n, -1, idx)


def settling_time(
    signal: ArrayLike, Ts: ArrayLike, band: Band = Band(), reference: ArrayLike | None = None
) -> NDArray:
    """Settling time in seconds: ``Ts`` times :func:`settling_index`; ``inf`` if never.

    Parameters
    ----------
    signal : array_like, shape (runs, N)
    Ts : array_like, shape (runs,) or scalar
    band : Band
        Default: 2 % of ``|reference|``.
    reference : array_like, shape (runs,), optional
        Magnitude the relative band refers to; default ``|signal[:, 0]|`` (``|x1(0)|``).
    """
    s = np.asarray(signal, dtype=float)
    ref = np.abs(s[:, 0]) if reference is None else np.abs(np.asarray(reference, dtype=float))
    idx = settling_index(s, band.width(ref))
    Ts = np.broadcast_to(np.asarray(Ts, dtype=float), idx.shape)
    return np.where(idx >= 0, idx * Ts, DID_NOT_SETTLE)


def overshoot_pct(x1: ArrayLike) -> NDArray:
    """Largest excursion past zero on the side opposite to ``x1(0)``, in % of ``|x1(0)|``.

    ``100 * max_k max(0, -sign(x1(0)) x1[k]) / |x1(0)|``; 0 for a monotone approach, and 0
    when ``x1(0) = 0``. NaN samples are ignored.
    """
    x = np.asarray(x1, dtype=float)
    x0 = x[:, 0]
    sgn = np.sign(x0)
    with np.errstate(invalid="ignore"):
        past = np.nanmax(np.where(np.isnan(x), 0.0, -sgn[:, None] * x), axis=1)
    past = np.maximum(past, 0.0)
    scale = np.abs(x0)
    return np.where(scale > 0, 100.0 * past / np.where(scale > 0, scale, 1.0), 0.0)


def peak_abs(signal: ArrayLike) -> NDArray:
    """``max_k |signal[k]|`` over finite samples (0 for a run with none)."""
    s = np.abs(np.asarray(signal, dtype=float))
    return np.max(np.where(np.isfinite(s), s, 0.0), axis=1)


def fraction_at_bound(u: ArrayLike, bound: ArrayLike, rtol: float = 1e-9) -> NDArray:
    """Fraction of finite samples with ``|u| >= bound (1 - rtol)``; 0 where unbounded."""
    a = np.abs(np.asarray(u, dtype=float))
    U = np.asarray(bound, dtype=float)[:, None]
    finite = np.isfinite(a)
    at = finite & np.isfinite(U) & (a >= U * (1 - rtol))
    count = np.maximum(finite.sum(axis=1), 1)
    return at.sum(axis=1) / count


def sign_changes_per_s(u: ArrayLike, Ts: ArrayLike) -> NDArray:
    """Sign changes of ``u`` per second: how often the input switches between ``u > 0`` and
    ``u < 0`` (samples with ``u = 0`` or NaN are skipped, so ``+, 0, -`` is one change),
    divided by the duration ``Ts`` times the number of finite samples (0 for a run with
    none). A relay that switches sign every sample gives about ``1/Ts``; a smooth
    approach, a few.
    """
    a = np.asarray(u, dtype=float)
    sgn = np.where(np.isfinite(a), np.sign(a), 0.0)
    runs, n = sgn.shape
    # forward-fill the last nonzero sign along each run
    last = np.maximum.accumulate(np.where(sgn != 0, np.arange(n), 0), axis=1)
    held = sgn[np.arange(runs)[:, None], last]
    changes = np.sum((held[:, 1:] != held[:, :-1]) & (held[:, :-1] != 0), axis=1)
    duration = np.isfinite(a).sum(axis=1) * np.broadcast_to(np.asarray(Ts, float), (runs,))
    return np.where(duration > 0, changes / np.where(duration > 0, duration, 1.0), 0.0)


def ise(signal: ArrayLike, Ts: ArrayLike) -> NDArray:
    """Integral of squared signal, rectangle rule ``Ts sum_k s[k]^2`` (``inf`` on NaN)."""
    s = np.asarray(signal, dtype=float)
    total = np.sum(s * s, axis=1) * np.asarray(Ts, dtype=float)
    return np.where(np.isnan(total), np.inf, total)


def iae(signal: ArrayLike, Ts: ArrayLike) -> NDArray:
    """Integral of absolute signal, rectangle rule ``Ts sum_k |s[k]|`` (``inf`` on NaN)."""
    s = np.asarray(signal, dtype=float)
    total = np.sum(np.abs(s), axis=1) * np.asarray(Ts, dtype=float)
    return np.where(np.isnan(total), np.inf, total)


def final_abs(signal: ArrayLike) -> NDArray:
    """``|signal[N-1]|``; ``inf`` where the last sample is not finite (diverged)."""
    last = np.abs(np.asarray(signal, dtype=float)[:, -1])
    return np.where(np.isfinite(last), last, np.inf)


def fell(x1: ArrayLike, limit: float = np.pi / 2) -> NDArray:
    """True where ``|x1| > limit`` (default pi/2: the bar passed horizontal) at any sample,
    or where the run diverged (NaN samples)."""
    x = np.asarray(x1, dtype=float)
    return np.any(~(np.abs(x) <= limit), axis=1)


def run_outcome(settled: ArrayLike, fell_: ArrayLike, diverged: ArrayLike) -> NDArray:
    """The ``outcome`` column: one of :data:`OUTCOMES` per run, by precedence."""
    d = np.asarray(diverged, dtype=bool)
    f = np.asarray(fell_, dtype=bool)
    s = np.asarray(settled, dtype=bool)
    return np.select([d, f, s], list(OUTCOMES[:3]), default=OUTCOMES[3]).astype(object)


def apply_outcome(columns: dict[str, NDArray]) -> dict[str, NDArray]:
    """Outcome semantics on a dict of :func:`summarise` columns, in place and returned.

    Where a run fell or diverged: ``settled`` False, settling times ``inf`` and
    ``settling_samples`` -1 (it did not settle), ``overshoot_pct`` :data:`NOT_DEFINED`;
    then the ``outcome`` column (:func:`run_outcome`). Shared by :func:`summarise` and the
    streaming metrics of ``rwp.sim.simulate(output="metrics")`` so that both mean the same.
    """
    gone = np.asarray(columns["fell"], dtype=bool) | np.asarray(columns["diverged"], dtype=bool)
    for key in ("settling_time_s", "x2_settling_time_s"):
        if key in columns:
            columns[key] = np.where(gone, DID_NOT_SETTLE, columns[key])
    columns["settling_samples"] = np.where(gone, -1, columns["settling_samples"]).astype(int)
    columns["settled"] = np.asarray(columns["settled"], dtype=bool) & ~gone
    columns["overshoot_pct"] = np.where(gone, NOT_DEFINED, columns["overshoot_pct"])
    columns["outcome"] = run_outcome(columns["settled"], columns["fell"], columns["diverged"])
    return columns


def summarise(
    traj, band: Band = Band(), x2_band: Band = Band(), fall_limit: float = np.pi / 2
) -> dict[str, NDArray]:
    """All per-run metrics of a :class:`rwp.sim.batch.Trajectories`, as columns.

    ``settling_time_s`` uses ``band`` on x1 relative to ``|x1(0)|``; ``x2_settling_time_s``
    uses ``x2_band`` on x2 relative to ``max_k |x2[k]|``. Runs that fell or diverged get
    the outcome semantics of :func:`apply_outcome` (module docs); ``fall_limit``: the
    fall rule's |x1| (rad; default pi/2, :func:`fell`).
    """
    Ts = traj.Ts
    st = settling_time(traj.x1, Ts, band)
    st2 = settling_time(traj.x2, Ts, x2_band, reference=peak_abs(traj.x2))
    columns = {
        "settling_time_s": st,
        "settling_samples": np.where(np.isfinite(st), np.rint(st / Ts), -1).astype(int),
        "settled": np.isfinite(st),
        "overshoot_pct": overshoot_pct(traj.x1),
        "x2_settling_time_s": st2,
        "peak_abs_u": peak_abs(traj.u),
        "frac_at_bound": fraction_at_bound(traj.u, traj.u_bound),
        "u_sign_changes_per_s": sign_changes_per_s(traj.u, Ts),
        "ise_x1": ise(traj.x1, Ts),
        "iae_x1": iae(traj.x1, Ts),
        "final_abs_x1": final_abs(traj.x1),
        "final_wheel_speed": np.where(
            np.isfinite(traj.wheel_speed[:, -1]), traj.wheel_speed[:, -1], np.inf
        ),
        "peak_abs_wheel_speed": peak_abs(traj.wheel_speed),
        "fell": fell(traj.x1, fall_limit),
        "diverged": traj.diverged.copy(),
    }
    return apply_outcome(columns)
