"""Synthetic views for tests and benchmarks (no PyBullet): random camera poses over the
board, the recommended hover board, and (re-exported from
:mod:`vision_hover.world.analytic_camera`) the exact OpenCV disk drawing.

Camera pose: ``R_WC`` rotates camera-frame coordinates into the world frame W (z up, the
board in z = 0) and ``p_WC`` is the camera centre in W [m]; r_C = R_WC^T (x_W - p_WC).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from vision_hover.camera.profile import CameraProfile
from vision_hover.messages import LandmarkBoard
from vision_hover.world.analytic_camera import (
    DISK_LEVEL,
    GROUND_LEVEL,
    ImageDisk,
    circle_points_W,
    fill_polygon,
    render_board,
    to_camera,
    true_centres_px,
)

__all__ = [
    "BOARD_POINTS_W",
    "BOARD_RADII_M",
    "DISK_LEVEL",
    "GROUND_LEVEL",
    "ImageDisk",
    "circle_points_W",
    "example_board",
    "fill_polygon",
    "look_at",
    "random_view",
    "render_board",
    "to_camera",
    "true_centres_px",
]

Array = np.ndarray


def look_at(p_WC: ArrayLike, target_W: ArrayLike, roll: float = 0.0) -> Array:
    """R_WC of a camera at ``p_WC`` whose optical axis (z_C) points at ``target_W``, rotated
    by ``roll`` [rad] about it (roll 0: image x along the world x-ish horizontal direction)."""
    z = np.asarray(target_W, dtype=float) - np.asarray(p_WC, dtype=float)
    z /= np.linalg.norm(z)
    ref = np.array([0.0, 1.0, 0.0]) if abs(z[1]) < 0.9 else np.array([1.0, 0.0, 0.0])
    x = np.cross(ref, z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    c, s = np.cos(roll), np.sin(roll)
    x, y = c * x + s * y, -s * x + c * y
    return np.column_stack([x, y, z])


def random_view(
    rng: np.random.Generator,
    profile: CameraProfile,
    board: LandmarkBoard,
    *,
    range_m: tuple[float, float] = (4.0, 13.0),
    max_tilt_deg: float = 55.0,
    margin_px: float = 3.0,
    max_tries: int = 1000,
) -> tuple[Array, Array]:
    """A random camera pose (R_WC, p_WC) above the board that sees every disk whole, at least
    ``margin_px`` inside the image: range uniform in ``range_m``, view direction up to
    ``max_tilt_deg`` from the board normal (uniform in solid angle), aimed within 1.5 m of
    the board centroid, random roll."""
    pts = np.asarray(board.points_W, dtype=float)
    centroid = pts.mean(axis=0)
    cos_max = np.cos(np.radians(max_tilt_deg))
    for _ in range(max_tries):
        d = rng.uniform(*range_m)
        cz = rng.uniform(cos_max, 1.0)
        az = rng.uniform(0.0, 2.0 * np.pi)
        sz = np.sqrt(1.0 - cz * cz)
        target = centroid + np.r_[rng.uniform(-1.5, 1.5, 2), 0.0]
        p = target + d * np.array([sz * np.cos(az), sz * np.sin(az), cz])
        R = look_at(p, target, rng.uniform(-np.pi, np.pi))
        if _all_disks_inside(profile, board, R, p, margin_px):
            return R, p
    raise RuntimeError("random_view: no pose found with every disk in view")


def _all_disks_inside(profile: CameraProfile, board: LandmarkBoard, R_WC: Array, p_WC: Array, margin: float) -> bool:
    for x_W, radius in zip(np.asarray(board.points_W, dtype=float), board.radii, strict=True):
        r_C = to_camera(circle_points_W(x_W, radius, 32), R_WC, p_WC)
        if np.any(r_C[:, 2] <= 0.1):
            return False
        uv = profile.project(r_C, distort=True)
        if (uv.min(axis=0) < margin).any() or uv[:, 0].max() > profile.width - 1 - margin:
            return False
        if uv[:, 1].max() > profile.height - 1 - margin:
            return False
    return True


BOARD_POINTS_W = ((2.0, 1.2, 0.0), (-1.6, 1.6, 0.0), (-2.0, -1.4, 0.0), (1.6, -1.4, 0.0))
"""The hover board's landmark centres [m] (W, z = 0): centroid at the origin, convex, no
three collinear, no symmetry (docs/perception.md)."""
BOARD_RADII_M = (0.7, 0.45, 0.45, 0.45)
"""Recommended disk radii [m]: landmark 0 is the larger anchor (area ratio 2.4)."""


def example_board(radii: tuple[float, ...] = BOARD_RADII_M) -> LandmarkBoard:
    """The recommended hover board (:data:`BOARD_POINTS_W`, ``radii``)."""
    return LandmarkBoard(np.array(BOARD_POINTS_W, dtype=float), tuple(radii))
