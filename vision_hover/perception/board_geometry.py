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

from vision_hover.perception.undistort import Lens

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


_N_VERTICES = 32


class DiskImager:
    """Predicts the distorted-image blob of each disk of a board under a homography H.

    Each disk's boundary circle (an ``n_vertices``-gon, uniform in angle) and centre are
    mapped through H and the lens model; the polygon's moments (Green's theorem) give the
    blob's area, centroid and covariance. The polygon's centroid error is O(1/M^2) (0.1 px at
    32 vertices for a 60 px disk at 4 m); Richardson extrapolation with the every-other-vertex
    polygon, (4 c_M - c_{M/2}) / 3, takes it to < 0.002 px. Complex arithmetic (u + i v) keeps
    the numpy call count low: this runs once per frame.
    """

    def __init__(self, lens: Lens, centres_xy: Array, radii: Array, n_vertices: int = _N_VERTICES) -> None:
        if n_vertices % 2:
            raise ValueError("DiskImager: n_vertices must be even")
        self.lens = lens
        c = np.asarray(centres_xy, dtype=float)
        r = np.asarray(radii, dtype=float)
        th = np.linspace(0.0, 2.0 * np.pi, n_vertices, endpoint=False)
        bx = c[:, :1] + r[:, None] * np.cos(th)
        by = c[:, 1:] + r[:, None] * np.sin(th)
        self.n, self.m = len(c), n_vertices
        # (3, P): homogeneous board points, the boundary vertices then the centres
        self._B = np.vstack([np.r_[bx.ravel(), c[:, 0]], np.r_[by.ravel(), c[:, 1]], np.ones(bx.size + len(c))])
        # edges (vertex, successor) of the M-gon followed by those of the every-other-vertex M/2-gon,
        # and the (2M/2 + M/2, 2) selector that sums each polygon's edge terms in one matmul
        full, half = np.arange(n_vertices), np.arange(0, n_vertices, 2)
        self._edges = (np.r_[full, half], np.r_[np.roll(full, -1), np.roll(half, -1)])
        self._sel = np.zeros((len(self._edges[0]), 2))
        self._sel[:n_vertices, 0] = 1.0
        self._sel[n_vertices:, 1] = 1.0
        self._sel_full = np.ascontiguousarray(self._sel[:, 0])
        self._Kinv = np.linalg.inv(lens.profile.K)
        self._inscribed = np.sin(2 * np.pi / n_vertices) / (2 * np.pi / n_vertices)
        self._tangential = lens.p2 + 1j * lens.p1
        self._tangential2 = np.array([2.0 * lens.p2, 2.0 * lens.p1])
        self._c = lens.cx + 1j * lens.cy
        # (p, Re q, Im q) -> (sxx, sxy, sxy, syy) / inscribed-area factor
        s = 0.5 / self._inscribed
        self._to_cov = np.array([[s, 0.0, 0.0, s], [s, 0.0, 0.0, -s], [0.0, s, s, 0.0]])

    def __call__(self, H: Array) -> DiskImages:
        w = self._distorted(H)
        nm = self.n * self.m
        poly = w[:nm].reshape(self.n, self.m)
        area, cen, cen_half, p, q = _complex_polygon_moments(poly[:, self._edges[0]], poly[:, self._edges[1]], self)
        cen_r = (4.0 * cen - cen_half) / 3.0
        cov = (np.column_stack([p, q.real, q.imag]) @ self._to_cov).reshape(-1, 2, 2)
        return DiskImages(area / self._inscribed, _as_xy(cen_r), cov, _as_xy(w[nm:]))

    def _distorted(self, H: Array) -> Array:
        """Distorted pixels (complex u + i v) of the boundary vertices, then the disk centres."""
        L = self.lens
        q = (self._Kinv @ H) @ self._B
        xy = (q[:2] / q[2]).T.copy()  # normalized pinhole coordinates, (P, 2) contiguous: viewed as x + i y
        z = xy.view(complex).ravel()
        x, y = xy[:, 0], xy[:, 1]
        r2 = x * x + y * y
        radial = r2 * (L.k1 + r2 * (L.k2 + r2 * L.k3)) if L.k3 else r2 * (L.k1 + r2 * L.k2)
        radial += 1.0 + xy @ self._tangential2
        zd = z * radial + self._tangential * r2
        return zd * L.fx + self._c if L.fx == L.fy else zd.real * L.fx + L.cx + 1j * (zd.imag * L.fy + L.cy)


def _as_xy(z: Array) -> Array:
    """(P, 2) real copy of complex points z (P,)."""
    return np.ascontiguousarray(z).view(float).reshape(-1, 2).copy()


def _complex_polygon_moments(z: Array, z1: Array, imager: DiskImager) -> tuple[Array, Array, Array, Array, Array]:
    """Moments of the M-gons (and the centroids of the every-other-vertex M/2-gons) whose edges
    run from z to z1 (P, M + M/2, complex; the M-gon's edges first): |area| (P,), centroid (P,)
    complex, the M/2-gon's centroid (P,) complex, and the central second moments
    p = E[x^2 + y^2] - |c|^2 and q = E[(x + i y)^2] - c^2 (P,) of the M-gon.
    Edge sums are matmuls with ``imager._sel`` (a few large numpy calls, not many reductions)."""
    g = z.conj() * z1
    c = g.imag  # twice each edge triangle's signed area
    a = c @ imager._sel  # (P, 2): twice the signed areas of both polygons
    cens = ((z + z1) * c) @ imager._sel / (3.0 * a)
    cen = cens[:, 0]
    a_full = a[:, 0]
    q = ((z * z + z * z1 + z1 * z1) * c) @ imager._sel_full / (6.0 * a_full) - cen * cen
    p = (((z * z.conj()).real + g.real + (z1 * z1.conj()).real) * c) @ imager._sel_full / (6.0 * a_full)
    return 0.5 * np.abs(a_full), cen, cens[:, 1], p - (cen * cen.conj()).real, q


def polygon_moments_xy(x: Array, y: Array, nxt: Array) -> tuple[Array, Array, Array]:
    """:func:`polygon_moments` of polygons given as vertex arrays x, y (P, M) with ``nxt`` the
    index of each vertex's successor (fewer temporaries: the per-frame path)."""
    x1, y1 = x[:, nxt], y[:, nxt]
    c = x * y1 - x1 * y
    a = c.sum(1) * 0.5
    sx, sy = x + x1, y + y1
    cx = (sx * c).sum(1) / (6 * a)
    cy = (sy * c).sum(1) / (6 * a)
    sxx = ((sx * sx - x * x1) * c).sum(1) / (12 * a)
    syy = ((sy * sy - y * y1) * c).sum(1) / (12 * a)
    sxy = ((sx * sy + x * y + x1 * y1) * c).sum(1) / (24 * a)
    vxy = sxy - cx * cy
    cov = np.stack([sxx - cx * cx, vxy, vxy, syy - cy * cy], 1).reshape(-1, 2, 2)
    return np.abs(a), np.column_stack([cx, cy]), cov
