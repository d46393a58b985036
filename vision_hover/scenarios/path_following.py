"""The scenario schema of kind ``path-following`` (Chapter 4): the path, the timing law, the
controller's gains and the metrics' windows, over the truth-fed sections. The episode:
:mod:`vision_hover.episode.path_following`."""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field, field_validator, model_validator

from vision_hover.config import ConfigModel
from vision_hover.control.path_following_timing import Bump, TimingLaw
from vision_hover.control.references import Curve, StraightLine, horizontal_lemniscate
from vision_hover.scenarios.command_link import CommandLinkConfig, GustConfig
from vision_hover.scenarios.tracking import SigmoidConfig, ThesisDisturbanceConfig
from vision_hover.scenarios.truth_fed import TruthFedScenario

Vec3 = tuple[float, float, float]


class PathConfig(ConfigModel):
    """The path p_d(gamma) in the thesis frame T (z down), unit speed in gamma."""

    shape: Literal["lemniscate", "line"] = "lemniscate"
    lemniscate_offset_down_m: float = Field(1.0, description="third coordinate of the lemniscate (printed: 1)")
    line_start_T: Vec3 = Field((0.0, 0.0, -1.0), description="line point at gamma = 0, T frame, m")
    line_direction_T: Vec3 = Field((1.0, 0.0, 0.0), description="line direction, T frame")

    @field_validator("line_direction_T")
    @classmethod
    def _a_direction(cls, v: Vec3) -> Vec3:
        length = float(np.linalg.norm(v))
        if not (length > 0 and np.isfinite(length)):
            raise ValueError("the line's direction must be a non-zero vector of finite length")
        return v

    def build(self) -> Curve:
        if self.shape == "lemniscate":
            return horizontal_lemniscate(self.lemniscate_offset_down_m)
        return StraightLine(np.array(self.line_start_T), np.array(self.line_direction_T))


class TimingConfig(ConfigModel):
    """Timing law (4.23) and reference speed gamma_r' = V Psi_{wait}(|z1|) (Section 4.4.1)."""

    k1: float = Field(1.0, gt=0, description="k_gamma, 1/s")
    k3: float = Field(1.0, ge=0, description="cubic gain of (4.23)")
    V: float = Field(1.0, ge=0, description="path speed, m/s (0: hover)")
    A: float = Field(0.5, gt=0, description="bump A on the trigger, m/s^2 (not printed)")
    B: float = Field(1.0, gt=0, description="bump B on the trigger, m/s^2 (not printed)")
    M: float = Field(1.0, description="offset M != 0 of (4.23), m/s^2 (not printed)")
    wait_A: float = Field(0.5, gt=0, description="Psi_{0.5,1}(|z1|): A, m")
    wait_B: float = Field(1.0, gt=0, description="Psi_{0.5,1}(|z1|): B, m")
    trigger: Literal["v2w", "v2"] = Field("v2w", description="v2w: |(v2, w)| (corrected, D5); v2: as printed")
    gamma0: float = 0.0
    gamma_dot0: float = 1.0

    @model_validator(mode="after")
    def _bumps_and_offset(self) -> TimingConfig:
        for (an, a), (bn, b) in ((("A", self.A), ("B", self.B)), (("wait_A", self.wait_A), ("wait_B", self.wait_B))):
            if not a < b:
                raise ValueError(f"a bump Psi_{{A,B}} needs 0 < A < B, got {an} = {a:g}, {bn} = {b:g}")
        if self.M == 0:
            raise ValueError("the offset M of (4.23) must not be 0")
        return self

    def build(self) -> TimingLaw:
        return TimingLaw(self.k1, self.k3, self.V, Bump(self.A, self.B), self.M, Bump(self.wait_A, self.wait_B),
                         self.trigger)


class PathControllerConfig(ConfigModel):
    """Gains of Section 4.4.1 (k_b2 = k_b1 / k_a) and the yaw gains l1 = l2 = 1."""

    actuation: Literal["rate", "torque"] = "torque"
    rate_hz: float = Field(250.0, gt=0, description="controller update rate, Hz (the law is stiff: >= 250)")
    k2: float = Field(3.0, gt=0)
    k3: float = Field(1.0, gt=0)
    k4: float = Field(3.0, gt=0)
    ka: float = Field(20.0, gt=0)
    kb1: float = Field(1.0, gt=0)
    kb2: float = Field(0.05, gt=0)
    l1: float = Field(1.0, gt=0)
    l2: float = Field(1.0, gt=0)
    sigma: SigmoidConfig = SigmoidConfig(M=2.0, r=1.0)
    timing: TimingConfig = TimingConfig()


class PathMetricsConfig(ConfigModel):
    steady_state_start_s: float = Field(15.0, ge=0, description="start of the steady-state window, s")
    converged_position_m: float = Field(0.05, gt=0, description="error that counts as converged, m")
    settled_fraction: float = Field(0.05, gt=0, lt=1, description="errors_settled_s: every backstepping error "
                                    "z1..z4 stays below this fraction of its own peak (the 5 % settling time)")


class Config(TruthFedScenario):
    """Scenario of kind ``path-following``."""

    path: PathConfig = PathConfig()
    thesis_disturbance: ThesisDisturbanceConfig = ThesisDisturbanceConfig()
    controller: PathControllerConfig = PathControllerConfig()
    metrics: PathMetricsConfig = PathMetricsConfig()
    command_link: CommandLinkConfig | None = Field(None, description="the radio link of the Blade mQX experiments "
                                                   "(Sec. 3.5); None: the vehicle receives the held command")
    gust: GustConfig | None = Field(None, description="a fan's gust with onset, rise and turbulence (Sec. 4.4.2)")
    thesis_figures: dict[str, float] = Field(default_factory=dict, description="the thesis's quoted numbers")
