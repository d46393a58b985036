"""The PyBullet plant: a rigid body (quadrotor) carrying a pan-tilt camera.

Inputs each physics step: body force f_B [N] (a quadrotor uses (0, 0, T)), body
torque n_B [N m], optional world force f_W [N] (disturbances, drag; the vision loop's wind: one row per
step of the plant's ``world_force``, :meth:`PyBulletPlant.advance`), and pan/tilt
rate commands [rad/s] (clipped to the servo limit). Outputs: the rigid-body state
in simulator frames, the gimbal angles and the camera pose.

PyBullet details this module owns (tested in tests/test_pybullet_plant.py):
forces go in at the centre of mass in WORLD_FRAME; the body torque is rotated to
the world frame here and applied with WORLD_FRAME (LINK_FRAME torques on a base
have not always been honoured); damping is off; the base's mass and inertia come
from the scenario, not the URDF.
"""

from __future__ import annotations

import numpy as np
import pybullet as pb

from vision_hover.messages import RigidBodyState
from vision_hover.resources import data_dir
from vision_hover.world.gimbal_servo import GimbalSpec, clip_rates
from vision_hover.world.plant import force_rows, force_steps
from vision_hover.world.rigid_body import RigidBodyParams

Array = np.ndarray
__all__ = ["GimbalSpec", "PyBulletPlant"]


def _rotation_from_pb_quat(q_xyzw: tuple[float, ...]) -> Array:
    return np.array(pb.getMatrixFromQuaternion(q_xyzw)).reshape(3, 3)


def _pb_quat_from_rotation(R: Array) -> list[float]:
    from scipy.spatial.transform import Rotation  # scalar-last, as PyBullet

    return list(Rotation.from_matrix(R).as_quat())


class PyBulletPlant:
    """One PyBullet DIRECT client holding the vehicle (and whatever scene is added to it)."""

    PAN_JOINT, TILT_JOINT = 0, 1
    CAMERA_LINK = 1

    def __init__(
        self,
        params: RigidBodyParams,
        initial: RigidBodyState,
        physics_hz: float = 240.0,
        gimbal: GimbalSpec | None = None,
        world_force: Array | None = None,
    ) -> None:
        self.params = params
        self.world_force = force_steps(world_force)
        self.dt = 1.0 / physics_hz
        self.gimbal = gimbal or GimbalSpec()
        self.client = pb.connect(pb.DIRECT)
        c = self.client
        pb.setGravity(0, 0, -params.gravity, physicsClientId=c)
        pb.setPhysicsEngineParameter(fixedTimeStep=self.dt, numSubSteps=1, physicsClientId=c)
        urdf = str(data_dir("rendering") / "quadrotor.urdf")
        self.body = pb.loadURDF(
            urdf,
            basePosition=list(initial.p_W),
            baseOrientation=_pb_quat_from_rotation(initial.R_WB),
            flags=pb.URDF_USE_INERTIA_FROM_FILE,
            physicsClientId=c,
        )
        J = np.asarray(params.J, dtype=float)
        if np.max(np.abs(J - np.diag(np.diag(J)))) > 1e-12:
            raise ValueError("the PyBullet plant needs a diagonal inertia J (principal axes = body axes)")
        pb.changeDynamics(
            self.body, -1, mass=params.mass, localInertiaDiagonal=list(np.diag(J)),
            linearDamping=0.0, angularDamping=0.0, physicsClientId=c,
        )
        for j in (self.PAN_JOINT, self.TILT_JOINT):
            pb.changeDynamics(self.body, j, linearDamping=0.0, angularDamping=0.0, jointDamping=0.0, physicsClientId=c)
        pb.resetJointState(self.body, self.PAN_JOINT, self.gimbal.initial_alpha, physicsClientId=c)
        pb.resetJointState(self.body, self.TILT_JOINT, self.gimbal.initial_beta, physicsClientId=c)
        pb.resetBaseVelocity(
            self.body, list(initial.v_W), list(initial.R_WB @ initial.omega_B), physicsClientId=c
        )
        self._rates = (0.0, 0.0)
        self._hold_gimbal()

    def _hold_gimbal(self) -> None:
        for j, rate in zip((self.PAN_JOINT, self.TILT_JOINT), self._rates, strict=True):
            pb.setJointMotorControl2(
                self.body, j, pb.VELOCITY_CONTROL, targetVelocity=rate, force=1.0, physicsClientId=self.client
            )

    def set_gimbal_rates(self, alpha_dot: float, beta_dot: float) -> tuple[float, float]:
        """Command pan/tilt rates; returns the rates applied after the servo rate limit."""
        self._rates = clip_rates(self.gimbal, alpha_dot, beta_dot)
        self._hold_gimbal()
        return self._rates

    def step(
        self, f_B: Array, n_B: Array, f_W: Array | None = None, omega_cmd_B: Array | None = None
    ) -> None:
        """One physics step with body force f_B, body torque n_B and world force f_W.
        With ``omega_cmd_B`` the vehicle is angular-velocity actuated: its body rate is set
        to the command at the start of the step and the gyroscopic torque is cancelled."""
        c = self.client
        p, q = pb.getBasePositionAndOrientation(self.body, physicsClientId=c)
        R = _rotation_from_pb_quat(q)
        if omega_cmd_B is not None:
            w_B = np.asarray(omega_cmd_B, dtype=float)
            v_W, _ = pb.getBaseVelocity(self.body, physicsClientId=c)
            pb.resetBaseVelocity(self.body, v_W, list(R @ w_B), physicsClientId=c)
            n_B = np.cross(w_B, np.asarray(self.params.J) @ w_B)
        force_W = R @ np.asarray(f_B, dtype=float)
        if f_W is not None:
            force_W = force_W + np.asarray(f_W, dtype=float)
        pb.applyExternalForce(self.body, -1, list(force_W), list(p), pb.WORLD_FRAME, physicsClientId=c)
        torque_W = R @ np.asarray(n_B, dtype=float)
        pb.applyExternalTorque(self.body, -1, list(torque_W), pb.WORLD_FRAME, physicsClientId=c)
        pb.stepSimulation(physicsClientId=c)

    def advance(self, i0: int, i1: int, f_B: Array, n_B: Array, omega_cmd_B: Array | None = None) -> None:
        """Physics steps i0..i1-1 with (f_B, n_B) [and omega_cmd_B] held, stepped from Python (the
        :class:`vision_hover.world.plant.Plant` protocol; the gimbal keeps its commanded rates), with step i's
        row of ``world_force`` (the wind, where the plant was given one) added at the centre of mass in the world
        frame where it is not zero."""
        if self.world_force is None:
            for _ in range(int(i1) - int(i0)):
                self.step(f_B, n_B, None, omega_cmd_B)
            return
        for f_W in force_rows(self.world_force, i0, i1):
            self.step(f_B, n_B, f_W if f_W.any() else None, omega_cmd_B)

    def state(self) -> RigidBodyState:
        """The vehicle's rigid-body state in simulator frames."""
        c = self.client
        p, q = pb.getBasePositionAndOrientation(self.body, physicsClientId=c)
        v, w = pb.getBaseVelocity(self.body, physicsClientId=c)
        R = _rotation_from_pb_quat(q)
        return RigidBodyState(np.array(p), np.array(v), R, R.T @ np.array(w))

    def gimbal_angles(self) -> tuple[float, float]:
        """True pan and tilt angles (alpha, beta) [rad]."""
        states = pb.getJointStates(self.body, [self.PAN_JOINT, self.TILT_JOINT], physicsClientId=self.client)
        return float(states[0][0]), float(states[1][0])

    def camera_pose(self) -> tuple[Array, Array]:
        """Camera centre p_WC [m] and rotation R_WC (camera->world) from the tilt link's frame."""
        ls = pb.getLinkState(self.body, self.CAMERA_LINK, computeForwardKinematics=True, physicsClientId=self.client)
        return np.array(ls[4]), _rotation_from_pb_quat(ls[5])

    def close(self) -> None:
        """Disconnect the PyBullet client."""
        if self.client is not None and pb.isConnected(self.client):
            pb.disconnect(self.client)
        self.client = None
