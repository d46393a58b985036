"""The one roll-pitch-yaw convention of the scenarios (geometry.rotations.rotation_from_rpy_deg)."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from vision_hover.geometry.rotations import Rx, Ry, Rz, rotation_from_rpy_deg


def test_rpy_is_extrinsic_xyz_as_scipy_reads_it() -> None:
    """Rz(yaw) Ry(pitch) Rx(roll) is scipy's extrinsic "xyz" (the convention the vision episode
    used before the one function): equal to a few 1e-16 over random angles and the scenarios' own."""
    rng = np.random.default_rng(0)
    angles = [(60.0, -30.0, 120.0), (0.0, 0.0, 30.0), (180.0, 0.0, 0.0), (0.0, 0.0, 100.0), (90.0, 0.0, 0.0)]
    angles += [tuple(a) for a in rng.uniform(-180.0, 180.0, (2000, 3))]
    for rpy in angles:
        R = rotation_from_rpy_deg(rpy)
        np.testing.assert_allclose(R, Rotation.from_euler("xyz", rpy, degrees=True).as_matrix(), rtol=0, atol=2e-15)
        np.testing.assert_allclose(R.T @ R, np.eye(3), rtol=0, atol=2e-15)


def test_rpy_axes_and_order() -> None:
    """Each angle alone is a rotation about its axis; roll is applied first (about the fixed x)."""
    np.testing.assert_array_equal(rotation_from_rpy_deg((0.0, 0.0, 0.0)), np.eye(3))
    a = 37.0
    np.testing.assert_allclose(rotation_from_rpy_deg((a, 0, 0)), Rx(np.radians(a)), atol=1e-15)
    np.testing.assert_allclose(rotation_from_rpy_deg((0, a, 0)), Ry(np.radians(a)), atol=1e-15)
    np.testing.assert_allclose(rotation_from_rpy_deg((0, 0, a)), Rz(np.radians(a)), atol=1e-15)
    # roll 90 then yaw 90 about the fixed axes: body y goes to world z, then stays; body x goes to world y
    R = rotation_from_rpy_deg((90.0, 0.0, 90.0))
    np.testing.assert_allclose(R @ [1.0, 0, 0], [0, 1.0, 0], atol=1e-15)
    np.testing.assert_allclose(R @ [0, 1.0, 0], [0, 0, 1.0], atol=1e-15)
