"""PnP baseline against analytic projections and the independent Lemma 24 solution."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from vision_hover.estimation.landmark_attitude import camera_attitude
from vision_hover.estimation.pnp_baseline import pnp_camera_attitude, pnp_candidates
from vision_hover.geometry.rotations import angle_between


def _look_at(p_WC: np.ndarray, target: np.ndarray, roll: float) -> np.ndarray:
    """R_WC of a camera at p_WC whose optical axis (z_C) points at target, rolled by ``roll``."""
    z = (target - p_WC) / np.linalg.norm(target - p_WC)
    x = np.cross(z, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    R = np.column_stack([x, np.cross(z, x), z])
    return R @ Rotation.from_rotvec([0.0, 0.0, roll]).as_matrix()


def _project(K, R_WC, p_WC, X_W):
    r_C = (X_W - p_WC) @ R_WC
    return (r_C[:, :2] / r_C[:, 2:3]) * [K[0, 0], K[1, 1]] + K[:2, 2]


@pytest.fixture
def K(profile):
    return profile.K


@pytest.mark.parametrize("seed", range(5))
def test_recovers_the_true_attitude_from_exact_pixels(K, landmarks_W, seed):
    rng = np.random.default_rng(seed)
    p_WC = np.array([*rng.uniform(-5, 5, 2), rng.uniform(3, 9)])
    R_WC = _look_at(p_WC, rng.uniform(-0.5, 0.5, 3) * [1, 1, 0], rng.uniform(-np.pi, np.pi))
    uv = _project(K, R_WC, p_WC, landmarks_W)
    R = pnp_camera_attitude(uv, K, landmarks_W)
    assert R is not None and np.allclose(R, R_WC, atol=1e-9)
    # the independent reference (Lemma 24, (6.5)) agrees
    assert np.allclose(camera_attitude(uv, K, landmarks_W), R_WC, atol=1e-9)


def test_prior_selects_between_the_two_ippe_candidates(K, landmarks_W):
    p_WC = np.array([7.0, 5.0, 9.0])
    R_WC = _look_at(p_WC, np.zeros(3), 0.3)
    rng = np.random.default_rng(3)
    uv = _project(K, R_WC, p_WC, landmarks_W) + rng.normal(0, 0.3, (4, 2))
    cands = pnp_candidates(uv, K, landmarks_W)
    assert len(cands) == 2
    assert cands[0][2] <= cands[1][2]
    R_a, R_b = cands[0][0], cands[1][0]
    assert np.rad2deg(angle_between(R_a, R_b)) > 0.5  # two genuinely different answers
    for R_target in (R_a, R_b):
        prior = R_target @ Rotation.from_rotvec([0.002, -0.001, 0.001]).as_matrix()
        got = pnp_camera_attitude(uv, K, landmarks_W, prior)
        assert got is not None and np.allclose(got, R_target)
    # with the truth as prior, the candidate nearer the truth is returned
    got = pnp_camera_attitude(uv, K, landmarks_W, R_WC)
    assert got is not None
    assert angle_between(got, R_WC) == min(angle_between(R_a, R_WC), angle_between(R_b, R_WC))


def test_missing_landmark_gives_none(K, landmarks_W):
    uv = _project(K, _look_at(np.array([1.0, 1.0, 6.0]), np.zeros(3), 0.0), np.array([1.0, 1.0, 6.0]), landmarks_W)
    uv[2] = np.nan
    assert pnp_camera_attitude(uv, K, landmarks_W) is None
