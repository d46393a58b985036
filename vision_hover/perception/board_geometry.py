"""Plane geometry of the landmark board seen through the camera.

H (3x3) maps board-plane coordinates (x, y, 1) [m] (world W, z = 0) to homogeneous
undistorted pixels. With K known, H = K [r1 r2 t] up to scale for a true view, which gives
two metric checks (|r1| = |r2|, r1 . r2 = 0) beyond the 8 parameters four points fix, and
a side check (the camera must be above the board). The image of each disk is predicted by
mapping its boundary circle through H and the lens distortion (a polygon in the distorted
image) and taking that polygon's area moments (Green's theorem): the exact centroid, area
and covariance of the blob the camera sees, up to the polygon's discretization.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from vision_hover.camera.profile import CameraProfile

Array = np.ndarray


def homography(board_xy: Array, uv: Array) -> Array:
    """H mapping board (x, y) [m] (N >= 4, no 3 collinear) to undistorted pixels uv (N, 2)."""
    src = np.asarray(board_xy, dtype=np.float64).reshape(-1, 2)
    dst = np.asarray(uv, dtype=np.float64).reshape(-1, 2)
    if len(src) == 4:
        return cv2.getPerspectiveTransform(src.astype(np.float32), dst.astype(np.float32)).astype(float)
    H, _ = cv2.findHomography(src, dst, 0)
    return H


def apply_h(H: Array, xy: Array) -> Array:
    """Pixels (N, 2) of board points xy (N, 2) through H."""
    p = np.column_stack([xy, np.ones(len(xy))]) @ H.T
    return p[:, :2] / p[:, 2:3]


@dataclass(frozen=True)
class PlanePose:
    """Board pose from H: R_CB (board axes in the camera frame), t_C [m] (board origin in C),
    camera centre in board coordinates c_B [m], and the metric residuals of H: scale
    (|r1|/|r2| - 1) and orthogonality (cosine between r1 and r2)."""

    R_CB: Array
    t_C: Array
    c_B: Array
    scale_residual: float
    orth_residual: float

    @property
    def metric_residual(self) -> float:
        return float(np.hypot(self.scale_residual, self.orth_residual))


def plane_pose(H: Array, K: Array) -> PlanePose:
    """Decompose H = lambda K [r1 r2 t] with t_z > 0 (board in front); R_CB is projected on SO(3)."""
    M = np.linalg.solve(K, H)
    n1, n2 = np.linalg.norm(M[:, 0]), np.linalg.norm(M[:, 1])
    lam = 2.0 / (n1 + n2)
    if M[2, 2] * lam < 0:
        lam = -lam
    r1, r2, t = lam * M[:, 0], lam * M[:, 1], lam * M[:, 2]
    U, _, Vt = np.linalg.svd(np.column_stack([r1, r2, np.cross(r1, r2)]))
    R = U @ np.diag([1.0, 1.0, np.sign(np.linalg.det(U @ Vt))]) @ Vt
    return PlanePose(R, t, -R.T @ t, float(n1 / n2 - 1.0), float(r1 @ r2 / (np.linalg.norm(r1) * np.linalg.norm(r2))))


def polygon_moments(poly: Array) -> tuple[Array, Array, Array]:
    """Area [px^2], centroid (2,) and covariance (2, 2) of simple polygons.

    poly: (..., M, 2) vertices; returns area (...), centroid (..., 2), cov (..., 2, 2)."""
    x, y = poly[..., 0], poly[..., 1]
    x1, y1 = np.roll(x, -1, axis=-1), np.roll(y, -1, axis=-1)
    c = x * y1 - x1 * y
    a = 0.5 * c.sum(-1)
    cx = ((x + x1) * c).sum(-1) / (6 * a)
    cy = ((y + y1) * c).sum(-1) / (6 * a)
    sxx = ((x * x + x * x1 + x1 * x1) * c).sum(-1) / (12 * a)
    syy = ((y * y + y * y1 + y1 * y1) * c).sum(-1) / (12 * a)
    sxy = ((x * y1 + 2 * x * y + 2 * x1 * y1 + x1 * y) * c).sum(-1) / (24 * a)
    cov = np.stack([np.stack([sxx - cx * cx, sxy - cx * cy], -1), np.stack([sxy - cx * cy, syy - cy * cy], -1)], -2)
    return np.abs(a), np.stack([cx, cy], -1), cov


@dataclass(frozen=True)
class DiskImages:
    """Predicted images of the board's disks through H: blob area [px^2], centroid (N, 2) and
    covariance (N, 2, 2) in the distorted image, and each disk centre's distorted pixel (N, 2)."""

    area: Array
    centroid: Array
    cov: Array
    centre: Array


_N_VERTICES = 128
_UNIT = np.exp(1j * np.linspace(0.0, 2.0 * np.pi, _N_VERTICES, endpoint=False))
_INSCRIBED = np.sin(2 * np.pi / _N_VERTICES) / (2 * np.pi / _N_VERTICES)  # polygon area / ellipse area


def disk_images(H: Array, profile: CameraProfile, centres_xy: Array, radii: Array) -> DiskImages:
    """Predict the distorted-image blob of each disk (centre xy [m], radius [m]) under H."""
    centres_xy = np.asarray(centres_xy, dtype=float)
    n = len(centres_xy)
    ring = np.asarray(radii, dtype=float)[:, None] * _UNIT[None, :]
    bx = (centres_xy[:, :1] + ring.real).ravel()
    by = (centres_xy[:, 1:] + ring.imag).ravel()
    pts = apply_h(H, np.column_stack([np.r_[bx, centres_xy[:, 0]], np.r_[by, centres_xy[:, 1]]]))
    d = profile.distort_pixels(pts)
    poly = d[: n * len(_UNIT)].reshape(n, len(_UNIT), 2)
    area, centroid, cov = polygon_moments(poly)
    return DiskImages(area / _INSCRIBED, centroid, cov / _INSCRIBED, d[n * len(_UNIT) :])
