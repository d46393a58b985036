"""The generic truth-fed episode loop: plant + mocap sensor + controller, each at its rate.

One loop serves every truth-fed controller (Chapters 2-4, Appendix A). Per physics
step of length dt = 1 / ``plant.physics_hz`` (>= 240 Hz), at t = i dt:

1. read the true state of the plant;
2. if a mocap sample is due (rate ``mocap.rate_hz``), sample it (:mod:`vision_hover.world.mocap`);
3. if a controller update is due (rate ``controller.rate_hz``), call
   ``controller.update(latest_sample)``; the command is held (zero-order hold) until the next update;
4. pass the held command through the optional first-order actuator lag (unknown to the controller);
5. add the world forces the scenario asks for: a constant disturbance force switched on at
   ``disturbance.start_s`` and the quadratic drag of Section 2.7, F = -c_v ||v|| v, n = -c_w ||w|| w
   (in body frame at the identity: a left-invariant covector field; ||v_B|| = ||v_W||);
6. advance the plant by dt.

The **controller protocol** (:class:`Controller`): an object with

- ``rate_hz: float`` -- its update rate [Hz];
- ``update(sample: MocapSample) -> Actuation`` -- the command in simulator frames
  (body force f_B [N], body torque n_B [N m], or body-rate command omega_cmd_B [rad/s]);
- optionally ``log_signals() -> dict[str, array]`` -- controller-internal signals (estimates,
  bounds, errors) that the loop records after every update as ``ctrl.<name>``.

A controller written in thesis frames converts at its own boundary with
:mod:`vision_hover.geometry.frames`; the loop knows only simulator frames
(W: z up, gravity -z; B: x forward, y left, z up).

Logged signals (:class:`~vision_hover.episode.signal_log.SignalLog`):
``truth.p_W, truth.v_W, truth.R_WB, truth.omega_B`` and the applied actuation
``truth.f_B, truth.n_B`` (after the lag, before drag) and world force ``truth.f_W`` (disturbance + drag)
every ``log_every`` physics steps; ``meas.p_W, meas.v_W, meas.R_WB, meas.omega_B`` per mocap sample;
``cmd.f_B, cmd.n_B`` (and ``cmd.omega_B`` when rate actuated) and ``ctrl.*`` per controller update.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal, Protocol, runtime_checkable

import numpy as np
from pydantic import Field, field_validator, model_validator
from tqdm import tqdm

from vision_hover.config import ConfigModel
from vision_hover.control.actuation import Actuation
from vision_hover.episode.base import ScenarioBase
from vision_hover.episode.signal_log import SignalLog
from vision_hover.errors import ScenarioError
from vision_hover.geometry.rotations import Rx, Ry, Rz
from vision_hover.world.actuators import FirstOrderLag
from vision_hover.world.mocap import MocapConfig, MocapSensor
from vision_hover.world.mocap_types import MocapSample
from vision_hover.world.randomness import rng_for
from vision_hover.world.rigid_body import GRAVITY, NumpyRigidBody, RigidBodyParams, RigidBodyState

Array = np.ndarray
Vec3 = tuple[float, float, float]


@runtime_checkable
class Controller(Protocol):
    """What the truth-fed loop drives (see the module docstring)."""

    rate_hz: float

    def update(self, sample: MocapSample) -> Actuation:
        """One control update from the latest mocap sample; the command is held until the next one."""
        ...


# --------------------------------------------------------------------------- configuration


def rotation_from_rpy_deg(rpy_deg: Vec3) -> Array:
    """R = Rz(yaw) Ry(pitch) Rx(roll) from (roll, pitch, yaw) in degrees (ZYX)."""
    r, p, y = np.radians(rpy_deg)
    return Rz(y) @ Ry(p) @ Rx(r)


class InitialStateConfig(ConfigModel):
    """Initial state in simulator frames; attitude R_WB = Rz(yaw) Ry(pitch) Rx(roll)."""

    p_W: Vec3 = Field((0.0, 0.0, 0.0), description="position, m")
    rpy_deg: Vec3 = Field((0.0, 0.0, 0.0), description="roll, pitch, yaw (ZYX), degrees")
    v_W: Vec3 = Field((0.0, 0.0, 0.0), description="linear velocity, m/s")
    omega_B: Vec3 = Field((0.0, 0.0, 0.0), description="body angular velocity, rad/s")

    def state(self) -> RigidBodyState:
        """The :class:`RigidBodyState` this section describes."""
        R = rotation_from_rpy_deg(self.rpy_deg)
        return RigidBodyState(np.array(self.p_W, float), np.array(self.v_W, float), R, np.array(self.omega_B, float))


class PlantConfig(ConfigModel):
    """Which plant, its physics rate and the vehicle's rigid-body parameters."""

    engine: Literal["pybullet", "numpy"] = Field("pybullet", description="PyBullet plant or the numpy model")
    physics_hz: float = Field(240.0, ge=240.0, description="physics step rate, Hz")
    mass_kg: float = Field(..., gt=0, description="vehicle mass, kg")
    inertia_diag: Vec3 = Field(..., description="principal inertia diag(J), kg m^2")
    gravity: float = Field(GRAVITY, ge=0, description="gravitational acceleration, m/s^2")
    initial: InitialStateConfig = InitialStateConfig()

    @field_validator("inertia_diag")
    @classmethod
    def _positive_inertia(cls, v: Vec3) -> Vec3:
        if min(v) <= 0:
            raise ValueError("the principal moments of inertia must be three numbers > 0 (kg m^2)")
        return v

    def params(self) -> RigidBodyParams:
        """The plant's :class:`RigidBodyParams`."""
        return RigidBodyParams(self.mass_kg, np.diag(np.array(self.inertia_diag, float)), self.gravity)


class ActuatorConfig(ConfigModel):
    """First-order lag between controller and plant (Section 3.6.1), run at the physics rate; None = ideal.

    ``channels`` picks what lags: ``all`` (f_B and n_B), ``force`` (f_B only: a quadrotor's thrust)
    or ``torque`` (n_B only). A body-rate command omega_cmd_B is never lagged.
    """

    lag_pole_hz: float | None = Field(None, gt=0, description="pole of the first-order actuator lag, Hz")
    channels: Literal["all", "force", "torque"] = Field("all", description="which commands the lag acts on")

    def mask(self) -> Array:
        """(6,) 1 where the lag acts on (f_B, n_B)."""
        on = {"all": (1, 1), "force": (1, 0), "torque": (0, 1)}[self.channels]
        return np.repeat(np.array(on, dtype=float), 3)


class DisturbanceConfig(ConfigModel):
    """Constant world force switched on at ``start_s`` (a fan or gust)."""

    force_W: Vec3 = Field((0.0, 0.0, 0.0), description="constant force in W, N")
    start_s: float = Field(0.0, ge=0, description="time the force switches on, s")


class DragConfig(ConfigModel):
    """Quadratic drag of Section 2.7: F = -linear ||v|| v [N], n = -angular ||w|| w [N m]."""

    linear: float = Field(0.0, ge=0, description="c_v in N s^2/m^2")
    angular: float = Field(0.0, ge=0, description="c_w in N m s^2/rad^2")


class LogConfig(ConfigModel):
    """How densely truth is logged."""

    truth_every: int = Field(1, ge=1, description="log truth every N physics steps")


class TruthFedScenario(ScenarioBase):
    """Scenario sections every truth-fed kind shares; a kind subclasses this and adds its controller."""

    plant: PlantConfig
    mocap: MocapConfig = MocapConfig()
    actuators: ActuatorConfig = ActuatorConfig()
    disturbance: DisturbanceConfig = DisturbanceConfig()
    drag: DragConfig = DragConfig()
    log: LogConfig = LogConfig()

    def clock_rates(self) -> tuple[tuple[str, float], list[tuple[str, float]]]:
        """The plant's physics rate; the mocap's and the controller's rates (event rates)."""
        events = [("mocap.rate_hz", self.mocap.rate_hz)]
        controller_hz = getattr(getattr(self, "controller", None), "rate_hz", None)
        if controller_hz is not None:
            events.append(("controller.rate_hz", controller_hz))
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


# --------------------------------------------------------------------------- plants


class Plant(Protocol):
    """Common face of the two plants, used by the loop."""

    dt: float

    def step(self, f_B: Array, n_B: Array, f_W: Array | None = None, omega_cmd_B: Array | None = None) -> None: ...

    def state(self) -> RigidBodyState: ...

    def close(self) -> None: ...


class NumpyPlant:
    """Adapter: :class:`NumpyRigidBody` with a fixed step ``dt`` and a ``state()`` method."""

    def __init__(self, params: RigidBodyParams, initial: RigidBodyState, physics_hz: float) -> None:
        self.dt = 1.0 / physics_hz
        self.model = NumpyRigidBody(params, initial)

    def step(self, f_B: Array, n_B: Array, f_W: Array | None = None, omega_cmd_B: Array | None = None) -> None:
        """One step of length ``dt`` (inputs as :meth:`NumpyRigidBody.step`)."""
        self.model.step(self.dt, f_B, n_B, f_W, omega_cmd_B)

    def state(self) -> RigidBodyState:
        """The current state."""
        return self.model.state

    def close(self) -> None:
        """Nothing to release."""


def make_plant(config: PlantConfig, initial: RigidBodyState | None = None) -> Plant:
    """Build the plant ``config.engine`` names, starting at ``initial`` (default: ``config.initial``)."""
    state = config.initial.state() if initial is None else initial
    if config.engine == "numpy":
        return NumpyPlant(config.params(), state, config.physics_hz)
    from vision_hover.world.pybullet_plant import PyBulletPlant

    return PyBulletPlant(config.params(), state, physics_hz=config.physics_hz)


# --------------------------------------------------------------------------- the loop


@dataclass
class TruthFedResult:
    """What :func:`run_truth_fed` returns."""

    log: SignalLog
    final_state: RigidBodyState
    sim_time_s: float
    wall_time_s: float
    n_controller_updates: int

    @property
    def real_time_factor(self) -> float:
        """Simulated time over wall time (> 1: faster than real time)."""
        return self.sim_time_s / self.wall_time_s if self.wall_time_s > 0 else float("inf")


def _due(step: int, count: int, dt: float, rate_hz: float) -> bool:
    """Whether the ``count``-th event of a ``rate_hz`` clock falls at or before physics step ``step``."""
    return step * dt * rate_hz + 1e-9 >= count


def drag_wrench(drag: DragConfig, state: RigidBodyState) -> tuple[Array, Array]:
    """Quadratic drag of Section 2.7: world force [N] and body torque [N m]."""
    v, w = np.asarray(state.v_W), np.asarray(state.omega_B)
    return -drag.linear * np.linalg.norm(v) * v, -drag.angular * np.linalg.norm(w) * w


def run_truth_fed(
    config: TruthFedScenario,
    controller: Controller,
    progress: bool = False,
    initial: RigidBodyState | None = None,
    on_step: Callable[[float, RigidBodyState], None] | None = None,
) -> TruthFedResult:
    """Run ``controller`` on the plant of ``config`` for ``config.duration`` seconds.

    ``initial`` overrides ``config.plant.initial`` (tests sample initial states this way);
    ``on_step(t, truth)`` is called each physics step before the plant advances (optional hook).
    """
    plant = make_plant(config.plant, initial)
    mocap = MocapSensor(config.mocap, rng_for(config.seed, "mocap"))
    dt = plant.dt
    n_steps = round(config.duration / dt)
    lag = FirstOrderLag(config.actuators.lag_pole_hz, np.zeros(6))
    lag_mask = config.actuators.mask()
    dist = np.asarray(config.disturbance.force_W, dtype=float)
    log = SignalLog()
    log_signals = getattr(controller, "log_signals", None)
    n_mocap = n_ctrl = 0
    sample: MocapSample | None = None
    cmd = Actuation(np.zeros(3), np.zeros(3))
    bar = tqdm(total=n_steps, disable=not progress, desc=config.kind or "truth-fed", unit="step", leave=False)
    chunk = max(1, n_steps // 100)
    wall0 = time.perf_counter()
    state = plant.state()
    try:
        for i in range(n_steps):
            t = i * dt
            state = plant.state()
            if _due(i, n_mocap, dt, config.mocap.rate_hz):
                sample = mocap.sample(t, state)
                n_mocap += 1
                log.record("meas.p_W", t, sample.p_W)
                log.record("meas.v_W", t, sample.v_W)
                log.record("meas.R_WB", t, sample.R_WB)
                log.record("meas.omega_B", t, sample.omega_B)
            if _due(i, n_ctrl, dt, controller.rate_hz):
                assert sample is not None  # the first mocap sample is taken at step 0
                cmd = controller.update(sample)
                n_ctrl += 1
                log.record("cmd.f_B", t, cmd.f_B)
                log.record("cmd.n_B", t, cmd.n_B)
                if cmd.omega_cmd_B is not None:
                    log.record("cmd.omega_B", t, cmd.omega_cmd_B)
                if log_signals is not None:
                    for name, value in log_signals().items():
                        log.record(f"ctrl.{name}", t, value)
            raw = np.concatenate([cmd.f_B, cmd.n_B])
            applied = lag_mask * lag.step(raw, dt) + (1.0 - lag_mask) * raw
            f_B, n_B = applied[:3], applied[3:]
            f_drag, n_drag = drag_wrench(config.drag, state)
            f_W = f_drag + (dist if t >= config.disturbance.start_s else 0.0)
            if i % config.log.truth_every == 0:
                log.record("truth.p_W", t, state.p_W)
                log.record("truth.v_W", t, state.v_W)
                log.record("truth.R_WB", t, state.R_WB)
                log.record("truth.omega_B", t, state.omega_B)
                log.record("truth.f_B", t, f_B)
                log.record("truth.n_B", t, n_B)
                log.record("truth.f_W", t, f_W)
            if on_step is not None:
                on_step(t, state)
            plant.step(f_B, n_B + n_drag, f_W, cmd.omega_cmd_B)
            if (i + 1) % chunk == 0:
                bar.update(chunk)
        state = plant.state()
    finally:
        bar.close()
        plant.close()
    wall = time.perf_counter() - wall0
    return TruthFedResult(log, state, n_steps * dt, wall, n_ctrl)
