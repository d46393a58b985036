"""PyBullet renders against the analytic projection, at both profiles."""

from __future__ import annotations

import cv2
import numpy as np
import pybullet as pb
import pytest
from scipy.spatial.transform import Rotation

from vision_hover.messages import LandmarkBoard
from vision_hover.world.renderer import PyBulletCamera, opengl_projection
from vision_hover.world.scene import add_ground, add_landmarks


@pytest.fixture
def client():
    c = pb.connect(pb.DIRECT)
    yield c
    pb.disconnect(c)


def _blob_centroids(image: np.ndarray) -> np.ndarray:
    _, bw = cv2.threshold(image, 128, 255, cv2.THRESH_BINARY)
    contours, _ = cv2.findContours(bw, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    moments = [cv2.moments(c) for c in contours]
    return np.array([(m["m10"] / m["m00"], m["m01"] / m["m00"]) for m in moments if m["m00"] > 0])


def test_fronto_parallel_landmark_lands_on_its_analytic_pixel(client, profile):
    """A disk parallel to the image plane projects to a disk centred on the projection of its
    centre (no perspective bias), so the rendered centroid must match K r / z. Off-centre
    principal point included; three positions across the image."""
    add_ground(client)
    points = np.array([[0.7, 0.3, 0.0], [-1.2, 0.5, 0.0], [0.2, -0.9, 0.0]])
    add_landmarks(client, LandmarkBoard(points, (0.25, 0.25, 0.25)))
    cam = PyBulletCamera(client, profile)
    p_WC, R_WC = np.array([0.0, 0.0, 5.0]), np.diag([1.0, -1.0, -1.0])
    found = _blob_centroids(cam.render_pinhole(p_WC, R_WC))
    expected = (points - p_WC) @ R_WC @ cam.canvas.K.T
    expected = expected[:, :2] / expected[:, 2:3]
    for e in expected:
        assert np.min(np.linalg.norm(found - e, axis=1)) < 0.5


def test_distorted_render_places_landmarks_where_the_lens_model_says(client, profile):
    """After the lens warp, undistorting the rendered centroid recovers the pinhole projection
    within 0.5 px, at an oblique, rolled camera pose."""
    add_ground(client)
    point = np.array([[1.0, -0.5, 0.0]])
    add_landmarks(client, LandmarkBoard(point, (0.2,)))
    cam = PyBulletCamera(client, profile)
    R_WC = np.diag([1.0, -1.0, -1.0]) @ Rotation.from_rotvec([0.15, -0.2, 0.4]).as_matrix()
    p_WC = np.array([-0.5, 0.8, 4.0])
    found = profile.undistort_pixels(_blob_centroids(cam.render(p_WC, R_WC)))
    expected = profile.project((point - p_WC) @ R_WC, distort=False)
    assert len(found) == 1
    assert np.linalg.norm(found[0] - expected[0]) < 0.5


def test_projection_matrix_maps_points_to_opencv_pixels():
    """The OpenGL matrix reproduces u = fx x/z + cx under the stated sampling convention."""
    K = np.array([[300.0, 0, 170.3], [0, 310.0, 95.2], [0, 0, 1]])
    W, H, ox, oy = 320, 200, 0.0, 1.0
    P = opengl_projection(K, W, H, 0.1, 100.0, (ox, oy))
    r_C = np.array([0.3, -0.2, 2.0])
    clip = P @ np.append(np.diag([1.0, -1.0, -1.0]) @ r_C, 1.0)
    ndc = clip[:3] / clip[3]
    u = (ndc[0] + 1) / 2 * W - ox
    v = H - (ndc[1] + 1) / 2 * H - oy
    assert np.allclose([u, v], (K @ r_C)[:2] / r_C[2])
