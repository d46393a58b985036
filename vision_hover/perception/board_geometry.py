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

from vision_hover.perception import geometry_kernels as gk
from vision_hover.perception.undistort import Lens

Array = np.ndarray


def homography(board_xy: Array, uv: Array) -> Array:
    """H mapping board (x, y) [m] (N >= 4, no 3 collinear) to undistorted pixels uv (N, 2)."""
    src = np.asarray(board_xy, dtype=np.float64).reshape(-1, 2)
    dst = np.asarray(uv, dtype=np.float64).reshape(-1, 2)
    if len(src) == 4:  # OpenCV's getPerspectiveTransform system (h33 = 1), solved in float64
        return gk.homography4(np.ascontiguousarray(src), np.ascontiguousarray(dst))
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


_N_VERTICES = 32


class DiskImager:
    """Predicts the distorted-image blob of each disk of a board under a homography H.

    Each disk's boundary circle (an ``n_vertices``-gon, uniform in angle) and centre are
    mapped through H and the lens model; the polygon's moments (Green's theorem) give the
    blob's area, centroid and covariance. The polygon's centroid error is O(1/M^2) (0.1 px at
    32 vertices for a 60 px disk at 4 m); Richardson extrapolation with the every-other-vertex
    polygon, (4 c_M - c_{M/2}) / 3, takes it to < 0.002 px. Area and covariance are divided by
    the inscribed polygon's area factor sin(2 pi / M) / (2 pi / M). One compiled call
    (:func:`~vision_hover.perception.geometry_kernels.disk_images`): this runs every frame.
    """

    def __init__(self, lens: Lens, centres_xy: Array, radii: Array, n_vertices: int = _N_VERTICES) -> None:
        if n_vertices % 2:
            raise ValueError("DiskImager: n_vertices must be even")
        self.lens = lens
        c = np.asarray(centres_xy, dtype=float)
        r = np.asarray(radii, dtype=float)
        th = np.linspace(0.0, 2.0 * np.pi, n_vertices, endpoint=False)
        self.n, self.m = len(c), n_vertices
        # boundary vertices (N, M) [m] and centres (N, 2) on the board, float64 C-contiguous for the kernel
        self._bx = np.ascontiguousarray(c[:, :1] + r[:, None] * np.cos(th))
        self._by = np.ascontiguousarray(c[:, 1:] + r[:, None] * np.sin(th))
        self._cxy = np.ascontiguousarray(c[:, :2])
        self._Kinv = np.linalg.inv(lens.profile.K)
        self._inscribed = float(np.sin(2 * np.pi / n_vertices) / (2 * np.pi / n_vertices))

    def __call__(self, H: Array) -> DiskImages:
        n = self.n
        area, centroid, cov, centre = np.empty(n), np.empty((n, 2)), np.empty((n, 2, 2)), np.empty((n, 2))
        gk.disk_images(
            np.ascontiguousarray(H, dtype=np.float64),
            self._Kinv,
            self._bx,
            self._by,
            self._cxy,
            self.lens.params,
            self._inscribed,
            area,
            centroid,
            cov,
            centre,
        )
        return DiskImages(area, centroid, cov, centre)

    def distorted_polygons(self, H: Array) -> tuple[Array, Array]:
        """Distorted pixels (N, M, 2) of the boundary vertices and (N, 2) of the centres under H
        (numpy, for checks against :func:`polygon_moments`)."""
        L = self.lens
        G = self._Kinv @ np.asarray(H, dtype=float)

        def through(x: Array, y: Array) -> Array:
            q = np.stack([x, y, np.ones_like(x)], -1) @ G.T
            xd, yd = L.distort_xy(q[..., 0] / q[..., 2], q[..., 1] / q[..., 2])
            return np.stack([xd * L.fx + L.cx, yd * L.fy + L.cy], -1)

        return through(self._bx, self._by), through(self._cxy[:, 0], self._cxy[:, 1])
