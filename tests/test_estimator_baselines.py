"""The estimator baselines of the ``estimators`` study (docs/estimators.md) on synthetic measurements
with a known gyro bias: the landmark MEKF (filterpy) and the Mahony passive / explicit complementary
filters find the bias and filter the per-frame image noise; their building blocks (pixel model and
its Jacobian, position from bearings, the correction terms) against direct computations."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from vision_hover.camera.gimbal import CAMERA_OFFSET_B, R_BC
from vision_hover.estimation.complementary import ComplementaryFilter, omega_mes_attitude, omega_mes_vectors
from vision_hover.estimation.landmark_attitude import camera_attitude, camera_landmark_directions
from vision_hover.estimation.mekf import (
    LandmarkMEKF,
    MEKFNoise,
    landmark_pixels,
    measurement_jacobian,
    position_from_bearings,
)
from vision_hover.geometry.rotations import angle_between, exp_so3, project_to_so3

K_CI = np.array([[86.025, 0.0, 91.775], [0.0, 86.025, 54.625], [0.0, 0.0, 1.0]])
"""The ci profile's calibration (188 x 120 px)."""
X_W = np.array([[2.0, 1.2, 0.0], [-1.6, 1.6, 0.0], [-2.0, -1.4, 0.0], [1.6, -1.4, 0.0]])
"""The hover scenario's landmarks."""
BIAS = np.array([0.02, -0.015, 0.01])
"""The hover scenario's gyro bias [rad/s]."""
GYRO_HZ, FRAME_EVERY = 120.0, 4  # frames at 30 Hz
GYRO_SIGMA, PIXEL_SIGMA = 0.002, 0.3


@dataclass
class Synthetic:
    """A vehicle hovering at p_W while it sways, seen through a downward camera: gyro samples at
    120 Hz (the rate of the interval ending at each sample, plus BIAS and white noise), pixel
    measurements at 30 Hz with white noise."""

    t: np.ndarray
    omega_r: np.ndarray
    R: np.ndarray
    frame_k: np.ndarray
    uv: np.ndarray
    p_W: np.ndarray
    R_BC: np.ndarray


def synthetic(seed: int, duration: float = 30.0) -> Synthetic:
    rng = np.random.default_rng(seed)
    n = round(duration * GYRO_HZ) + 1
    t = np.arange(n) / GYRO_HZ
    omega = np.column_stack([0.08 * np.sin(0.7 * t), 0.06 * np.cos(0.5 * t), 0.1 * np.sin(0.3 * t + 1.0)])
    R = np.empty((n, 3, 3))
    R[0] = exp_so3(np.array([0.05, -0.03, 0.4]))
    for k in range(1, n):
        R[k] = R[k - 1] @ exp_so3(omega[k] / GYRO_HZ)
    omega_r = omega + BIAS + GYRO_SIGMA * rng.standard_normal((n, 3))
    p_W = np.array([0.3, -0.2, 5.0])
    mount = R_BC(0.0, 0.0)
    frame_k = np.arange(0, n, FRAME_EVERY)
    uv = np.array([landmark_pixels(R[k], p_W, mount, CAMERA_OFFSET_B, K_CI, X_W) for k in frame_k])
    uv += PIXEL_SIGMA * rng.standard_normal(uv.shape)
    return Synthetic(t, omega_r, R, frame_k, uv, p_W, mount)


def per_frame_rms_deg(s: Synthetic, after: float) -> float:
    """RMS error of the image-only attitude R_m (Lemma 24) over the frames after ``after``."""
    err = [float(angle_between(project_to_so3(camera_attitude(s.uv[j], K_CI, X_W) @ s.R_BC.T), s.R[k]))
           for j, k in enumerate(s.frame_k) if s.t[k] >= after]
    return float(np.rad2deg(np.sqrt(np.mean(np.square(err)))))


def run_filter(s: Synthetic, f, on_frame) -> tuple[np.ndarray, np.ndarray]:
    """Feed ``f`` the gyro samples and, at each frame (before the gyro sample of its stamp, as the
    episode does), ``on_frame(f, t, j)``; returns R_hat (N, 3, 3) and b_hat (N, 3) at the samples."""
    frames = dict(zip(s.frame_k.tolist(), range(len(s.frame_k)), strict=True))
    R_hat, b_hat = np.empty_like(s.R), np.empty((len(s.t), 3))
    for k in range(len(s.t)):
        if k in frames:
            on_frame(f, s.t[k], frames[k])
        est = f.update_gyro(s.t[k], s.omega_r[k])
        R_hat[k], b_hat[k] = est.R_WB, est.bias_B
    return R_hat, b_hat


SEEDS = (0, 1, 2)
R0_ERROR = np.array([0.1, -0.08, 0.05])  # the filters start 7.7 deg off, with zero bias


def _check(s: Synthetic, R_hat: np.ndarray, b_hat: np.ndarray) -> None:
    """The bias found to 10 % of its norm over the last 10 s, and the attitude error over the last
    10 s below the per-frame image attitude's: fusing the gyro filters the image noise."""
    late = s.t >= s.t[-1] - 10.0
    b_err = np.linalg.norm(b_hat[late] - BIAS, axis=1)
    assert b_err.max() < 0.1 * np.linalg.norm(BIAS)
    rms = float(np.rad2deg(np.sqrt(np.mean(angle_between(R_hat[late], s.R[late]) ** 2))))
    assert rms < per_frame_rms_deg(s, s.t[-1] - 10.0)
    assert np.isfinite(R_hat).all()


@pytest.mark.parametrize("seed", SEEDS)
def test_mekf_finds_the_gyro_bias_and_filters_the_pixels(seed):
    s = synthetic(seed)
    f = LandmarkMEKF(K_CI, X_W, CAMERA_OFFSET_B, MEKFNoise(2e-4, 1e-5, 0.1, PIXEL_SIGMA), s.R[0] @ exp_so3(R0_ERROR))
    R_hat, b_hat = run_filter(s, f, lambda f, t, j: f.update_landmarks(t, s.uv[j], np.ones(4, bool), s.R_BC))
    _check(s, R_hat, b_hat)
    assert f.updates == len(s.frame_k) - 1  # the first frame sets the position
    assert np.linalg.norm(f.p_hat - s.p_W) < 0.05
    # the covariance stays symmetric positive definite and the attitude error within 4 sigma
    P = f.ekf.P
    assert np.allclose(P, P.T, atol=1e-12) and np.linalg.eigvalsh(P).min() > 0
    assert np.rad2deg(angle_between(R_hat[-1], s.R[-1])) < 4 * np.rad2deg(np.sqrt(np.trace(P[:3, :3])))


@pytest.mark.parametrize("seed", SEEDS)
def test_mahony_passive_finds_the_gyro_bias(seed):
    s = synthetic(seed)
    R_m = [project_to_so3(camera_attitude(uv, K_CI, X_W)) @ s.R_BC.T for uv in s.uv]
    f = ComplementaryFilter(0.6, 0.1, s.R[0] @ exp_so3(R0_ERROR))
    R_hat, b_hat = run_filter(s, f, lambda f, t, j: f.update_attitude(t, R_m[j]))
    _check(s, R_hat, b_hat)


@pytest.mark.parametrize("seed", SEEDS)
def test_mahony_explicit_finds_the_gyro_bias(seed):
    s = synthetic(seed)
    v0 = X_W / np.linalg.norm(X_W, axis=1, keepdims=True)
    v = [(s.R_BC @ camera_landmark_directions(uv, K_CI, X_W)).T for uv in s.uv]
    f = ComplementaryFilter(1.0, 0.2, s.R[0] @ exp_so3(R0_ERROR))
    R_hat, b_hat = run_filter(s, f, lambda f, t, j: f.update_vectors(t, v[j], v0))
    _check(s, R_hat, b_hat)


def test_complementary_without_measurements_is_gyro_integration():
    s = synthetic(0, duration=2.0)
    f = ComplementaryFilter(1.0, 0.1, s.R[0])
    R_hat, b_hat = run_filter(s, f, lambda f, t, j: None)
    expected = s.R[0].copy()
    for k in range(1, len(s.t)):
        expected = expected @ exp_so3(s.omega_r[k] * (s.t[k] - s.t[k - 1]))
    assert np.allclose(R_hat[-1], expected, atol=1e-12) and not b_hat.any()


def test_correction_terms_point_back_to_the_truth():
    """For R = R_hat exp(-S(theta)) (small theta) both omega_mes are -M theta: passive M = I, explicit
    M = sum_i k_i (I - v_i v_i^T); and a correction along omega_mes reduces the error."""
    R_hat = exp_so3(np.array([0.3, -0.2, 0.5]))
    theta = np.array([2e-4, -1e-4, 3e-4])
    R = R_hat @ exp_so3(-theta)
    assert np.allclose(omega_mes_attitude(R_hat, R), -theta, rtol=0, atol=2 * theta @ theta)
    v0 = X_W / np.linalg.norm(X_W, axis=1, keepdims=True)
    v_B = v0 @ R
    k = np.full(4, 0.25)
    M = sum(ki * (np.eye(3) - np.outer(vi, vi)) for ki, vi in zip(k, v_B, strict=True))
    second_order = 2 * theta @ theta  # the neglected terms are O(|theta|^2)
    assert np.allclose(omega_mes_vectors(R_hat, v_B, v0, k), -M @ theta, rtol=0, atol=second_order)


def test_pixel_jacobian_matches_finite_differences():
    R = exp_so3(np.array([0.1, -0.05, 0.7]))
    p = np.array([0.4, -0.3, 5.0])
    mount = R_BC(0.1, -0.05)
    H = measurement_jacobian(R, p, mount, CAMERA_OFFSET_B, K_CI, X_W)
    y0 = landmark_pixels(R, p, mount, CAMERA_OFFSET_B, K_CI, X_W).reshape(-1)
    eps = 1e-6
    for i in range(3):
        d = np.zeros(3)
        d[i] = eps
        num_theta = (landmark_pixels(R @ exp_so3(d), p, mount, CAMERA_OFFSET_B, K_CI, X_W).reshape(-1) - y0) / eps
        num_p = (landmark_pixels(R, p + d, mount, CAMERA_OFFSET_B, K_CI, X_W).reshape(-1) - y0) / eps
        assert np.allclose(H[:, i], num_theta, rtol=1e-4, atol=1e-4)
        assert np.allclose(H[:, 6 + i], num_p, rtol=1e-4, atol=1e-4)
    assert not H[:, 3:6].any() and not H[:, 9:12].any()


def test_position_from_noise_free_bearings_is_exact():
    R = exp_so3(np.array([0.1, 0.05, -0.3]))
    p = np.array([0.4, -0.3, 5.0])
    mount = R_BC(0.05, 0.1)
    uv = landmark_pixels(R, p, mount, CAMERA_OFFSET_B, K_CI, X_W)
    got = position_from_bearings(R, uv, mount, CAMERA_OFFSET_B, K_CI, X_W)
    assert got is not None and np.allclose(got, p, atol=1e-9)
    assert position_from_bearings(R, uv[:1], mount, CAMERA_OFFSET_B, K_CI, X_W[:1]) is None


def test_mekf_skips_frames_with_fewer_than_two_landmarks_and_refuses_bad_noise():
    s = synthetic(0, duration=1.0)
    f = LandmarkMEKF(K_CI, X_W, CAMERA_OFFSET_B, R0_WB=s.R[0])
    valid = np.array([True, False, False, False])
    assert f.update_landmarks(0.0, s.uv[0], valid, s.R_BC) is False and not f.position_known
    with pytest.raises(ValueError, match="pixel_sigma"):
        LandmarkMEKF(K_CI, X_W, CAMERA_OFFSET_B, MEKFNoise(pixel_sigma=0.0))
