"""The Chapter 6 laws closing the loop on the numpy model (3.1)-(3.4) with exact image
quantities: checks the frame conversions and signs of (6.14), (6.21), (6.27), (6.31)."""

from __future__ import annotations

import numpy as np
import pytest

from vision_hover.camera.gimbal import CAMERA_OFFSET_B, R_BC_thesis
from vision_hover.camera.profile import load_profile
from vision_hover.control.nested_saturation import NestedSaturationGains, attitude_reference
from vision_hover.control.vertical import VerticalGains
from vision_hover.control.vision_controller import VisionController
from vision_hover.geometry.frames import world_to_thesis_rotation, world_to_thesis_vector
from vision_hover.messages import AttitudeEstimate, ImageState, OnboardEstimates, RigidBodyState
from vision_hover.world.rigid_body import NumpyRigidBody, RigidBodyParams

GAINS = NestedSaturationGains(lambda1=10.0, lambda2=0.3, K1=0.3, K2=0.3)


def exact_image_state(t, s: RigidBodyState, alpha, beta, K) -> ImageState:
    """What perfect perception + estimation would give (test-side truth)."""
    p_C = s.p_W + s.R_WB @ CAMERA_OFFSET_B
    v_C = s.v_W + s.R_WB @ np.cross(s.omega_B, CAMERA_OFFSET_B)
    height = p_C[2]
    l_bar = world_to_thesis_vector(-p_C)  # centroid seen from the camera, thesis axes
    R_LC = world_to_thesis_rotation(s.R_WB) @ R_BC_thesis(alpha, beta)
    r_bar_C = R_LC.T @ l_bar
    y_bar = (K @ r_bar_C)[:2] / r_bar_C[2]
    v_T = world_to_thesis_vector(v_C)
    return ImageState(t, y_bar, -l_bar[:2] / height, v_T / height)


def _initial_positions() -> list[tuple[float, float, float]]:
    """Five initial positions drawn from seed 0 (within 8 m laterally of the hover point, 3-9 m
    up), and the thesis's (Section 6.5) moved by 1e-9 m (docs/testing.md)."""
    rng = np.random.default_rng(0)
    drawn = [(float(p[0]), float(p[1]), float(p[2])) for p in rng.uniform([-8.0, -8.0, 3.0], [8.0, 8.0, 9.0], (5, 3))]
    return [*drawn, (8.0 + 1e-9, 6.0, 8.0)]


@pytest.mark.closed_loop
@pytest.mark.parametrize("p0", _initial_positions())
def test_chapter6_laws_hover_the_numpy_model(p0):
    """Theorem 34 with exact estimates: from any start with the landmarks in view the vehicle
    converges to the hover point with z > 0 throughout (Lemma 29), |q*| <= lambda2 (6.31) and the
    centroid image at the image centre. The convergence is asymptotic and slow laterally (the
    nested saturations, lambda2 = 0.3): 35 s take every start here within 0.25 m (design margin:
    the slowest of these starts is at 0.16 m)."""
    K = load_profile("pelican").K
    plant = NumpyRigidBody(RigidBodyParams(1.0, 0.5 * np.eye(3)), RigidBodyState.at_rest(p0))
    ctrl = VisionController(K, 1.0, 9.81, VerticalGains(0.1, 6.0, 5.0), GAINS, 10.0, 0.5, 1.0)
    dt, alpha, beta = 1.0 / 100, 0.0, 0.0  # controller at 100 Hz (the gyro rate), zero-order hold
    # camera aimed at the centroid at t = 0 (thesis body: R_x(alpha) R_y(beta) e3 = d)
    d = world_to_thesis_vector(-np.asarray(p0) - CAMERA_OFFSET_B)
    d /= np.linalg.norm(d)
    beta, alpha = np.arcsin(d[0]), np.arctan2(-d[1], d[2])
    heights, q_star_max = [], 0.0
    for k in range(int(35.0 / dt)):
        t, s = k * dt, plant.state
        att = AttitudeEstimate(t, s.R_WB, np.zeros(3), s.omega_B, True)
        img = exact_image_state(t, s, alpha, beta, K)
        cmd = ctrl.update(OnboardEstimates(att, img, (s.p_W[2], s.v_W[2]), (alpha, beta)))
        q_star_max = max(q_star_max, np.max(np.abs(cmd.q_star)))
        rates = np.clip(cmd.gimbal_rates, -0.3, 0.3)
        alpha, beta = alpha + rates[0] * dt, beta + rates[1] * dt
        plant.step(dt, cmd.actuation.f_B, cmd.actuation.n_B)
        heights.append(plant.state.p_W[2])
    final = plant.state
    assert np.linalg.norm(np.asarray(p0) - [0.0, 0.0, 5.0]) > 2.0  # a real distance to cover
    assert np.linalg.norm(final.p_W - [0.0, 0.0, 5.0]) < 0.25
    assert np.linalg.norm(final.v_W) < 0.05
    assert min(heights) > 0
    assert q_star_max <= GAINS.lambda2
    img = exact_image_state(0, final, alpha, beta, K)
    assert np.linalg.norm(img.y_bar_px - K[:2, 2]) < 2.0  # centroid image at the image centre


def test_attitude_reference_is_bounded_by_lambda2():
    rng = np.random.default_rng(0)
    for zeta2 in rng.normal(0, 50, (200, 2)):
        q = attitude_reference(zeta2, GAINS)
        assert np.all(np.abs(q) <= GAINS.lambda2) and q[2] == 0.0
