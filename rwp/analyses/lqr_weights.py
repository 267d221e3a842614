"""Why the LQR baseline has the weights it has: Bryson's rule from the bound and the angle.

The LQR baseline (``rwp.controllers.lqr``, not in the paper) minimises
``sum x^T diag(q1, q2) x + r u^2`` on the Euler model eq. (4) linearised at the origin.
Bryson's rule (Bryson & Ho, *Applied Optimal Control*, 1975, sec. 5.4) weighs each
quantity by the inverse square of its largest acceptable value:
``q1 = 1 / x1_max^2``, ``q2 = 1 / x2_max^2``, ``r = 1 / u_max^2``. The LQR gain is unchanged
when all three are multiplied by one constant, so the weights are stated with ``r = 1``:
``q1 = (u_max / x1_max)^2``, ``q2 = (u_max / x2_max)^2``.

The committed weights ``q1 = 1e4, q2 = 1e2, r = 1`` are Bryson's rule with
``x1_max = 0.1 rad`` (the size of ref. [8]'s initial angle, 0.12 rad), ``x2_max = 1 rad/s``
and ``u_max = 10`` (the paper's bound |u| <= 10). Analyses that run the LQR declare these
three values (``lqr_weights`` in their config); a config whose LQR weights do not follow
from them is refused, and the rationale is written to the analysis summary.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Annotated, Any

from pydantic import BaseModel, ConfigDict, Field

from rwp import controllers as controllers_registry
from rwp.spec.schema import ControllerSpec

Positive = Annotated[float, Field(gt=0, allow_inf_nan=False)]


class BrysonWeights(BaseModel):
    """The largest acceptable ``|x1|`` [rad], ``|x2|`` [rad/s] and ``|u|`` of Bryson's rule."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    x1_max_rad: Positive = 0.1
    x2_max_rad_s: Positive = 1.0
    u_max: Positive = 10.0

    def weights(self) -> dict[str, float]:
        """``{q1, q2, r}`` of Bryson's rule, scaled to ``r = 1``."""
        return {
            "q1": (self.u_max / self.x1_max_rad) ** 2,
            "q2": (self.u_max / self.x2_max_rad_s) ** 2,
            "r": 1.0,
        }

    def statement(self) -> str:
        w = self.weights()
        return (
            f"LQR weights by Bryson's rule: q1 = (u_max/x1_max)^2 = {w['q1']:g}, "
            f"q2 = (u_max/x2_max)^2 = {w['q2']:g}, r = 1, with x1_max = {self.x1_max_rad:g} "
            f"rad (ref. [8]'s initial angle is 0.12 rad), x2_max = {self.x2_max_rad_s:g} "
            f"rad/s and u_max = {self.u_max:g} (the paper's bound); not tuned on any result."
        )


def check_lqr_weights(controllers: Sequence[ControllerSpec], rule: BrysonWeights) -> None:
    """Refuse an LQR controller whose ``q1, q2, r`` differ from Bryson's (rel. 1e-9)."""
    want = rule.weights()
    for c in controllers:
        if c.law != "lqr":
            continue
        resolved = controllers_registry.get("lqr").resolve_params(c.params, 1)  # with defaults
        got = {k: float(resolved[k][0]) for k in want}
        if not all(math.isclose(got[k], want[k], rel_tol=1e-9) for k in want):
            raise ValueError(
                f"controller {c.label!r}: LQR weights {got} do not follow Bryson's rule "
                f"from lqr_weights ({want})"
            )


def lqr_summary(controllers: Sequence[ControllerSpec], rule: BrysonWeights) -> dict[str, Any]:
    """The ``lqr_weights`` summary entry: the rule's inputs, weights and a sentence."""
    return {
        "rule": "bryson",
        "x1_max_rad": rule.x1_max_rad,
        "x2_max_rad_s": rule.x2_max_rad_s,
        "u_max": rule.u_max,
        **rule.weights(),
        "controllers": [c.label for c in controllers if c.law == "lqr"],
        "statement": rule.statement(),
    }
