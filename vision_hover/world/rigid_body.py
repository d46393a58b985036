"""Rigid-body state and the fast numpy model of (3.1)-(3.4), in simulator frames.

Frames (docs/conventions.md): world W is z up with gravity -g e3; body B is
x forward, y left, z up. The model integrates

    p' = v,   m v' = R f_B + f_W - m g e3,   R' = R S(omega),
    J omega' = -S(omega) J omega + n_B,

which is (3.1)-(3.4) with the thesis's z-down frames rotated by pi about x
(:mod:`vision_hover.geometry.frames`). A quadrotor has f_B = (0, 0, T).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from vision_hover.geometry.rotations import exp_so3, project_to_so3

Array = np.ndarray
GRAVITY = 9.81  # m/s^2, the thesis's g


@dataclass(frozen=True)
class RigidBodyState:
    """Pose and velocity: p_W [m], v_W [m/s], R_WB (body->world), omega_B [rad/s]."""

    p_W: Array
    v_W: Array
    R_WB: Array
    omega_B: Array

    @staticmethod
    def at_rest(p_W: Array, R_WB: Array | None = None) -> RigidBodyState:
        """A state at rest at position ``p_W`` with attitude ``R_WB`` (identity by default)."""
        R = np.eye(3) if R_WB is None else np.asarray(R_WB, dtype=float)
        return RigidBodyState(np.asarray(p_W, dtype=float), np.zeros(3), R, np.zeros(3))


@dataclass(frozen=True)
class RigidBodyParams:
    """Mass [kg], inertia J [kg m^2] about the centre of mass in B, gravity [m/s^2]."""

    mass: float
    J: Array = field(default_factory=lambda: 0.5 * np.eye(3))
    gravity: float = GRAVITY


class NumpyRigidBody:
    """Fixed-step integrator of (3.1)-(3.4): RK4 for translation and body rates,
    the exponential map for attitude (stays on SO(3))."""

    def __init__(self, params: RigidBodyParams, state: RigidBodyState) -> None:
        self.params = params
        self.state = state
        self._J = np.asarray(params.J, dtype=float)
        self._J_inv = np.linalg.inv(self._J)

    def _omega_dot(self, omega: Array, n_B: Array) -> Array:
        return self._J_inv @ (n_B - np.cross(omega, self._J @ omega))

    def step(
        self, dt: float, f_B: Array, n_B: Array, f_W: Array | None = None, omega_cmd_B: Array | None = None
    ) -> RigidBodyState:
        """Advance by ``dt`` with body force f_B [N], body torque n_B [N m], world force f_W [N]
        held over the step. With ``omega_cmd_B`` the vehicle is angular-velocity actuated
        ((3.1)-(3.3) only): the body rate is set to the command and held; n_B is ignored."""
        if omega_cmd_B is not None:
            w = np.asarray(omega_cmd_B, dtype=float)
            self.state = RigidBodyState(self.state.p_W, self.state.v_W, self.state.R_WB, w)
            n_B = np.cross(w, self._J @ w)  # cancels the gyroscopic term: omega stays constant
        s, prm = self.state, self.params
        f_ext = np.zeros(3) if f_W is None else np.asarray(f_W, dtype=float)
        g_W = np.array([0.0, 0.0, -prm.gravity])
        n_B = np.asarray(n_B, dtype=float)
        f_B = np.asarray(f_B, dtype=float)

        # body rates: RK4
        w = s.omega_B
        k1 = self._omega_dot(w, n_B)
        k2 = self._omega_dot(w + 0.5 * dt * k1, n_B)
        k3 = self._omega_dot(w + 0.5 * dt * k2, n_B)
        k4 = self._omega_dot(w + dt * k3, n_B)
        w_next = w + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        # attitude: exponential map with the Simpson-averaged rate
        w_mid = w + 0.5 * dt * k2
        w_avg = (w + 4 * w_mid + w_next) / 6.0
        R_mid = s.R_WB @ exp_so3(w_mid * 0.5 * dt)
        R_next = project_to_so3(s.R_WB @ exp_so3(w_avg * dt))
        # translation: thrust direction sampled at start, middle and end of the step
        a0 = (s.R_WB @ f_B + f_ext) / prm.mass + g_W
        am = (R_mid @ f_B + f_ext) / prm.mass + g_W
        a1 = (R_next @ f_B + f_ext) / prm.mass + g_W
        v_next = s.v_W + dt / 6.0 * (a0 + 4 * am + a1)
        p_next = s.p_W + dt * s.v_W + dt**2 / 6.0 * (a0 + 2 * am)
        self.state = RigidBodyState(p_next, v_next, R_next, w_next)
        return self.state
