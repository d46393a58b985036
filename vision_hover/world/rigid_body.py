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

The kernel works on scalars and tuples: no array is allocated per step (a physics step of the numpy plant
costs about 0.4 µs instead of 1.4 µs, which were mostly small allocations), and every sum is taken in the order
of the array formulas it replaced, so the steps are bit for bit those of the array version
(``tests/test_truth_fed_speed.py``). A numba function that calls it from another
file keeps its cached compilation until that file changes (numba's cache tracks the caller's source only).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numba
import numpy as np

from vision_hover.messages import RigidBodyState

Array = np.ndarray
GRAVITY = 9.81  # m/s^2, the thesis's g
STATE_SIZE = 18  # p_W (3), v_W (3), R_WB (9, row-major), omega_B (3)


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
# Scalars and tuples throughout (no array is allocated per step); each sum is taken in the order the
# vectorised formulas write it: M x is (M_i0 x_0 + M_i1 x_1) + M_i2 x_2.
@numba.njit(cache=True, inline="always")
def _matvec(M: Array, x0: float, x1: float, x2: float) -> tuple[float, float, float]:
    return (M[0, 0] * x0 + M[0, 1] * x1 + M[0, 2] * x2, M[1, 0] * x0 + M[1, 1] * x1 + M[1, 2] * x2,
            M[2, 0] * x0 + M[2, 1] * x1 + M[2, 2] * x2)


@numba.njit(cache=True, inline="always")
def _matvec9(R: tuple, x0: float, x1: float, x2: float) -> tuple[float, float, float]:
    """``R x`` for R a row-major 9-tuple."""
    return (R[0] * x0 + R[1] * x1 + R[2] * x2, R[3] * x0 + R[4] * x1 + R[5] * x2,
            R[6] * x0 + R[7] * x1 + R[8] * x2)


@numba.njit(cache=True, inline="always")
def _matmul(A: tuple, B: tuple) -> tuple:
    """``A B`` of row-major 9-tuples."""
    return (A[0] * B[0] + A[1] * B[3] + A[2] * B[6], A[0] * B[1] + A[1] * B[4] + A[2] * B[7],
            A[0] * B[2] + A[1] * B[5] + A[2] * B[8],
            A[3] * B[0] + A[4] * B[3] + A[5] * B[6], A[3] * B[1] + A[4] * B[4] + A[5] * B[7],
            A[3] * B[2] + A[4] * B[5] + A[5] * B[8],
            A[6] * B[0] + A[7] * B[3] + A[8] * B[6], A[6] * B[1] + A[7] * B[4] + A[8] * B[7],
            A[6] * B[2] + A[7] * B[5] + A[8] * B[8])


@numba.njit(cache=True, inline="always")
def _omega_dot(w0: float, w1: float, w2: float, n0: float, n1: float, n2: float, J: Array,
               J_inv: Array) -> tuple[float, float, float]:
    """J^-1 (n_B - w x J w)."""
    Jw0, Jw1, Jw2 = _matvec(J, w0, w1, w2)
    return _matvec(J_inv, n0 - (w1 * Jw2 - w2 * Jw1), n1 - (w2 * Jw0 - w0 * Jw2), n2 - (w0 * Jw1 - w1 * Jw0))


@numba.njit(cache=True, inline="always")
def _exp_so3(x: float, y: float, z: float) -> tuple:
    """exp(S(w)) by the Rodrigues formula (as :func:`vision_hover.geometry.rotations.exp_so3`), row-major."""
    theta = np.sqrt(x * x + y * y + z * z)
    if theta < 1e-8:
        a, b = 1.0, 0.5
    else:
        a, b = np.sin(theta) / theta, (1.0 - np.cos(theta)) / theta**2
    xx, yy, zz = -(y * y) - z * z, -(x * x) - z * z, -(x * x) - y * y
    xy, xz, yz = x * y, x * z, y * z
    return (1.0 + b * xx, -a * z + b * xy, a * y + b * xz,
            a * z + b * xy, 1.0 + b * yy, -a * x + b * yz,
            -a * y + b * xz, a * x + b * yz, 1.0 + b * zz)


@numba.njit(cache=True, inline="always")
def _orthonormalize(R: tuple) -> tuple:
    """(R + R^-T) / 2 of a row-major 9-tuple (one Newton step of the polar decomposition): for R orthogonal
    to rounding the step is the closest rotation to rounding."""
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = R
    c00 = r11 * r22 - r12 * r21  # cofactors: R^-T = C / det R
    c01 = r12 * r20 - r10 * r22
    c02 = r10 * r21 - r11 * r20
    c10 = r02 * r21 - r01 * r22
    c11 = r00 * r22 - r02 * r20
    c12 = r01 * r20 - r00 * r21
    c20 = r01 * r12 - r02 * r11
    c21 = r02 * r10 - r00 * r12
    c22 = r00 * r11 - r01 * r10
    det = r00 * c00 + r01 * c01 + r02 * c02
    return (0.5 * (r00 + c00 / det), 0.5 * (r01 + c01 / det), 0.5 * (r02 + c02 / det),
            0.5 * (r10 + c10 / det), 0.5 * (r11 + c11 / det), 0.5 * (r12 + c12 / det),
            0.5 * (r20 + c20 / det), 0.5 * (r21 + c21 / det), 0.5 * (r22 + c22 / det))


@numba.njit(cache=True)
def step_kernel(x: Array, f_B: Array, n_B: Array, f_W: Array, omega_cmd: Array, rate_actuated: bool, dt: float,
                body: Array, out: Array) -> None:
    """One step of (3.1)-(3.4) from the flat state ``x`` into ``out`` (may be ``x``).

    ``body``: :meth:`RigidBodyParams.vector`. With ``rate_actuated`` the body rate is set to
    ``omega_cmd`` and held ((3.1)-(3.3) only; n_B ignored): the gyroscopic term is cancelled."""
    m, g = body[0], body[1]
    J = body[2:11].reshape(3, 3)
    J_inv = body[11:20].reshape(3, 3)
    R = (x[6], x[7], x[8], x[9], x[10], x[11], x[12], x[13], x[14])
    if rate_actuated:
        w0, w1, w2 = omega_cmd[0], omega_cmd[1], omega_cmd[2]
        Jw0, Jw1, Jw2 = _matvec(J, w0, w1, w2)
        n0, n1, n2 = w1 * Jw2 - w2 * Jw1, w2 * Jw0 - w0 * Jw2, w0 * Jw1 - w1 * Jw0
    else:
        w0, w1, w2 = x[15], x[16], x[17]
        n0, n1, n2 = n_B[0], n_B[1], n_B[2]
    # body rates: RK4
    h = 0.5 * dt
    k10, k11, k12 = _omega_dot(w0, w1, w2, n0, n1, n2, J, J_inv)
    k20, k21, k22 = _omega_dot(w0 + h * k10, w1 + h * k11, w2 + h * k12, n0, n1, n2, J, J_inv)
    k30, k31, k32 = _omega_dot(w0 + h * k20, w1 + h * k21, w2 + h * k22, n0, n1, n2, J, J_inv)
    k40, k41, k42 = _omega_dot(w0 + dt * k30, w1 + dt * k31, w2 + dt * k32, n0, n1, n2, J, J_inv)
    s = dt / 6.0
    wn0 = w0 + s * (k10 + 2 * k20 + 2 * k30 + k40)
    wn1 = w1 + s * (k11 + 2 * k21 + 2 * k31 + k41)
    wn2 = w2 + s * (k12 + 2 * k22 + 2 * k32 + k42)
    # attitude: exponential map with the Simpson-averaged rate
    wm0, wm1, wm2 = w0 + h * k20, w1 + h * k21, w2 + h * k22
    wa0, wa1, wa2 = (w0 + 4 * wm0 + wn0) / 6.0, (w1 + 4 * wm1 + wn1) / 6.0, (w2 + 4 * wm2 + wn2) / 6.0
    R_mid = _matmul(R, _exp_so3(wm0 * 0.5 * dt, wm1 * 0.5 * dt, wm2 * 0.5 * dt))
    R_next = _orthonormalize(_matmul(R, _exp_so3(wa0 * dt, wa1 * dt, wa2 * dt)))
    # translation: thrust direction sampled at start, middle and end of the step
    f0, f1, f2 = f_B[0], f_B[1], f_B[2]
    a00, a01, a02 = _matvec9(R, f0, f1, f2)
    am0, am1, am2 = _matvec9(R_mid, f0, f1, f2)
    a10, a11, a12 = _matvec9(R_next, f0, f1, f2)
    a00, a01, a02 = (a00 + f_W[0]) / m + 0.0, (a01 + f_W[1]) / m + 0.0, (a02 + f_W[2]) / m + -g
    am0, am1, am2 = (am0 + f_W[0]) / m + 0.0, (am1 + f_W[1]) / m + 0.0, (am2 + f_W[2]) / m + -g
    a10, a11, a12 = (a10 + f_W[0]) / m + 0.0, (a11 + f_W[1]) / m + 0.0, (a12 + f_W[2]) / m + -g
    p0, p1, p2, v0, v1, v2 = x[0], x[1], x[2], x[3], x[4], x[5]
    q = dt**2 / 6.0
    out[0], out[1], out[2] = p0 + dt * v0 + q * (a00 + 2 * am0), p1 + dt * v1 + q * (a01 + 2 * am1), \
        p2 + dt * v2 + q * (a02 + 2 * am2)
    out[3], out[4], out[5] = v0 + s * (a00 + 4 * am0 + a10), v1 + s * (a01 + 4 * am1 + a11), \
        v2 + s * (a02 + 4 * am2 + a12)
    for i in range(9):
        out[6 + i] = R_next[i]
    out[15], out[16], out[17] = wn0, wn1, wn2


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
