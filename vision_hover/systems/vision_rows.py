"""The vision loop's gyro-rate log row (:meth:`vision_hover.signal_log.SignalLog.table`): its column
layout and the compiled call that fills every column the controller kernel does not, one call per gyro
update instead of a dozen numpy assignments; and the gyro event (:func:`gyro_event`): the observer's step,
the controller and the row in one compiled call, where no sink, fault or controller of the contract needs
the messages in between. Loaded by the vision warm-up (:func:`vision_hover.scenarios.vision_assembly.warm_up`)
before anything is timed."""

from __future__ import annotations

import numpy as np
from numba import njit

from vision_hover.control.vision_kernel import vision_control
from vision_hover.estimation.attitude_observer import AttitudeObserver, observer_gyro_update

Array = np.ndarray

GYRO_COLUMNS = ("cmd.thrust", "cmd.torque_B", "cmd.gimbal_rates", "cmd.q_star", "est.zeta",  # vision_kernel.OUT
               "truth.p_W", "truth.v_W", "truth.R_WB", "truth.omega_B",
               "meas.gyro_B", "est.R_WB", "est.bias_B", "est.corrected", "est.height", "truth.gimbal",
               "truth.bias_B")
"""The channels logged at every gyro update, in the order of their columns (the first five: the
controller kernel's output vector, :data:`vision_hover.control.vision_kernel.OUT`)."""


GYRO_OFFSETS = (13, 16, 19, 28, 31, 34, 43, 46, 47, 49, 51, 54)
"""Where the columns of GYRO_COLUMNS[5:] start in the row, and the row's width (what gyro_row_into writes)."""


@njit(cache=True, error_model="numpy")
def gyro_row_into(row: Array, p_W: Array, v_W: Array, R_WB: Array, omega_B: Array, gyro_B: Array, R_hat: Array,
                  b_hat: Array, corrected: float, z: float, z_dot: float, alpha: float, beta: float,
                  b_true: Array) -> None:  # pragma: no cover - compiled
    """The columns 13.. of a gyro row (:data:`GYRO_COLUMNS` after the controller's 13): truth p, v, R (row
    major), omega; the gyro sample; the observer's R_hat, b_hat and flag; the height; the gimbal; the true bias."""
    for i in range(3):
        row[13 + i] = p_W[i]
        row[16 + i] = v_W[i]
        row[28 + i] = omega_B[i]
        row[31 + i] = gyro_B[i]
        row[43 + i] = b_hat[i]
        row[51 + i] = b_true[i]
        for j in range(3):
            row[19 + 3 * i + j] = R_WB[i, j]
            row[34 + 3 * i + j] = R_hat[i, j]
    row[46] = corrected
    row[47], row[48] = z, z_dot
    row[49], row[50] = alpha, beta


@njit(cache=True, error_model="numpy")
def gyro_event(t: float, x: Array, bias_B: Array, noise: Array, b_true: Array, observer_state: Array,
               observer_schedule: Array, has_image: bool, image: Array, z: float, z_dot: float, alpha_m: float,
               beta_m: float, alpha: float, beta: float, params: Array, max_rate: float, apply: bool, R_hat: Array,
               b_hat: Array, w: Array, gyro_B: Array, row: Array, f_B: Array, n_B: Array,
               rates: Array) -> tuple[int, bool]:  # pragma: no cover - compiled
    """One gyro update of the vision loop from the true state ``x`` (18,) (``RigidBodyState.vector``): the gyro
    sample gyro_B = (omega_B + bias_B) + noise (``RateGyro.sample``), the observer's step on it
    (:func:`observer_gyro_update` on its packed state, writing R_hat, b_hat and the corrected rate w), the
    controller (:func:`vision_control` on them, the image terms, the height (z, z_dot) and the measured gimbal
    angles, into the row's first 13 columns), the rest of the row (:func:`gyro_row_into`: the truth p, v, R,
    omega, the gimbal's true angles (alpha, beta) and the true bias) and, where the controller's status is OK and
    ``apply``, its command: thrust f_B[2], torque n_B, and the gimbal rates after the servo's rate limit
    |rate| <= max_rate (``gimbal_servo.clip_rates``) into ``rates``. Returns (the controller's status, corrected)."""
    for i in range(3):
        gyro_B[i] = x[15 + i] + bias_B[i] + noise[i]
    corrected = observer_gyro_update(observer_state, observer_schedule, t, gyro_B, R_hat, b_hat, w)
    status = vision_control(R_hat, w, has_image, image, z, z_dot, alpha_m, beta_m, params, row[:13])
    gyro_row_into(row, x[0:3], x[3:6], x[6:15].reshape((3, 3)), x[15:18], gyro_B, R_hat, b_hat,
                  1.0 if corrected else 0.0, z, z_dot, alpha, beta, b_true)
    if apply and status == 0:
        f_B[2] = row[0]
        n_B[0], n_B[1], n_B[2] = row[1], row[2], row[3]
        for j in range(2):  # Python's min(max(r, -m), m), NaN included
            r = row[4 + j]
            r = -max_rate if -max_rate > r else r
            rates[j] = max_rate if max_rate < r else r
    return status, corrected


@njit(cache=True, error_model="numpy")
def frame_row_into(row: Array, offsets: Array, R_WB: Array, hidden: Array, uv: Array, valid: Array, n_blobs: float,
                   n_rejected: float, true_uv: Array, alpha: float, beta: float) -> None:  # pragma: no cover
    """A delivered frame's row of the vision loop's frame table (``episode.vision._FRAME_COLUMNS``, its columns
    starting at ``offsets`` (7,)): the true attitude R_WB (row major), the landmarks the vehicle hides, the
    observation's pixels (N, 2) and mask, its blob counts, the true pixels (N, 2), the encoders."""
    o = offsets
    for i in range(3):
        for j in range(3):
            row[o[0] + 3 * i + j] = R_WB[i, j]
    for i in range(uv.shape[0]):
        row[o[1] + i] = 1.0 if hidden[i] else 0.0
        row[o[2] + 2 * i], row[o[2] + 2 * i + 1] = uv[i, 0], uv[i, 1]
        row[o[3] + i] = 1.0 if valid[i] else 0.0
        row[o[5] + 2 * i], row[o[5] + 2 * i + 1] = true_uv[i, 0], true_uv[i, 1]
    row[o[4]], row[o[4] + 1] = n_blobs, n_rejected
    row[o[6]], row[o[6] + 1] = alpha, beta


def load_kernel() -> None:
    """Compile or load :func:`gyro_row_into`, :func:`frame_row_into` and :func:`gyro_event` with the argument types
    of the loop (C-ordered float64 arrays), on throwaway state."""
    from vision_hover.control.vision_kernel import pack_params

    v, R = np.zeros(3), np.eye(3)
    row = np.zeros(GYRO_OFFSETS[-1])
    gyro_row_into(row, v, v, R, v, v, R, v, 0.0, 1.0, 0.0, 0.0, 0.0, v)
    mask, uv = np.zeros(4, np.bool_), np.zeros((4, 2))
    frame_row_into(np.zeros(40), np.array([0, 9, 13, 21, 25, 27, 35]), R, mask, uv, mask, 4.0, 0.0, uv, 0.0, 0.0)
    state, schedule = AttitudeObserver(1.0, 0.1).packed
    params = pack_params(np.eye(3), 1.0, 9.81, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0)
    x = np.concatenate([v, v, R.reshape(9), v])
    gyro_event(0.0, x, v, v, v, state, schedule, False, np.zeros(9), 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, params, 0.3, True,
               np.empty((3, 3)), np.empty(3), np.empty(3), np.empty(3), row, np.zeros(3), np.zeros(3), np.zeros(2))
