"""Config of the ``limits`` analysis (pydantic, unknown keys refused); see
:mod:`rwp.analyses.limits`."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field

from rwp.spec.schema import ControllerSpec, PlantSpec

PositiveFinite = Annotated[float, Field(gt=0, allow_inf_nan=False)]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class SolverConfig(_Strict):
    """IPOPT iteration limit per solve and the roll-out acceptance tolerance."""

    max_iter: Annotated[int, Field(ge=10, le=10000)] = 200
    check_tol: PositiveFinite = 1.0e-6


class HeadlineConfig(_Strict):
    """The experiment and controller label of the report's one line."""

    experiment: str
    controller: str


class BandConfig(_Strict):
    kind: Literal["relative", "absolute"] = "relative"
    value: PositiveFinite = 0.02


class PrintedConfig(_Strict):
    """The printed setup and the practical law run on it."""

    x1_0_deg: float = 76.0
    x2_0: float = 0.0
    u_bound: PositiveFinite = 10.0
    plant: PlantSpec = Field(default_factory=PlantSpec)
    n_samples: Annotated[int, Field(ge=10, le=200000)] = 2500
    #: Steps of the time-optimal NLPs (at most ``n_samples - 1``); the band problem keeps
    #: the bar in the band up to this sample.
    nlp_horizon: Annotated[int, Field(ge=10, le=200000)] = 1500
    band: BandConfig = Field(default_factory=BandConfig)
    controller: ControllerSpec
    band_limit: bool = True


class MpcWeightsConfig(_Strict):
    q1: PositiveFinite = 1.0
    q2: PositiveFinite = 1.0e-3
    r: PositiveFinite = 1.0e-7
    qf: PositiveFinite = 100.0


class MpcConfig(_Strict):
    """The nonlinear MPC baseline (:mod:`rwp.limits.mpc`) and the setups it runs on."""

    setups: list[str] = Field(default_factory=list)
    blocks: Annotated[int, Field(ge=1, le=1000)] = 50
    block: Annotated[int, Field(ge=1, le=1000)] = 10
    weights: MpcWeightsConfig = Field(default_factory=MpcWeightsConfig)
    max_iter: Annotated[int, Field(ge=5, le=10000)] = 100


class RoaRuleConfig(_Strict):
    """The capture box of the ``roa`` analysis (``rwp.analyses.roa.StabilityRule``).

    ``wrap_x1``: x1 tested wrapped (upright after whole turns is upright), the one rule of
    the ``roa`` analysis too; the run refuses a roa result made under the other rule.
    """

    x1_tol_rad: PositiveFinite = 0.0175
    x2_tol_rad_s: PositiveFinite = 0.1
    hold_s: PositiveFinite = 0.1
    wrap_x1: bool = True


class RoaPossibleConfig(_Strict):
    """Region of attraction against the possible, on the ``roa`` analysis's grid."""

    experiment: str = "roa"
    u_bound: PositiveFinite = 10.0
    rule: RoaRuleConfig = Field(default_factory=RoaRuleConfig)
    controller: ControllerSpec
    nlp: bool = True
    #: IPOPT iteration limit of these feasibility solves (a failed one stays "unknown").
    max_iter: Annotated[int, Field(ge=10, le=10000)] = 80


class LimitsConfig(_Strict):
    """Config of the ``limits`` analysis (see the module docstring)."""

    setups: Annotated[list[str], Field(min_length=1)]
    headline: HeadlineConfig
    solver: SolverConfig = Field(default_factory=SolverConfig)
    printed: PrintedConfig
    mpc: MpcConfig = Field(default_factory=MpcConfig)
    roa: RoaPossibleConfig | None = None
