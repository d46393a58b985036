"""Rigid-body state and the fast numpy model of (3.1)-(3.4), in simulator frames.

Frames (docs/conventions.md): world W is z up with gravity -g e3; body B is
x forward, y left, z up. The model integrates

    p' = v,   m v' = R f_B + f_W - m g e3,   R' = R S(omega),
    J omega' = -S(omega) J omega + n_B,

which is (3.1)-(3.4) with the thesis's z-down frames rotated by pi about x
(:mod:`vision_hover.geometry.frames`). A quadrotor has f_B = (0, 0, T).

One step (:func:`step_kernel`, compiled with numba): RK4 for the body rates, the exponential
map for attitude with the Simpson-averaged rate (then one Newton step of the polar
decomposition, R <- (R + R^-T) / 2, which keeps R on SO(3) to rounding), and Simpson's rule on
the thrust direction at the start, middle and end of the step for translation. The state is a
flat vector :data:`STATE_SIZE` = 18: p_W, v_W, R_WB (row-major), omega_B. :func:`step_batch`
advances N bodies at once (the batch interface for studies).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numba
import numpy as np

Array = np.ndarray
GRAVITY = 9.81  # m/s^2, the thesis's g
STATE_SIZE = 18  # p_W (3), v_W (3), R_WB (9, row-major), omega_B (3)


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

    def vector(self) -> Array:
        """The flat state (18,): p_W, v_W, R_WB row-major, omega_B."""
        return np.concatenate([np.ravel(self.p_W), np.ravel(self.v_W), np.ravel(self.R_WB), np.ravel(self.omega_B)])

    @staticmethod
    def from_vector(x: Array) -> RigidBodyState:
        """The state of a flat vector (copies)."""
        x = np.array(x, dtype=float)
        return RigidBodyState(x[0:3], x[3:6], x[6:15].reshape(3, 3), x[15:18])


@dataclass(frozen=True)
class RigidBodyParams:
    """Mass [kg], inertia J [kg m^2] about the centre of mass in B, gravity [m/s^2]."""

    mass: float
    J: Array = field(default_factory=lambda: 0.5 * np.eye(3))
    gravity: float = GRAVITY

    def vector(self) -> Array:
        """(20,): mass, gravity, J (row-major), J^-1 (row-major): what the kernels read."""
        J = np.asarray(self.J, dtype=float)
        return np.concatenate([[float(self.mass), float(self.gravity)], J.ravel(), np.linalg.inv(J).ravel()])


# --------------------------------------------------------------------------- compiled kernels
@numba.njit(cache=True, inline="always")
def _matvec(M: Array, x: Array, out: Array) -> None:
    for i in range(3):
        out[i] = M[i, 0] * x[0] + M[i, 1] * x[1] + M[i, 2] * x[2]


@numba.njit(cache=True, inline="always")
def _matmul(A: Array, B: Array, out: Array) -> None:
    for i in range(3):
        for j in range(3):
            out[i, j] = A[i, 0] * B[0, j] + A[i, 1] * B[1, j] + A[i, 2] * B[2, j]


@numba.njit(cache=True, inline="always")
def _omega_dot(w: Array, n_B: Array, J: Array, J_inv: Array, out: Array) -> None:
    """J^-1 (n_B - w x J w)."""
    Jw = np.empty(3)
    _matvec(J, w, Jw)
    r = np.empty(3)
    r[0] = n_B[0] - (w[1] * Jw[2] - w[2] * Jw[1])
    r[1] = n_B[1] - (w[2] * Jw[0] - w[0] * Jw[2])
    r[2] = n_B[2] - (w[0] * Jw[1] - w[1] * Jw[0])
    _matvec(J_inv, r, out)


@numba.njit(cache=True, inline="always")
def _exp_so3(x: float, y: float, z: float, out: Array) -> None:
    """exp(S(w)) by the Rodrigues formula (as :func:`vision_hover.geometry.rotations.exp_so3`)."""
    theta = np.sqrt(x * x + y * y + z * z)
    if theta < 1e-8:
        a, b = 1.0, 0.5
    else:
        a, b = np.sin(theta) / theta, (1.0 - np.cos(theta)) / theta**2
    xx, yy, zz = -(y * y) - z * z, -(x * x) - z * z, -(x * x) - y * y
    xy, xz, yz = x * y, x * z, y * z
    out[0, 0], out[0, 1], out[0, 2] = 1.0 + b * xx, -a * z + b * xy, a * y + b * xz
    out[1, 0], out[1, 1], out[1, 2] = a * z + b * xy, 1.0 + b * yy, -a * x + b * yz
    out[2, 0], out[2, 1], out[2, 2] = -a * y + b * xz, a * x + b * yz, 1.0 + b * zz


@numba.njit(cache=True, inline="always")
def _orthonormalize(R: Array) -> None:
    """R <- (R + R^-T) / 2 (one Newton step of the polar decomposition, in place): for R orthogonal to
    rounding the step is the closest rotation to rounding."""
    c = np.empty((3, 3))  # cofactors: R^-T = C / det R
    c[0, 0] = R[1, 1] * R[2, 2] - R[1, 2] * R[2, 1]
    c[0, 1] = R[1, 2] * R[2, 0] - R[1, 0] * R[2, 2]
    c[0, 2] = R[1, 0] * R[2, 1] - R[1, 1] * R[2, 0]
    c[1, 0] = R[0, 2] * R[2, 1] - R[0, 1] * R[2, 2]
    c[1, 1] = R[0, 0] * R[2, 2] - R[0, 2] * R[2, 0]
    c[1, 2] = R[0, 1] * R[2, 0] - R[0, 0] * R[2, 1]
    c[2, 0] = R[0, 1] * R[1, 2] - R[0, 2] * R[1, 1]
    c[2, 1] = R[0, 2] * R[1, 0] - R[0, 0] * R[1, 2]
    c[2, 2] = R[0, 0] * R[1, 1] - R[0, 1] * R[1, 0]
    det = R[0, 0] * c[0, 0] + R[0, 1] * c[0, 1] + R[0, 2] * c[0, 2]
    for i in range(3):
        for j in range(3):
            R[i, j] = 0.5 * (R[i, j] + c[i, j] / det)


@numba.njit(cache=True)
def step_kernel(x: Array, f_B: Array, n_B: Array, f_W: Array, omega_cmd: Array, rate_actuated: bool, dt: float,
                body: Array, out: Array) -> None:
    """One step of (3.1)-(3.4) from the flat state ``x`` into ``out`` (may be ``x``).

    ``body``: :meth:`RigidBodyParams.vector`. With ``rate_actuated`` the body rate is set to
    ``omega_cmd`` and held ((3.1)-(3.3) only; n_B ignored): the gyroscopic term is cancelled."""
    m, g = body[0], body[1]
    J = body[2:11].reshape(3, 3)
    J_inv = body[11:20].reshape(3, 3)
    p, v, R = x[0:3].copy(), x[3:6].copy(), x[6:15].reshape(3, 3).copy()
    w = omega_cmd.copy() if rate_actuated else x[15:18].copy()
    n = np.empty(3)
    if rate_actuated:
        Jw = np.empty(3)
        _matvec(J, w, Jw)
        n[0], n[1], n[2] = w[1] * Jw[2] - w[2] * Jw[1], w[2] * Jw[0] - w[0] * Jw[2], w[0] * Jw[1] - w[1] * Jw[0]
    else:
        n[:] = n_B
    # body rates: RK4
    k1, k2, k3, k4, tmp = np.empty(3), np.empty(3), np.empty(3), np.empty(3), np.empty(3)
    _omega_dot(w, n, J, J_inv, k1)
    tmp[:] = w + 0.5 * dt * k1
    _omega_dot(tmp, n, J, J_inv, k2)
    tmp[:] = w + 0.5 * dt * k2
    _omega_dot(tmp, n, J, J_inv, k3)
    tmp[:] = w + dt * k3
    _omega_dot(tmp, n, J, J_inv, k4)
    w_next = w + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    # attitude: exponential map with the Simpson-averaged rate
    w_mid = w + 0.5 * dt * k2
    w_avg = (w + 4 * w_mid + w_next) / 6.0
    E = np.empty((3, 3))
    R_mid, R_next = np.empty((3, 3)), np.empty((3, 3))
    _exp_so3(w_mid[0] * 0.5 * dt, w_mid[1] * 0.5 * dt, w_mid[2] * 0.5 * dt, E)
    _matmul(R, E, R_mid)
    _exp_so3(w_avg[0] * dt, w_avg[1] * dt, w_avg[2] * dt, E)
    _matmul(R, E, R_next)
    _orthonormalize(R_next)
    # translation: thrust direction sampled at start, middle and end of the step
    a0, am, a1 = np.empty(3), np.empty(3), np.empty(3)
    _matvec(R, f_B, a0)
    _matvec(R_mid, f_B, am)
    _matvec(R_next, f_B, a1)
    for i in range(3):
        gi = -g if i == 2 else 0.0
        a0[i] = (a0[i] + f_W[i]) / m + gi
        am[i] = (am[i] + f_W[i]) / m + gi
        a1[i] = (a1[i] + f_W[i]) / m + gi
    for i in range(3):
        out[i] = p[i] + dt * v[i] + dt**2 / 6.0 * (a0[i] + 2 * am[i])
        out[3 + i] = v[i] + dt / 6.0 * (a0[i] + 4 * am[i] + a1[i])
        out[15 + i] = w_next[i]
    for i in range(3):
        for j in range(3):
            out[6 + 3 * i + j] = R_next[i, j]


@numba.njit(cache=True)
def step_batch(X: Array, F_B: Array, N_B: Array, F_W: Array, Omega: Array, rate_actuated: bool, dt: float,
               body: Array, out: Array) -> None:
    """:func:`step_kernel` for N bodies: rows of X (N, 18) and of the (N, 3) inputs; ``out`` may be X."""
    for k in range(X.shape[0]):
        step_kernel(X[k], F_B[k], N_B[k], F_W[k], Omega[k], rate_actuated, dt, body, out[k])


_ZERO3 = np.zeros(3)


class NumpyRigidBody:
    """Fixed-step integrator of (3.1)-(3.4) (:func:`step_kernel`) holding a :class:`RigidBodyState`."""

    def __init__(self, params: RigidBodyParams, state: RigidBodyState) -> None:
        self.params = params
        self._body = params.vector()
        self.x = state.vector()
        scratch = self.x.copy()  # load (the first time ever: compile) the kernel here, not in a timed loop
        step_kernel(scratch, _ZERO3, _ZERO3, _ZERO3, _ZERO3, False, 1e-3, self._body, scratch)

    @property
    def state(self) -> RigidBodyState:
        """The current state (a copy)."""
        return RigidBodyState.from_vector(self.x)

    @state.setter
    def state(self, value: RigidBodyState) -> None:
        self.x = value.vector()

    def step(
        self, dt: float, f_B: Array, n_B: Array, f_W: Array | None = None, omega_cmd_B: Array | None = None
    ) -> RigidBodyState:
        """Advance by ``dt`` with body force f_B [N], body torque n_B [N m], world force f_W [N]
        held over the step. With ``omega_cmd_B`` the vehicle is angular-velocity actuated
        ((3.1)-(3.3) only): the body rate is set to the command and held; n_B is ignored."""
        rate = omega_cmd_B is not None
        step_kernel(self.x, np.asarray(f_B, dtype=float), np.asarray(n_B, dtype=float),
                    _ZERO3 if f_W is None else np.asarray(f_W, dtype=float),
                    np.asarray(omega_cmd_B, dtype=float) if rate else _ZERO3, rate, float(dt), self._body, self.x)
        return self.state
