"""Synthetic camera frames drawn with OpenCV, for tests and benchmarks (no PyBullet).

Each landmark disk's boundary circle is projected exactly through the profile's pinhole
and lens-distortion model (a dense polygon in the distorted image), filled at
``supersample`` x the resolution in a window around it and box-filtered down, so each
pixel holds its area coverage (``supersample=1`` samples each pixel at its centre, like
an aliased rasterizer). Pixel convention: OpenCV, centre of the top-left pixel at (0, 0).

Camera pose: ``R_WC`` rotates camera-frame coordinates into the world frame W (z up, the
board in z = 0) and ``p_WC`` is the camera centre in W [m]; r_C = R_WC^T (x_W - p_WC).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from vision_hover.camera.profile import CameraProfile
from vision_hover.world.scene import LandmarkBoard

Array = np.ndarray

GROUND_LEVEL = 38
DISK_LEVEL = 255
_SHIFT = 8  # fixed-point fraction bits for cv2.fillPoly


def circle_points_W(center_W: Array, radius: float, n: int = 256) -> Array:
    """(n, 3) points on a horizontal circle of ``radius`` [m] about ``center_W``."""
    th = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    c = np.asarray(center_W, dtype=float)
    return np.column_stack([c[0] + radius * np.cos(th), c[1] + radius * np.sin(th), np.full(n, c[2])])


def to_camera(points_W: Array, R_WC: Array, p_WC: Array) -> Array:
    """Camera-frame coordinates (N, 3) of world points (N, 3)."""
    return (np.asarray(points_W, dtype=float) - np.asarray(p_WC, dtype=float)) @ np.asarray(R_WC, dtype=float)


def fill_polygon(image: Array, poly_uv: Array, level: float, supersample: int = 8) -> None:
    """Blend ``level`` into ``image`` (float32 HxW, in place) over the polygon (M, 2) [px],
    weighted by each pixel's area coverage (estimated on a supersample x grid)."""
    h, w = image.shape
    u0 = max(int(np.floor(poly_uv[:, 0].min())) - 1, 0)
    v0 = max(int(np.floor(poly_uv[:, 1].min())) - 1, 0)
    u1 = min(int(np.ceil(poly_uv[:, 0].max())) + 2, w)
    v1 = min(int(np.ceil(poly_uv[:, 1].max())) + 2, h)
    if u1 <= u0 or v1 <= v0:
        return
    s = supersample
    fine = np.zeros(((v1 - v0) * s, (u1 - u0) * s), np.uint8)
    # coarse pixel u covers [u - 0.5, u + 0.5); fine pixel centres sit at (k + 0.5)/s - 0.5
    f = _shrink_half_pixel(((poly_uv - [u0, v0]) + 0.5) * s - 0.5)
    cv2.fillPoly(fine, [np.round(f * (1 << _SHIFT)).astype(np.int32)], 255, cv2.LINE_8, _SHIFT)
    cover = fine.astype(np.float32) / 255.0
    if s > 1:
        cover = cv2.resize(cover, (u1 - u0, v1 - v0), interpolation=cv2.INTER_AREA)
    win = image[v0:v1, u0:u1]
    win += (level - win) * cover


def _shrink_half_pixel(poly: Array) -> Array:
    """Offset a dense counter- or clockwise polygon inwards so that cv2.fillPoly, which fills
    every pixel whose centre lies within half a pixel (per axis) of the outline, fills about
    the pixels whose centres lie inside the original outline."""
    d = np.roll(poly, -1, axis=0) - np.roll(poly, 1, axis=0)
    n = np.column_stack([d[:, 1], -d[:, 0]]) / np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-12)
    area2 = np.sum(poly[:, 0] * np.roll(poly[:, 1], -1) - np.roll(poly[:, 0], -1) * poly[:, 1])
    n *= -np.sign(area2) if area2 != 0 else 1.0  # n points inwards
    return poly + n * 0.5 * (np.abs(n[:, :1]) + np.abs(n[:, 1:]))


@dataclass(frozen=True)
class ImageDisk:
    """An extra disk drawn in image space (a spurious bright blob, or a dark occluder):
    centre (u, v) [distorted px], radius [px], grey level."""

    u: float
    v: float
    radius: float
    level: float


def render_board(
    profile: CameraProfile,
    board: LandmarkBoard,
    R_WC: Array,
    p_WC: Array,
    *,
    supersample: int = 8,
    ground: float = GROUND_LEVEL,
    disk: float = DISK_LEVEL,
    extras: tuple[ImageDisk, ...] = (),
    polygon_vertices: int = 256,
) -> Array:
    """A lens-distorted uint8 frame (H, W) of the board's disks on a uniform ground, plus
    ``extras`` drawn on top in order. Disks not entirely in front of the camera are skipped."""
    img = np.full((profile.height, profile.width), float(ground), np.float32)
    for x_W, radius in zip(np.asarray(board.points_W, dtype=float), board.radii, strict=True):
        r_C = to_camera(circle_points_W(x_W, radius, polygon_vertices), R_WC, p_WC)
        if np.any(r_C[:, 2] <= 1e-3):
            continue
        poly = profile.project(r_C, distort=True)
        fill_polygon(img, poly, disk, supersample)
    for e in extras:
        th = np.linspace(0.0, 2.0 * np.pi, 64, endpoint=False)
        fill_polygon(
            img, np.column_stack([e.u + e.radius * np.cos(th), e.v + e.radius * np.sin(th)]), e.level, supersample
        )
    return np.clip(np.round(img), 0, 255).astype(np.uint8)


def true_centres_px(profile: CameraProfile, board: LandmarkBoard, R_WC: Array, p_WC: Array) -> Array:
    """Undistorted (pinhole) pixels (N, 2) of the landmark centres: the accuracy truth."""
    return profile.project(to_camera(board.points_W, R_WC, p_WC), distort=False)


def look_at(p_WC: Array, target_W: Array, roll: float = 0.0) -> Array:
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
