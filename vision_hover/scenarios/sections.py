"""The sections every kind with a rigid-body vehicle shares, one vocabulary for all of them
(vision and the four truth-fed kinds): ``vehicle``, ``initial``, the gyro noise model, and the world forces:
a switched constant force (:class:`DisturbanceConfig`: section ``disturbance`` of the truth-fed kinds), a gust's
time profile (:class:`GustProfileConfig`: section ``gust`` of kind ``path-following`` gives its mean as the
thesis's b, :class:`vision_hover.scenarios.command_link.GustConfig`), and the two together as the vision
kind's ``wind`` (:class:`WindConfig`, a world force in N). The force models: :mod:`vision_hover.world.gust`.

Frames and units are in the field names (docs/conventions.md): W is the world (z up, gravity -z),
B the body (x forward, y left, z up); a vector's name ends in its frame (``p_W``, ``omega_B``,
``bias_B``), a scalar's in its unit (``mass_kg``, ``noise_sigma_rad_s``). Attitudes are
roll-pitch-yaw in degrees, R_WB = Rz(yaw) Ry(pitch) Rx(roll)
(:func:`vision_hover.geometry.rotations.rotation_from_rpy_deg`).
"""

from __future__ import annotations

import numpy as np
from pydantic import Field, field_validator, model_validator

from vision_hover.config import ConfigModel
from vision_hover.geometry.rotations import rotation_from_rpy_deg
from vision_hover.messages import RigidBodyState
from vision_hover.world.gust import GustForce, GustSettings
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


class DisturbanceConfig(ConfigModel):
    """Constant world force switched on at ``start_s`` (a fan or gust)."""

    force_W: Vec3 = Field((0.0, 0.0, 0.0), description="constant force in W, N")
    start_s: float = Field(0.0, ge=0, description="time the force switches on, s")


class GustProfileConfig(ConfigModel):
    """A gust's time profile and turbulence (:mod:`vision_hover.world.gust`); a subclass names its mean."""

    start_s: float = Field(..., ge=0, description="gust onset (the fan switched on), s")
    rise_s: float = Field(0.0, ge=0, description="linear rise to the full force, s")
    duration_s: float | None = Field(None, ge=0, description="full force held this long after the rise; None: "
                                     "to the end of the run")
    fall_s: float = Field(0.0, ge=0, description="linear fall after the hold, s")
    turbulence_fraction: float = Field(0.0, ge=0, description="turbulence std per world axis / |mean force|")
    turbulence_time_s: float = Field(0.1, gt=0, description="turbulence correlation time, s")

    def settings_for(self, force_W: Array) -> GustSettings:
        """The :class:`~vision_hover.world.gust.GustSettings` of this profile around the mean world force [N]."""
        f = np.asarray(force_W, dtype=float)
        return GustSettings((float(f[0]), float(f[1]), float(f[2])), self.start_s, self.rise_s, self.duration_s,
                            self.fall_s, self.turbulence_fraction, self.turbulence_time_s)


class WindGustConfig(GustProfileConfig):
    """The gust of a vision scenario's ``wind``: its mean as a world force [N] and the profile of
    :class:`GustProfileConfig`."""

    force_W: Vec3 = Field(..., description="mean gust force in W once risen, N")

    @model_validator(mode="after")
    def _turbulence_needs_a_mean(self) -> WindGustConfig:
        if self.turbulence_fraction > 0.0 and not any(self.force_W):
            raise ValueError("turbulence_fraction > 0 needs a non-zero force_W: the turbulence's standard deviation "
                             "is turbulence_fraction x |force_W|")
        return self


class WindConfig(DisturbanceConfig):
    """Wind on the vehicle of a vision scenario (section ``wind``): a world force [N] at the centre of mass, the
    constant part of :class:`DisturbanceConfig` (``force_W`` from ``start_s`` on) plus an optional ``gust``
    (:class:`WindGustConfig`); the turbulence draws from the scenario seed's own stream ``wind``
    (:class:`vision_hover.world.gust.GustForce`)."""

    gust: WindGustConfig | None = Field(None, description="a gust on top of the constant force (None: none)")

    def forces(self, dt: float, n_steps: int, rng: np.random.Generator) -> Array | None:
        """(n_steps, 3): the world force at each physics step of length ``dt`` [N]; None when there is none."""
        gust = None if self.gust is None else self.gust.settings_for(np.asarray(self.gust.force_W, dtype=float))
        if gust is None and not any(self.force_W):
            return None
        return GustForce(dt, gust, np.asarray(self.force_W, dtype=float), self.start_s, rng).sequence(n_steps)
