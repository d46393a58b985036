"""Pan-tilt kinematics, (6.1) and (6.11).

The pan and tilt axes are those of the thesis's body frame (x forward, y right,
z down): ``{}^B_C R = R_pan R_tilt = R_x(alpha) R_y(beta)`` (6.1), so at
alpha = beta = 0 the camera looks straight down. In the simulator's body frame
(z up, :mod:`vision_hover.geometry.frames`) the same mounting is ``F R_x R_y``.
"""

from __future__ import annotations

import math

import numpy as np

from vision_hover.geometry.rotations import Ry

Array = np.ndarray

CAMERA_OFFSET_B = np.array([0.0, 0.0, -0.08])
"""Camera centre in the simulator body frame [m] (rendering/quadrotor.urdf)."""


def R_BC_thesis(alpha: float, beta: float) -> Array:
    """Camera-to-body rotation in the thesis body frame, (6.1): R_x(alpha) R_y(beta), multiplied out."""
    ca, sa, cb, sb = math.cos(alpha), math.sin(alpha), math.cos(beta), math.sin(beta)
    return np.array([[cb, 0.0, sb], [sa * sb, ca, -sa * cb], [-ca * sb, sa, ca * cb]])


def R_BC(alpha: float, beta: float) -> Array:
    """Camera-to-body rotation in the simulator body frame: F R_x(alpha) R_y(beta), F = diag(1, -1, -1)."""
    ca, sa, cb, sb = math.cos(alpha), math.sin(alpha), math.cos(beta), math.sin(beta)
    return np.array([[cb, 0.0, sb], [-sa * sb, -ca, sa * cb], [ca * sb, -sa, -ca * cb]])


def camera_angular_velocity(
    omega_B_thesis: Array, alpha: float, beta: float, alpha_dot: float, beta_dot: float
) -> Array:
    """omega_C of (6.11): {}^C_B R omega_B + R_tilt^T [alpha_dot, beta_dot, 0]^T, with
    omega_B in the thesis body frame (simulator body rate times F)."""
    return R_BC_thesis(alpha, beta).T @ np.asarray(omega_B_thesis, dtype=float) + Ry(beta).T @ np.array(
        [alpha_dot, beta_dot, 0.0]
    )
