"""Continuous-time reference: the plant eq. (2) and the wheel, integrated with ``solve_ivp``.

Two references are provided.

:func:`simulate_reference`
    The *same sampled controller* as :func:`rwp.sim.simulate` (registry law evaluated at
    ``x(k Ts)``, saturated, held constant over ``[k Ts, (k+1) Ts)``: a zero-order hold) acting
    on the continuous plant eq. (2), ``x1' = x2``, ``x2' = a sin(x1) - b u``, instead of the
    Euler model eq. (4). The difference between the two is the error of the Euler model.
:func:`simulate_continuous_law`
    A law evaluated continuously inside the ODE, ``u(t) = sat(law(x(t)))``, on the continuous
    plant: the comparators eqs. (34)-(35) as the continuous-time laws of ref. [8] (``scaling:
    ref8``, the ``1/b`` form, is the default for laws that have that option).

Both return :class:`rwp.sim.batch.Trajectories` sampled at ``t = k Ts`` (the same instants as
the discrete run), with the same divergence convention: a run whose state becomes non-finite
or exceeds the threshold is flagged at that sample and is NaN afterwards.

Numerics
--------
``scipy.integrate.solve_ivp`` with ``DOP853`` (explicit Runge-Kutta of order 8 with an
embedded error estimate and order-7 dense output): the plant is smooth and non-stiff over a
sample interval (time scale ``1/sqrt(a)`` ~ 0.11 s against ``Ts`` = 1 ms), where a high-order
explicit method reaches ``rtol = 1e-10`` in one or two steps per interval. Default tolerances
``rtol = 1e-10``, ``atol = 1e-12`` (on x1 in rad and x2 in rad/s).

All runs of a batch are integrated as one ODE system. scipy's error norm is the RMS over all
components, which would let one run's local error exceed the stated tolerance by up to
``sqrt(n_components)``; the tolerances passed to the solver are therefore divided by
``sqrt(n_components)``, so that every component of every run meets the stated ``rtol``,
``atol`` on each step. Time is normalised per run, ``tau = t / Ts``, so runs with different
``Ts`` share one integration over ``tau`` in ``[k, k+1]``.

Over one sample interval under the hold, the flow is computed by ``scipy.integrate.DOP853``
stepped directly (``integrator="scipy"``) or, where numba is installed (``"auto"``, the
default), by the same algorithm compiled (``rwp.sim.zoh_kernel.zoh_dop853``: scipy's tableau,
error estimate and step-size control; equal to scipy's to rounding). The per-call overhead of
the scipy solver object, about 0.1 ms per interval, was most of the reference's cost.

Under the hold the wheel equation ``theta'' = c u`` has the exact solution
``w(t) = w(k Ts) + c u_k (t - k Ts)``, which is used directly (with the continuous law it is
integrated with the other states).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.integrate import BDF, DOP853, LSODA, RK23, RK45, Radau, solve_ivp

from rwp import controllers
from rwp.jit import python
from rwp.metrics import DID_NOT_SETTLE, NOT_DEFINED, Band, fell, overshoot_pct, settling_time
from rwp.model import DIVERGENCE_THRESHOLD, saturate, wheel_step
from rwp.model import rhs as plant_rhs
from rwp.sim.batch import K_A, K_B, K_C, K_TS, K_U, K_W0, Batch, Trajectories, prepare

zoh_kernel: Any
try:  # the compiled DOP853 needs numba; without it scipy's solver is stepped
    from rwp.sim import zoh_kernel
except ImportError:  # pragma: no cover - exercised only where numba is missing
    zoh_kernel = None

DEFAULT_RTOL = 1e-10
DEFAULT_ATOL = 1e-12
DEFAULT_METHOD = "DOP853"
#: The ``solve_ivp`` methods by name (the solver classes that :func:`zoh_interval` steps).
SOLVERS = {"RK23": RK23, "RK45": RK45, "DOP853": DOP853, "Radau": Radau, "BDF": BDF,
           "LSODA": LSODA}  # fmt: skip
#: ``zoh_interval`` integrators: the compiled DOP853 where available, or scipy's.
INTEGRATORS = ("auto", "compiled", "scipy")
#: The default settling band (2 % of |x1(0)|), as in :func:`rwp.metrics.summarise`.
DEFAULT_BAND = Band()

#: ``control(idx, x1, x2) -> u`` (unsaturated) for the runs ``idx`` of a batch.
Control = Callable[[NDArray, NDArray, NDArray], NDArray]


def make_control(
    controller: str,
    n: int,
    *,
    params: Mapping[str, ArrayLike] | None = None,
    options: Mapping[str, str] | None = None,
    model: Mapping[str, NDArray],
) -> Control:
    """A registry law as ``control(idx, x1, x2) -> u`` over a subset ``idx`` of ``n`` runs.

    Parameters and options are resolved (and ``prepare`` run) exactly as in
    :func:`rwp.sim.simulate`; ``model`` holds the design ``a, b, Ts`` per run.
    """
    definition = controllers.get(controller)
    opts = definition.resolve_options(options)
    P = definition.pack(definition.resolve_params(params, n), model, opts).reshape(n, -1)
    return control_of(definition.kernel, P)


def control_of(kernel: Callable[..., Any], P: NDArray) -> Control:
    """``control(idx, x1, x2)``: the Python source of a scalar law on the runs ``idx`` of a
    batch whose constants are ``P`` ``(runs, k)``."""
    law = python(kernel)
    subset = _Subsets({"P": P}, P.shape[0])

    def control(idx: NDArray, x1: NDArray, x2: NDArray) -> NDArray:
        with np.errstate(all="ignore"):
            u = law(x1, x2, subset(idx)["P"].T)
        return np.broadcast_to(np.asarray(u, dtype=float), np.shape(x1))

    return control


class _Split:
    """The runs ``idx`` split by group: ``(mask into idx, runs)`` per group, the last split
    kept (consecutive samples ask for the same runs; see :class:`_Subsets`)."""

    def __init__(self, group: NDArray, n_groups: int) -> None:
        self._group = group
        self._n_groups = n_groups
        self._idx: NDArray | None = None
        self._parts: list[tuple[NDArray, NDArray]] = []

    def __call__(self, idx: NDArray) -> list[tuple[NDArray, NDArray]]:
        if self._idx is None or not np.array_equal(idx, self._idx):
            g = self._group[idx]
            self._parts = [(g == i, idx[g == i]) for i in range(self._n_groups)]
            self._idx = idx.copy()
        return self._parts


class _Subsets:
    """Per-run arrays restricted to the runs ``idx``, the last restriction kept.

    The runs alive change only when one diverges or ends, so consecutive samples ask for the
    same ``idx``; re-indexing every array on every call was most of a law's cost.
    """

    def __init__(self, arrays: Mapping[str, ArrayLike], n: int) -> None:
        self._arrays = {key: np.asarray(val) for key, val in arrays.items()}
        self._n = n
        self._idx: NDArray | None = None
        self._sub: dict[str, NDArray] = {}

    def __call__(self, idx: NDArray) -> dict[str, NDArray]:
        if idx.size == self._n:  # indices are distinct, so this is the whole batch
            return self._arrays
        if self._idx is None or not np.array_equal(idx, self._idx):
            self._sub = {key: val[idx] for key, val in self._arrays.items()}
            self._idx = idx.copy()
        return self._sub


def combine_controls(controls: list[Control], group: ArrayLike) -> Control:
    """One ``control`` for a batch whose run ``i`` uses ``controls[group[i]]``.

    Lets runs of several laws (or of one law at several settings) share one reference
    integration, e.g. all controllers of a comparison.
    """
    split = _Split(np.asarray(group, dtype=int), len(controls))

    def control(idx: NDArray, x1: NDArray, x2: NDArray) -> NDArray:
        out = np.empty(idx.size)
        for fn, (sel, sub) in zip(controls, split(idx), strict=True):
            if sub.size:
                out[sel] = fn(sub, x1[sel], x2[sel])
        return out

    return control


def zoh_interval(
    x1: NDArray,
    x2: NDArray,
    u: NDArray,
    a: NDArray,
    b: NDArray,
    Ts: NDArray,
    *,
    rtol: float = DEFAULT_RTOL,
    atol: float = DEFAULT_ATOL,
    method: str = DEFAULT_METHOD,
    integrator: str = "auto",
) -> tuple[NDArray, NDArray, NDArray]:
    """Flow of eq. (2) over one sample interval with ``u`` held, for a batch of runs.

    Integrates ``dx/dtau = Ts (x2, a sin x1 - b u)`` over ``tau`` in ``[0, 1]`` as one ODE
    system. Returns ``(x1, x2, ok)``; ``ok`` is False for runs whose integration failed
    (each run is retried alone when the batch fails, so one bad run does not spoil others).
    ``integrator``: ``"scipy"`` steps ``scipy.integrate``'s solver ``method``; ``"compiled"``
    runs :func:`rwp.sim.zoh_kernel.zoh_dop853` (``method`` DOP853 only; needs numba);
    ``"auto"`` = compiled where it applies, else scipy.
    """
    if integrator not in INTEGRATORS:
        raise ValueError(f"integrator must be one of {INTEGRATORS}, got {integrator!r}")
    m = x1.size
    scale = np.sqrt(2.0 * m)
    with np.errstate(all="ignore"):
        ts_a, ts_bu = Ts * a, Ts * b * u
    compiled = _use_compiled(integrator, method, rtol / scale)
    if compiled:
        y, ok = zoh_kernel.zoh_dop853(
            np.concatenate([x1, x2]), np.ascontiguousarray(Ts, dtype=float),
            np.ascontiguousarray(ts_a, dtype=float), np.ascontiguousarray(ts_bu, dtype=float),
            rtol / scale, atol / scale, *_DOP853_TABLEAU,
        )  # fmt: skip
        if ok:
            return y[:m], y[m:], np.isfinite(y[:m]) & np.isfinite(y[m:])
        return _one_by_one(x1, x2, u, a, b, Ts, rtol, atol, method, integrator)

    def rhs(_tau: float, y: NDArray) -> NDArray:
        d1, d2 = python(plant_rhs)(y[:m], y[m:], ts_bu, ts_a, 1.0)  # eq. (2) in tau = t / Ts
        return np.concatenate((Ts * d1, d2))

    with np.errstate(all="ignore"):
        # the stepping loop of solve_ivp without its per-call set-up and output assembly
        # (same solver, same steps, same end state): one call per sample interval
        solver = SOLVERS[method](
            rhs, 0.0, np.concatenate([x1, x2]), 1.0, rtol=rtol / scale, atol=atol / scale,
            first_step=1.0,
        )  # fmt: skip
        while solver.status == "running":
            solver.step()
    if solver.status == "finished":
        y = solver.y
        return y[:m], y[m:], np.isfinite(y[:m]) & np.isfinite(y[m:])
    return _one_by_one(x1, x2, u, a, b, Ts, rtol, atol, method, integrator)


#: DOP853's tableau and error-estimator exponent as ``zoh_dop853`` takes them.
_DOP853_TABLEAU = (
    np.ascontiguousarray(DOP853.A, dtype=float),
    np.ascontiguousarray(DOP853.B, dtype=float),
    np.ascontiguousarray(DOP853.C, dtype=float),
    np.ascontiguousarray(DOP853.E3, dtype=float),
    np.ascontiguousarray(DOP853.E5, dtype=float),
    -1.0 / (DOP853.error_estimator_order + 1),
)


def _use_compiled(integrator: str, method: str, rtol: float) -> bool:
    """Whether ``zoh_interval`` runs the compiled DOP853 (scipy raises a ``rtol`` below
    100 machine epsilons to that floor with a warning; such calls are left to scipy)."""
    if integrator == "scipy":
        return False
    usable = zoh_kernel is not None and method == "DOP853"
    if integrator == "compiled" and not usable:
        raise ValueError("integrator 'compiled' needs numba and method 'DOP853'")
    return bool(usable and rtol >= 100 * np.finfo(float).eps)


def _one_by_one(x1, x2, u, a, b, Ts, rtol, atol, method, integrator):
    """``zoh_interval`` run by run, after the batch failed (one bad run fails only itself)."""
    m = x1.size
    if m == 1:
        return np.full(1, np.nan), np.full(1, np.nan), np.zeros(1, dtype=bool)
    n1, n2, ok = np.empty(m), np.empty(m), np.empty(m, dtype=bool)
    for i in range(m):
        s = slice(i, i + 1)
        n1[s], n2[s], ok[s] = zoh_interval(
            x1[s], x2[s], u[s], a[s], b[s], Ts[s], rtol=rtol, atol=atol, method=method,
            integrator=integrator,
        )  # fmt: skip
    return n1, n2, ok


def _held_flow(x1, x2, u, a, b, Ts, **kw: Any) -> tuple[NDArray, NDArray, NDArray]:
    """:func:`zoh_interval` for the runs with a finite input; NaN and not ok for the others."""
    finite_u = np.isfinite(u)
    if finite_u.all():
        return zoh_interval(x1, x2, u, a, b, Ts, **kw)
    n1, n2 = np.full(u.size, np.nan), np.full(u.size, np.nan)
    ok = np.zeros(u.size, dtype=bool)
    go = np.flatnonzero(finite_u)
    if go.size:
        n1[go], n2[go], ok[go] = zoh_interval(x1[go], x2[go], u[go], a[go], b[go], Ts[go], **kw)
    return n1, n2, ok


def sampled_reference(
    control: Control,
    x0: NDArray,
    n_samples: ArrayLike,
    pl: Mapping[str, NDArray],
    bound: NDArray,
    wheel_speed0: NDArray,
    *,
    rtol: float = DEFAULT_RTOL,
    atol: float = DEFAULT_ATOL,
    method: str = DEFAULT_METHOD,
    divergence_threshold: float = DIVERGENCE_THRESHOLD,
    integrator: str = "auto",
) -> Trajectories:
    """Core of :func:`simulate_reference` for an arbitrary ``control`` and per-run ``N``.

    ``n_samples`` may differ per run (shape ``(runs,)``); the arrays have ``max N`` columns and
    a run's samples beyond its own ``N`` are NaN (used by the Ts study to integrate runs with
    different ``Ts`` over one horizon in a single batch).
    """
    n = x0.shape[0]
    n_each = np.broadcast_to(np.asarray(n_samples, dtype=int), (n,))
    n_max = int(n_each.max())
    a, b, c, Ts = pl["a"], pl["b"], pl["c"], pl["Ts"]
    x1 = np.full((n, n_max), np.nan)
    x2 = np.full((n, n_max), np.nan)
    u = np.full((n, n_max), np.nan)
    w = np.full((n, n_max), np.nan)
    x1[:, 0], x2[:, 0], w[:, 0] = x0[:, 0], x0[:, 1], wheel_speed0
    diverged = ~np.isfinite(x0).all(axis=1)
    diverged_at = np.where(diverged, 0, -1)
    alive = np.flatnonzero(~diverged)
    for k in range(n_max):
        alive = alive[n_each[alive] > k]
        if alive.size == 0:
            break
        s1, s2 = x1[alive, k], x2[alive, k]
        uk = python(saturate)(control(alive, s1, s2), bound[alive])
        u[alive, k] = uk
        more = n_each[alive] > k + 1
        if more.all():
            step, us = alive, uk
        else:
            step, us = alive[more], uk[more]
        if step.size == 0:
            continue
        kw = {"rtol": rtol, "atol": atol, "method": method, "integrator": integrator}
        n1, n2, ok = _held_flow(x1[step, k], x2[step, k], us, a[step], b[step], Ts[step], **kw)
        with np.errstate(all="ignore"):
            nw = python(wheel_step)(w[step, k], Ts[step] * c[step], us)
        bad = ~ok | (np.abs(n1) > divergence_threshold) | (np.abs(n2) > divergence_threshold)
        x1[step, k + 1], x2[step, k + 1], w[step, k + 1] = n1, n2, nw
        if bad.any():
            gone = step[bad]
            diverged[gone] = True
            diverged_at[gone] = k + 1
            x1[gone, k + 1] = x2[gone, k + 1] = w[gone, k + 1] = np.nan
            alive = alive[~np.isin(alive, gone)]
    return Trajectories(x1, x2, u, w, Ts.copy(), bound, diverged, diverged_at)


def simulate_reference(
    controller: str,
    x0: ArrayLike,
    n_samples: int,
    *,
    rtol: float = DEFAULT_RTOL,
    atol: float = DEFAULT_ATOL,
    method: str = DEFAULT_METHOD,
    integrator: str = "auto",
    **setup: Any,
) -> Trajectories:
    """The sampled controller on the continuous plant eq. (2), input held over each sample.

    Same arguments, sample convention and output as :func:`rwp.sim.simulate`: sample
    ``k`` is ``t = k Ts``, ``u[k] = sat(law(x(k Ts)))`` is held on ``[k Ts, (k+1) Ts)``, and
    ``x[k+1]`` is the exact (to ``rtol``, ``atol``) flow of eq. (2) over that interval instead
    of the Euler step eq. (4). The wheel speed is ``w[k+1] = w[k] + Ts c u[k]`` (exact under
    the hold).

    Parameters
    ----------
    controller, x0, n_samples
        As in :func:`rwp.sim.simulate`.
    rtol, atol : float
        Per-component tolerances on every step of every run (see module notes).
    method : str
        ``solve_ivp`` method (default ``DOP853``).
    integrator : {"auto", "compiled", "scipy"}
        How each interval is integrated (see :func:`zoh_interval`); the same method and
        tolerances either way.
    **setup
        ``params, options, plant, design, u_bound, wheel_speed0, divergence_threshold``, as
        :func:`rwp.sim.batch.prepare` (checked there).

    Returns
    -------
    rwp.sim.batch.Trajectories
    """
    batch = prepare(controller, x0, n_samples, **setup)
    return reference_of_batch(batch, rtol=rtol, atol=atol, method=method, integrator=integrator)


def _plant_of(batch: Batch) -> dict[str, NDArray]:
    K = batch.K
    return {"a": K[:, K_A], "b": K[:, K_B], "c": K[:, K_C], "Ts": K[:, K_TS]}


def reference_of_batch(
    batch: Batch,
    *,
    rtol: float = DEFAULT_RTOL,
    atol: float = DEFAULT_ATOL,
    method: str = DEFAULT_METHOD,
    integrator: str = "auto",
) -> Trajectories:
    """:func:`simulate_reference` of a validated batch (``rwp.sim.simulate(method="zoh")``)."""
    return sampled_reference(
        control_of(batch.law.kernel, batch.P), batch.x0, batch.n_samples, _plant_of(batch),
        batch.K[:, K_U].copy(), batch.K[:, K_W0].copy(), rtol=rtol, atol=atol, method=method,
        divergence_threshold=batch.threshold, integrator=integrator,
    )  # fmt: skip


def simulate_continuous_law(
    controller: str,
    x0: ArrayLike,
    n_samples: int,
    *,
    options: Mapping[str, str] | None = None,
    rtol: float = DEFAULT_RTOL,
    atol: float = DEFAULT_ATOL,
    method: str = DEFAULT_METHOD,
    **setup: Any,
) -> Trajectories:
    """A law evaluated continuously, ``u(t) = sat(law(x(t)))``, on the continuous plant eq. (2).

    For laws with a ``scaling`` option (eqs. (34)-(35)) the default is ``"ref8"``: the
    continuous-time ``1/b`` form of ref. [8]. Laws that contain ``Ts`` (eq. (33), LQR) are
    evaluated with the model's ``Ts`` as a constant. The state ``(x1, x2, w)``, with the wheel
    ``w' = c u``, is integrated in one ``solve_ivp`` call over the horizon and sampled at
    ``t = k Ts``; ``u[k]`` is the law at the sampled state. A divergence (``|x1|`` or ``|x2|``
    above the threshold) is detected by a terminal event; the run is flagged at the first
    sample at or after the event, and the others continue.

    Parameters and return value as in :func:`simulate_reference`.
    """
    definition = controllers.get(controller)
    opts = dict(options or {})
    if "scaling" in definition.options and "scaling" not in opts:
        opts["scaling"] = "ref8"
    batch = prepare(definition, x0, n_samples, options=opts, **setup)
    return continuous_of_batch(batch, rtol=rtol, atol=atol, method=method)


def _solve_segment(control, alive, y0, tau0, n_samples, pl, bound, threshold, rtol, atol,
                   method):  # fmt: skip
    """``solve_ivp`` of ``(x1, x2, w)`` of the runs ``alive`` under ``u = sat(law(x))`` from
    ``tau0`` (normalised time) to the last sample, stopped by a divergence event."""
    m = alive.size
    aa, bb, cc, tt = pl["a"][alive], pl["b"][alive], pl["c"][alive], pl["Ts"][alive]
    uu = bound[alive]

    def rhs(_tau: float, y: NDArray) -> NDArray:
        uk = python(saturate)(control(alive, y[:m], y[m : 2 * m]), uu)
        d1, d2 = python(plant_rhs)(y[:m], y[m : 2 * m], uk, aa, bb)
        return np.concatenate([tt * d1, tt * d2, tt * cc * uk])

    def blow_up(_tau: float, y: NDArray) -> float:
        return threshold - np.max(np.abs(y[: 2 * m]))

    blow_up.terminal = True  # type: ignore[attr-defined]
    t_eval = np.arange(np.ceil(tau0), n_samples, dtype=float)
    scale = np.sqrt(3.0 * m)
    with np.errstate(all="ignore"):
        return solve_ivp(rhs, (tau0, float(n_samples - 1)), y0, method=method, t_eval=t_eval,
                         events=blow_up, rtol=rtol / scale, atol=atol / scale)  # fmt: skip


def continuous_of_batch(
    batch: Batch,
    *,
    rtol: float = DEFAULT_RTOL,
    atol: float = DEFAULT_ATOL,
    method: str = DEFAULT_METHOD,
) -> Trajectories:
    """:func:`simulate_continuous_law` of a validated batch (``method="continuous"``)."""
    control = control_of(batch.law.kernel, batch.P)
    x0, n_samples, n = batch.x0, batch.n_samples, batch.n_runs
    divergence_threshold = batch.threshold
    pl = _plant_of(batch)
    bound = batch.K[:, K_U].copy()
    Ts = pl["Ts"]
    x1 = np.full((n, n_samples), np.nan)
    x2 = np.full((n, n_samples), np.nan)
    w = np.full((n, n_samples), np.nan)
    diverged = ~np.isfinite(x0).all(axis=1)
    diverged_at = np.where(diverged, 0, -1)
    alive = np.flatnonzero(~diverged)
    y0 = np.concatenate([x0[alive, 0], x0[alive, 1], batch.K[alive, K_W0]])
    tau0 = 0.0
    while alive.size and tau0 <= n_samples - 1:
        m = alive.size
        sol = _solve_segment(control, alive, y0, tau0, n_samples, pl, bound,
                             divergence_threshold, rtol, atol, method)  # fmt: skip
        ks = np.rint(sol.t).astype(int)
        x1[np.ix_(alive, ks)] = sol.y[:m]
        x2[np.ix_(alive, ks)] = sol.y[m : 2 * m]
        w[np.ix_(alive, ks)] = sol.y[2 * m :]
        if sol.status == 1 and sol.t_events[0].size:
            tau_e = float(sol.t_events[0][0])
            ye = sol.y_events[0][0]
            out = np.abs(ye[:m]) >= divergence_threshold * (1 - 1e-9)
            out |= np.abs(ye[m : 2 * m]) >= divergence_threshold * (1 - 1e-9)
            if not out.any():  # pragma: no cover - event fired on a component at the limit
                out = np.abs(ye[: 2 * m]).reshape(2, m).max(axis=0) >= np.max(np.abs(ye[: 2 * m]))
            gone = alive[out]
            k_flag = int(np.ceil(tau_e))
            diverged[gone] = True
            diverged_at[gone] = min(k_flag, n_samples - 1)
            x1[gone, k_flag:] = x2[gone, k_flag:] = w[gone, k_flag:] = np.nan
            keep = ~out
            alive = alive[keep]
            y0 = np.concatenate([ye[:m][keep], ye[m : 2 * m][keep], ye[2 * m :][keep]])
            tau0 = tau_e
        elif not sol.success:
            gone = alive
            k_flag = int(np.ceil(sol.t[-1])) if sol.t.size else 0
            diverged[gone] = True
            diverged_at[gone] = k_flag
            x1[gone, k_flag:] = x2[gone, k_flag:] = w[gone, k_flag:] = np.nan
            break
        else:
            break
    u = np.full((n, n_samples), np.nan)
    ok = np.isfinite(x1) & np.isfinite(x2)
    rows = np.flatnonzero(ok.any(axis=1))
    for k in range(n_samples):
        r = rows[ok[rows, k]]
        if r.size:
            u[r, k] = python(saturate)(control(r, x1[r, k], x2[r, k]), bound[r])
    return Trajectories(x1, x2, u, w, Ts.copy(), bound, diverged, diverged_at)


def _max_abs_diff(s: NDArray, r: NDArray) -> NDArray:
    """``max_k |s[k] - r[k]|``; ``inf`` where one of the two is NaN at a sample and the other
    is not (one diverged, the other did not) or where both diverged."""
    s, r = np.asarray(s, dtype=float), np.asarray(r, dtype=float)
    both = np.isfinite(s) & np.isfinite(r)
    mismatch = (np.isfinite(s) != np.isfinite(r)).any(axis=1)
    d = np.where(both, np.abs(s - r), 0.0).max(axis=1)
    return np.where(mismatch | ~both.all(axis=1), np.inf, d)


def _difference(x: NDArray, y: NDArray) -> NDArray:
    """``x - y`` with ``inf - inf`` (neither settles) reported as NaN (undefined)."""
    with np.errstate(invalid="ignore"):
        d = x - y
    return np.where(np.isinf(x) & np.isinf(y), np.nan, d)


def compare(
    traj: Trajectories,
    ref: Trajectories,
    band: Band = DEFAULT_BAND,
    x2_band: Band = DEFAULT_BAND,
) -> dict[str, NDArray]:
    """Per-run comparison of a discrete run with its reference: the ``ref_*`` metrics columns.

    Parameters
    ----------
    traj, ref : Trajectories
        The discrete run and its reference, same runs and sample instants.
    band : Band
        Settling band on x1 (as in :func:`rwp.metrics.summarise`).
    x2_band : Band
        Accepted for symmetry with :func:`rwp.metrics.summarise`; none of the returned
        columns uses it.

    Returns
    -------
    dict
        ``ref_settling_time_s`` and ``ref_overshoot_pct`` (the reference's own metrics, same
        definitions as the discrete run's), ``ref_max_abs_dx1``, ``ref_max_abs_dx2``
        (``max_k |x - x_ref|`` over the common instants; ``inf`` if exactly one of them
        diverged or both did), ``ref_d_settling_time_s`` and ``ref_d_overshoot_pct``
        (discrete minus reference; ``inf`` if only one settles, NaN if neither does).
    """
    del x2_band
    if traj.x1.shape != ref.x1.shape:
        raise ValueError(f"shapes differ: run {traj.x1.shape}, reference {ref.x1.shape}")
    # outcome semantics of rwp.metrics.apply_outcome: a run that fell has not settled and
    # has no overshoot (NaN), on either side
    gone, gone_ref = fell(traj.x1), fell(ref.x1)
    st = np.where(gone, DID_NOT_SETTLE, settling_time(traj.x1, traj.Ts, band))
    st_ref = np.where(gone_ref, DID_NOT_SETTLE, settling_time(ref.x1, ref.Ts, band))
    os_ = np.where(gone, NOT_DEFINED, overshoot_pct(traj.x1))
    os_ref = np.where(gone_ref, NOT_DEFINED, overshoot_pct(ref.x1))
    return {
        "ref_settling_time_s": st_ref,
        "ref_overshoot_pct": os_ref,
        "ref_max_abs_dx1": _max_abs_diff(traj.x1, ref.x1),
        "ref_max_abs_dx2": _max_abs_diff(traj.x2, ref.x2),
        "ref_d_settling_time_s": _difference(st, st_ref),
        "ref_d_overshoot_pct": os_ - os_ref,
    }
