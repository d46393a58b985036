"""The scenario schema of kind ``se3-landmark`` (Chapter 2): the landmarks, the target, the bounds
and gains of (2.15) and the metrics' windows, over the truth-fed sections. The episode:
:mod:`vision_hover.episode.se3_landmark`."""

from __future__ import annotations

from typing import Any

import numpy as np
from pydantic import Field, ValidationInfo, field_validator

from vision_hover.config import ConfigModel
from vision_hover.scenarios.truth_fed import TruthFedScenario

Vec3 = tuple[float, float, float]

SECTION_2_7_LANDMARKS: list[Vec3] = [(5, 0, 0), (0, 2, 0), (0, 0, 3), (-5, 0, 0), (0, -2, 0), (0, 0, -3)]


class TargetConfig(ConfigModel):
    """Desired configuration q* in W: position [m] and attitude (roll, pitch, yaw ZYX) [deg]."""

    p_W: Vec3 = (0.0, 0.0, 0.0)
    rpy_deg: Vec3 = (0.0, 0.0, 0.0)


class SE3ControllerConfig(ConfigModel):
    """Gains and bounds of (2.15)."""

    rate_hz: float = Field(240.0, gt=0, description="controller update rate, Hz")
    max_force_n: float = Field(25.0, gt=0, description="M_f, N (Section 2.7: 25)")
    max_torque_nm: float = Field(5.0, gt=0, description="M_tau, N m (Section 2.7: 5)")
    k_tau: float = Field(0.5, gt=0, lt=1, description="share of delta_tau for potential shaping, (2.13)")
    k_f: float = Field(0.5, gt=0, lt=1, description="share of delta_f for potential shaping, (2.13)")
    kd_tau: Vec3 = Field((1.0, 1.0, 1.0), description="diag(K_d_tau) of Psi_tau, s")
    kd_f: Vec3 = Field((1.0, 1.0, 1.0), description="diag(K_d_f) of Psi_f, s/m")


class SE3MetricsConfig(ConfigModel):
    """How the figures in metrics.json are computed."""

    steady_state_start_s: float = Field(30.0, ge=0, description="start of the steady-state window, s")
    converged_position_m: float = Field(0.05, gt=0, description="position error that counts as converged, m")
    converged_attitude_deg: float = Field(2.0, gt=0, description="attitude error that counts as converged, deg")


class Config(TruthFedScenario):
    """Scenario of kind ``se3-landmark``."""

    landmarks_W: list[Vec3] = Field(SECTION_2_7_LANDMARKS, min_length=4, description="landmarks X in W, m")
    landmark_noise_sigma_m: float = Field(0.0, ge=0, description="noise std on each landmark coordinate, m")
    target: TargetConfig = TargetConfig()
    controller: SE3ControllerConfig = SE3ControllerConfig()
    metrics: SE3MetricsConfig = SE3MetricsConfig()

    @field_validator("landmarks_W")
    @classmethod
    def _not_coplanar(cls, v: list[Vec3]) -> list[Vec3]:
        X = np.array(v, dtype=float)
        if np.linalg.matrix_rank(X[1:] - X[0]) < 3:
            raise ValueError("landmarks must not be coplanar (Assumption 1)")
        return v

    @field_validator("controller")
    @classmethod
    def _force_exceeds_weight(cls, v: Any, info: ValidationInfo) -> Any:
        vehicle = info.data.get("vehicle")
        if vehicle is not None and v.max_force_n <= vehicle.mass_kg * vehicle.gravity_m_s2:
            raise ValueError(
                f"max_force_n = {v.max_force_n} N must exceed the weight m g = "
                f"{vehicle.mass_kg * vehicle.gravity_m_s2:.3f} N, (2.12)"
            )
        return v
