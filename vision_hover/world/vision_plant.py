"""The plant of the vision episode: one protocol, served by PyBullet and by the numpy model.

:class:`VisionPlant` is what the vision loop reads and drives: the rigid-body state, the pan-tilt
angles and their rate commands, the camera pose, one physics step under a held body wrench, or
a whole hold interval (``advance``, the :class:`~vision_hover.world.plant.Plant` protocol).
:func:`make_vision_plant` builds the one ``plant.engine`` names:

- ``pybullet``: :class:`vision_hover.world.pybullet_plant.PyBulletPlant`, a multibody stepped from
  Python (semi-implicit Euler, first order in dt), which can also hold a rendered scene;
- ``numpy``: :class:`NumpyVisionPlant`, the rigid body (3.1)-(3.4) of
  :func:`vision_hover.world.rigid_body.step_kernel` (high order in dt) and the two servo angles,
  advanced over a hold interval in one compiled call; no PyBullet is imported.

The gimbal, as PyBullet's velocity-controlled joints behave (measured in tests/test_vision_plant.py):
the commanded rate, clipped to ``max_rate`` (:func:`clip_rates`), is reached within the step it is
set for (the motor's force limit, 1 N m, is far above what the 0.1 g links need), so each angle
moves by ``rate * dt`` per step. The URDF's joint limit +-1.5 rad is a soft one: the step that
crosses it overshoots, and from beyond the limit the angle moves back by 20 % of the overshoot
per step (:data:`LIMIT_ERP`) unless the command moves it back faster. Where the models
differ: PyBullet's links weigh 0.1 g each (the base carries 2e-4 kg more than ``mass``: about
1.5e-4 of g at 1.3 kg) and their inertia and the servo reaction torques act on the base; the numpy
model has a massless gimbal (the thesis's model). The camera pose is the same function of the
base pose and the angles in both: p_WC = p_W + R_WB c_B, R_WC = R_WB R_BC(alpha, beta)
(:mod:`vision_hover.camera.gimbal`).
"""

from __future__ import annotations

from typing import Literal, Protocol

import numba
import numpy as np

from vision_hover.camera.gimbal import CAMERA_OFFSET_B, R_BC
from vision_hover.messages import RigidBodyState
from vision_hover.world.gimbal_servo import JOINT_LIMIT_RAD, GimbalSpec, clip_rates
from vision_hover.world.plant import Plant, force_rows, force_steps
from vision_hover.world.rigid_body import RigidBodyParams, step_kernel

Array = np.ndarray
Engine = Literal["pybullet", "numpy"]
ENGINES: tuple[str, ...] = ("pybullet", "numpy")


class VisionPlant(Plant, Protocol):
    """The vehicle with its pan-tilt camera, as the vision episode drives it (simulator frames): a
    :class:`~vision_hover.world.plant.Plant` with the gimbal and the camera pose."""

    world_force: Array | None
    """The world force [N] on the centre of mass at each physics step i (row i, (steps, 3): the wind); None: none."""

    def gimbal_angles(self) -> tuple[float, float]:
        """True pan and tilt angles (alpha, beta) [rad]."""
        ...

    def set_gimbal_rates(self, alpha_dot: float, beta_dot: float) -> tuple[float, float]:
        """Command pan/tilt rates [rad/s], held until the next command; returns them after the rate limit."""
        ...

    def camera_pose(self) -> tuple[Array, Array]:
        """Camera centre p_WC [m] and rotation R_WC (camera -> world)."""
        ...

    def step(self, f_B: Array, n_B: Array) -> None:
        """One physics step with body force f_B [N] and body torque n_B [N m] held over it."""
        ...



_ZERO3 = np.zeros(3)
LIMIT_ERP = 0.2
"""PyBullet's joint-limit constraint: an angle past its limit at the start of a step may move at most
towards it, and then by at most this fraction of the overshoot (Baumgarte, per step whatever dt)."""


@numba.njit(cache=True, inline="always")
def _servo_step(gimbal: Array, rates: Array, limit: float, dt: float) -> None:
    """One physics step of the pan-tilt angles ``gimbal`` (2,) at the held ``rates`` (2,) with PyBullet's joint limit
    at +-``limit``."""
    for j in range(2):
        q, r = gimbal[j], rates[j]
        if q > limit:  # beyond the limit: the joint may move back at most ERP of the overshoot per step
            r = min(r, -LIMIT_ERP * (q - limit) / dt)
        elif q < -limit:
            r = max(r, -LIMIT_ERP * (q + limit) / dt)
        gimbal[j] = q + dt * r


@numba.njit(cache=True)
def advance_kernel(x: Array, gimbal: Array, n_steps: int, dt: float, f_B: Array, n_B: Array, rates: Array,
                   limit: float, body: Array) -> None:
    """``n_steps`` physics steps of the rigid body ``x`` (18,) (in place) under the held body wrench, and of the
    pan-tilt angles ``gimbal`` (2,) at the held ``rates`` (2,) with PyBullet's joint limit at +-``limit``."""
    zero = np.zeros(3)
    for _ in range(n_steps):
        step_kernel(x, f_B, n_B, zero, zero, False, dt, body, x)
        _servo_step(gimbal, rates, limit, dt)


@numba.njit(cache=True)
def advance_wind_kernel(x: Array, gimbal: Array, dt: float, f_B: Array, n_B: Array, rates: Array, limit: float,
                        body: Array, f_W: Array) -> None:
    """:func:`advance_kernel` with a world force [N] on the centre of mass held over each step: one step per row of
    ``f_W`` (steps, 3), the wind (a separate kernel: the windless one keeps its arguments and its speed)."""
    zero = np.zeros(3)
    for k in range(f_W.shape[0]):
        step_kernel(x, f_B, n_B, f_W[k], zero, False, dt, body, x)
        _servo_step(gimbal, rates, limit, dt)


def camera_pose_of(p_W: Array, R_WB: Array, alpha: float, beta: float) -> tuple[Array, Array]:
    """p_WC = p_W + R_WB c_B and R_WC = R_WB R_BC(alpha, beta): the camera (tilt) link's frame."""
    R = np.asarray(R_WB, dtype=float)
    return np.asarray(p_W, dtype=float) + R @ CAMERA_OFFSET_B, R @ R_BC(alpha, beta)


class NumpyVisionPlant:
    """The numpy rigid body with a massless pan-tilt gimbal (see the module docstring)."""

    def __init__(self, params: RigidBodyParams, initial: RigidBodyState, physics_hz: float = 240.0,
                 gimbal: GimbalSpec | None = None, world_force: Array | None = None) -> None:
        J = np.asarray(params.J, dtype=float)
        if np.max(np.abs(J - np.diag(np.diag(J)))) > 1e-12:  # as PyBulletPlant: one scenario, both engines
            raise ValueError("the vision plant needs a diagonal inertia J (principal axes = body axes)")
        self.params = params
        self.dt = 1.0 / physics_hz
        self.gimbal = gimbal or GimbalSpec()
        self._body = params.vector()
        self.x = initial.vector()
        self._angles = np.array([self.gimbal.initial_alpha, self.gimbal.initial_beta], dtype=float)
        self._rates = np.zeros(2)
        self.client = None  # no simulator client: nothing can be rendered from it
        self.world_force = force_steps(world_force)
        scratch_x, scratch_g = self.x.copy(), self._angles.copy()  # load (first time: compile) the kernel here
        advance_kernel(scratch_x, scratch_g, 1, self.dt, _ZERO3, _ZERO3, self._rates, JOINT_LIMIT_RAD, self._body)
        if self.world_force is not None:  # and the wind's, where there is wind
            advance_wind_kernel(scratch_x, scratch_g, self.dt, _ZERO3, _ZERO3, self._rates, JOINT_LIMIT_RAD,
                                self._body, np.zeros((1, 3)))

    def state(self) -> RigidBodyState:
        """The rigid-body state (a copy)."""
        x = self.x.copy()
        return RigidBodyState(x[0:3], x[3:6], x[6:15].reshape(3, 3), x[15:18])

    def gimbal_angles(self) -> tuple[float, float]:
        """True pan and tilt angles (alpha, beta) [rad]."""
        return float(self._angles[0]), float(self._angles[1])

    @property
    def packed(self) -> tuple[Array, Array]:
        """The packed state (18,) (``RigidBodyState.vector``) and the gimbal angles (2,), the arrays the plant
        advances in place (not to be modified): for a compiled call that reads the pose (the analytic camera's
        frame, :meth:`AnalyticCamera.observe_plant`)."""
        return self.x, self._angles

    @property
    def rates(self) -> Array:
        """The gimbal rates (2,) held until the next command, in place (for a compiled call that applies the
        servo's rate limit itself, as :meth:`set_gimbal_rates` does: the vision loop's gyro event)."""
        return self._rates

    def set_gimbal_rates(self, alpha_dot: float, beta_dot: float) -> tuple[float, float]:
        """Command pan/tilt rates; returns the rates applied after the servo rate limit."""
        applied = clip_rates(self.gimbal, alpha_dot, beta_dot)
        self._rates[0], self._rates[1] = applied
        return applied

    def camera_pose(self) -> tuple[Array, Array]:
        """Camera centre p_WC [m] and rotation R_WC (camera -> world), as the tilt link's frame in PyBullet."""
        return camera_pose_of(self.x[0:3], self.x[6:15].reshape(3, 3), float(self._angles[0]),
                              float(self._angles[1]))

    def step(self, f_B: Array, n_B: Array) -> None:
        """One physics step with body force f_B [N] and body torque n_B [N m] held over it (no world force: the
        wind needs the step's index, :meth:`advance`)."""
        advance_kernel(self.x, self._angles, 1, self.dt, np.asarray(f_B, dtype=float), np.asarray(n_B, dtype=float),
                       self._rates, JOINT_LIMIT_RAD, self._body)

    def advance(self, i0: int, i1: int, f_B: Array, n_B: Array, omega_cmd_B: Array | None = None) -> None:
        """Physics steps i0..i1-1 with (f_B, n_B) held, the gimbal at its commanded rates and the world force of
        each step (``world_force[i0:i1]``, where there is wind), in one compiled call. Torque actuated only: a
        body-rate command is refused."""
        if omega_cmd_B is not None:
            raise ValueError("the numpy vision plant is torque actuated: omega_cmd_B must be None")
        if self.world_force is None:
            advance_kernel(self.x, self._angles, int(i1) - int(i0), self.dt, np.asarray(f_B, dtype=float),
                           np.asarray(n_B, dtype=float), self._rates, JOINT_LIMIT_RAD, self._body)
        else:
            advance_wind_kernel(self.x, self._angles, self.dt, np.asarray(f_B, dtype=float),
                                np.asarray(n_B, dtype=float), self._rates, JOINT_LIMIT_RAD, self._body,
                                force_rows(self.world_force, int(i0), int(i1)))

    def close(self) -> None:
        """Nothing to release."""


def make_vision_plant(engine: str, params: RigidBodyParams, initial: RigidBodyState, physics_hz: float,
                      gimbal_spec: GimbalSpec, world_force: Array | None = None) -> VisionPlant:
    """The vision plant ``engine`` names (``pybullet`` or ``numpy``), at ``initial`` with the gimbal ``gimbal_spec``;
    ``world_force`` (steps, 3): the world force [N] on the centre of mass at each physics step i (the wind of
    section ``wind``; None: none). The numpy engine imports no PyBullet."""
    if engine == "numpy":
        return NumpyVisionPlant(params, initial, physics_hz, gimbal_spec, world_force)
    if engine == "pybullet":
        from vision_hover.world.pybullet_plant import PyBulletPlant

        return PyBulletPlant(params, initial, physics_hz, gimbal_spec, world_force)
    raise ValueError(f"plant engine {engine!r}: one of {', '.join(ENGINES)}")
