"""The closed-form / compiled estimator math against the previous numpy formulations (kept here as references)."""

from __future__ import annotations

import numpy as np
import pytest
from filterpy.common import Q_discrete_white_noise
from filterpy.kalman import KalmanFilter
from scipy.spatial.transform import Rotation

from vision_hover.camera.gimbal import R_BC, R_BC_thesis
from vision_hover.estimation.attitude_observer import AttitudeObserver, GainSchedule, observer_step_reference
from vision_hover.estimation.image_geometry import normalized, velocity_over_height
from vision_hover.estimation.landmark_attitude import camera_attitude, camera_landmark_directions
from vision_hover.estimation.rate_filters import ConstantVelocityKF
from vision_hover.estimation.small_linalg import observer_step
from vision_hover.geometry.frames import F_THESIS_FROM_WORLD
from vision_hover.geometry.rotations import Rx, Ry, exp_so3, skew

K = np.array([[410.0, 0.0, 322.5], [0.0, 405.0, 241.0], [0.0, 0.0, 1.0]])
X_W = np.array([[-0.3, -0.2, 0.0], [0.3, -0.22, 0.0], [0.35, 0.25, 0.0], [-0.35, 0.17, 0.0]])
X_W = X_W - X_W.mean(axis=0)


def _ref_directions(uv, K, X_I):
    uv = np.asarray(uv, dtype=float)
    X = np.asarray(X_I, dtype=float).T
    n = X.shape[1]
    Y = np.vstack([uv.T, np.ones(n)])
    sigma = np.linalg.svd(Y)[2][-1]
    rho = np.linalg.svd(np.vstack([X, np.ones(n)]))[2][-1]
    M = np.linalg.solve(K, Y) @ np.diag(sigma / rho) @ (np.eye(n) - np.ones((n, n)) / n)
    return np.sign(np.median(rho / sigma)) * M / np.linalg.norm(M, axis=0)


def _ref_attitude(uv, K, X_I):
    def with_cross(V):
        return np.column_stack([V, np.cross(V[:, 0], V[:, 1])])

    X = np.asarray(X_I, dtype=float)
    I_bar = with_cross((X / np.linalg.norm(X, axis=1, keepdims=True)).T)
    return I_bar @ np.linalg.pinv(with_cross(_ref_directions(uv, K, X)))


def _images(n: int, noise_px: float):
    rng = np.random.default_rng(7)
    out: list[tuple[np.ndarray, np.ndarray]] = []
    while len(out) < n:
        R_WC = Rx(np.pi) @ Rotation.from_rotvec(rng.normal(0.0, 0.4, 3)).as_matrix()
        p = np.array([0.0, 0.0, 1.5]) + rng.normal(0.0, 0.3, 3)
        Xc = (X_W - p) @ R_WC
        if np.any(Xc[:, 2] < 0.2):
            continue
        uv = (Xc @ K.T)[:, :2] / Xc[:, 2:3] + rng.normal(0.0, noise_px, (4, 2))
        out.append((uv, R_WC))
    return out


@pytest.mark.parametrize("noise_px", [0.0, 0.5, 5.0])
def test_camera_attitude_matches_svd_pinv(noise_px: float) -> None:
    dev = 0.0
    for uv, R_WC in _images(300, noise_px):
        R = camera_attitude(uv, K, X_W)
        ref = _ref_attitude(uv, K, X_W)
        dev = max(dev, np.abs(R - ref).max())
        np.testing.assert_allclose(camera_landmark_directions(uv, K, X_W), _ref_directions(uv, K, X_W), atol=1e-12)
        if noise_px == 0.0:
            np.testing.assert_allclose(R, R_WC, atol=1e-9)
    assert dev < 1e-11


def test_observer_step_matches_numpy_formulation() -> None:
    """The compiled observer step and the observer built on it equal the package's readable
    (6.3)-(6.8) (:func:`observer_step_reference`), whose exponential is checked against Rodrigues."""
    def exp_ref(w):
        w = np.asarray(w, dtype=float)
        theta = float(np.sqrt(w @ w))
        S = skew(w)
        if theta < 1e-8:
            return np.eye(3) + S + 0.5 * S @ S
        return np.eye(3) + (np.sin(theta) / theta) * S + ((1.0 - np.cos(theta)) / theta**2) * (S @ S)

    rng = np.random.default_rng(3)
    for w in [*rng.normal(0.0, 1.0, (200, 3)), *rng.normal(0.0, 1e-9, (20, 3)), np.zeros(3)]:
        np.testing.assert_allclose(exp_so3(w), exp_ref(w), atol=1e-15)
    R_out, b_out, Rm_out = np.empty((3, 3)), np.empty(3), np.empty((3, 3))
    for _ in range(500):  # the kernel alone, at random inputs, with and without a measurement
        R_hat, R_meas = (Rotation.random(random_state=rng).as_matrix() for _ in range(2))
        b_hat, omega = rng.normal(0.0, 0.1, 3), rng.normal(0.0, 1.0, 3)
        dt, dt_meas, k_omega, k_b = rng.uniform(1e-4, 0.05), rng.uniform(-0.01, 0.05), *rng.uniform(0.0, 3.0, 2)
        corrected = bool(rng.random() < 0.8)
        observer_step(R_hat, b_hat, R_meas, omega, dt, dt_meas, k_omega, k_b, corrected, True, R_out, b_out, Rm_out)
        R_ref, b_ref, Rm_ref = observer_step_reference(R_hat, b_hat, R_meas if corrected else None, omega, dt,
                                                      dt_meas, k_omega, k_b)
        np.testing.assert_allclose(R_out, R_ref, atol=1e-12)
        np.testing.assert_allclose(b_out, b_ref, atol=1e-12)
        if corrected:
            assert Rm_ref is not None
            np.testing.assert_allclose(Rm_out, Rm_ref, atol=1e-12)
    _check_observer_against_reference(rng, exp_ref, None)


def test_scheduled_observer_matches_the_reference_with_the_scheduled_gains() -> None:
    """A :class:`GainSchedule` only picks the gains each compiled step gets: the observer equals the
    readable (6.3)-(6.8) fed (k_omega, k_b) before the first gyro update at t >= t_switch and the
    schedule's gains from there on (the kernel and its signature unchanged)."""
    def exp_ref(w):
        return exp_so3(np.asarray(w, dtype=float))

    _check_observer_against_reference(np.random.default_rng(4), exp_ref, GainSchedule(1.55, 0.4, 0.05))


def _check_observer_against_reference(rng, exp_ref, schedule: GainSchedule | None) -> None:
    k_omega, k_b, max_age = 2.0, 0.3, 0.1
    R0 = Rotation.from_rotvec([0.2, -0.1, 0.3]).as_matrix()
    obs = AttitudeObserver(k_omega, k_b, R0, np.zeros(3), max_age, schedule)
    switched = 0
    R_hat, b_hat, R_m, t_m, t_prev = R0.copy(), np.zeros(3), None, -np.inf, None
    for i in range(400):
        t = 0.01 * i + 0.001 * rng.random()
        omega = rng.normal(0.0, 0.5, 3)
        if i % 3 == 0 and i < 300:
            R_meas = Rotation.from_rotvec(rng.normal(0.0, 0.5, 3)).as_matrix()
            obs.update_image(t - 0.002, R_meas)
            R_m, t_m = R_meas, t - 0.002
        est = obs.update_gyro(t, omega)
        if schedule is not None and t >= schedule.t_switch:
            k_omega, k_b = schedule.k_omega, schedule.k_b
            switched += 1
        corrected = R_m is not None and (t - t_m) <= max_age
        if t_prev is not None:
            dt = t - t_prev
            R_hat, b_hat, R_carried = observer_step_reference(R_hat, b_hat, R_m if corrected else None, omega, dt,
                                                             min(dt, t - t_m), k_omega, k_b)
            if R_m is not None:
                R_m = R_carried if corrected else R_m @ exp_ref((omega - b_hat) * max(min(dt, t - t_m), 0.0))
        t_prev = t
        assert est.corrected == corrected
        np.testing.assert_allclose(est.R_WB, R_hat, atol=1e-12)
        np.testing.assert_allclose(est.bias_B, b_hat, atol=1e-12)
        np.testing.assert_allclose(est.omega_B, omega - b_hat, atol=1e-12)
        assert (obs.k_omega, obs.k_b) == (k_omega, k_b)
    assert schedule is None or 0 < switched < 400


def test_gimbal_and_image_geometry_match_numpy() -> None:
    rng = np.random.default_rng(5)
    for a, b in rng.uniform(-1.5, 1.5, (50, 2)):
        np.testing.assert_allclose(R_BC_thesis(a, b), Rx(a) @ Ry(b), atol=1e-15)
        np.testing.assert_allclose(R_BC(a, b), F_THESIS_FROM_WORLD @ Rx(a) @ Ry(b), atol=1e-15)
    for _ in range(50):
        uv = rng.uniform(0.0, 640.0, (4, 2))
        ref = np.linalg.solve(K, np.vstack([uv.T, np.ones(4)])).T
        np.testing.assert_allclose(normalized(uv, K), ref, rtol=0, atol=1e-14)
        s, s_dot = rng.normal(0.0, 0.5, (4, 2)), rng.normal(0.0, 0.2, (4, 2))
        A = np.zeros((8, 3))
        A[0::2, 0], A[1::2, 1], A[0::2, 2], A[1::2, 2] = -1.0, -1.0, s[:, 0], s[:, 1]
        w_ref = np.linalg.lstsq(A, s_dot.reshape(-1), rcond=None)[0]
        np.testing.assert_allclose(velocity_over_height(s, s_dot), w_ref, rtol=0, atol=1e-12)


@pytest.mark.parametrize("n", [1, 8])
def test_rate_filter_equals_filterpy(n: int) -> None:
    accel_var, sigma = 3.0, 0.02
    f = ConstantVelocityKF(n, accel_var, sigma)
    kf = KalmanFilter(dim_x=2 * n, dim_z=n)
    kf.H = np.zeros((n, 2 * n))
    kf.H[np.arange(n), 2 * np.arange(n)] = 1.0
    kf.R = np.eye(n) * sigma**2
    rng = np.random.default_rng(11)
    t, t_prev = 0.0, None
    for i in range(500):
        t += [0.01, 0.02, 0.0333][i % 3] + (1e-4 * rng.random() if i % 7 == 0 else 0.0)
        z = np.sin(t + np.arange(n)) + rng.normal(0.0, sigma, n)
        value, rate = f.update(t, z)
        if t_prev is None:
            kf.x = np.zeros((2 * n, 1))
            kf.x[0::2] = z.reshape(n, 1)
            kf.P = np.diag(np.column_stack([np.diag(kf.R), np.ones(n)]).ravel())
        else:
            dt = max(t - t_prev, 1e-9)
            kf.F = np.kron(np.eye(n), np.array([[1.0, dt], [0.0, 1.0]]))
            kf.Q = np.kron(np.eye(n), Q_discrete_white_noise(2, dt=dt, var=accel_var))
            kf.predict()
            kf.update(z.reshape(n, 1))
        t_prev = t
        np.testing.assert_allclose(value, kf.x[0::2, 0], rtol=0, atol=1e-12)
        np.testing.assert_allclose(rate, kf.x[1::2, 0], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(f.kf.P, kf.P, rtol=1e-10, atol=1e-15)
    np.testing.assert_allclose(f.kf.x, kf.x, rtol=0, atol=1e-12)
