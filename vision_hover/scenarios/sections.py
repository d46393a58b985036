"""The sections every kind with a rigid-body vehicle shares, one vocabulary for all of them
(vision and the four truth-fed kinds): ``vehicle``, ``initial`` and the gyro noise model.

Frames and units are in the field names (docs/conventions.md): W is the world (z up, gravity -z),
B the body (x forward, y left, z up); a vector's name ends in its frame (``p_W``, ``omega_B``,
``bias_B``), a scalar's in its unit (``mass_kg``, ``noise_sigma_rad_s``). Attitudes are
roll-pitch-yaw in degrees, R_WB = Rz(yaw) Ry(pitch) Rx(roll)
(:func:`vision_hover.geometry.rotations.rotation_from_rpy_deg`).
"""

from __future__ import annotations

import numpy as np
from pydantic import Field, field_validator

from vision_hover.config import ConfigModel
from vision_hover.geometry.rotations import rotation_from_rpy_deg
from vision_hover.messages import RigidBodyState
from vision_hover.world.rigid_body import GRAVITY, RigidBodyParams

Array = np.ndarray
Vec3 = tuple[float, float, float]


class VehicleConfig(ConfigModel):
    """The rigid body (scenario section ``vehicle``): mass, principal inertia, gravity."""

    mass_kg: float = Field(..., gt=0, description="vehicle mass, kg")
    inertia_diag_kg_m2: Vec3 = Field(..., description="principal moments of inertia diag(J) in B, kg m^2")
    gravity_m_s2: float = Field(GRAVITY, ge=0, description="gravitational acceleration along -z of W, m/s^2")

    @field_validator("inertia_diag_kg_m2")
    @classmethod
    def _positive_inertia(cls, v: Vec3) -> Vec3:
        if min(v) <= 0:
            raise ValueError("the principal moments of inertia must be three numbers > 0 (kg m^2)")
        return v

    def params(self) -> RigidBodyParams:
        """The plant's :class:`RigidBodyParams`."""
        return RigidBodyParams(self.mass_kg, np.diag(np.array(self.inertia_diag_kg_m2, float)), self.gravity_m_s2)


class InitialStateConfig(ConfigModel):
    """The rigid body's state at t = 0 (scenario section ``initial``), in simulator frames."""

    p_W: Vec3 = Field((0.0, 0.0, 0.0), description="position in W, m")
    v_W: Vec3 = Field((0.0, 0.0, 0.0), description="linear velocity in W, m/s")
    rpy_deg: Vec3 = Field((0.0, 0.0, 0.0), description="roll, pitch, yaw of R_WB = Rz Ry Rx, degrees")
    omega_B: Vec3 = Field((0.0, 0.0, 0.0), description="angular velocity in B, rad/s")

    def R_WB(self) -> Array:
        """The initial attitude (:func:`~vision_hover.geometry.rotations.rotation_from_rpy_deg`)."""
        return rotation_from_rpy_deg(self.rpy_deg)

    def state(self) -> RigidBodyState:
        """The :class:`RigidBodyState` this section describes."""
        return RigidBodyState(np.array(self.p_W, float), np.array(self.v_W, float), self.R_WB(),
                              np.array(self.omega_B, float))


class GyroNoiseConfig(ConfigModel):
    """A rate gyro aligned with B: omega_B + bias_B + white noise
    (:class:`vision_hover.world.sensors.RateGyro`)."""

    bias_B: Vec3 = Field((0.0, 0.0, 0.0), description="constant unknown bias in B, rad/s")
    noise_sigma_rad_s: float = Field(0.0, ge=0, description="white-noise standard deviation per axis and sample, rad/s")
