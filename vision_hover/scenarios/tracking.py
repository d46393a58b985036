"""The scenario schema of kind ``tracking`` (Chapter 3): the reference, the thesis's disturbance b,
the controller's gains and the metrics' windows, over the truth-fed sections
(:mod:`vision_hover.scenarios.truth_fed`). :class:`SigmoidConfig` and the thesis disturbance are
shared with path following. The episode: :mod:`vision_hover.episode.tracking`."""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field

from vision_hover.config import ConfigModel
from vision_hover.control.sigmoid import AlgebraicSigmoid
from vision_hover.control.thesis_frames import disturbance_force_W
from vision_hover.errors import VisionHoverError
from vision_hover.scenarios.command_link import CommandLinkConfig
from vision_hover.scenarios.truth_fed import DisturbanceConfig, TruthFedScenario

Vec3 = tuple[float, float, float]


class SigmoidConfig(ConfigModel):
    """sigma(s) = M r s / sqrt(1 + r^2 s^2): bound M, slope r at 0."""

    M: float = Field(..., gt=0)
    r: float = Field(..., gt=0)

    def build(self) -> AlgebraicSigmoid:
        return AlgebraicSigmoid(self.M, self.r)


class ThesisDisturbanceConfig(ConfigModel):
    """Constant disturbance acceleration b of (3.5) in the thesis frame T (z down), m/s^2,
    switched on at ``start_s``; applied as the world force m F b (added to ``disturbance``)."""

    b: Vec3 = Field((0.0, 0.0, 0.0), description="b in T, m/s^2")
    start_s: float = Field(0.0, ge=0, description="switch-on time, s")


def with_thesis_disturbance(config: TruthFedScenario, dist: ThesisDisturbanceConfig) -> TruthFedScenario:
    """``config`` with the world force m F b added to its ``disturbance`` section."""
    if not np.any(dist.b):
        return config
    if np.any(config.disturbance.force_W) and config.disturbance.start_s != dist.start_s:
        raise VisionHoverError("scenario keys 'disturbance' and 'thesis_disturbance' must switch on at the same time")
    force = np.asarray(config.disturbance.force_W) + disturbance_force_W(config.vehicle.mass_kg, np.array(dist.b))
    section = DisturbanceConfig(force_W=tuple(float(x) for x in force), start_s=dist.start_s)
    return config.model_copy(update={"disturbance": section})


class ReferenceConfig(ConfigModel):
    """The inclined lemniscate of Section 3.6 at speed V."""

    speed_m_s: float = Field(1.0, gt=0, description="V, m/s")


class TrackingControllerConfig(ConfigModel):
    """Gains of Theorems 15/16 (defaults: Section 3.6.1) and the projection (3.17)."""

    actuation: Literal["rate", "torque"] = "torque"
    rate_hz: float = Field(200.0, gt=0, description="controller update rate, Hz")
    k3: float = Field(4.0, gt=0)
    k4: float = Field(5.0, gt=0)
    kb1: float = Field(1.0, gt=0)
    kb2: float = Field(1.0, gt=0)
    sigma: SigmoidConfig = SigmoidConfig(M=1.0, r=1.0)
    rho: SigmoidConfig = SigmoidConfig(M=1.0, r=2.0)
    B: float = Field(1.0, gt=0, description="bound B on |b| of Assumption 12, m/s^2 (not printed)")
    eps: float = Field(0.2, gt=0, description="projection boundary layer, m/s^2 (not printed)")
    delta: float = Field(0.1, gt=0, description="projection smoothing delta (not printed)")
    n: int = Field(2, ge=1, description="projection smoothness class C^n")
    thrust_floor_n: float = Field(0.08, gt=0, description="T_min of Assumption 14, N")
    initial_thrust_n: float | None = Field(None, description="T(0), N; null: minimize |z3(0)|")
    on_thrust_floor: Literal["warn", "stop"] = "warn"


class TrackingMetricsConfig(ConfigModel):
    steady_state_start_s: float = Field(10.0, ge=0, description="start of the steady-state window, s")
    converged_position_m: float = Field(0.1, gt=0, description="error that counts as converged, m")


class Config(TruthFedScenario):
    """Scenario of kind ``tracking``."""

    reference: ReferenceConfig = ReferenceConfig()
    thesis_disturbance: ThesisDisturbanceConfig = ThesisDisturbanceConfig()
    command_link: CommandLinkConfig | None = Field(None, description="the radio link of the Blade mQX experiment "
                                                   "(Sec. 3.5); None: the vehicle receives the held command")
    controller: TrackingControllerConfig = TrackingControllerConfig()
    metrics: TrackingMetricsConfig = TrackingMetricsConfig()
    thesis_figures: dict[str, float] = Field(default_factory=dict, description="the thesis's quoted numbers")
