"""The position-aware attitude measurement and its thrust-driven position filter
(vision_hover/estimation/position_aware.py, docs/estimators.md): Wahba's rotation exactly, the attitude of
noise-free pixels at a known position exactly, the tilt-translation ambiguity it removes, the filter's
attitude-to-translation Jacobian against finite differences, and on a synthetic tilt-driven hover track the
filter's position, bias and attitude against the constant-velocity MEKF and the per-frame image attitude."""

from __future__ import annotations

import numpy as np
import pytest

from vision_hover.camera.gimbal import CAMERA_OFFSET_B, R_BC
from vision_hover.estimation.attitude_observer import AttitudeObserver
from vision_hover.estimation.landmark_attitude import camera_attitude
from vision_hover.estimation.mekf import LandmarkMEKF, MEKFNoise, landmark_pixels
from vision_hover.estimation.position_aware import ThrustLandmarkMEKF, attitude_from_position, wahba_rotation
from vision_hover.geometry.rotations import angle_between, exp_so3, project_to_so3

K_CI = np.array([[86.025, 0.0, 91.775], [0.0, 86.025, 54.625], [0.0, 0.0, 1.0]])
"""The ci profile's calibration (188 x 120 px)."""
X_W = np.array([[2.0, 1.2, 0.0], [-1.6, 1.6, 0.0], [-2.0, -1.4, 0.0], [1.6, -1.4, 0.0]])
"""The hover scenario's landmarks."""
G = 9.81
BIAS = np.array([0.02, -0.015, 0.01])


def test_wahba_rotation_recovers_a_rotation_exactly():
    rng = np.random.default_rng(0)
    for _ in range(5):
        R = exp_so3(rng.normal(size=3))
        b = rng.normal(size=(4, 3))
        assert np.allclose(wahba_rotation(b, b @ R.T), R, atol=1e-12)
        assert np.allclose(wahba_rotation(b, b @ R.T, np.array([1.0, 2.0, 0.5, 3.0])), R, atol=1e-12)
        assert np.isclose(np.linalg.det(wahba_rotation(b, rng.normal(size=(4, 3)))), 1.0)  # never a reflection


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_attitude_from_noise_free_pixels_at_the_true_position_is_exact(seed):
    """At the true position the bearings give the attitude exactly (gimbal off its zero, camera offset
    included); a sideways position error of 0.1 m at 5 m tilts it by about 0.1 / 5 rad (the ambiguity that
    R_m of one frame cannot resolve), a vertical one barely."""
    rng = np.random.default_rng(seed)
    R = exp_so3(np.array([0.05, -0.04, 0.0]) + 0.02 * rng.normal(size=3))
    p = np.array([0.3, -0.2, 5.0]) + 0.1 * rng.normal(size=3)
    mount = R_BC(0.04 * rng.normal(), 0.04 * rng.normal())
    uv = landmark_pixels(R, p, mount, CAMERA_OFFSET_B, K_CI, X_W)
    assert np.allclose(attitude_from_position(uv, K_CI, mount, X_W, p, CAMERA_OFFSET_B, R), R, rtol=0, atol=1e-12)
    assert np.allclose(camera_attitude(uv, K_CI, X_W) @ mount.T, R, rtol=0, atol=1e-9)  # R_m agrees here
    side, up = p + np.array([0.1, 0.0, 0.0]), p + np.array([0.0, 0.0, 0.1])
    tilt = angle_between(attitude_from_position(uv, K_CI, mount, X_W, side, CAMERA_OFFSET_B, R), R)
    assert 0.7 * 0.1 / p[2] < tilt < 1.3 * 0.1 / p[2]
    assert angle_between(attitude_from_position(uv, K_CI, mount, X_W, up, CAMERA_OFFSET_B, R), R) < 0.2 * 0.1 / p[2]


def test_transition_attitude_blocks_are_the_derivative_of_the_held_acceleration():
    """Phi's blocks d(p, v) / d dtheta against finite differences of the nominal propagation."""
    R0 = exp_so3(np.array([0.1, -0.2, 0.7]))
    h, f, eps = 0.01, 10.3, 1e-6
    base = ThrustLandmarkMEKF(K_CI, X_W, CAMERA_OFFSET_B, R0_WB=R0)
    base.set_specific_thrust(f)
    F, _, _ = base.transition(np.zeros(3), h)
    for i in range(3):
        runs = []
        for sign in (1.0, -1.0):
            filt = ThrustLandmarkMEKF(K_CI, X_W, CAMERA_OFFSET_B, R0_WB=R0 @ exp_so3(sign * eps * np.eye(3)[i]))
            filt.set_specific_thrust(f)
            filt.update_gyro(0.0, np.zeros(3))
            est = filt.update_gyro(h, np.zeros(3))
            runs.append(np.concatenate([est.p_W, est.v_W]))
        assert np.allclose((runs[0] - runs[1]) / (2 * eps), F[6:12, i], rtol=1e-6, atol=1e-9)


def _hover_track(seed: int, duration: float = 30.0, gyro_hz: float = 120.0, frame_every: int = 4,
                 pixel_sigma: float = 0.05, slow_sigma: float = 0.05, disturbance: tuple = (0.0, 0.0, 0.0)):
    """A vehicle swaying over the board, R(t) = exp(S(tilt(t))) R_z(yaw(t)) with a zero-mean tilt, whose
    position follows the thrust model p'' = f R e_3 - g e_3 + d (a constant external acceleration d, default
    none) with the thrust that holds its height, f = g / R_33
    (the acceleration held over each interval, as the filter models it; the initial velocity cancels the mean
    drift): gyro samples (the interval's rate, plus BIAS and white noise), frames at 30 Hz with white pixel
    noise plus a slowly varying part (as the rendered centroids have, docs/estimators.md), and the thrust
    commanded over each interval."""
    rng = np.random.default_rng(seed)
    n = round(duration * gyro_hz) + 1
    dt = 1.0 / gyro_hz
    t = np.arange(n) * dt
    tilt = np.column_stack([0.02 * np.sin(0.8 * t), 0.015 * np.sin(0.6 * t + 0.5), np.zeros(n)])
    R = np.array([exp_so3(tilt[k]) @ exp_so3(np.array([0.0, 0.0, 0.4 + 0.1 * np.sin(0.3 * t[k])])) for k in range(n)])
    f = G / R[:, 2, 2]
    a = f[:, None] * R[:, :, 2] - G * np.array([0.0, 0.0, 1.0]) + np.asarray(disturbance)
    dv = np.vstack([np.zeros(3), np.cumsum(dt * a[:-1], axis=0)])
    v = dv - dv.mean(axis=0)
    p = np.array([0.3, -0.2, 5.0]) + np.vstack([np.zeros(3), np.cumsum(v[:-1] * dt + 0.5 * dt * dt * a[:-1], axis=0)])
    omega = np.zeros((n, 3))
    for k in range(1, n):  # the constant rate that takes R_{k-1} to R_k
        E = R[k - 1].T @ R[k]
        angle = np.arccos(np.clip((np.trace(E) - 1.0) / 2.0, -1.0, 1.0))
        axis = np.array([E[2, 1] - E[1, 2], E[0, 2] - E[2, 0], E[1, 0] - E[0, 1]])
        omega[k] = axis * (0.5 / np.sinc(angle / np.pi) if angle > 0 else 0.5) / dt
    omega_r = omega + BIAS + 0.002 * rng.standard_normal((n, 3))
    mount = R_BC(0.0, 0.0)
    frame_k = np.arange(0, n, frame_every)
    uv = np.array([landmark_pixels(R[k], p[k], mount, CAMERA_OFFSET_B, K_CI, X_W) for k in frame_k])
    uv += pixel_sigma * rng.standard_normal(uv.shape)
    slow = np.empty(uv.shape)  # a slowly varying centroid error per landmark and axis (Gauss-Markov, 2 s)
    rho = np.exp(-frame_every * dt / 2.0)
    slow[0] = slow_sigma * rng.standard_normal(uv.shape[1:])
    for j in range(1, len(slow)):
        slow[j] = rho * slow[j - 1] + slow_sigma * np.sqrt(1.0 - rho**2) * rng.standard_normal(uv.shape[1:])
    return t, omega_r, R, p, f, frame_k, uv + slow, mount


def _tilt_rms_deg(R_est, R_true) -> float:
    """RMS [deg] of the angle between the estimated and the true body z axes (the tilt error)."""
    cos = np.clip(np.einsum("ni,ni->n", R_est[:, :, 2], R_true[:, :, 2]), -1.0, 1.0)
    return float(np.rad2deg(np.sqrt(np.mean(np.arccos(cos) ** 2))))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_thrust_filter_on_a_tilt_driven_track_beats_the_constant_velocity_filter(seed):
    t, omega_r, R, p, f, frame_k, uv, mount = _hover_track(seed)
    valid = np.ones(len(X_W), dtype=bool)
    R0 = R[0] @ exp_so3(np.array([0.03, -0.02, 0.01]))
    thrust = ThrustLandmarkMEKF(K_CI, X_W, CAMERA_OFFSET_B, MEKFNoise(2e-4, 1e-5, 0.01, 0.3), R0, gravity=G)
    cv = LandmarkMEKF(K_CI, X_W, CAMERA_OFFSET_B, MEKFNoise(2e-4, 1e-5, 1.0, 0.3), R0)
    obs = AttitudeObserver(1.0, 0.3, R0, np.zeros(3))
    frames = dict(zip(frame_k.tolist(), range(len(frame_k)), strict=True))
    n = len(t)
    R_th, R_cv, R_obs, p_th, b_th = (np.empty((n, 3, 3)), np.empty((n, 3, 3)), np.empty((n, 3, 3)), np.empty((n, 3)),
                                     np.empty((n, 3)))
    for k in range(n):
        if k in frames:  # a frame before the gyro sample of its stamp, as the episode orders them
            j = frames[k]
            thrust.update_landmarks(t[k], uv[j], valid, mount)
            cv.update_landmarks(t[k], uv[j], valid, mount)
            obs.update_image(t[k], attitude_from_position(uv[j], K_CI, mount, X_W, thrust.p_hat, CAMERA_OFFSET_B,
                                                          thrust.R_hat))
        thrust.set_specific_thrust(f[max(k - 1, 0)])
        est = thrust.update_gyro(t[k], omega_r[k])
        R_th[k], p_th[k], b_th[k] = est.R_WB, est.p_W, est.bias_B
        R_cv[k] = cv.update_gyro(t[k], omega_r[k]).R_WB
        R_obs[k] = obs.update_gyro(t[k], omega_r[k]).R_WB
    late = t >= 20.0
    assert np.max(np.linalg.norm(p_th[late] - p[late], axis=1)) < 0.02  # the position converges (m)
    assert np.all(np.linalg.norm(b_th[late] - BIAS, axis=1) < 0.1 * np.linalg.norm(BIAS))  # and the bias
    image = [project_to_so3(camera_attitude(uv[j], K_CI, X_W) @ mount.T) for j, k in enumerate(frame_k) if late[k]]
    per_frame = _tilt_rms_deg(np.array(image), R[frame_k[late[frame_k]]])
    e_th, e_cv, e_obs = (_tilt_rms_deg(X[late], R[late]) for X in (R_th, R_cv, R_obs))
    assert e_th < 0.6 * e_cv  # the thrust model resolves the tilt that the constant-velocity model leaves to R_m
    assert e_th < 0.2 * per_frame
    assert e_obs < e_cv  # and the observer fed the bearings against its position inherits most of it


def _run_thrust_filter(track, **kw):
    t, omega_r, R, _, f, frame_k, uv, mount = track
    filt = ThrustLandmarkMEKF(K_CI, X_W, CAMERA_OFFSET_B, MEKFNoise(2e-4, 1e-5, 0.01, 0.3),
                              R[0] @ exp_so3(np.array([0.03, -0.02, 0.01])), gravity=G, **kw)
    frames = dict(zip(frame_k.tolist(), range(len(frame_k)), strict=True))
    R_hat = np.empty_like(R)
    for k in range(len(t)):
        if k in frames:
            filt.update_landmarks(t[k], uv[frames[k]], np.ones(len(X_W), dtype=bool), mount)
        filt.set_specific_thrust(f[max(k - 1, 0)])
        R_hat[k] = filt.update_gyro(t[k], omega_r[k]).R_WB
    return filt, R_hat


@pytest.mark.parametrize("seed", [0, 1])
def test_an_unmodelled_force_tilts_the_estimate_unless_the_filter_estimates_it(seed):
    """A constant external acceleration d that the model does not know tilts the estimate (on the rendered
    runs by about |d| / g, docs/estimators.md; here the shape of the pattern holds it to a fraction of that);
    estimated as a random walk, d is learnt and the tilt error falls back to that of the same track without d."""
    d = np.array([0.05, -0.03, 0.0])
    track = _hover_track(seed, duration=60.0, disturbance=tuple(d))
    t, R = track[0], track[2]
    late = t >= 40.0
    _, R_known = _run_thrust_filter(track)  # d held at 0
    filt, R_learnt = _run_thrust_filter(track, disturbance_walk=1e-3)
    _, R_calm = _run_thrust_filter(_hover_track(seed, duration=60.0))  # the same track without d
    e_known, e_learnt, e_calm = (_tilt_rms_deg(X[late], R[late]) for X in (R_known, R_learnt, R_calm))
    assert e_learnt < 0.7 * e_known and e_learnt < 1.3 * e_calm
    assert np.linalg.norm(filt.d_hat - d) < 0.3 * np.linalg.norm(d)
