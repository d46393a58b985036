"""Landmark identification: which blob is which landmark, or none (a wrong id is worse).

Cold start (no prior). Four coplanar points fix a homography, so point positions alone
cannot name them; the board's design does (docs/perception.md):
1. the board's points are in convex position, and a camera above the board sees their
   convex-hull cycle in the same rotational order (a mirrored order would need a camera
   below the board), so the ids of four hull-ordered blobs are fixed up to a cyclic shift;
2. with K known, a true view has H = K [r1 r2 t]: each hypothesis' H must be metric
   (|r1| = |r2|, r1 . r2 = 0) with the camera above the board and every point in front;
3. landmark 0 is a larger disk: each hypothesis predicts every blob's area and second
   moments through H (:class:`~vision_hover.perception.board_geometry.DiskImager`); all
   must match what was measured.
Every 4-subset of candidate blobs and every shift is scored; the frame is locked only when
exactly one assignment passes every check. Tracking: blobs are gated to the predicted
landmark pixels (nearest neighbour, unambiguous), then the same checks verify a full set.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vision_hover.perception import geometry_kernels as gk
from vision_hover.perception import search_kernels as sk
from vision_hover.perception.blobs import Blob, blob_arrays
from vision_hover.perception.board_geometry import DiskImager, DiskImages, homography
from vision_hover.perception.undistort import Lens
from vision_hover.world.scene import LandmarkBoard

Array = np.ndarray


@dataclass(frozen=True)
class IdTolerances:
    """Acceptance limits for a landmark assignment.

    metric (+ metric_px / pattern extent [px]): the metric residual of H; area_log
    (+ area_px / sqrt(predicted area)): |log(measured / predicted blob area)|; cov
    (+ cov_px / sqrt(predicted area)): relative Frobenius error of the blob covariance.
    blur_px: largest blur (sigma [px]) whose isotropic covariance excess is forgiven.
    area_noise: in heavy noise (:meth:`Identifier.set_noise`), area_log grows by area_noise *
    noise sigma / contrast: the plateau level of a blob (its brightest pixel) is then off by a
    few % (saturated disks under read sigma 25, shot gain 2: 7 % low at pelican).
    partial_factor widens the shape limits for partial sets, whose H comes partly from
    predicted pixels. Set from the worst cases over random views (aliased, anti-aliased, noisy; range 4-13 m)
    with a margin of 1.2-1.5; the 1/sqrt(area) terms cover pixel quantization of small blobs.
    """

    metric: float = 0.03
    metric_px: float = 4.0
    area_log: float = 0.04
    area_px: float = 1.0
    cov: float = 0.05
    cov_px: float = 1.2
    partial_factor: float = 1.5
    blur_px: float = 1.0
    area_noise: float = 0.5


@dataclass(frozen=True)
class Verdict:
    """Outcome of checking one assignment: ok; the homography H (board -> undistorted px) of
    the bias-corrected centroids; the corrected undistorted pixels uv (N, 2); the bias
    offsets delta (N, 2) [distorted px] (blob centroid minus disk-centre image); the worst
    normalized residual (<= 1 passes)."""

    ok: bool
    H: Array | None = None  # of the centroids before the last refinement
    uv: Array | None = None
    delta: Array | None = None
    score: float = math.inf


REJECT = Verdict(False)


def _convex_order(p: Array) -> Array | None:
    """Angular order of points about their mean, or None unless strictly convex in that order."""
    d = p - p.mean(axis=0)
    order = np.argsort(np.arctan2(d[:, 1], d[:, 0]))
    q = p[order]
    e1 = np.roll(q, -1, axis=0) - q
    e2 = np.roll(e1, -1, axis=0)
    return order if np.all(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0] > 0) else None


def board_cycle(board_xy: Array) -> Array:
    """Indices of the board points counter-clockwise about their centroid (x, y of W, z up);
    ValueError unless every point is a vertex of the convex hull (the cold start needs it)."""
    order = _convex_order(np.asarray(board_xy, dtype=float))
    if order is None:
        raise ValueError("landmark board: the points must be in convex position (every one a hull vertex)")
    return order


def image_cycle(uv: Array) -> Array | None:
    """Indices of image points by increasing atan2(v, u) about their mean (clockwise on screen,
    image y down), or None unless they are in strictly convex position."""
    return _convex_order(np.asarray(uv, dtype=float))


class Identifier:
    """Checks and searches landmark assignments for one board seen through one lens."""

    def __init__(self, lens: Lens, board: LandmarkBoard, tol: IdTolerances | None = None) -> None:
        self.lens = lens
        self.xy = np.asarray(board.points_W, dtype=float)[:, :2]
        self.radii = np.asarray(board.radii, dtype=float)
        self.n = len(self.xy)
        if self.n != 4:
            raise ValueError(
                f"landmark board: the identifier needs exactly four landmarks (Assumption 23), got {self.n}"
            )
        self.cycle = board_cycle(self.xy)
        self._cycle = np.ascontiguousarray(self.cycle, dtype=np.int64)
        self._shifts = sk.shift_maps(self.xy, self._cycle)
        self._pairs = sk.pair_limits(self.xy, self.radii)
        self.tol = tol or IdTolerances()
        self.imager = DiskImager(lens, self.xy, self.radii)
        self._Kinv = np.linalg.inv(lens.profile.K)
        self._xy1 = np.column_stack([self.xy, np.ones(self.n)])
        self._xy = np.ascontiguousarray(self.xy)
        self._noise = math.nan
        self.set_noise(0.0)

    def set_noise(self, noise_to_contrast: float) -> None:
        """Heavy noise (the pipeline smooths the frame): the area tolerance of the checks that follow
        widens by ``tol.area_noise * noise_to_contrast`` (the ground's noise sigma over the frame's
        contrast, peak - ground); 0 restores it."""
        if noise_to_contrast == self._noise:
            return
        self._noise = noise_to_contrast
        t = self.tol
        area_log = t.area_log + t.area_noise * noise_to_contrast
        self._tol = gk.tolerance_params(t.metric, t.metric_px, area_log, t.area_px, t.cov, t.cov_px, t.blur_px)

    # -- checking one assignment ------------------------------------------------------
    def verify(self, meas: Array, area: Array, cov: Array, delta0: Array | None = None, iterations: int = 6) -> Verdict:
        """Check that blob k (distorted centroid meas[k] (N, 2) [px], area[k] [px^2], cov[k]
        (2, 2) [px^2]) is landmark k, for all N landmarks.

        The centroids are corrected for the perspective/lens bias: undistort(meas - delta),
        starting from ``delta0`` (a previous frame's offsets; None: zero), H from them, the
        offsets again from the disk images under H, up to ``iterations`` times (until they
        change by < 0.005 px); then the side,
        metric and shape checks on the H of the corrected centroids, and a last correction
        with that H's offsets. Tracking passes the last frame's offsets and 0 iterations.

        Four landmarks inside the image: one compiled call
        (:func:`~vision_hover.perception.geometry_kernels.verify_track`); otherwise (a point
        to undistort outside the image or NaN, N != 4) the same steps on numpy / cv2."""
        meas = np.ascontiguousarray(meas, dtype=np.float64)
        area = np.ascontiguousarray(area, dtype=np.float64)
        cov = np.ascontiguousarray(cov, dtype=np.float64)
        delta = np.zeros_like(meas) if delta0 is None else np.ascontiguousarray(delta0, dtype=np.float64)
        im = self.imager
        status, score, H, uv, d = gk.verify_track(
            meas,
            area,
            cov,
            delta,
            iterations,
            im._cxy,
            im._bx,
            im._by,
            self._Kinv,
            self.lens.params,
            self._tol,
            im._inscribed,
        )
        if status == gk.OK:
            return Verdict(True, H, uv, d, score)
        if status == gk.REJECT:
            return REJECT
        if status == gk.REJECT_SCORED:
            return Verdict(False, score=score)
        return self._verify_numpy(meas, area, cov, delta, iterations)

    def _verify_numpy(self, meas: Array, area: Array, cov: Array, delta: Array, iterations: int) -> Verdict:
        """:meth:`verify` step by step (points outside the image go to cv2's undistortion)."""
        lens, t = self.lens, self.tol
        for _ in range(iterations):
            H = homography(self.xy, lens.undistort(meas - delta))
            if not self.in_front(H):
                return REJECT
            pred = self.imager(H)
            step = float(np.abs(pred.centroid - pred.centre - delta).max())
            delta = pred.centroid - pred.centre
            if not all(gk.offset_plausible(d[0], d[1], c) for d, c in zip(delta, cov, strict=True)):
                return REJECT
            if step < 0.005:
                break
        uv = lens.undistort(meas - delta)
        H = homography(self.xy, uv)
        residual, above = self.metric_residual(H)
        if not above or not self.in_front(H):
            return REJECT
        us, vs = uv.T.tolist()
        extent = (max(us) - min(us)) * (max(vs) - min(vs))  # of the pattern [px^2]
        metric_tol = t.metric + t.metric_px / (math.sqrt(max(extent, 1e-9)))
        if residual > metric_tol:
            return Verdict(False, score=residual / metric_tol)
        pred = self.imager(H)
        worst = max(float(self.shape_residuals(pred, area, cov).max()), residual / metric_tol)
        if not worst <= 1.0:  # NaN fails
            return Verdict(False, score=worst)
        delta = pred.centroid - pred.centre
        uv = lens.undistort(meas - delta)  # refined with the offsets of this H
        return Verdict(True, H, uv, delta, worst)

    def shape_residuals(self, pred: DiskImages, area: Array, cov: Array) -> Array:
        """Per landmark, the larger of the area and covariance residuals of measured blobs
        (area (K,), cov (K, 2, 2)) against predicted disk images, in units of their tolerance."""
        # optics and interpolation blur add an isotropic s^2 I to a blob's covariance: the
        # kernel removes the best isotropic excess in [0, blur_px^2] before comparing shapes
        out = np.empty(len(pred.area))
        f8 = np.float64
        gk.shape_residuals(
            np.ascontiguousarray(pred.area, dtype=f8),
            np.ascontiguousarray(pred.cov, dtype=f8),
            np.ascontiguousarray(area, dtype=f8).reshape(-1),
            np.ascontiguousarray(cov, dtype=f8).reshape(-1, 2, 2),
            self._tol,
            out,
        )
        return out

    def check_each(self, meas: Array, area: Array, cov: Array, H_pred: Array, gate_px: float) -> Array:
        """For a partial set: blob k (distorted centroid meas[k], area, cov) against landmark k's
        disk image predicted by H_pred (e.g. of the predicted pixels): (N,) bool, True where
        shape and position (within ``gate_px``) agree. Rows of meas that are NaN get False."""
        pred = self.imager(H_pred)
        ok = np.isfinite(meas).all(axis=1)
        safe_area = np.where(ok, area, 1.0)
        e = self.shape_residuals(pred, safe_area, np.where(ok[:, None, None], cov, pred.cov))
        dist = np.linalg.norm(np.where(ok[:, None], meas, 0.0) - pred.centroid, axis=1)
        return ok & (e <= self.tol.partial_factor) & (dist <= gate_px)

    def metric_residual(self, H: Array) -> tuple[float, bool]:
        """(hypot(|r1|/|r2| - 1, cos(r1, r2)), camera above the board) of H = lambda K [r1 r2 t]."""
        residual, above, _ = gk.metric_check(np.ascontiguousarray(H, dtype=np.float64), self._Kinv, self._xy)
        return residual, above

    def in_front(self, H: Array) -> bool:
        """Every board point maps with one sign of homogeneous scale (all in front of the
        camera) and H is finite and non-degenerate."""
        return gk.metric_check(np.ascontiguousarray(H, dtype=np.float64), self._Kinv, self._xy)[2]

    # -- cold start -----------------------------------------------------------------
    def cold_start(self, blobs: list[Blob], max_candidates: int = 24) -> tuple[Array | None, Verdict]:
        """Search every N-subset of (at most ``max_candidates`` largest) blobs and every cyclic
        shift of their hull order; return (assign, verdict) with assign[i] = index of landmark
        i's blob when exactly one assignment passes, else (None, REJECT). One compiled call
        (:func:`~vision_hover.perception.search_kernels.cold_start_search`); the hypotheses it
        hands back for the slow path are verified here."""
        if len(blobs) < self.n:
            return None, REJECT
        idx = np.array(sorted(np.argsort([-b.area for b in blobs])[:max_candidates].tolist()), dtype=np.int64)
        meas_all, area_all, cov_all = (np.ascontiguousarray(a, dtype=np.float64) for a in blob_arrays(blobs))
        raw = self.lens.undistort(meas_all)
        im = self.imager
        count, assign, H, uv, d, score, pending = sk.cold_start_search(
            raw, meas_all, area_all, cov_all, idx, self._cycle, self._shifts, self._pairs, im._cxy, im._bx, im._by,
            self._Kinv, self.lens.params, self._tol, im._inscribed,
        )  # fmt: skip
        if count > 1:
            return None, REJECT
        passing = [(assign.astype(int), Verdict(True, H, uv, d, score))] if count else []
        zero = np.zeros((self.n, 2))
        for a in pending:
            v = self._verify_numpy(meas_all[a], area_all[a], cov_all[a], zero, sk.COLD_START_ITERATIONS)
            if v.ok:
                passing.append((a.astype(int), v))
                if len(passing) > 1:
                    return None, REJECT
        return passing[0] if len(passing) == 1 else (None, REJECT)

    # -- tracking -------------------------------------------------------------------
    @staticmethod
    def associate(points: Array, predicted: Array, gate_px: float, strict: bool = False) -> Array:
        """Landmark i -> index of the point (M, 2) nearest its prediction (N, 2; NaN rows get
        none) within ``gate_px``, kept only when that point's nearest prediction is also i and
        the second-nearest point is clearly farther (beyond 2 d1 + 1 px; with ``strict``,
        beyond the gate as well). Ambiguous landmarks get -1."""
        n = len(predicted)
        assign = -np.ones(n, dtype=int)
        if len(points) == 0:
            return assign
        d = np.linalg.norm(predicted[:, None, :] - points[None, :, :], axis=2)
        d[~np.isfinite(d)] = np.inf
        nearest_pred = np.argmin(d, axis=0)
        for i in range(n):
            order = np.argsort(d[i])
            j = int(order[0])
            d1 = d[i, j]
            if not np.isfinite(d1) or d1 > gate_px or nearest_pred[j] != i:
                continue
            d2 = d[i, order[1]] if len(order) > 1 else np.inf
            if d2 <= 2 * d1 + 1.0 or (strict and d2 <= gate_px):
                continue
            assign[i] = j
        return assign
