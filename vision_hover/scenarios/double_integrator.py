"""The scenario schema of kind ``double-integrator`` (Appendix A, Proposition 13): which law, its
parameters, the target, the attitude hold and the metrics' windows, over the truth-fed sections.
The episode: :mod:`vision_hover.episode.double_integrator`."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from vision_hover.config import ConfigModel
from vision_hover.scenarios.truth_fed import TruthFedScenario

Vec3 = tuple[float, float, float]


class SaturatedPDConfig(ConfigModel):
    """(A.1): u = -sigma(k1 x1 + k2 x2), sigma(s) = M r s / sqrt(1 + r^2 s^2)."""

    k1: float = Field(1.0, gt=0, description="position gain, 1/s^2")
    k2: float = Field(2.0, gt=0, description="velocity gain, 1/s")
    sigma_max: float = Field(2.0, gt=0, description="bound of u, m/s^2")
    sigma_slope: float = Field(1.0, gt=0, description="sigma'(0)/sigma_max")


class NestedDIConfig(ConfigModel):
    """(3.8): saturations sigma, rho (M r s / sqrt(1 + r^2 s^2)) and Omega's quadratic tail."""

    sigma_max: float = Field(1.5, gt=0, description="Section 3.6: 1.5")
    sigma_slope: float = Field(3.0, gt=0, description="Section 3.6: 3")
    rho_max: float = Field(1.0, gt=0)
    rho_slope: float = Field(2.0, gt=0)
    omega_k: float = Field(1.0, gt=0, description="Omega's tail coefficient (QuadraticTail.k)")


class DIControllerConfig(ConfigModel):
    """Which law, its parameters, the target and the attitude hold."""

    rate_hz: float = Field(100.0, gt=0, description="controller update rate, Hz")
    law: Literal["appendix-a", "prop13"] = Field("prop13", description="Appendix A.1 or Proposition 13 (3.8)")
    target_p_W: Vec3 = Field((0.0, 0.0, 1.0), description="target position in W, m")
    appendix_a: SaturatedPDConfig = SaturatedPDConfig()
    prop13: NestedDIConfig = NestedDIConfig()
    attitude_kp: float = Field(2.0, gt=0, description="attitude hold: torque per unit vee(R - R^T)/2, N m")
    attitude_kd: float = Field(1.0, gt=0, description="attitude hold: torque per rad/s, N m s")


class DIMetricsConfig(ConfigModel):
    """How the figures in metrics.json are computed."""

    steady_state_start_s: float = Field(20.0, ge=0, description="start of the steady-state window, s")
    converged_position_m: float = Field(0.02, gt=0, description="position error that counts as converged, m")


class Config(TruthFedScenario):
    """Scenario of kind ``double-integrator``."""

    controller: DIControllerConfig = DIControllerConfig()
    metrics: DIMetricsConfig = DIMetricsConfig()
