"""Mocap sensor (Section 3.5): noise statistics, backward-difference velocity, gyro model, determinism."""

from __future__ import annotations

import numpy as np
import pytest
from pydantic import ValidationError

from vision_hover.geometry.rotations import Rz, angle_between
from vision_hover.messages import RigidBodyState
from vision_hover.scenarios.truth_fed import MocapConfig
from vision_hover.world.mocap import MocapSensor


def _state(p, R=None, w=(0.0, 0.0, 0.0)) -> RigidBodyState:
    return RigidBodyState(np.asarray(p, float), np.zeros(3), np.eye(3) if R is None else R, np.asarray(w, float))


def test_noise_free_sample_is_truth_and_velocity_is_backward_difference() -> None:
    sensor = MocapSensor(MocapConfig(rate_hz=50), np.random.default_rng(0))
    R = Rz(0.3)
    s0 = sensor.sample(0.0, _state([1.0, 2.0, 3.0], R, (0.1, 0.2, 0.3)))
    assert np.allclose(s0.p_W, [1, 2, 3]) and np.allclose(s0.R_WB, R) and np.allclose(s0.omega_B, [0.1, 0.2, 0.3])
    assert np.allclose(s0.v_W, 0.0)  # warm start at rest
    s1 = sensor.sample(0.02, _state([1.1, 1.9, 3.0], R))
    assert np.allclose(s1.v_W, [5.0, -5.0, 0.0])


def test_warm_start_reports_the_initial_velocity() -> None:
    sensor = MocapSensor(MocapConfig(rate_hz=50), np.random.default_rng(0))
    moving = RigidBodyState(np.array([1.0, 0.0, 0.0]), np.array([0.5, -1.0, 2.0]), np.eye(3), np.zeros(3))
    assert np.allclose(sensor.sample(0.0, moving).v_W, [0.5, -1.0, 2.0])


def test_velocity_differences_the_measured_positions() -> None:
    sensor = MocapSensor(MocapConfig(rate_hz=100, position_sigma_m=0.01), np.random.default_rng(1))
    a = sensor.sample(0.0, _state([0, 0, 0]))
    b = sensor.sample(0.01, _state([0, 0, 0]))
    assert np.allclose(b.v_W, (b.p_W - a.p_W) / 0.01)
    assert np.linalg.norm(b.v_W) > 0  # noise differenced, not truth velocity


def test_noise_statistics() -> None:
    cfg = MocapConfig(position_sigma_m=0.02, attitude_sigma_rad=0.01)
    sensor = MocapSensor(cfg, np.random.default_rng(2))
    truth = _state([0.5, -0.5, 1.0], Rz(1.0))
    offsets: list[np.ndarray] = []
    angles: list[float] = []
    for k in range(4000):
        s = sensor.sample(k * 0.01, truth)
        offsets.append(s.p_W - truth.p_W)
        angles.append(float(angle_between(s.R_WB, truth.R_WB)))
        assert abs(np.linalg.det(s.R_WB) - 1) < 1e-9
    ps = np.array(offsets)
    assert np.allclose(ps.mean(axis=0), 0.0, atol=0.002)
    assert np.allclose(ps.std(axis=0), 0.02, rtol=0.1)
    # angle of a rotation vector N(0, s^2 I3): E[angle^2] = 3 s^2
    assert np.sqrt(np.mean(np.square(angles))) == pytest.approx(np.sqrt(3) * 0.01, rel=0.1)


def test_gyro_model_bias_and_noise() -> None:
    cfg = MocapConfig(angular_velocity="gyro", gyro={"bias_B": (0.01, -0.02, 0.03), "noise_sigma_rad_s": 0.005})
    sensor = MocapSensor(cfg, np.random.default_rng(3))
    w = np.array([[*sensor.sample(k * 0.01, _state([0, 0, 0], w=(1.0, 0.0, 0.0))).omega_B] for k in range(3000)])
    assert np.allclose(w.mean(axis=0), [1.01, -0.02, 0.03], atol=0.001)
    assert np.allclose(w.std(axis=0), 0.005, rtol=0.1)


def test_same_generator_seed_same_samples() -> None:
    cfg = MocapConfig(
        position_sigma_m=0.1, attitude_sigma_rad=0.1, angular_velocity="gyro", gyro={"noise_sigma_rad_s": 0.1}
    )
    runs = []
    for _ in range(2):
        sensor = MocapSensor(cfg, np.random.default_rng(42))
        runs.append([sensor.sample(k * 0.01, _state([0, 0, 0])) for k in range(5)])
    for a, b in zip(*runs, strict=True):
        assert np.array_equal(a.p_W, b.p_W) and np.array_equal(a.R_WB, b.R_WB) and np.array_equal(a.omega_B, b.omega_B)


@pytest.mark.parametrize("rate", [10.0, 300.0])
def test_rate_outside_50_250_hz_is_refused(rate: float) -> None:
    with pytest.raises(ValidationError):
        MocapConfig(rate_hz=rate)
