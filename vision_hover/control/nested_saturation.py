"""Lateral-longitudinal stabilization by nested saturation, (6.31), with the attitude
PD law (6.27). All quantities in the thesis frame (z down, body z down; see
:mod:`vision_hover.geometry.frames`); the episode converts at the boundary."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vision_hover.geometry.saturation import sigma

Array = np.ndarray

P2 = np.array([[1.0, 0.0], [0.0, -1.0], [0.0, 0.0]])
"""The matrix P2 of (6.31): maps the (y, x) saturation pair onto (q1, q2, q3)."""


@dataclass(frozen=True)
class NestedSaturationGains:
    """lambda_1, lambda_2 (saturation levels) and K_1, K_2 (slopes) of (6.31)."""

    lambda1: float
    lambda2: float
    K1: float
    K2: float


def zeta_states(pos_over_height: Array, vel_over_height: Array, height_rate_over_height: float,
                gains: NestedSaturationGains) -> tuple[Array, Array]:
    """zeta_1 = [y, x]/z and zeta_2 = [v_y, v_x]/z + lambda1 sigma(K1/lambda1 zeta_1) - (v_z/z) zeta_1.

    pos_over_height: (x, y)/z, vehicle over landmark centroid in thesis axes; vel_over_height:
    (v_x, v_y)/z; height_rate_over_height: z_dot / z with z the height (up), v_z = z_dot.
    """
    xy = np.asarray(pos_over_height, dtype=float)
    vxy = np.asarray(vel_over_height, dtype=float)
    zeta1 = np.array([xy[1], xy[0]])
    lam1 = gains.lambda1
    zeta2 = np.array([vxy[1], vxy[0]]) + lam1 * sigma(gains.K1 / lam1 * zeta1) - height_rate_over_height * zeta1
    return zeta1, zeta2


def attitude_reference(zeta2: Array, gains: NestedSaturationGains) -> Array:
    """q* = -P2 lambda2 sigma(K2/lambda2 zeta_2), the virtual control of (6.31); |q*_i| < lambda2."""
    lam2 = gains.lambda2
    return -P2 @ (lam2 * sigma(gains.K2 / lam2 * np.asarray(zeta2, dtype=float)))


def attitude_pd_torque(q_star: Array, q_hat: Array, omega_hat: Array, K_P: float, K_D: float) -> Array:
    """n = K_P (eta - K_D omega_hat), eta = q* - q_hat (vector parts), (6.27); thesis body frame."""
    eta = np.asarray(q_star, dtype=float) - np.asarray(q_hat, dtype=float)
    out: Array = K_P * (eta - K_D * np.asarray(omega_hat, dtype=float))
    return out
