"""quat_from_rotation: SciPy's Rotation.from_matrix bit for bit, without its per-call overhead."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from vision_hover.geometry.rotations import quat_from_rotation


def _scipy(R: np.ndarray) -> np.ndarray:
    x, y, z, w = Rotation.from_matrix(R).as_quat()
    q = np.array([w, x, y, z])
    return q if w >= 0 else -q


def _assert_same_bits(ours: np.ndarray, theirs: np.ndarray) -> None:
    np.testing.assert_array_equal(ours.view(np.uint64), theirs.view(np.uint64))  # tolerance 0: the same bits


def _assert_as_scipy(matrices: np.ndarray) -> None:
    _assert_same_bits(np.array([quat_from_rotation(R) for R in matrices]), np.array([_scipy(R) for R in matrices]))


def test_equals_scipy_on_random_rotations():
    R = Rotation.random(100_000, rng=np.random.default_rng(15)).as_matrix()
    x, y, z, w = Rotation.from_matrix(R).as_quat().T  # SciPy on the whole stack at once: the same per-matrix code
    q = np.column_stack([w, x, y, z])
    _assert_same_bits(np.array([quat_from_rotation(m) for m in R]), np.where(w[:, None] >= 0, q, -q))
    _assert_as_scipy(R[:2000])  # and one call per matrix, as the controller calls it


def test_equals_scipy_near_the_identity_and_half_turns():
    rng = np.random.default_rng(7)
    axes = np.vstack([np.eye(3), -np.eye(3), rng.normal(size=(300, 3))])
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    angles = [0.0, 1e-12, 1e-9, 1e-6, np.pi - 1e-6, np.pi - 1e-9, np.pi - 1e-12, np.pi]
    matrices = [Rotation.from_rotvec(a * ax).as_matrix() for ax in axes for a in angles]
    _assert_as_scipy(np.array([np.eye(3), *matrices]))


def test_equals_scipy_off_orthogonal_where_scipy_orthogonalizes_first():
    rng = np.random.default_rng(3)
    R = Rotation.random(1000, rng=rng).as_matrix()
    for scale in (1e-15, 1e-13, 1e-12, 1e-10, 1e-6):  # below, around and above SciPy's SVD threshold
        _assert_as_scipy(R + rng.normal(scale=scale, size=R.shape))


def test_a_reflection_or_nan_fails_as_in_scipy():
    for bad in (np.diag([1.0, 1.0, -1.0]), np.full((3, 3), np.nan)):
        with np.errstate(invalid="ignore"):  # SciPy's determinant of the NaN matrix, on purpose
            with pytest.raises(Exception) as theirs:
                Rotation.from_matrix(bad)
            with pytest.raises(theirs.type):
                quat_from_rotation(bad)
