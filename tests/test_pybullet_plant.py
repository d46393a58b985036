"""PyBullet actuation: body torques and thrust act as the rigid-body model says."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from vision_hover.camera.gimbal import CAMERA_OFFSET_B, R_BC
from vision_hover.messages import RigidBodyState
from vision_hover.world.pybullet_plant import GimbalSpec, PyBulletPlant
from vision_hover.world.rigid_body import RigidBodyParams

J = np.diag([0.5, 1.0, 1.5])
R0 = Rotation.from_euler("xyz", [35.0, -20.0, 60.0], degrees=True).as_matrix()


@pytest.fixture
def plant():
    pl = PyBulletPlant(RigidBodyParams(1.3, J), RigidBodyState.at_rest([0.0, 0.0, 10.0], R0), 240.0)
    yield pl
    pl.close()


def test_body_torque_on_rotated_body_gives_expected_angular_acceleration(plant):
    n_B = np.array([0.4, -0.3, 0.25])
    plant.step(np.zeros(3), n_B)
    w1 = plant.state().omega_B
    assert np.allclose(w1 / plant.dt, np.linalg.solve(J, n_B), rtol=1e-3, atol=1e-6)
    # with a body rate, Euler's equation: J w' = n - w x J w
    for _ in range(50):
        plant.step(np.zeros(3), n_B)
    s0 = plant.state()
    plant.step(np.zeros(3), n_B)
    s1 = plant.state()
    w_dot = (s1.omega_B - s0.omega_B) / plant.dt
    expected = np.linalg.solve(J, n_B - np.cross(s0.omega_B, J @ s0.omega_B))
    assert np.allclose(w_dot, expected, rtol=0.02, atol=1e-3)


def test_thrust_acts_along_body_z(plant):
    T = 20.0
    plant.step(np.array([0.0, 0.0, T]), np.zeros(3))
    a = plant.state().v_W / plant.dt
    expected = R0 @ [0.0, 0.0, T / 1.3] - [0.0, 0.0, 9.81]
    assert np.allclose(a, expected, rtol=1e-3, atol=1e-4)


def test_gimbal_follows_rate_commands_within_the_servo_limit():
    pl = PyBulletPlant(RigidBodyParams(1.0, 0.5 * np.eye(3)), RigidBodyState.at_rest([0, 0, 10.0]), 240.0,
                       GimbalSpec(max_rate=0.3, initial_alpha=0.1, initial_beta=-0.2))
    try:
        applied = pl.set_gimbal_rates(1.0, -0.1)
        assert applied == (0.3, -0.1)
        for _ in range(240):
            pl.step(np.array([0.0, 0.0, 9.81]), np.zeros(3))
        alpha, beta = pl.gimbal_angles()
        assert abs(alpha - 0.4) < 0.01 and abs(beta + 0.3) < 0.01
        s = pl.state()
        p_WC, R_WC = pl.camera_pose()
        assert np.allclose(R_WC, s.R_WB @ R_BC(alpha, beta), atol=1e-6)
        assert np.allclose(p_WC, s.p_W + s.R_WB @ CAMERA_OFFSET_B, atol=1e-6)
    finally:
        pl.close()
