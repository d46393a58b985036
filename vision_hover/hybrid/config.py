"""Scenario model of the ``hybrid-slope`` kind (Chapter 5). Angles in radians."""

from __future__ import annotations

from typing import Literal

from pydantic import Field, model_validator

from vision_hover.config import ConfigModel
from vision_hover.scenarios.base import ScenarioBase

HALF_PI = 1.5707963267948966


class VehicleConfig(ConfigModel):
    """Planar quadrotor (Fig. 5.2)."""

    m: float = Field(1.0, gt=0, description="mass, kg")
    J: float = Field(0.5, gt=0, description="planar moment of inertia, kg m^2")
    l_g: float = Field(0.3, gt=0, description="horizontal CM-to-gear offset l cos(gamma), m")
    gamma: float = Field(0.5235987756, gt=0, lt=HALF_PI, description="gear angle, rad")
    r: float = Field(0.5, gt=0, description="CM-to-motor arm, m")
    F_min: float = Field(0.0, ge=0, description="lower motor force bound, N")
    F_max: float = Field(10.0, gt=0, description="upper motor force bound, N")

    @model_validator(mode="after")
    def _bounds(self) -> VehicleConfig:
        if self.F_max <= self.F_min:
            raise ValueError("F_max must exceed F_min")
        return self


class TerrainConfig(ConfigModel):
    """Slope and friction: the true mu, the controller's nominal mu0 and its bounds."""

    beta: float = Field(0.2, ge=0, lt=HALF_PI, description="slope angle, rad")
    mu: float = Field(0.45, gt=0, description="true Coulomb friction coefficient")
    mu0: float = Field(0.5, gt=0, description="nominal mu used by planner and controllers")
    mu_lo: float = Field(0.44, gt=0, description="lower bound mu^L assumed by the planner")
    mu_hi: float = Field(0.56, gt=0, description="upper bound mu^U assumed by the planner")

    @model_validator(mode="after")
    def _order(self) -> TerrainConfig:
        if not self.mu_lo <= self.mu0 <= self.mu_hi:
            raise ValueError("need mu_lo <= mu0 <= mu_hi")
        return self


class NoiseConfig(ConfigModel):
    """Std. dev. of the additive measurement noise (Section 5.4)."""

    position: float = Field(0.02, ge=0, description="m")
    velocity: float = Field(0.02, ge=0, description="m/s")
    angle: float = Field(0.0198967535, ge=0, description="rad (1.14 deg)")
    rate: float = Field(0.0198967535, ge=0, description="rad/s (1.14 deg/s)")


class GainsConfig(ConfigModel):
    """Low-level controller gains (5.12)-(5.17)."""

    k_LL: float = Field(5.0, gt=0, description="(5.12)")
    tl_Kp: float = Field(3.0, gt=0)
    tl_Kd: float = Field(3.0, gt=0)
    tls_Kp_alpha: float = Field(3.0, gt=0)
    tls_Kd_alpha: float = Field(3.0, gt=0)
    tls_Kp_theta: float = Field(3.0, gt=0)
    tls_Kd_theta: float = Field(3.0, gt=0)
    tls_contact_floor: float = Field(0.5, ge=0, description="N, commanded normal force kept while the TLs "
                                     "reference slides (0: (5.14) as printed); docs/chapter5.md")
    ff_Kp: float = Field(70.0, gt=0)
    ff_Kd: float = Field(0.3, gt=0)
    ff_k1: float = Field(4.0, gt=0)
    ff_k2: float = Field(4.0, gt=0)
    ff_K1: float = Field(0.5, gt=0)
    ff_K2: float = Field(0.3, gt=0)
    ff_lam1: float = Field(1.0, gt=0)
    ff_lam2: float = Field(0.3, gt=0)


class ObstacleConfig(ConfigModel):
    """Box obstacle standing on the ground: x in [x_min, x_max], z <= z_max (inertial, m)."""

    x_min: float
    x_max: float
    z_max: float

    @model_validator(mode="after")
    def _order(self) -> ObstacleConfig:
        if self.x_max <= self.x_min:
            raise ValueError("x_max must exceed x_min")
        return self


class TakeoffConfig(ConfigModel):
    """Robust take-off planner (Section 5.3.2)."""

    margin_force: float = Field(0.15, gt=0, description="N")
    margin_torque: float = Field(0.4, gt=0, description="N m")
    margin_contact: float = Field(1.0, gt=0, description="N, normal force while sliding; F_perp at lift-off")
    margin_liftoff: float = Field(2.0, gt=0, description="N, separation m zetadd_A of gear A at lift-off")
    margin_angle: float = Field(0.05, gt=0, description="rad")
    margin_speed: float = Field(0.05, gt=0, description="m/s")
    margin_distance: float = Field(0.05, gt=0, description="m")
    margin_actuator: float = Field(0.0, ge=0, description="N below F_max (TL, TLs)")
    margin_actuator_ff: float = Field(2.0, ge=0, description="N inside [F_min, F_max] in FF (feedback room)")
    getaway: float = Field(0.3, ge=0, description="m slid up-slope before lift-off")
    tilt_at_slip: float = Field(0.3, gt=0, lt=HALF_PI, description="rad")
    rate_at_liftoff: float = Field(0.5, gt=0, description="rad/s")
    hover_dx: float = Field(0.5, description="hover point from lift-off CM, m")
    hover_dz: float = Field(1.0, gt=0, description="m")
    rate_max: float = Field(40.0, gt=0, description="|v| bound in LL, N/s")
    w_u: float = Field(1.0, ge=0, description="weight of integral ||u||^2")
    n_nodes: int = Field(16, ge=5, le=40, description="collocation nodes per maneuver (FF: at least 20)")
    solver: Literal["ipopt", "slsqp"] = Field("ipopt", description="collocation NLP solver (docs/chapter5.md)")


class HeuristicConfig(ConfigModel):
    """Open-loop 'large vertical thrust' take-off (Figs. 5.1, 5.5)."""

    ramp_rate: float = Field(20.0, gt=0, description="N/s per motor")
    thrust_per_motor: float = Field(7.5, gt=0, description="N")


class LandingConfig(ConfigModel):
    """Landing family of Section 5.5.1."""

    x0: float = Field(-0.135, description="approach start, m")
    z0: float = Field(0.3, description="approach altitude, m")
    speed: float = Field(0.1, gt=0, description="approach speed, m/s")
    alpha_stop: float = Field(0.92, description="halt point of gear A on the slope, m")
    theta0: float = Field(0.1308996939, gt=0, lt=HALF_PI, description="tilt while sliding, rad")
    v_theta: float = Field(0.7, gt=0, description="levelling rate (5.18), rad/s")
    rate_blend: float = Field(1.0, ge=0, description="s, smoothstep of the levelling rate from the halt into "
                              "-v_theta (0: the printed step of (5.18)); docs/chapter5.md")
    level_past: float = Field(0.05, ge=0, description="rad, the levelling reference ends this far past the "
                              "touchdown of gear B")
    touchdown_decel: float = Field(0.2, ge=0, description="rad/s^2, the levelling reference accelerates by this "
                                   "after the blend, so B lands with the torque about A below the gravity moment")
    F2_end: float = Field(0.1, ge=0, description="motor 2 force at touchdown of B, N")
    tilt_time: float = Field(1.0, gt=0, description="s")


class ToleranceConfig(ConfigModel):
    """epsilon of the tracking requirement, per unit (max_tracking_error_over_eps)."""

    position: float = Field(0.1, gt=0, description="m")
    velocity: float = Field(0.2, gt=0, description="m/s")
    angle: float = Field(0.1, gt=0, description="rad")
    rate: float = Field(0.3, gt=0, description="rad/s")
    force: float = Field(0.5, gt=0, description="N")


class SlopeConfig(ScenarioBase):
    """Take-off / landing on a slope (Chapter 5)."""

    kind: Literal["hybrid-slope"]
    maneuver: Literal["takeoff", "heuristic", "landing"]
    duration: float = Field(9.0, gt=0, le=120)
    vehicle: VehicleConfig = VehicleConfig()
    terrain: TerrainConfig = TerrainConfig()
    c_E: float = Field(0.5, gt=0, le=1, description="energy-loss coefficient of the impact reset")
    dt: float = Field(0.01, gt=0, le=0.1, description="supervisor period, s")
    switch_dwell: float = Field(0.01, ge=0, le=1.0, description="a sensed mode change switches the law after "
                                "persisting this long, s (0: at once, Sec. 5.3.4); docs/chapter5.md")
    noise: NoiseConfig = NoiseConfig()
    gains: GainsConfig = GainsConfig()
    obstacle: ObstacleConfig | None = None
    takeoff: TakeoffConfig = TakeoffConfig()
    heuristic: HeuristicConfig = HeuristicConfig()
    landing: LandingConfig = LandingConfig()
    tolerance: ToleranceConfig = ToleranceConfig()
    pybullet_check: bool = Field(False, description="fly the same supervisor in PyBullet too")
    animation: bool = Field(True, description="write animation.gif")
