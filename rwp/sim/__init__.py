"""One front door for every simulation: :func:`simulate`.

``simulate(law, x0, n_samples, method=..., output=..., backend=...)`` validates its arguments
once (:func:`rwp.sim.batch.prepare`) and dispatches through two registries, as
``scipy.integrate.solve_ivp`` does with its ``METHODS``. Euler-model trajectories of a law
named with scalar arguments reuse a memo of validated setups (``rwp.sim.single``), so a
repeated call checks only its initial states (the latency path of notebook sliders), with
the same results bit for bit.

- ``method``: ``"euler"`` (the discrete model eq. (4), the paper's plant), ``"zoh"`` (the
  sampled law on the continuous plant eq. (2), input held over each sample; see
  ``rwp.sim.reference.simulate_reference``) or ``"continuous"`` (the law evaluated continuously
  inside the ODE; ``rwp.sim.reference.simulate_continuous_law``).
- ``backend``: ``"numba"`` (compiled drivers), ``"numpy"`` (the same scalar equations on
  arrays) or ``"auto"`` (numba where installed, see :func:`auto_backend`).
- ``output``: ``"trajectories"`` (:class:`Trajectories`) or ``"metrics"``: a *list* with
  one dict per settling band in ``bands`` (in that order), each dict mapping a column of
  ``rwp.metrics.summarise`` to an array over the runs (``pandas.DataFrame(result[0])`` is
  the table); on the Euler model these are streamed, without storing trajectories.
- Arguments are checked as the spec loader checks a spec (same parameter domains, a start
  within one turn, finite values); an unknown law names the closest known one.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from rwp import paper
from rwp.metrics import Band, summarise
from rwp.model import DIVERGENCE_THRESHOLD, Plant
from rwp.sim import chunked, euler_numpy, stream
from rwp.sim.backends import (
    AUTO_COMPILE_ABOVE,
    BACKENDS,
    auto_backend,
    resolve_backend,
    trajectory_driver,
)
from rwp.sim.batch import Batch, Trajectories, prepare

METHODS = ("euler", "zoh", "continuous")
OUTPUTS = ("trajectories", "metrics")
DEFAULT_BAND = Band()


def _trajectories_numba(batch: Batch) -> dict[str, Any]:
    n, N = batch.n_runs, batch.n_samples
    out: dict[str, Any] = {s: np.empty((n, N)) for s in ("x1", "x2", "u", "wheel_speed")}
    div_at = np.empty(n, dtype=np.int64)
    driver = trajectory_driver(batch)
    chunked.trajectories(driver, batch.x0, batch.P, batch.K, batch.threshold,
                         out["x1"], out["x2"], out["u"], out["wheel_speed"], div_at)  # fmt: skip
    out["diverged_at"] = div_at
    return out


#: Euler-model drivers per backend: trajectories and streamed metrics.
EULER: dict[str, tuple[Callable[[Batch], dict], Callable[..., list[dict]]]] = {
    "numpy": (euler_numpy.trajectories, stream.metrics_numpy),
    "numba": (_trajectories_numba, stream.metrics_numba),
}


def _euler(batch: Batch, output: str, backend: str, bands, x2_band, **kw: Any):
    trajectories, metrics = EULER[backend]
    if output == "metrics":
        return metrics(batch, bands, x2_band, kw.get("fall_limit", stream.FELL_LIMIT))
    return stream.to_trajectories(batch, trajectories(batch))


def _reference(kind: str) -> Callable[..., Any]:
    def run(batch: Batch, output: str, backend: str, bands, x2_band, **kw: Any):
        from rwp.sim import reference

        if kind == "zoh":
            kw.setdefault("integrator", "compiled" if backend == "numba" else "scipy")
            traj = reference.reference_of_batch(batch, **kw)
        else:
            traj = reference.continuous_of_batch(batch, **kw)
        if output == "trajectories":
            return traj
        return [_summary(traj, band, x2_band) for band in bands]

    return run


def _summary(traj: Trajectories, band: Band, x2_band: Band | None) -> dict:
    cols = summarise(traj, band, x2_band if x2_band is not None else Band())
    if x2_band is None:
        del cols["x2_settling_time_s"]
    return cols


#: Plant discretisations by name.
METHOD_RUNNERS: dict[str, Callable[..., Any]] = {
    "euler": _euler,
    "zoh": _reference("zoh"),
    "continuous": _reference("continuous"),
}


def simulate(
    law: Any,
    x0: ArrayLike,
    n_samples: int,
    *,
    params: Mapping[str, ArrayLike] | None = None,
    options: Mapping[str, str] | None = None,
    plant: Plant | Mapping[str, ArrayLike] | None = None,
    design: Mapping[str, ArrayLike] | None = None,
    u_bound: ArrayLike | None = paper.U_BOUND,
    wheel_speed0: ArrayLike = 0.0,
    divergence_threshold: float = DIVERGENCE_THRESHOLD,
    method: str = "euler",
    output: str = "trajectories",
    backend: str = "auto",
    bands: Sequence[Band] = (DEFAULT_BAND,),
    x2_band: Band | None = DEFAULT_BAND,
    fall_limit: float | None = None,
    **method_options: Any,
) -> Any:
    """Simulate a batch of closed loops of one law.

    Parameters
    ----------
    law : str or ControllerDef
        Registry name (``rwp.controllers.names()``) or a law definition.
    x0 : array_like, shape (runs, 2) or (2,)
        Initial states ``(x1, x2)`` in rad and rad/s.
    n_samples : int
        Number of samples N (states ``x[0..N-1]``), as Appendix 1's ``N``.
    params, options : mapping, optional
        Law parameters (scalars or arrays ``(runs,)``; defaults: the paper's) and categorical
        options (one value for the batch).
    plant : Plant or mapping, optional
        True plant constants ``a, b, c, Ts``, scalars or per-run arrays.
    design : mapping, optional
        The controller's model ``a, b, Ts`` where it differs from the plant's (robustness).
    u_bound : array_like or None
        Saturation bound per run; default the paper's ``|u| <= 10`` (Appendix 1, lines
        18-22, as the specs' default); ``None`` or ``inf`` for none.
    wheel_speed0 : array_like
        Initial wheel speed.
    divergence_threshold : float
        A state beyond this magnitude counts as diverged.
    method : {"euler", "zoh", "continuous"}
    output : {"trajectories", "metrics"}
    backend : {"auto", "numba", "numpy"}
    bands, x2_band : Band
        Settling bands on x1 (one metrics dict each) and on x2 (``None``: no
        ``x2_settling_time_s``); ``output="metrics"`` only.
    fall_limit : float, optional
        The fall rule: |x1| (rad) beyond which a run counts as fallen (default pi/2,
        ``rwp.metrics.fell``); ``method="euler"``, ``output="metrics"`` only.
    **method_options
        ``rtol``, ``atol``, ``method`` (the ODE solver), ``integrator`` for ``"zoh"`` and
        ``"continuous"``.

    Returns
    -------
    Trajectories or list of dict
        ``output="trajectories"``: a :class:`Trajectories` (``help(rwp.sim.Trajectories)``
        lists its arrays). ``output="metrics"``: a list with one dict per band of ``bands``,
        in that order (``result[0]`` for the default single band); each dict maps a metric
        name (the columns of ``rwp.metrics.summarise``, units in
        ``rwp.metrics.METRIC_UNITS``) to a numpy array of shape ``(runs,)``. For a table,
        ``pandas.DataFrame(result[0])``: one row per run, as in a ``metrics.csv``.

    Raises
    ------
    rwp.registry.UnknownNameError
        ``law`` is not a registered name; the message names the closest registered law
        (``(did you mean 'ioc'?)``) and lists them all. A ``KeyError``.
    ValueError
        One line naming the argument, each check as the spec loader's: ``x0`` not of shape
        ``(runs, 2)``, not finite, or with ``|x1(0)|`` beyond one turn
        (:data:`rwp.model.MAX_ABS_X1`, 2 pi rad: the state is in rad, and 76 is degrees
        given as radians); a law parameter or option the law does not have, or a parameter
        value outside its domain (``rwp.controllers.registry.PARAM_DOMAINS``, as the
        specs: e.g. ``q22 > 0`` for Q > 0 of Eq. (8); NaN and inf are outside every
        domain; an array names its first bad run); plant or design constants not finite or
        ``Ts <= 0``; ``u_bound <= 0`` or NaN; a non-finite ``wheel_speed0``; ``n_samples``
        not a positive integer; ``divergence_threshold <= 0``; an unknown ``method``,
        ``output`` or ``backend``. The plant constants are not held to the specs' physical
        ranges here (``a = 0``, no gravity, is a valid check of a law).

    Notes
    -----
    With ``method="euler"``, ``output="trajectories"``, ``law`` a registry name and every
    other argument but ``x0`` a scalar (or a mapping of scalars), the validated setup is
    kept in a bounded memo (``rwp.sim.single.validated_setup``) and a repeated call validates
    only ``x0``; every returned array is new. Invalid arguments raise the same errors.
    """
    if method not in METHOD_RUNNERS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    if output not in OUTPUTS:
        raise ValueError(f"output must be one of {OUTPUTS}, got {output!r}")
    bands = list(bands)
    if not bands:
        raise ValueError("bands: at least one settling band is needed")
    if fall_limit is not None and (method != "euler" or output != "metrics"):
        raise ValueError("fall_limit: only with method='euler' and output='metrics'")
    be = resolve_backend(backend)
    if method == "euler" and output == "trajectories" and not method_options:
        traj = memo_trajectories(
            law, x0, n_samples, params=params, options=options, plant=plant, design=design,
            u_bound=u_bound, wheel_speed0=wheel_speed0,
            divergence_threshold=divergence_threshold, backend=backend,
        )  # fmt: skip
        if traj is not None:
            return traj
    batch = prepare(
        law, x0, n_samples, params=params, options=options, plant=plant, design=design,
        u_bound=u_bound, wheel_speed0=wheel_speed0, divergence_threshold=divergence_threshold,
    )  # fmt: skip
    if backend == "auto" and method == "euler":
        be = auto_backend(batch, output)
    if fall_limit is not None:
        method_options = {**method_options, "fall_limit": float(fall_limit)}
    return METHOD_RUNNERS[method](batch, output, be, bands, x2_band, **method_options)


from rwp.sim.single import Runner, memo_trajectories, runner  # noqa: E402  (see above)

__all__ = [
    "AUTO_COMPILE_ABOVE", "BACKENDS", "resolve_backend", "trajectory_driver",
    "auto_backend", "METHODS", "OUTPUTS", "Batch", "Runner", "Trajectories", "prepare", "runner",
    "simulate",
]  # fmt: skip
