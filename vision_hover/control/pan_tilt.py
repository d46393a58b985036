"""Image-based pan and tilt camera control, (6.14) (Lemma 27)."""

from __future__ import annotations

import math

import numpy as np

Array = np.ndarray


def pan_tilt_rates(y_bar: Array, alpha: float, beta: float, omega_B_thesis: Array, k_c: float) -> tuple[float, float]:
    """(alpha_dot, beta_dot) [rad/s] of (6.14).

    y_bar: image of the landmarks' centroid in normalized coordinates (A = I, as the
    thesis assumes after (6.16)); alpha, beta: measured pan/tilt angles [rad];
    omega_B_thesis: bias-corrected body rate in the thesis body frame [rad/s]; k_c > 0.
    Requires cos(beta) != 0 (the law's only singularity, intrinsic to the gimbal).
    """
    # scalar trigonometry from the C library (math), not numpy's: numpy dispatches float64 cos/sin/tan to
    # SIMD implementations on some CPUs (AVX-512) that differ from libm by an ulp, and the compiled
    # controller (control/vision_kernel.py) calls libm; both must round alike on every machine
    cb, ca, sa = math.cos(beta), math.cos(alpha), math.sin(alpha)
    image_term = k_c * np.array([[0.0, -1.0 / cb], [1.0, 0.0]]) @ np.asarray(y_bar, dtype=float)
    Rx = np.array([[1.0, 0.0, 0.0], [0.0, ca, -sa], [0.0, sa, ca]])  # transposed below: numpy's product of
    # the transposed view is the one the kernel reproduces (a C-ordered copy takes another BLAS path)
    rate_term = np.array([[1.0, 0.0, -math.tan(beta)], [0.0, 1.0, 0.0]]) @ (Rx.T @ np.asarray(omega_B_thesis))
    rates = image_term - rate_term
    return float(rates[0]), float(rates[1])


def lyapunov_W(r_bar_C: Array) -> float:
    """W = (r_x^2 + r_y^2) / 2 of (6.12), r_bar the landmarks' centroid in the camera frame."""
    r = np.asarray(r_bar_C, dtype=float)
    return 0.5 * float(r[0] ** 2 + r[1] ** 2)
