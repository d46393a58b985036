"""The sections every truth-fed kind shares (Chapters 2-4, Appendix A): the vehicle and its initial
state (:mod:`vision_hover.scenarios.sections`, as for every kind), the plant, the mocap sensor, the
actuator lag, the world forces and the log density; a kind subclasses :class:`TruthFedScenario`
and adds its controller. The loop that reads them: :mod:`vision_hover.episode.truth_fed`."""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field, model_validator

from vision_hover.config import ConfigModel
from vision_hover.errors import ScenarioError
from vision_hover.scenarios.base import ScenarioBase
from vision_hover.scenarios.sections import DisturbanceConfig, GyroNoiseConfig, InitialStateConfig, VehicleConfig

Array = np.ndarray
Vec3 = tuple[float, float, float]


class PlantConfig(ConfigModel):
    """Which plant and its physics rate (the vehicle it simulates: section ``vehicle``)."""

    engine: Literal["pybullet", "numpy"] = Field("pybullet", description="PyBullet plant or the numpy model")
    physics_hz: float = Field(240.0, ge=240.0, description="physics step rate, Hz")


class ActuatorConfig(ConfigModel):
    """First-order lag between controller and plant (Section 3.6.1), run at the physics rate; None = ideal.

    ``channels`` picks what lags: ``all`` (f_B and n_B), ``force`` (f_B only: a quadrotor's thrust)
    or ``torque`` (n_B only). A body-rate command omega_cmd_B is never lagged here (section ``command_link``
    of kinds ``tracking`` and ``path-following`` lags thrust and body rate, :mod:`vision_hover.world.command_link`).
    """

    lag_pole_hz: float | None = Field(None, gt=0, description="pole of the first-order actuator lag, Hz")
    channels: Literal["all", "force", "torque"] = Field("all", description="which commands the lag acts on")

    def mask(self) -> Array:
        """(6,) 1 where the lag acts on (f_B, n_B)."""
        on = {"all": (1, 1), "force": (1, 0), "torque": (0, 1)}[self.channels]
        return np.repeat(np.array(on, dtype=float), 3)


class DragConfig(ConfigModel):
    """Quadratic drag of Section 2.7: F = -linear ||v|| v [N], n = -angular ||w|| w [N m]."""

    linear: float = Field(0.0, ge=0, description="c_v in N s^2/m^2")
    angular: float = Field(0.0, ge=0, description="c_w in N m s^2/rad^2")


class LogConfig(ConfigModel):
    """How densely truth is logged."""

    truth_every: int = Field(1, ge=1, description="log truth every N physics steps")


class MocapConfig(ConfigModel):
    """Mocap sensor settings (scenario section ``mocap``)."""

    rate_hz: float = Field(100.0, ge=50.0, le=250.0, description="sample rate, Hz (the thesis's OMCS: up to 250)")
    position_sigma_m: float = Field(0.0, ge=0, description="position noise standard deviation per axis, m")
    attitude_sigma_rad: float = Field(0.0, ge=0, description="attitude noise: std of the small rotation vector, rad")
    angular_velocity: Literal["truth", "gyro"] = Field("truth", description="source of omega_B")
    gyro: GyroNoiseConfig = GyroNoiseConfig()


class TruthFedScenario(ScenarioBase):
    """Scenario sections every truth-fed kind shares; a kind subclasses this and adds its controller."""

    vehicle: VehicleConfig
    initial: InitialStateConfig = InitialStateConfig()
    plant: PlantConfig = PlantConfig()
    mocap: MocapConfig = MocapConfig()
    actuators: ActuatorConfig = ActuatorConfig()
    disturbance: DisturbanceConfig = DisturbanceConfig()
    drag: DragConfig = DragConfig()
    log: LogConfig = LogConfig()

    def clock_rates(self) -> tuple[tuple[str, float], list[tuple[str, float]]]:
        """The plant's physics rate; the mocap's, the controller's and a command link's transmission rates (event
        rates)."""
        events = [("mocap.rate_hz", self.mocap.rate_hz)]
        controller_hz = getattr(getattr(self, "controller", None), "rate_hz", None)
        if controller_hz is not None:
            events.append(("controller.rate_hz", controller_hz))
        period = getattr(getattr(self, "command_link", None), "period_s", None)
        if period is not None:
            events.append(("1 / command_link.period_s", 1.0 / period))
        return ("plant.physics_hz", self.plant.physics_hz), events

    @model_validator(mode="after")
    def _steady_state_window_inside_run(self) -> TruthFedScenario:
        """A kind's ``metrics.steady_state_start_s`` (where it has one) must lie inside the run."""
        start = getattr(getattr(self, "metrics", None), "steady_state_start_s", None)
        if start is not None and start >= self.duration:
            raise ScenarioError(
                f"metrics.steady_state_start_s = {start} must be below duration = {self.duration} "
                "(set both, e.g. --set metrics.steady_state_start_s=...)"
            )
        return self
