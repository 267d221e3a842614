"""Nonlinear model predictive control on the Euler model eq. (4) under ``|u| <= U`` (CasADi).

A constrained baseline, not in the paper. Every ``block`` samples the controller solves

``min  sum_{j<M} Ts (q1 x1_j^2 + q2 x2_j^2 + r u_j^2) + qf (x1_M^2 + x2_M^2)``

over ``M = blocks * block`` steps of eq. (4) from the measured state, with the input held
over each block of ``block`` samples (move blocking: ``blocks`` decisions) and
``|u| <= U``, by direct multiple shooting and IPOPT, warm-started from the previous
solution shifted by one block; it applies the first block's input for ``block`` samples.
The NLP is built once (the measured state is a parameter). The closed loop runs on eq. (4)
itself (:func:`rwp.model.discrete_step`), with the same sample convention and wheel
integration as :func:`rwp.sim.simulate`; each solve's wall time and IPOPT status are
recorded (a state beyond the simulator's divergence threshold ends the run as diverged),
and a failed solve is kept with its status (its input is still IPOPT's last
iterate, clipped to ``+-U``; the count of failed solves is reported beside the result).

Move blocking and the update period are what keep the cost inside the reproduce budget:
the horizon has to span the manoeuvre (a few hundred samples) while a solve per sample
would be 1000 solves per run.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rwp.limits import symbolic
from rwp.model import DIVERGENCE_THRESHOLD, Plant, discrete_step
from rwp.sim.batch import Trajectories


@dataclass(frozen=True)
class MpcWeights:
    """Stage weights ``q1, q2, r`` and terminal weight ``qf`` of the MPC cost."""

    q1: float = 1.0
    q2: float = 0.01
    r: float = 1e-6
    qf: float = 10.0


@dataclass(frozen=True)
class MpcRun:
    """A closed-loop MPC run: the trajectories and one row per solve."""

    traj: Trajectories
    solve_seconds: NDArray
    solve_status: tuple[str, ...]

    @property
    def n_failed(self) -> int:
        ok = ("Solve_Succeeded", "Solved_To_Acceptable_Level")
        return sum(s not in ok for s in self.solve_status)


class Mpc:
    """The MPC's NLP for one plant, bound and horizon (see the module docstring)."""

    def __init__(
        self,
        plant: Plant,
        u_bound: float,
        blocks: int,
        block: int,
        weights: MpcWeights,
        max_iter: int = 100,
    ) -> None:
        import casadi as ca

        if blocks < 1 or block < 1:
            raise ValueError("blocks and block must be positive")
        self.plant, self.u_bound, self.blocks, self.block = plant, float(u_bound), blocks, block
        M = blocks * block
        self.M = M
        X = ca.SX.sym("X", 2, M + 1)
        V = ca.SX.sym("V", 1, blocks)
        P = ca.SX.sym("P", 2)
        U = ca.repmat(V, block, 1).reshape((1, M))  # u_j = V[j // block]
        Ts = plant.Ts
        x1, x2 = X[0, :M], X[1, :M]
        f1, f2 = symbolic.step("euler", x1, x2, U, Ts, plant.a, plant.b)
        g = ca.vertcat(ca.vec(X[:, 0] - P), ca.vec(ca.vertcat(X[0, 1:] - f1, X[1, 1:] - f2)))
        w = weights
        f = Ts * ca.sum2(w.q1 * x1**2 + w.q2 * x2**2 + w.r * U**2) + w.qf * (
            X[0, M] ** 2 + X[1, M] ** 2
        )
        nlp = {"x": ca.vertcat(ca.vec(X), ca.vec(V)), "f": f, "g": g, "p": P}
        opts: dict[str, Any] = {
            "print_time": False,
            "ipopt.print_level": 0,
            "ipopt.sb": "yes",
            "ipopt.max_iter": int(max_iter),
            "ipopt.warm_start_init_point": "yes",
        }
        self._solver = ca.nlpsol("mpc", "ipopt", nlp, opts)
        n_x = 2 * (M + 1)
        self._lbx = np.concatenate([np.full(n_x, -np.inf), np.full(blocks, -self.u_bound)])
        self._ubx = -self._lbx
        self._n_x = n_x

    def run(self, x0: tuple[float, float], n_samples: int) -> MpcRun:
        """Closed loop of ``n_samples`` samples from ``x0`` (wheel speed from 0)."""
        p, M, blk = self.plant, self.M, self.block
        x = np.full((n_samples, 2), np.nan)
        u = np.full(n_samples, np.nan)
        w = np.zeros(n_samples)
        x[0] = x0
        guess = np.zeros(self._n_x + self.blocks)
        guess[: self._n_x : 2] = x0[0]
        lam_g = None
        seconds, status = [], []
        k, diverged_at = 0, -1
        while k < n_samples and diverged_at < 0:
            args: dict[str, Any] = {"x0": guess, "lbx": self._lbx, "ubx": self._ubx}
            args.update(lbg=0.0, ubg=0.0, p=x[k])
            if lam_g is not None:
                args["lam_g0"] = lam_g
            t0 = time.perf_counter()
            out = self._solver(**args)
            seconds.append(time.perf_counter() - t0)
            status.append(str(self._solver.stats().get("return_status", "unknown")))
            sol = np.asarray(out["x"], dtype=float).ravel()
            lam_g = np.asarray(out["lam_g"], dtype=float).ravel()
            uk = float(np.clip(sol[self._n_x], -self.u_bound, self.u_bound))
            for _ in range(blk):
                if k >= n_samples:
                    break
                u[k] = uk
                if k + 1 < n_samples:
                    x[k + 1] = discrete_step(x[k], uk, p.a, p.b, p.Ts)
                    w[k + 1] = w[k] + p.Ts * p.c * uk
                    if not np.all(np.abs(x[k + 1]) <= DIVERGENCE_THRESHOLD):
                        x[k + 1] = np.nan
                        diverged_at = k + 1
                        break
                k += 1
            # shift the solution by one block for the next warm start
            X = sol[: self._n_x].reshape(M + 1, 2)
            V = sol[self._n_x :]
            Xs = np.concatenate([X[blk:], np.repeat(X[-1:], blk, axis=0)])
            Vs = np.concatenate([V[1:], V[-1:]])
            guess = np.concatenate([Xs.ravel(), Vs])
        traj = Trajectories(
            x1=x[None, :, 0],
            x2=x[None, :, 1],
            u=u[None],
            wheel_speed=w[None],
            Ts=np.array([p.Ts]),
            u_bound=np.array([self.u_bound]),
            diverged=np.array([diverged_at >= 0]),
            diverged_at=np.array([diverged_at]),
        )
        return MpcRun(traj=traj, solve_seconds=np.array(seconds), solve_status=tuple(status))
