"""Appendix 1 of the paper: the MATLAB/OCTAVE script, reproduced two independent ways.

:func:`run_appendix` is the documented one-call reproduction through the package: the
general inverse optimal control law, Eqs. (8)-(11), with the appendix's drift (``f_variant =
"appendix"``, line 12: ``Ts*a*x2 + x1`` in the first row), the appendix's non-symmetric
``Q = [12e3, 2e4; 32e6, 12e5]`` (line 9), ``x1(0) = 76 deg`` (line 6), ``|u| <= 10``
(lines 18-22) and ``N = 1000`` (line 2), simulated by :func:`rwp.sim.simulate`.

:func:`appendix_script` is a literal, line-by-line transcription of the MATLAB loop in plain
Python (scalar arithmetic, a ``for`` loop, MATLAB's 1-based ``k`` shifted to 0-based), with
no use of the simulator, the model or the controller registry. It serves as the independent
check of :func:`run_appendix`. Like the script, it never assigns ``u(N)``, which therefore
stays 0; the simulator instead evaluates the law at the last state, so the two agree on
``u[0..N-2]`` and on every state sample.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rwp.controllers.ioc import APPENDIX_Q
from rwp.model import PAPER_A, PAPER_B, PAPER_TS
from rwp.sim import simulate
from rwp.sim.batch import Trajectories

#: Appendix 1, line 2.
APPENDIX_N = 1000
#: Appendix 1, line 6 (degrees).
APPENDIX_X1_0_DEG = 76.0
#: Appendix 1, lines 18-22.
APPENDIX_U_BOUND = 10.0


def appendix_x0() -> NDArray:
    """Initial state of Appendix 1, line 6, computed as MATLAB does: ``76 * pi/180``."""
    return np.array([[APPENDIX_X1_0_DEG * np.pi / 180, 0.0]])


def run_appendix(n_samples: int = APPENDIX_N) -> Trajectories:
    """Reproduce Appendix 1 with the package: Eqs. (8)-(11), appendix f, ``|u| <= 10``.

    Parameters
    ----------
    n_samples : int
        Number of samples ``N`` (Appendix 1: 1000).

    Returns
    -------
    Trajectories
        One run. Sample ``k`` is MATLAB's index ``k + 1``; ``u[N-1]`` is the law at the last
        state (the script leaves ``u(N) = 0``).
    """
    (q11, q12), (q21, q22) = APPENDIX_Q
    return simulate(
        "ioc_general",
        appendix_x0(),
        n_samples,
        params={"q11": q11, "q12": q12, "q21": q21, "q22": q22},
        options={"f_variant": "appendix"},
        u_bound=APPENDIX_U_BOUND, backend="numpy",
    )


class AppendixScriptResult(NamedTuple):
    """The three arrays of Appendix 1 (lines 4-5), each of length ``N``."""

    x1: NDArray
    x2: NDArray
    u: NDArray


def appendix_script(
    N: int = APPENDIX_N,
    a: float = PAPER_A,
    b: float = PAPER_B,
    Ts: float = PAPER_TS,
    x1_0_deg: float = APPENDIX_X1_0_DEG,
    Q: ArrayLike = APPENDIX_Q,
    u_max: float = APPENDIX_U_BOUND,
) -> AppendixScriptResult:
    """Literal transcription of the MATLAB loop of Appendix 1 (lines 2-26).

    Written out by hand on purpose, as an independent check of :func:`run_appendix`; each
    statement carries the number of the MATLAB line it transcribes. It is the one place
    outside :mod:`rwp.model` and the laws that writes eq. (4) and the drift again, and
    deliberately so: it keeps the script's own order of operations (line 24 adds ``x2``
    last), so it checks the package's equations instead of repeating them. The plant update
    (lines 23-25) is Eq. (4); the controller (lines 12-17) is Eqs. (8a), (8b) and (11) with
    the appendix's drift.
    """
    x1 = np.zeros(N)  # line 4
    x2 = np.zeros(N)
    u = np.zeros(N)  # line 5
    x1[0] = x1_0_deg * np.pi / 180  # line 6
    x2[0] = 0.0
    Q = np.asarray(Q, dtype=float)  # line 9
    for k in range(1, N):  # line 11: for k = 2:N
        sin_x1 = np.sin(x1[k - 1])  # sin(x1(k-1)) of lines 13 and 24, the same value
        fxk = np.array([[Ts * a * x2[k - 1] + x1[k - 1]], [Ts * a * sin_x1 + x2[k - 1]]])  # 12-13
        gxk = np.array([[0.0], [-Ts * b]])  # line 14
        hxk = gxk.T @ Q @ fxk  # line 15
        jxk = (1 / 2) * gxk.T @ Q @ gxk  # line 16
        u[k - 1] = (-np.linalg.inv(1 + jxk) @ hxk)[0, 0]  # line 17
        if u[k - 1] > u_max:  # lines 18-22
            u[k - 1] = u_max
        elif u[k - 1] < -u_max:
            u[k - 1] = -u_max
        x1[k] = Ts * x2[k - 1] + x1[k - 1]  # line 23
        x2[k] = Ts * a * sin_x1 - Ts * b * u[k - 1] + x2[k - 1]  # lines 24-25
    return AppendixScriptResult(x1=x1, x2=x2, u=u)
