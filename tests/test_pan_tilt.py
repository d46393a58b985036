"""Pan-tilt law (6.14): W of (6.12) decreases (Lemma 27)."""

from __future__ import annotations

import numpy as np
import pytest

from vision_hover.camera.gimbal import R_BC_thesis, camera_angular_velocity
from vision_hover.control.pan_tilt import lyapunov_W, pan_tilt_rates
from vision_hover.geometry.rotations import Rx, Ry, exp_so3


def simulate(alpha0, beta0, omega_B=(0.0, 0.0, 0.0), k_c=1.0, duration=8.0, dt=1e-3):
    """Static vehicle position (thesis frame: body at height 5 m over the landmark centroid,
    offset laterally); the body may rotate at a constant known rate omega_B."""
    omega_B = np.asarray(omega_B, dtype=float)
    R_TB = Rx(0.1) @ Ry(-0.15)
    p_T = np.array([2.0, -1.5, -5.0])  # z down: 5 m above the origin
    alpha, beta = alpha0, beta0
    W = []
    for _ in range(int(duration / dt)):
        R_TC = R_TB @ R_BC_thesis(alpha, beta)
        r_bar = R_TC.T @ (-p_T)  # inertial origin seen from the camera
        assert r_bar[2] > 0
        W.append(lyapunov_W(r_bar))
        y_bar = r_bar[:2] / r_bar[2]
        a_dot, b_dot = pan_tilt_rates(y_bar, alpha, beta, omega_B, k_c)
        alpha += a_dot * dt
        beta += b_dot * dt
        R_TB = R_TB @ exp_so3(omega_B * dt)
    return np.array(W)


@pytest.mark.parametrize("alpha0,beta0", [(0.0, 0.0), (0.4, -0.3), (-0.3, 0.5)])
def test_W_decreases_for_a_static_vehicle(alpha0, beta0):
    W = simulate(alpha0, beta0)
    assert W[0] > 0.1
    assert np.all(np.diff(W) <= 1e-12)
    assert W[-1] < 1e-4 * W[0]


def test_rate_compensation_keeps_W_decreasing_on_a_rotating_vehicle():
    W = simulate(0.2, -0.1, omega_B=np.array([0.05, -0.04, 0.08]), duration=5.0)
    assert np.all(np.diff(W) <= 1e-9)
    assert W[-1] < 1e-2 * W[0]


def test_law_realizes_the_camera_rate_of_6_17():
    """Substituting (6.14) in (6.11) gives S(u3) omega_C = -k_c Pi y_bar."""
    rng = np.random.default_rng(0)
    for _ in range(20):
        a, b = rng.uniform(-0.8, 0.8, 2)
        w_B = rng.normal(0, 0.3, 3)
        y = rng.normal(0, 0.3, 2)
        ad, bd = pan_tilt_rates(y, a, b, w_B, k_c=0.7)
        w_C = camera_angular_velocity(w_B, a, b, ad, bd)
        assert np.allclose(np.cross([0, 0, 1.0], w_C)[:2], -0.7 * y)
