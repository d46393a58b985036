"""Image quantities of (6.18)-(6.19) and the centroid image, against analytic geometry."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from vision_hover.estimation.image_geometry import centroid_image, normalized, velocity_over_height, virtual_camera


def _camera(rng):
    p = np.array([rng.uniform(-3, 3), rng.uniform(-3, 3), rng.uniform(-9, -3)])  # thesis axes, z down
    R_LC = Rotation.from_rotvec(rng.normal(0, 0.3, 3)).as_matrix()
    return p, R_LC


def test_centroid_image_is_the_projection_of_the_origin(profile, landmarks_W):
    rng = np.random.default_rng(5)
    X = landmarks_W * [1, -1, -1]  # the same board in thesis axes
    for _ in range(30):
        p, R_LC = _camera(rng)
        r = (X - p) @ R_LC
        uv = (r @ profile.K.T)[:, :2] / r[:, 2:3]
        r0 = R_LC.T @ (-p)
        expected = (profile.K @ r0)[:2] / r0[2]
        assert np.allclose(centroid_image(uv, X), expected, atol=1e-6)
        assert not np.allclose(uv.mean(axis=0), expected, atol=1e-2)  # the mean is not it


def test_virtual_camera_and_least_squares_velocity(landmarks_W, profile):
    """s_i of (6.18) equals l_i / l_iz, and (6.19) by least squares recovers v / z."""
    rng = np.random.default_rng(6)
    X = landmarks_W * [1, -1, -1]
    p, R_LC = _camera(rng)
    v = np.array([0.7, -0.4, 0.3])
    dt = 1e-6

    def s_of(pos):
        r = (X - pos) @ R_LC
        uv = (r @ profile.K.T)[:, :2] / r[:, 2:3]
        return virtual_camera(normalized(uv, profile.K), R_LC)

    s0 = s_of(p)
    l = X - p
    assert np.allclose(s0, l / l[:, 2:3])
    s_dot = (s_of(p + v * dt) - s_of(p - v * dt)) / (2 * dt)
    z = -p[2]
    assert np.allclose(velocity_over_height(s0, s_dot), v / z, atol=1e-6)
