"""Landmark identification: which blob is which landmark, or none (a wrong id is worse).

Cold start (no prior). Four coplanar points fix a homography, so point positions alone
cannot name them; the board's design does:
1. the board's points are in convex position, and a camera above the board sees their
   convex-hull cycle in the same rotational order (a mirror would need a camera below),
   so the ids of four hull-ordered blobs are fixed up to a cyclic shift (4 hypotheses);
2. with K known, a true view has H = K [r1 r2 t]: each hypothesis' H must be metric
   (|r1| = |r2|, r1 . r2 = 0) with the camera above the board and every point in front;
3. landmark 0 is a larger disk: each hypothesis predicts every blob's area and second
   moments through H (board_geometry.disk_images); all must match what was measured.
Every 4-subset of candidate blobs and every shift is scored; the frame is locked only when
exactly one assignment passes every check. Tracking: blobs are gated to the predicted
landmark pixels (nearest neighbour, unique both ways), then the same checks verify a full set.
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import combinations

import numpy as np

from vision_hover.camera.profile import CameraProfile
from vision_hover.perception.blobs import Blob
from vision_hover.perception.board_geometry import disk_images, homography, plane_pose
from vision_hover.world.scene import LandmarkBoard

Array = np.ndarray


@dataclass(frozen=True)
class IdTolerances:
    """Acceptance limits for a landmark assignment.

    metric: base tolerance of the metric residual of H (plus ``metric_px`` px of centroid
    noise relative to the pattern's image extent); area_log: |log(measured / predicted area)|
    base tolerance plus ``area_px`` / sqrt(predicted area); cov: relative Frobenius error of
    the blob covariance, plus ``cov_px`` / sqrt(predicted area).
    """

    metric: float = 0.03
    metric_px: float = 4.0
    area_log: float = 0.10
    area_px: float = 1.2
    cov: float = 0.12
    cov_px: float = 1.5


@dataclass(frozen=True)
class Verdict:
    """Outcome of checking one assignment: ok, the homography H (board -> undistorted px) from
    the bias-corrected centroids, corrected undistorted pixels uv (N, 2), the bias offsets
    delta (N, 2) [distorted px] (measured centroid minus disk-centre image), and a score."""

    ok: bool
    H: Array | None = None
    uv: Array | None = None
    delta: Array | None = None
    score: float = np.inf


def board_cycle(board_xy: Array) -> Array:
    """Indices of the board points in counter-clockwise order about their centroid; raises
    ValueError unless every point is a vertex of the convex hull (the cold start needs it)."""
    xy = np.asarray(board_xy, dtype=float)
    d = xy - xy.mean(axis=0)
    order = np.argsort(np.arctan2(d[:, 1], d[:, 0]))
    p = xy[order]
    e1, e2 = np.roll(p, -1, axis=0) - p, np.roll(p, -2, axis=0) - np.roll(p, -1, axis=0)
    if np.any(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0] <= 1e-9):
        raise ValueError("landmark board: the points must be in convex position (every one a hull vertex)")
    return order


def image_cycle(uv: Array) -> Array | None:
    """Indices of image points in angular order about their mean (image y down: clockwise on
    screen), or None unless they are in strictly convex position."""
    d = uv - uv.mean(axis=0)
    order = np.argsort(np.arctan2(d[:, 1], d[:, 0]))
    p = uv[order]
    e1, e2 = np.roll(p, -1, axis=0) - p, np.roll(p, -2, axis=0) - np.roll(p, -1, axis=0)
    cross = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
    return order if np.all(cross > 0) else None


class Identifier:
    """Checks and searches landmark assignments for one board seen through one profile."""

    def __init__(self, profile: CameraProfile, board: LandmarkBoard, tol: IdTolerances | None = None):
        self.profile = profile
        self.xy = np.asarray(board.points_W, dtype=float)[:, :2]
        self.radii = np.asarray(board.radii, dtype=float)
        self.n = len(self.xy)
        self.cycle = board_cycle(self.xy)
        self.tol = tol or IdTolerances()
        self.bias_iterations = 2

    # -- checking one assignment ------------------------------------------------------
    def verify(self, blobs: list[Blob], uv_raw: Array, assign: Array) -> Verdict:
        """Check the assignment landmark i -> blob assign[i] (all N assigned).

        uv_raw: (M, 2) undistorted raw centroids of all blobs. Steps: H from the raw
        centroids; perspective/lens bias delta from the predicted disk images and H again from
        the corrected centroids (``bias_iterations`` times); then the metric, side and shape checks."""
        t = self.tol
        uv = uv_raw[assign]
        H = homography(self.xy, uv)
        if not self.in_front(H):
            return Verdict(False)
        meas = np.array([blobs[j].uv for j in assign])
        for _ in range(self.bias_iterations):
            pred = disk_images(H, self.profile, self.xy, self.radii)
            uv = self.profile.undistort_pixels(meas - (pred.centroid - pred.centre))
            H = homography(self.xy, uv)
            if not self.in_front(H):
                return Verdict(False)
        pose = plane_pose(H, self.profile.K)
        extent = float(np.sqrt(np.prod(np.ptp(uv, axis=0)))) + 1e-9
        metric_tol = t.metric + t.metric_px / extent
        if pose.c_B[2] <= 0 or pose.metric_residual > metric_tol:
            return Verdict(False)
        pred = disk_images(H, self.profile, self.xy, self.radii)
        area = np.array([blobs[j].area for j in assign])
        cov = np.array([blobs[j].cov for j in assign])
        sq = np.sqrt(np.maximum(pred.area, 1e-9))
        e_area = np.abs(np.log(area / pred.area)) / (t.area_log + t.area_px / sq)
        e_cov = np.linalg.norm(cov - pred.cov, axis=(1, 2)) / np.trace(pred.cov, axis1=1, axis2=2)
        e_cov /= t.cov + t.cov_px / sq
        worst = max(float(e_area.max()), float(e_cov.max()), pose.metric_residual / metric_tol)
        if worst > 1.0:
            return Verdict(False, score=worst)
        return Verdict(True, H, uv, pred.centroid - pred.centre, worst)

    def in_front(self, H: Array) -> bool:
        """All board points map with a positive homogeneous scale of the same sign as K^-1 H's
        (they lie in front of the camera) and H is not degenerate."""
        if not np.all(np.isfinite(H)) or abs(np.linalg.det(H)) < 1e-12:
            return False
        M = np.linalg.solve(self.profile.K, H)
        w = np.column_stack([self.xy, np.ones(self.n)]) @ M[2]
        return bool(np.all(w > 0) or np.all(w < 0))

    # -- cold start -----------------------------------------------------------------
    def cold_start(self, blobs: list[Blob], uv_raw: Array, max_candidates: int = 10) -> tuple[Array | None, Verdict]:
        """Search every N-subset of (at most ``max_candidates`` largest) blobs and every cyclic
        shift; return (assign, verdict) when exactly one assignment passes, else (None, ...)."""
        m = len(blobs)
        if m < self.n:
            return None, Verdict(False)
        idx = np.argsort([-b.area for b in blobs])[:max_candidates]
        passing: list[tuple[Array, Verdict]] = []
        for subset in combinations(sorted(idx.tolist()), self.n):
            sub = np.array(subset)
            order = image_cycle(uv_raw[sub])
            if order is None:
                continue
            ring = sub[order]
            for direction in (1, -1):
                for shift in range(self.n):
                    assign = np.empty(self.n, dtype=int)
                    assign[self.cycle] = np.roll(ring[::direction], shift)
                    v = self.verify(blobs, uv_raw, assign)
                    if v.ok:
                        passing.append((assign, v))
        if len(passing) != 1:
            return None, Verdict(False)
        return passing[0]

    # -- tracking -------------------------------------------------------------------
    @staticmethod
    def associate(uv_raw: Array, predicted: Array, gate_px: float, strict: bool = False) -> Array:
        """Landmark i -> blob index (or -1): the nearest blob within ``gate_px`` of the
        prediction (NaN rows: none), kept only when that blob's nearest prediction is also i
        and the second-nearest blob is clearly farther (beyond 2 d1 + 1 px; with ``strict``,
        beyond the gate as well). Ambiguous landmarks are left unassigned."""
        n = len(predicted)
        assign = -np.ones(n, dtype=int)
        if len(uv_raw) == 0:
            return assign
        d = np.linalg.norm(predicted[:, None, :] - uv_raw[None, :, :], axis=2)
        d[~np.isfinite(d)] = np.inf
        for i in range(n):
            order = np.argsort(d[i])
            j = int(order[0])
            d1 = d[i, j]
            if not np.isfinite(d1) or d1 > gate_px or int(np.argmin(d[:, j])) != i:
                continue
            d2 = d[i, order[1]] if len(order) > 1 else np.inf
            if d2 <= 2 * d1 + 1.0 or (strict and d2 <= gate_px):
                continue
            assign[i] = j
        return assign
