"""Camera model against OpenCV: projection and converged undistortion."""

from __future__ import annotations

import cv2
import numpy as np

from vision_hover.camera.profile import load_profile


def test_projection_matches_cv2_projectPoints(profile):
    rng = np.random.default_rng(1)
    r_C = np.column_stack([rng.uniform(-1, 1, 200), rng.uniform(-0.6, 0.6, 200), rng.uniform(1.0, 3.0, 200)])
    ours = profile.project(r_C)
    ref, _ = cv2.projectPoints(r_C, np.zeros(3), np.zeros(3), profile.K, profile.dist)
    assert np.max(np.abs(ours - ref.reshape(-1, 2))) < 1e-9


def test_undistortion_inverts_distortion_over_whole_image(profile):
    """Every pixel of a dense grid, corners included, comes back within 0.05 px."""
    u, v = np.meshgrid(np.linspace(0, profile.width - 1, 40), np.linspace(0, profile.height - 1, 30))
    distorted = np.column_stack([u.ravel(), v.ravel()])
    ideal = profile.undistort_pixels(distorted)
    back = profile.distort_pixels(ideal)
    assert np.max(np.linalg.norm(back - distorted, axis=1)) < 0.05


def test_opencv_default_undistortion_is_not_converged_in_the_corners():
    """The reason for our iteration criterion: 5 iterations leave > 0.5 px at a corner."""
    p = load_profile("pelican")
    corner = np.array([[0.0, 0.0]])
    naive = cv2.undistortPoints(corner.reshape(-1, 1, 2), p.K, p.dist, P=p.K).reshape(-1, 2)
    assert np.linalg.norm(p.distort_pixels(naive) - corner) > 0.5
    assert np.linalg.norm(p.distort_pixels(p.undistort_pixels(corner)) - corner) < 0.05


def test_ci_profile_is_the_pelican_lens_at_quarter_scale():
    pel, ci = load_profile("pelican"), load_profile("ci")
    q = pel.scaled(0.25)
    assert (ci.width, ci.height) == (q.width, q.height)
    assert np.allclose(ci.K, q.K) and np.allclose(ci.dist, pel.dist)
    # same field of view: a ray through a pelican corner lands on the matching ci corner
    ray = np.linalg.solve(pel.K, [0.0, 0.0, 1.0])
    assert np.allclose(ci.project(ray[None], distort=False)[0], [(0 + 0.5) / 4 - 0.5] * 2)
