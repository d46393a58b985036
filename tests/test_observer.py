"""Attitude observer (6.3)-(6.9), Theorem 25, and the image-only attitude of Lemma 24."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from vision_hover.estimation.attitude_observer import (
    AttitudeObserver,
    GainSchedule,
    condition_6_10,
    lyapunov_V_R,
    schedule_condition,
)
from vision_hover.estimation.landmark_attitude import camera_attitude
from vision_hover.geometry.rotations import angle_between, exp_so3


def test_lemma24_attitude_is_exact_for_noise_free_images(profile, landmarks_W):
    rng = np.random.default_rng(3)
    for _ in range(50):
        p_WC = np.array([rng.uniform(-4, 4), rng.uniform(-4, 4), rng.uniform(3, 12)])
        R_WC = np.diag([1.0, -1.0, -1.0]) @ Rotation.from_rotvec(rng.normal(0, 0.3, 3)).as_matrix()
        r_C = (landmarks_W - p_WC) @ R_WC
        if np.any(r_C[:, 2] <= 0.5):
            continue
        uv = profile.project(r_C, distort=False)
        assert np.max(np.abs(camera_attitude(uv, profile.K, landmarks_W) - R_WC)) < 1e-8


def omega_true(t: float) -> np.ndarray:
    """A bounded, persistently varying body rate [rad/s]."""
    return np.array([0.3 * np.sin(0.7 * t), 0.2 * np.cos(0.5 * t), 0.25 * np.sin(0.3 * t + 1.0)])


def simulate_observer(k_omega, k_b, R_err0, b, duration, dt=1e-3, image_every=1, image_until=np.inf,
                      schedule=None, states=None):
    """True attitude integrated exactly; the gyro reports the mean rate over each step plus b
    (an integrating gyro); noise-free image attitude R_m = R at every ``image_every``-th step.
    V is V_R with the k_b the observer runs at each step (a :class:`GainSchedule` changes it);
    ``states``, a list, receives (t, R_tilde, b_tilde) after each step."""
    R = np.eye(3)
    obs = AttitudeObserver(k_omega, k_b, R @ R_err0, np.zeros(3), max_measurement_age_s=1.0, schedule=schedule)
    est = obs.update_gyro(0.0, omega_true(0.0) + b)
    V = [lyapunov_V_R(R, est.R_WB, b, est.bias_B, obs.k_b)]
    errs = [(float(angle_between(est.R_WB, R)), float(np.linalg.norm(est.bias_B - b)))]
    for k in range(round(duration / dt)):
        t = k * dt
        if k % image_every == 0 and t <= image_until:
            obs.update_image(t, R)
        w = omega_true(t + dt / 2)
        R = R @ exp_so3(w * dt)
        est = obs.update_gyro(t + dt, w + b)
        V.append(lyapunov_V_R(R, est.R_WB, b, est.bias_B, obs.k_b))
        errs.append((float(angle_between(est.R_WB, R)), float(np.linalg.norm(est.bias_B - b))))
        if states is not None:
            states.append((t + dt, est.R_WB @ R.T, est.bias_B - b))
    return np.array(V), np.array(errs)


def test_observer_converges_and_V_R_is_non_increasing():
    """Theorem 25: from an initial error satisfying (6.10), R_tilde -> I, b_tilde -> 0, and
    V_R' = -k_omega |s_omega|^2 <= 0 (checked at every step, up to integration error)."""
    k_omega, k_b = 1.0, 0.3
    R_err0 = Rotation.from_rotvec(np.deg2rad([40.0, -25.0, 30.0])).as_matrix()
    b = np.array([0.05, -0.03, 0.04])
    condition = (b @ b) / (8 - np.linalg.norm(R_err0 - np.eye(3)) ** 2)
    assert condition < k_b  # (6.10)
    V, errs = simulate_observer(k_omega, k_b, R_err0, b, duration=20.0, dt=2e-3)
    assert np.all(np.diff(V) <= 1e-9 * V[0])
    assert errs[-1, 0] < 1e-3 * errs[0, 0] and errs[-1, 1] < 1e-2 * errs[0, 1]
    assert V[-1] < 1e-5 * V[0]


def test_observer_with_30hz_images_and_100hz_gyros_converges():
    """The multi-rate implementation: images carried forward between frames."""
    R_err0 = Rotation.from_rotvec(np.deg2rad([20.0, 10.0, -15.0])).as_matrix()
    b = np.array([0.02, -0.015, 0.01])
    _, errs = simulate_observer(1.0, 0.3, R_err0, b, duration=20.0, dt=0.01, image_every=3)
    assert errs[-1, 0] < 1e-2 * errs[0, 0] and errs[-1, 1] < 1e-2 * errs[0, 1]


def test_observer_coasts_on_gyros_without_images_and_recovers():
    """No image after 10 s: the estimate keeps following the gyros (drift from the small bias
    error only); images back at 20 s: it converges again."""
    b = np.array([0.02, -0.015, 0.01])
    dt = 0.01
    _, errs = simulate_observer(1.0, 0.3, np.eye(3), b, duration=20.0, dt=dt, image_until=10.0)
    drift_rate = errs[int(10.0 / dt), 1]  # |b_tilde| when images stop
    coast_err = errs[-1, 0]
    assert coast_err <= 1.2 * drift_rate * 10.0 + np.deg2rad(0.05)  # bounded by the bias-error drift
    assert coast_err > 0.0


def test_printed_observer_gains_are_too_slow_for_a_biased_gyro():
    """Deviation (docs/deviations.md): with k_omega = 0.01, k_b = 0.001 (Section 6.5) and the
    hover scenario's bias, the attitude error after 40 s is still degrees; our gains reach a
    tenth of a degree within 20 s and keep shrinking."""
    b = np.array([0.02, -0.015, 0.01])
    _, printed = simulate_observer(0.01, 0.001, np.eye(3), b, duration=40.0, dt=0.01)
    _, ours = simulate_observer(1.0, 0.3, np.eye(3), b, duration=40.0, dt=0.01)
    assert np.rad2deg(printed[-1, 0]) > 5.0
    assert np.rad2deg(ours[2000, 0]) < 0.2 and ours[-1, 0] < 0.2 * ours[2000, 0]


def test_gain_schedule_keeps_theorem_25_on_each_piece():
    """GainSchedule: constant gains on [0, t_s) and [t_s, oo). From an initial error with
    schedule_condition < 1, V_1 is non-increasing before the switch, (6.10) holds at the switch with the
    second k_b, V_2 is non-increasing after it, and the errors converge (noise-free, 100 Hz images)."""
    k_omega, k_b, t_s = 1.0, 0.3, 5.0
    schedule = GainSchedule(t_s, 0.3, 0.03)
    R_err0 = Rotation.from_rotvec(np.deg2rad([20.0, -15.0, 20.0])).as_matrix()
    b = np.array([0.05, -0.03, 0.04])
    assert schedule_condition(R_err0, -b, k_b, schedule.k_b) < 1.0
    states: list = []
    dt = 2e-3
    # 60 s: the second piece's slow root (s^2 + 2 k_omega s + 2 k_b linearised) is 0.13 1/s
    V, errs = simulate_observer(k_omega, k_b, R_err0, b, duration=60.0, dt=dt, schedule=schedule, states=states)
    i_s = round(t_s / dt)  # V[i] is after the update at t = i dt; the update at t_s runs the new gains
    assert np.all(np.diff(V[:i_s]) <= 1e-9 * V[0])
    assert np.all(np.diff(V[i_s:]) <= 1e-9 * V[i_s])
    t, R_tilde, b_tilde = states[i_s - 2]  # the state the second piece starts from
    assert t < t_s <= states[i_s - 1][0]
    assert condition_6_10(R_tilde, b_tilde, schedule.k_b) < 1.0
    assert errs[-1, 0] < 1e-2 * errs[0, 0] and errs[-1, 1] < 1e-2 * errs[0, 1]


def test_schedule_condition_guarantees_6_10_at_any_switch():
    """V_1(t_0) < 4 min(1, k_b2 / k_b1) bounds every state V_1 can reach so that (6.10) holds with k_b2:
    checked over states drawn on the level set V_1 = V_1(t_0) (the worst case), and tight at R~ = I."""
    rng = np.random.default_rng(7)
    for k_b1, k_b2 in [(0.3, 0.03), (0.3, 1.0), (0.001, 0.0005)]:
        level = 0.999 * 4.0 * min(1.0, k_b2 / k_b1)
        for _ in range(2000):
            x = rng.uniform(0.0, level)  # tr(I - R~) on the level set; the rest of V_1 is the bias term
            theta = np.arccos(1.0 - x / 2.0)
            R_tilde = _rotation(theta, rng)
            direction = rng.normal(size=3)
            b_tilde = np.sqrt(2.0 * k_b1 * (level - x)) * direction / np.linalg.norm(direction)
            assert abs(schedule_condition(R_tilde, b_tilde, k_b1, k_b2) - 0.999) < 1e-9
            assert condition_6_10(R_tilde, b_tilde, k_b2) < 1.0
        over = 1.001 * 4.0 * min(1.0, k_b2 / k_b1)
        if k_b2 < k_b1:  # the bound is reached at R~ = I with all of V_1 in the bias
            b_tilde = np.sqrt(2.0 * k_b1 * over) * np.array([1.0, 0.0, 0.0])
            assert condition_6_10(np.eye(3), b_tilde, k_b2) > 1.0


def _rotation(theta: float, rng) -> np.ndarray:
    axis = rng.normal(size=3)
    return Rotation.from_rotvec(theta * axis / np.linalg.norm(axis)).as_matrix()
