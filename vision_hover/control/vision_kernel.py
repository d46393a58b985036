"""The Chapter 6 controller set of :class:`~vision_hover.control.vision_controller.VisionController`
as one compiled (numba) call on flat float arrays: pan-tilt (6.14), vertical (6.21), nested
saturation (6.31), attitude PD (6.27), and the frame conversions at the
boundary (F = diag(1, -1, -1), :mod:`vision_hover.geometry.frames`).

The readable form stays in :mod:`nested_saturation`, :mod:`pan_tilt`, :mod:`vertical` and
:meth:`VisionController.update_reference`; this kernel does the same scalar arithmetic in the same
order (tests/test_vision_kernel.py: equal bit for bit on random inputs, saturation edges included).

Layouts (:data:`OUT`, :func:`pack_params`): ``out`` (13,) = T [N], n_B (3) [N m, simulator body
frame], (alpha_dot, beta_dot) [rad/s], q* (3), zeta_1 (2), zeta_2 (2) (thesis frame).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from vision_hover.geometry.rotations import shepperd_quat
from vision_hover.geometry.small_products import fma

Array = np.ndarray

OUT = {"thrust": slice(0, 1), "n_B": slice(1, 4), "gimbal_rates": slice(4, 6), "q_star": slice(6, 9),
       "zeta1": slice(9, 11), "zeta2": slice(11, 13)}
"""Blocks of the kernel's output vector."""
N_OUT = 13

OK, HEIGHT_NOT_POSITIVE, NOT_A_ROTATION = 0, 1, 2
"""Kernel status: done; z <= 0 (the vertical law refuses it); the attitude estimate is not a rotation
to :data:`~vision_hover.geometry.rotations._ORTHOGONAL_ATOL` (the caller takes the reference path, which
hands it to SciPy as :func:`~vision_hover.geometry.rotations.quat_from_rotation` does)."""


def pack_params(K: Array, mass: float, gravity: float, k1: float, k2: float, z_star: float, lambda1: float,
                lambda2: float, K1: float, K2: float, K_P: float, K_D: float, k_c: float,
                min_axis: float = 0.2) -> Array:
    """The kernel's parameter vector (23,): K (3x3, row-major), m, g, k1, k2, z*, lambda1, lambda2, K1, K2,
    K_P, K_D, k_c, the thrust-axis floor of (6.21), and 1.0 where numpy's matrix-vector product fuses
    multiply and add (:func:`gemv_fuses`)."""
    return np.concatenate([np.asarray(K, dtype=float).reshape(9),
                           [mass, gravity, k1, k2, z_star, lambda1, lambda2, K1, K2, K_P, K_D, k_c, min_axis,
                            float(gemv_fuses())]])


def gemv_fuses() -> bool:
    """Whether numpy's (2, 3) @ (3,) product -- the one of pan_tilt_rates (6.14) -- rounds a b + c once
    (OpenBLAS's FMA kernels: Haswell and later) or twice (OPENBLAS_CORETYPE=Prescott, other BLAS): probed
    on a product whose two roundings differ, so that the kernel rounds as the reference does."""
    a, b = 1.0 + 2.0**-30, 1.0 - 2.0**-30  # a b = 1 - 2^-60: 1.0 when rounded alone
    row = np.array([[1.0, 0.0, a], [0.0, 1.0, 0.0]]) @ np.array([-1.0, 0.0, b])
    return bool(row[0] != 0.0)


@njit(cache=True, error_model="numpy")
def vision_control(R_WB: Array, omega_B: Array, has_image: bool, image: Array, z: float, z_dot: float,
                   alpha: float, beta: float, params: Array, out: Array) -> int:  # pragma: no cover - compiled
    """One controller update into ``out`` (:data:`OUT`); returns the status (:data:`OK` ...).

    ``image`` (9,): what the latest image state gives the laws (read only when ``has_image``): zeta_1 (2),
    zeta_2 (2), q* (3) and the normalized centroid image y_bar (2), computed once per image state by
    :meth:`VisionController.image_block`; (z, z_dot) the height estimate; (alpha, beta) the measured
    gimbal angles; R_WB, omega_B the attitude estimate and bias-corrected rate (simulator frames)."""
    m, g = params[9], params[10]
    k1, k2, z_star = params[11], params[12], params[13]
    K_P, K_D, k_c, min_axis = params[18], params[19], params[20], params[21]
    # thesis frame: R_T = F R F (signs of entries 01, 02, 10, 20 flipped), omega_T = F omega
    m00, m01, m02 = R_WB[0, 0], -R_WB[0, 1], -R_WB[0, 2]
    m10, m11, m12 = -R_WB[1, 0], R_WB[1, 1], R_WB[1, 2]
    m20, m21, m22 = -R_WB[2, 0], R_WB[2, 1], R_WB[2, 2]
    w0, w1, w2 = omega_B[0], -omega_B[1], -omega_B[2]
    # q_hat: quat_from_rotation(R_T)[1:] (Shepperd's method as SciPy, q0 >= 0)
    ok, _, x, y, zq = shepperd_quat(m00, m01, m02, m10, m11, m12, m20, m21, m22)
    if not ok:
        return NOT_A_ROTATION
    # (6.31) zeta_1, zeta_2, q* and the normalized centroid image: per image state, from the laws' own numpy
    # functions (image_block); (6.14) the pan-tilt rates
    if has_image:
        zeta1_0, zeta1_1, zeta2_0, zeta2_1 = image[0], image[1], image[2], image[3]
        qs0, qs1, qs2 = image[4], image[5], image[6]
        y0, y1 = image[7], image[8]
        cb = math.cos(beta)
        ca, sa = math.cos(alpha), math.sin(alpha)
        v1 = ca * w1 + sa * w2  # Rx(alpha)^T omega_T
        v2 = -sa * w1 + ca * w2
        # [[1, 0, -tan(beta)], [0, 1, 0]] v as numpy's matrix-vector product computes it: one fused multiply-add
        tb = -math.tan(beta)
        rate_a = k_c * (-1.0 / cb) * y1 - (fma(tb, v2, w0) if params[22] != 0.0 else w0 + tb * v2)
        rate_b = k_c * y0 - v1
    else:
        zeta1_0 = zeta1_1 = zeta2_0 = zeta2_1 = 0.0
        qs0 = qs1 = qs2 = 0.0
        rate_a = rate_b = 0.0
    # (6.27): n = K_P (eta - K_D omega), eta = q* - q_hat; back to the simulator body frame
    n0 = K_P * ((qs0 - x) - K_D * w0)
    n1 = K_P * ((qs1 - y) - K_D * w1)
    n2 = K_P * ((qs2 - zq) - K_D * w2)
    # (6.21)
    if z <= 0.0:
        return HEIGHT_NOT_POSITIVE
    numerator = m * g - k1 * (z - z_star) - k2 * z_dot / z
    axis = R_WB[2, 2]
    out[0] = numerator / (axis if axis >= min_axis or axis != axis else min_axis)
    out[1], out[2], out[3] = n0, -n1, -n2
    out[4], out[5] = rate_a, rate_b
    out[6], out[7], out[8] = qs0, qs1, qs2
    out[9], out[10], out[11], out[12] = zeta1_0, zeta1_1, zeta2_0, zeta2_1
    return OK
