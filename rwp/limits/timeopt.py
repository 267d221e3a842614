"""Time-optimal limits on the Euler model eq. (4) under ``|u| <= U``, by CasADi and IPOPT.

Both problems are posed on ``x1(k+1) = x1 + Ts x2``, ``x2(k+1) = x2 + Ts a sin(x1) - Ts b u``
(eqs. (4)-(6)) with ``|u_k| <= U``, ``x(0)`` given and a target angle ``t`` (0, or a
multiple of 2 pi: the same upright position reached after a full turn):

``origin``
    The fewest samples ``N`` such that some admissible ``u_0 .. u_{N-1}`` gives
    ``x_N = (t, 0)``. That state is an equilibrium with ``u = 0`` (``a sin t = 0``), so the
    bar is then held there for ever: ``N`` is the settling index of "reach the origin and
    hold it".
``band``
    The fewest samples ``k`` such that some admissible input keeps ``|x1_j - t| <= w`` for
    every sample ``j = k .. H`` (a run of ``H + 1`` samples, counted as
    :func:`rwp.metrics.settling_index` counts) and brings the bar to rest, ``x2_H = 0``, by
    the last sample, so that the constant input ``u = a sin(x1_H) / b`` (admissible inside
    the holding limit) keeps it in the band for ever. Rest at ``H`` is a certificate of
    "for ever"; without it the minimum over "inside the band up to ``H``" can only be lower
    or equal.

Transcription: direct multiple shooting. States ``X_0 .. X_H`` and inputs
``U_0 .. U_{H-1}`` are all decision variables, linked by the equality constraints
``X_{j+1} = F(X_j, U_j)``. One NLP is built per (case, horizon ``H``); the sample index
``N`` (or ``k``) enters only through the variable bounds (``X_N`` fixed to the target and
``U_j = 0`` for ``j >= N``; ``|x1_j - t| <= w`` for ``j >= k``), so a bisection over it
re-solves the same NLP with new bounds. The objective ``sum u^2 / (H U^2)`` only
regularises the feasibility problem (it picks the least-effort admissible input).

Every solve is recorded as a :class:`Solve`. A solve counts as *feasible* only when IPOPT
reports success **and** an independent numpy roll-out of eq. (4) with the returned inputs,
clipped to ``+-U``, meets the constraints within ``check_tol``. IPOPT's "infeasible" is a
local statement: a failed or infeasible solve is kept with its status and is never turned
into a number. The bisection relies on monotonicity (a feasible ``N`` stays feasible at
``N + 1``: the target is held, the band is kept) and re-checks ``N* - 1`` from a second
starting point before it reports ``N*``.
"""

from __future__ import annotations

import functools
import hashlib
import json
import math
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rwp.limits import symbolic
from rwp.limits.solve_cache import SolveCache, Stored, solve_key

PROBLEMS = ("origin", "band")
MODELS = ("euler", "linearised")
#: IPOPT return statuses that count as a solution (still subject to the roll-out check).
SUCCESS_STATUSES = ("Solve_Succeeded", "Solved_To_Acceptable_Level")


@dataclass(frozen=True)
class Case:
    """One time-optimal problem: plant, sampling time, bound, initial state and target.

    Parameters
    ----------
    a, b : float
        Constants of eq. (2).
    Ts : float
        Sampling time of eq. (3).
    u_bound : float
        ``U`` in ``|u| <= U`` (finite).
    x0 : tuple of float
        ``(x1(0), x2(0))`` in rad, rad/s.
    target : float
        Upright angle to reach: 0 or a multiple of 2 pi.
    band : float
        Half-width ``w`` (rad) of the settling band on x1 (``band`` problem only).
    model : {"euler", "linearised"}
        Eq. (4), or eq. (4) with ``sin x1`` replaced by ``x1`` (the small-angle limit, whose
        minimum time is also an exact linear programme: :mod:`rwp.limits.checks`).
    """

    a: float
    b: float
    Ts: float
    u_bound: float
    x0: tuple[float, float]
    target: float = 0.0
    band: float = 0.0
    model: str = "euler"

    def __post_init__(self) -> None:
        if self.model not in MODELS:
            raise ValueError(f"model must be one of {MODELS}, got {self.model!r}")
        if not (np.isfinite(self.u_bound) and self.u_bound > 0):
            raise ValueError(f"u_bound must be positive and finite, got {self.u_bound!r}")
        if abs(math.remainder(self.target, 2 * math.pi)) > 1e-9:
            raise ValueError(f"target must be a multiple of 2 pi, got {self.target!r}")
        if self.band < 0:
            raise ValueError(f"band must be non-negative, got {self.band!r}")


@dataclass(frozen=True)
class Solve:
    """One NLP solve at sample index ``n`` and its independent check.

    ``feasible`` is True only when IPOPT succeeded and the roll-out met the constraints;
    ``residual`` is the roll-out's largest constraint violation (NaN when not checked).
    ``violation`` is the largest violation of the NLP's own constraints (initial state,
    bounds, every step of eq. (4), the problem's state constraints; no roll-out) by the
    point IPOPT returned, whatever its status: where IPOPT reports local infeasibility it
    is the least violation the solver found, the evidence behind "infeasible" (NaN when
    IPOPT returned no finite point).
    """

    problem: str
    n: int
    horizon: int
    status: str
    iterations: int
    seconds: float
    residual: float
    feasible: bool
    start: str
    violation: float = float("nan")
    x: NDArray | None = field(default=None, repr=False)
    u: NDArray | None = field(default=None, repr=False)


@dataclass(frozen=True)
class Minimum:
    """The outcome of a bisection: ``n_star`` is None when no feasible ``n`` was found.

    ``status``: ``"found"`` (``n_star`` feasible; every solve at ``n_star - 1``, from two
    starts, ended with IPOPT's local infeasibility certificate), ``"upper_bound"``
    (``n_star`` feasible, but some solve at ``n_star - 1`` failed otherwise, e.g. at the
    iteration limit: the true minimum may be lower), ``"none_up_to_horizon"`` (the largest
    ``n`` tried failed), ``"trivial"`` (the initial state already satisfies the target).
    """

    problem: str
    n_star: int | None
    status: str
    solves: tuple[Solve, ...]

    @property
    def best(self) -> Solve | None:
        """The feasible solve at ``n_star`` (None when there is none)."""
        for s in self.solves:
            if s.feasible and s.n == self.n_star:
                return s
        return None


def rollout(case: Case, u: NDArray, n_steps: int | None = None) -> NDArray:
    """States ``x_0 .. x_n`` of eq. (4) under the inputs ``u`` clipped to ``+-U`` (numpy).

    Evaluated in numpy, apart from the CasADi graph: it is the check every solve is accepted
    by (the same equation, :mod:`rwp.limits.symbolic`, on floats).
    """
    u = np.clip(np.asarray(u, dtype=float), -case.u_bound, case.u_bound)
    n = len(u) if n_steps is None else n_steps
    x = np.empty((n + 1, 2))
    x[0] = case.x0
    for j in range(n):
        x[j + 1] = symbolic.step(case.model, x[j, 0], x[j, 1], u[j], case.Ts, case.a, case.b)
    return x


def step(case: Case, x: NDArray, u: NDArray) -> NDArray:
    """Eq. (4) applied to every row of ``x`` (shape ``(m, 2)``) with inputs ``u`` (numpy)."""
    n1, n2 = symbolic.step(case.model, x[:, 0], x[:, 1], u, case.Ts, case.a, case.b)
    return np.stack([n1, n2], axis=1)


def _residual(
    case: Case, problem: str, n: int, horizon: int, x: NDArray, u: NDArray, rolled: bool = True
) -> float:
    """Largest violation of the problem's constraints by a candidate ``(x, u)``, in numpy.

    Checked: the initial state, ``|u| <= U``, every step of eq. (4) (the defect
    ``|x_{j+1} - F(x_j, u_j)|``), and the problem's own constraints on the states. For
    ``origin`` the open-loop roll-out of ``u`` to ``x_N`` is checked too (unless
    ``rolled`` is False: then it is the NLP's own constraint violation). The band problem's
    long held tail is not rolled out open-loop: on the unstable upright equilibrium a
    roll-out amplifies the solver's 1e-12 defects by ``(1 + Ts sqrt(a))^H``, which says
    nothing about the existence of the trajectory.
    """
    x = np.asarray(x, dtype=float)
    u = np.asarray(u, dtype=float)
    parts = [
        float(np.max(np.abs(x[0] - np.asarray(case.x0)))),
        float(np.max(np.abs(u) - case.u_bound, initial=0.0)),
        float(np.max(np.abs(x[1:] - step(case, x[:-1], u)))),
    ]
    if problem == "origin":
        parts.append(float(max(abs(x[n, 0] - case.target), abs(x[n, 1]))))
        if rolled:
            xr = rollout(case, u, n)
            parts.append(float(max(abs(xr[n, 0] - case.target), abs(xr[n, 1]))))
    else:
        over = np.abs(x[n:, 0] - case.target) - case.band
        parts.append(float(max(np.max(over, initial=0.0), abs(x[horizon, 1]))))
    return max(parts)


#: A named way to make a starting point ``(x, u)`` for a solve.
Start = tuple[str, Callable[[], tuple[NDArray, NDArray]]]


def _same(guess: tuple[NDArray, NDArray]) -> tuple[NDArray, NDArray]:
    """The given starting point itself."""
    return guess


@functools.cache
def _source_digest() -> str:
    """SHA-256 of the sources that build the NLP (this module, the model's equations)."""
    from rwp import jit, model

    h = hashlib.sha256()
    for mod in (sys.modules[__name__], symbolic, model, jit):
        h.update(Path(str(mod.__file__)).read_bytes())
    return h.hexdigest()


@functools.lru_cache(maxsize=8)
def built_nlp(
    model: str, Ts: float, a: float, b: float, u_bound: float, H: int, opts: tuple
) -> Any:
    """IPOPT on the multiple-shooting NLP of eq. (4) over ``H`` steps, built once per
    process for each (model, ``Ts``, ``a``, ``b``, ``U``, ``H``, options).

    A pure function of its arguments: the built solver keeps no state between calls that
    changes a later solve (each call starts IPOPT afresh from the given point and bounds),
    so sharing it gives the same solves as building one per problem. Building one costs
    about 0.1 s, as much as a solve; the cache keeps the last 8.
    """
    import casadi as ca  # here, not at module import: it costs ~0.2 s of start-up

    X = ca.SX.sym("X", 2, H + 1)
    U = ca.SX.sym("U", 1, H)
    f1, f2 = symbolic.step(model, X[0, :H], X[1, :H], U, Ts, a, b)
    g1, g2 = X[0, 1:] - f1, X[1, 1:] - f2
    nlp = {
        "x": ca.vertcat(ca.vec(X), ca.vec(U)),
        "f": ca.sumsqr(U) / (H * u_bound**2),
        "g": ca.vec(ca.vertcat(g1, g2)),
    }
    return ca.nlpsol("timeopt", "ipopt", nlp, dict(opts))


class TimeOptimal:
    """The multiple-shooting NLP of one case over a fixed horizon ``H``, re-solved per ``n``.

    Parameters
    ----------
    case : Case
    horizon : int
        ``H``: number of steps (``H + 1`` samples).
    problem : {"origin", "band"}
    max_iter : int
        IPOPT iteration limit per solve.
    check_tol : float
        Largest roll-out violation (rad, rad/s) that still counts as feasible.
    cache : SolveCache, optional
        Where solves are stored by the digest of their inputs
        (:mod:`rwp.limits.solve_cache`); a stored solve is returned as IPOPT returned it.
    """

    def __init__(
        self,
        case: Case,
        horizon: int,
        problem: str,
        *,
        max_iter: int = 1000,
        check_tol: float = 1e-6,
        cache: SolveCache | None = None,
    ) -> None:
        if problem not in PROBLEMS:
            raise ValueError(f"problem must be one of {PROBLEMS}, got {problem!r}")
        if horizon < 2:
            raise ValueError(f"horizon must be at least 2, got {horizon!r}")
        self.case, self.horizon, self.problem = case, int(horizon), problem
        self.check_tol = check_tol
        import casadi as ca  # here, not at module import: it costs ~0.2 s of start-up

        H = self.horizon
        self._opts: dict[str, Any] = {
            "print_time": False,
            "ipopt.print_level": 0,
            "ipopt.sb": "yes",
            "ipopt.max_iter": int(max_iter),
            "ipopt.tol": 1e-10,
            "ipopt.constr_viol_tol": 1e-10,
        }
        self._built: Any = None  # the CasADi solver, built at the first solve not cached
        self._cache = cache
        self._digest = ""
        if cache is not None:
            version = str(getattr(ca, "__version__", ""))
            parts = [version, sorted(self._opts.items()), self.problem, H, _source_digest()]
            parts += [float(v).hex() for v in (case.a, case.b, case.Ts, case.u_bound,
                                               *case.x0, case.target, case.band)]  # fmt: skip
            text = json.dumps([*parts, case.model])
            self._digest = hashlib.sha256(text.encode()).hexdigest()

    @property
    def _solver(self) -> Any:
        """IPOPT on the multiple-shooting NLP (built when first needed: a run whose solves
        all come from the cache builds none). The NLP depends on the case only through its
        model, plant, bound and horizon (x(0), the target and the band enter the bounds), so
        cases alike in these share one built solver (:func:`built_nlp`)."""
        if self._built is None:
            c = self.case
            key = (c.model, c.Ts, c.a, c.b, c.u_bound, self.horizon)
            self._built = built_nlp(*key, tuple(sorted(self._opts.items())))
        return self._built

    @_solver.setter
    def _solver(self, solver: Any) -> None:
        self._built = solver

    # ------------------------------------------------------------------ bounds and guesses

    def bounds(self, n: int) -> tuple[NDArray, NDArray]:
        """Variable bounds for sample index ``n`` (see the module docstring)."""
        H, c = self.horizon, self.case
        lo_x = np.full((H + 1, 2), -np.inf)
        hi_x = np.full((H + 1, 2), np.inf)
        lo_x[0] = hi_x[0] = c.x0
        lo_u = np.full(H, -c.u_bound)
        hi_u = np.full(H, c.u_bound)
        if self.problem == "origin":
            # Fix x_N and the later inputs only: the later states stay free variables that
            # the dynamics pin to the target (fixing them too would leave constraints
            # between constants, which IPOPT cannot treat).
            lo_x[n] = hi_x[n] = (c.target, 0.0)
            lo_u[n:] = hi_u[n:] = 0.0
        else:
            lo_x[max(n, 1) :, 0] = c.target - c.band
            hi_x[max(n, 1) :, 0] = c.target + c.band
            lo_x[H, 1] = hi_x[H, 1] = 0.0
        return np.concatenate([lo_x.ravel(), lo_u]), np.concatenate([hi_x.ravel(), hi_u])

    def linear_guess(self, n: int) -> tuple[NDArray, NDArray]:
        """States moving linearly from ``x(0)`` to the target in ``n`` samples, ``u = 0``."""
        H, c = self.horizon, self.case
        n = max(1, min(n, H))
        x = np.empty((H + 1, 2))
        x[: n + 1, 0] = np.linspace(c.x0[0], c.target, n + 1)
        x[n + 1 :, 0] = c.target
        x[:, 1] = 0.0
        x[:n, 1] = (c.target - c.x0[0]) / (n * c.Ts)
        return x, np.zeros(H)

    def resampled_guess(self, solve: Solve, n: int) -> tuple[NDArray, NDArray]:
        """A feasible solve at ``solve.n`` stretched in time so its event falls at ``n``."""
        assert solve.x is not None and solve.u is not None
        H = self.horizon
        j = np.arange(H + 1, dtype=float)
        src = np.where(j <= n, j * solve.n / max(n, 1), j - n + solve.n)
        src = np.clip(src, 0, H)
        grid = np.arange(H + 1, dtype=float)
        x = np.stack([np.interp(src, grid, solve.x[:, i]) for i in range(2)], axis=1)
        u = np.interp(src[:-1], grid[:-1], solve.u)
        return x, u

    # ------------------------------------------------------------------ solving

    def solve(self, n: int, guess: tuple[NDArray, NDArray], start: str = "") -> Solve:
        """Solve the NLP at sample index ``n`` from ``guess = (x, u)`` and check it."""
        if not 0 <= n <= self.horizon:
            raise ValueError(f"n must lie in [0, {self.horizon}], got {n!r}")
        lbx, ubx = self.bounds(n)
        x0 = np.concatenate([np.asarray(guess[0], float).ravel(), np.asarray(guess[1], float)])
        x0 = np.clip(x0, lbx, ubx)
        got = self._ipopt(x0, lbx, ubx)
        w, status = got.w, got.status
        H = self.horizon
        x = w[: 2 * (H + 1)].reshape(H + 1, 2)
        u = w[2 * (H + 1) :]
        finite = bool(np.all(np.isfinite(w)))
        ok = status in SUCCESS_STATUSES and finite
        residual = self.check(n, x, u) if ok else float("nan")
        feasible = ok and residual <= self.check_tol
        violation = (
            _residual(self.case, self.problem, n, H, x, u, rolled=False) if finite else math.nan
        )
        return Solve(
            problem=self.problem,
            n=int(n),
            horizon=H,
            status=status,
            iterations=got.iterations,
            seconds=got.seconds,
            residual=residual,
            feasible=feasible,
            start=start,
            violation=violation,
            x=x if feasible else None,
            u=u if feasible else None,
        )

    def _ipopt(self, x0: NDArray, lbx: NDArray, ubx: NDArray) -> Stored:
        """IPOPT's point, status, iterations and wall time, from the cache where stored."""
        key = solve_key(self._digest, lbx, ubx, x0) if self._cache is not None else ""
        if self._cache is not None:
            hit = self._cache.load(key, x0.size)
            if hit is not None:
                return hit
        t0 = time.perf_counter()
        out = self._solver(x0=x0, lbx=lbx, ubx=ubx, lbg=0.0, ubg=0.0)
        seconds = time.perf_counter() - t0
        stats = self._solver.stats()
        got = Stored(
            w=np.asarray(out["x"], dtype=float).ravel(),
            status=str(stats.get("return_status", "unknown")),
            iterations=int(stats.get("iter_count", -1)),
            seconds=seconds,
        )
        if self._cache is not None:
            self._cache.store(key, got)
        return got

    def minimum(
        self,
        first_guess: tuple[NDArray, NDArray] | None = None,
        *,
        hi: int | None = None,
        lo: int = 0,
        max_shrink: float = 0.8,
    ) -> Minimum:
        """Fewest samples ``n`` in ``(lo, hi]`` with a feasible solve, by bisection.

        ``hi`` (default ``H``) is solved first from ``first_guess`` (default the linear
        guess), then from the linear guess if that fails; if both fail, ``H`` is tried the
        same way. Each later ``n`` starts from the nearest feasible solve stretched to
        ``n``, and is never below ``max_shrink`` times it (a guess squeezed much more in
        time makes IPOPT fail for want of a start, not for want of a solution). ``n* - 1``
        is re-tried from the linear guess before ``n*`` is reported.
        """
        hi = self.horizon if hi is None else int(hi)
        solves: list[Solve] = []
        if self._trivial():
            return Minimum(self.problem, 0, "trivial", ())

        def attempt(n: int, starts: list[Start]) -> Solve | None:
            for name, make in starts:
                s = self.solve(n, make(), start=name)
                solves.append(s)
                if s.feasible:
                    return s
            return None

        tops = [hi] if hi == self.horizon else [hi, self.horizon]
        best = None
        for top in tops:
            starts: list[Start] = [("linear", functools.partial(self.linear_guess, top))]
            if first_guess is not None:
                starts.insert(0, ("given", functools.partial(_same, first_guess)))
            best = attempt(top, starts)
            if best is not None:
                break
        if best is None:
            return Minimum(self.problem, None, "none_up_to_horizon", tuple(solves))
        while True:
            while best.n - lo > 1:
                mid = max((lo + best.n) // 2, int(math.ceil(max_shrink * best.n)))
                mid = min(mid, best.n - 1)
                ref = best
                s = attempt(mid, [("stretched", functools.partial(self.resampled_guess, ref, mid))])
                if s is None:
                    lo = mid
                else:
                    best = s
            # Re-check n* - 1 from an independent start before reporting n*.
            below = best.n - 1
            if below <= 0:
                break
            tried = {s.start for s in solves if s.n == below}
            retry: list[Start] = [("linear", functools.partial(self.linear_guess, below))]
            if "stretched" not in tried:
                retry.insert(0, ("stretched", functools.partial(self.resampled_guess, best, below)))
            again = attempt(below, retry)
            if again is None:
                break
            best, lo = again, 0
        below_ok = all(
            s.status == "Infeasible_Problem_Detected" for s in solves if s.n == best.n - 1
        )
        status = "found" if below_ok else "upper_bound"
        return Minimum(self.problem, best.n, status, tuple(solves))

    def check(self, n: int, x: NDArray, u: NDArray) -> float:
        """Largest violation of this problem's constraints at ``n`` by ``(x, u)``."""
        return _residual(self.case, self.problem, n, self.horizon, x, u)

    def _trivial(self) -> bool:
        c = self.case
        if self.problem == "origin":
            return c.x0 == (c.target, 0.0)
        return False
