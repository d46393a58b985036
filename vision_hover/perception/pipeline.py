"""The landmark perception pipeline: image -> blobs -> sub-pixel centroids -> undistortion
-> landmark ids (-> :class:`~vision_hover.messages.LandmarkObservation`).

Per frame: background = median of a strided subsample, threshold = background +
max(min_contrast, threshold_fraction * (peak - background), threshold_sigmas * noise sigma)
(follows exposure changes; stays above heavy noise).
Fast path (a prediction for every landmark): blobs are extracted only in a window around
each predicted pixel, the nearest unambiguous blob is taken and the full set verified
(identify.py). Otherwise, or when that fails: the whole frame; blobs touching the image
border, too small, too large or far from elliptic are rejected; tracking by gating, then
the cold-start search. The centroids of a full set are corrected for the perspective and
lens bias of the disk images (board_geometry.py): a blob's centroid is not the image of
the disk centre (up to several px at 4 m range).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from vision_hover.camera.profile import CameraProfile
from vision_hover.messages import CameraFrame, LandmarkBoard, LandmarkObservation
from vision_hover.perception import window_kernels as wk
from vision_hover.perception.blob_kernels import N_MEASURED
from vision_hover.perception.blobs import (
    Blob,
    background_level,
    blob_arrays,
    blobs_of_rows,
    check_image,
    extract_blobs,
    kernel_levels,
)
from vision_hover.perception.board_geometry import homography
from vision_hover.perception.identify import REJECT, Identifier, IdTolerances, Verdict
from vision_hover.perception.undistort import lens_for

Array = np.ndarray


@dataclass(frozen=True)
class PerceptionConfig:
    """Tuning of the pipeline (pixel quantities are for the profile at hand).

    denoise_sigma: above this ground noise sigma [grey levels] the frame is smoothed first (3 x 3
    Gaussian, sigma 0.8 px: noise / 2.7, covariance + 0.64 px^2, forgiven as blur) and the area
    tolerance widens (:attr:`IdTolerances.area_noise`);
    threshold_fraction, min_contrast, threshold_sigmas: segmentation threshold above background
    (grey levels): the largest of min_contrast, threshold_fraction * (peak - background) and
    threshold_sigmas * the ground's noise sigma (heavy noise: read sigma 25 put 2 % of the ground
    above the fractional threshold, thousands of noise blobs per pelican frame);
    noise_floor_sigmas: moments weigh (I - ground - k sigma)^+ (sigma: the ground's noise);
    min_area_px / max_area_fraction: blob area limits [px^2] / [fraction of the image];
    ellipse_ratio: accepted range of area / (4 pi sqrt(det cov)) (1 for an ellipse), see
    :meth:`Blob.elliptic` (widened for small blobs and blur); rim_tol_px, rim_tol_fraction:
    largest rim deviation [px] (+ fraction of the radius) from the moment ellipse (Blob.rim_dev_px:
    catches disks cut by an occluder or merged with a neighbour); reject_crowded: drop blobs with
    a neighbour within 2 px;
    gate_fraction: tracking gate as a fraction of the image width; window_fraction: margin of
    the fast path's window around each predicted blob (fraction of the width; a blob not found
    inside falls back to the whole frame); fast_path: use those windows at all (False: always
    the whole frame); track_without_prediction:
    use the previous frame's pixels when no prediction is given; correct_bias: apply the
    perspective/lens bias correction; max_candidates: blobs searched at cold start (the largest;
    24: with 20 lookalike spurious blobs the 10 largest often left a landmark out, 1.3-5 ms a search).
    """

    threshold_fraction: float = 0.25
    threshold_sigmas: float = 4.0
    denoise_sigma: float = 8.0
    noise_floor_sigmas: float = 3.0
    min_contrast: float = 25.0
    min_area_px: float = 2.0
    max_area_fraction: float = 0.05
    ellipse_ratio: tuple[float, float] = (0.85, 1.12)
    rim_tol_px: float = 1.5
    reject_crowded: bool = False
    rim_tol_fraction: float = 0.04
    gate_fraction: float = 0.04
    window_fraction: float = 0.015
    track_without_prediction: bool = True
    fast_path: bool = True
    correct_bias: bool = True
    max_candidates: int = 24
    tolerances: IdTolerances = field(default_factory=IdTolerances)


def predict_uv(profile: CameraProfile, uv_prev: Array, R_C1_C0: Array) -> Array:
    """Undistorted pixels (N, 2) of landmarks seen at uv_prev (N, 2; NaN rows stay NaN) after
    the camera rotated by R_C1_C0 (maps camera-frame-0 coordinates to camera frame 1:
    b_C1 = R_C1_C0 b_C0), ignoring translation (depth-free): u1 ~ K R_C1_C0 K^-1 u0."""
    uv = np.asarray(uv_prev, dtype=float).reshape(-1, 2)
    K = profile.K
    Hr = K @ np.asarray(R_C1_C0, dtype=float) @ np.linalg.inv(K)
    p = np.column_stack([uv, np.ones(len(uv))]) @ Hr.T
    out = p[:, :2] / p[:, 2:3]
    out[p[:, 2] <= 0] = np.nan  # rotated behind the camera
    return out


class LandmarkPerception:
    """Landmark perception for one camera profile and landmark board.

    ``update(frame, predicted_uv)`` returns the undistorted pixels of each landmark (row i =
    landmark i of the board), NaN where not trusted. ``predicted_uv`` (N, 2) are undistorted
    pixels predicted for this frame: best :meth:`predict` (the camera rotation since the last
    processed frame applied to the pipeline's estimate of every landmark, seen or not), or
    :func:`predict_uv` of the last observation; None: the previous pixels, or a cold start.
    """

    def __init__(self, profile: CameraProfile, board: LandmarkBoard, config: PerceptionConfig | None = None):
        self.profile = profile
        self.board = board
        self.config = config or PerceptionConfig()
        self.lens = lens_for(profile)
        self.identifier = Identifier(self.lens, board, self.config.tolerances)
        self._K = np.ascontiguousarray(profile.K, dtype=float)
        self._Kinv = np.linalg.inv(self._K)
        cfg = self.config
        lo, hi = cfg.ellipse_ratio
        tol = (lo, hi, cfg.tolerances.blur_px, cfg.rim_tol_px, cfg.rim_tol_fraction, float(cfg.reject_crowded))
        self._shape_params = np.array(tol, dtype=float)  # window_kernels.SHAPE_COLUMNS
        self._last_blobs: list[Blob] | None = None  # None: not built yet from _last_rows
        self.reset()

    def reset(self) -> None:
        """Forget the track (the next frame starts cold)."""
        n = self.identifier.n
        self._uv = np.full((n, 2), np.nan)  # best estimate of every landmark's pixel at the last frame
        self._delta = np.zeros((n, 2))  # bias offsets of the last full set [distorted px]
        self._area = np.full(n, np.nan)  # blob area when last seen [px^2]
        self.last_blobs = []
        self.last_verdict: Verdict = REJECT
        self.last_path = ""
        self._floor = 0.0
        self._H: Array | None = None  # board -> undistorted px homography estimate at the last frame
        self._H_next: Array | None = None  # its rotation-only prediction, made by predict()
        self._pred_token: Array | None = None  # the array predict() returned
        self._H_pred: Array | None = None  # the homography predicted for the current frame

    def load_kernels(self) -> None:
        """Call once each compiled kernel that Python calls directly, with the argument types the
        pipeline passes: the 4-point homography of a prediction and the metric/side check
        (:meth:`Identifier.in_front`, :meth:`Identifier.metric_residual`). Numba compiles or loads
        a kernel on its first call; a warm-up calls this so that no timed frame pays for it (the
        blob, window, search and verification kernels are loaded by running frames)."""
        idf = self.identifier
        H = homography(idf.xy, np.ascontiguousarray(idf.xy * 100.0 + self.profile.K[:2, 2]))
        idf.in_front(H)
        idf.metric_residual(H)

    def predict(self, R_C1_C0: Array) -> Array:
        """Predicted undistorted pixels (N, 2) of every landmark in the next frame, given the
        camera rotation since the last processed frame (b_C1 = R_C1_C0 b_C0, e.g. from the
        bias-corrected gyros and gimbal encoders): :func:`predict_uv` of the pipeline's own
        estimate, which also holds landmarks not seen in the last frame (NaN before the first
        lock). Pass the result to :meth:`update`."""
        pred = np.empty_like(self._uv)
        H = wk.NO_H if self._H is None else np.ascontiguousarray(self._H, dtype=float)
        H_next = np.empty((3, 3))
        R = np.ascontiguousarray(R_C1_C0, dtype=float)
        wk.rotation_prediction(self._K, R, self._Kinv, self._uv, H, pred, H_next)  # Hr = K R K^-1; Hr H
        if self._H is not None:
            self._H_next = H_next
        self._pred_token = pred
        return pred

    @property
    def n_landmarks(self) -> int:
        return self.identifier.n

    def update(self, frame: CameraFrame, predicted_uv: Array | None = None) -> LandmarkObservation:
        """Process one frame; see the class docstring."""
        cfg, prof = self.config, self.profile
        image = check_image(frame.image, (prof.height, prof.width))
        n = self.n_landmarks
        pred = None
        if predicted_uv is not None:
            pred = np.asarray(predicted_uv, dtype=float)
            if pred.shape != (n, 2):
                raise ValueError(f"predicted_uv must have shape ({n}, 2) (one row per landmark), got {pred.shape}")
        elif cfg.track_without_prediction and np.isfinite(self._uv).any():
            pred = self._uv
        self._H_pred = self._predicted_homography(predicted_uv, pred)
        ground, sigma = background_level(image)
        noise = sigma if sigma > cfg.denoise_sigma else 0.0
        if noise:
            image = cv2.GaussianBlur(image, (3, 3), 0)
            ground, sigma = background_level(image)
        self._floor = cfg.noise_floor_sigmas * sigma
        peak = float(image.max())
        if peak - ground < cfg.min_contrast:
            self.last_blobs, self.last_path = [], "no contrast"
            return self._finish(frame, pred, REJECT, np.full((n, 2), np.nan), np.full(n, np.nan), np.zeros(n, bool), 0)
        self.identifier.set_noise(noise / (peak - ground))
        thr = ground + max(cfg.min_contrast, cfg.threshold_fraction * (peak - ground), cfg.threshold_sigmas * sigma)
        if cfg.fast_path and pred is not None and np.isfinite(pred).all() and np.isfinite(self._area).all():
            fast = self._windowed(frame, image, thr, ground, pred)
            if fast is not None:
                return fast
        return self._full_frame(frame, image, thr, ground, pred)

    # -- the fast path ------------------------------------------------------------
    def _windowed(
        self, frame: CameraFrame, image: Array, thr: float, bg: float, pred: Array
    ) -> LandmarkObservation | None:
        """Blobs in one window per landmark around its predicted (distorted) pixel; the full set
        verified with the last frame's bias offsets. None: fall back to the whole frame."""
        cfg, prof = self.config, self.profile
        thr_i, base, lift = kernel_levels(thr, bg, self._floor)
        status, rows, meas, area, cov = wk.window_stage(
            image,
            np.ascontiguousarray(pred),
            self._area,
            self.lens.params,
            max(cfg.window_fraction * prof.width, 4.0),
            cfg.gate_fraction * prof.width,
            thr_i,
            base,
            lift,
            float(cfg.min_area_px),
            self._shape_params,
        )
        if status != wk.OK:
            return None  # a window off the image; a blob missing, ambiguous, cut, not elliptic; taken twice
        verdict = self.identifier.verify(meas, area, cov, self._delta, iterations=0)
        if not verdict.ok:
            return None
        self._last_blobs, self._last_rows, self.last_path = None, rows, "windows"
        n = len(area)
        return self._finish(frame, pred, verdict, meas, area, np.ones(n, bool), int(rows[:, N_MEASURED + 1].sum()))

    @property
    def last_blobs(self) -> list[Blob]:
        """The blobs of the last frame (diagnostic): every blob of the whole frame, or the one
        taken in each window of the fast path (built on first access)."""
        if self._last_blobs is None:
            self._last_blobs = blobs_of_rows(self._last_rows)
        return self._last_blobs

    @last_blobs.setter
    def last_blobs(self, blobs: list[Blob]) -> None:
        self._last_blobs = blobs

    # -- the whole frame ------------------------------------------------------------
    def _full_frame(
        self, frame: CameraFrame, image: Array, thr: float, bg: float, pred: Array | None
    ) -> LandmarkObservation:
        """Every blob of the frame: gating to the prediction and verification, else the cold-start
        search, else a partial set of individually checked tracked landmarks."""
        cfg, prof = self.config, self.profile
        n = self.n_landmarks
        max_area = cfg.max_area_fraction * prof.width * prof.height
        blobs = extract_blobs(image, thr, bg, min_area=cfg.min_area_px, max_area=max_area, floor=self._floor)
        self.last_blobs = blobs
        cands = [b for b in blobs if not b.touches_border and self._shape_ok(b)]
        meas = np.array([b.uv for b in cands]).reshape(-1, 2)
        uv_raw = self.lens.undistort(meas)
        verdict, assign = REJECT, np.full(n, -1)
        track = pred if pred is not None and np.isfinite(pred).any() else None  # the prediction to gate to
        gate = cfg.gate_fraction * prof.width
        self.last_path = "full frame"
        if track is not None:
            assign = self.identifier.associate(uv_raw, track, gate)
            if np.all(assign >= 0):
                verdict = self._verify(cands, assign)
        if not verdict.ok and len(cands) >= n:
            found, v = self.identifier.cold_start(cands, cfg.max_candidates)
            if found is not None:
                assign, verdict = found, v
                self.last_path = "cold start"
        if verdict.ok:
            meas, area, _ = blob_arrays([cands[j] for j in assign])
            return self._finish(frame, pred, verdict, meas, area, np.ones(n, bool), len(blobs))
        valid = np.zeros(n, bool)
        meas, area = np.full((n, 2), np.nan), np.full(n, np.nan)
        if track is not None:
            assign = self.identifier.associate(uv_raw, track, gate, strict=True)
            valid = self._plausible_partial(cands, assign, track, gate)
            if valid.any():
                meas[valid], area[valid] = blob_arrays([cands[j] for j in assign[valid]])[:2]
            self.last_path = "partial"
        return self._finish(frame, pred, REJECT, meas, area, valid, len(blobs))

    def _shape_ok(self, b: Blob) -> bool:
        """A candidate blob must stand clear of other blobs (not crowded: a bright neighbour
        within 2 px spills light into its moments), be elliptic (:meth:`Blob.elliptic`) and
        have a smooth rim (outline within rim_tol_px + rim_tol_fraction * radius of its moment
        ellipse)."""
        return wk.shape_ok(b.area, b.mu20, b.mu11, b.mu02, b.rim_dev_px, b.crowded, self._shape_params)

    def _verify(self, cands: list[Blob], assign: Array) -> Verdict:
        return self.identifier.verify(*blob_arrays([cands[j] for j in assign]))

    def _finish(
        self,
        frame: CameraFrame,
        pred: Array | None,
        verdict: Verdict,
        meas: Array,
        area: Array,
        valid: Array,
        n_blobs: int,
    ) -> LandmarkObservation:
        """Build the observation and update the track state; meas (N, 2) [px] and area (N,)
        [px^2]: the blobs taken for the valid rows (distorted centroids)."""
        cfg = self.config
        n = self.n_landmarks
        self.last_verdict = verdict
        if verdict.ok:
            assert verdict.uv is not None and verdict.delta is not None  # an accepted verdict carries both
            if cfg.correct_bias:
                uv = verdict.uv
                self._delta = verdict.delta
            else:
                uv = self.lens.undistort(meas)
            self._uv = verdict.uv.copy()
            self._H = verdict.H
            return self._observed(frame, uv, valid, area, n_blobs)
        uv = np.full((n, 2), np.nan)
        if valid.any():
            assert pred is not None  # a partial set is taken only while tracking (_full_frame)
            meas = meas[valid]
            self._H = self._H_pred
            corr = self._partial_delta(pred, meas, valid)[valid] if cfg.correct_bias else 0.0
            uv[valid] = self.lens.undistort(meas - corr)
            est = pred if self._H is None else self._pixels_of(self._H)
            self._uv = np.where(valid[:, None], uv, est)
        elif pred is not None:
            self._H = self._H_pred
            self._uv = pred.copy() if self._H is None else self._pixels_of(self._H)
        return self._observed(frame, uv, valid, area, n_blobs)

    def _observed(self, frame: CameraFrame, uv: Array, valid: Array, area: Array, n_blobs: int) -> LandmarkObservation:
        """The observation of a frame; remembers the areas of the blobs taken (valid rows)."""
        n_valid = int(valid.sum())
        if n_valid:
            self._area[valid] = area[valid]
        return LandmarkObservation(frame.t, uv, valid.copy(), n_blobs=n_blobs, n_rejected=n_blobs - n_valid)

    def _predicted_homography(self, predicted_uv: Array | None, pred: Array | None) -> Array | None:
        """H expected for this frame: predict()'s rotation of the last H, else that of the
        given prediction (when every landmark has one), else the last H (zero motion)."""
        if predicted_uv is not None and predicted_uv is self._pred_token and self._H_next is not None:
            return self._H_next
        if pred is not None and np.isfinite(pred).all():
            H = homography(self.identifier.xy, pred)
            return H if self.identifier.in_front(H) else None
        return self._H if predicted_uv is None else None

    def _pixels_of(self, H: Array) -> Array:
        """Undistorted pixels (N, 2) of the landmarks under H (NaN behind the camera)."""
        q = self.identifier._xy1 @ H.T
        with np.errstate(divide="ignore", invalid="ignore"):
            uv = q[:, :2] / q[:, 2:3]
        w = self.identifier._xy1 @ np.linalg.solve(self.profile.K, H)[2]
        uv[w * np.sign(w.sum()) <= 0] = np.nan
        return uv

    def _partial_delta(self, pred: Array | None, meas: Array, valid: Array) -> Array:
        """Bias offsets (N, 2) [distorted px] for a partial set: from the disk images under the
        predicted homography shifted by the mean offset of the measured blobs from their
        predictions (a rotation-only prediction keeps the plane's orientation right but drifts
        with translation); it becomes the track's H. Without a prediction: the last full set's."""
        idf = self.identifier
        if self._H_pred is not None:
            at = self._pixels_of(self._H_pred)
            shift = np.nanmean(self.lens.undistort(meas - self._delta[valid]) - at[valid], axis=0)
            if np.isfinite(shift).all():
                H = np.array([[1.0, 0.0, shift[0]], [0.0, 1.0, shift[1]], [0.0, 0.0, 1.0]]) @ self._H_pred
                if idf.in_front(H):
                    self._H = H
                    d = idf.imager(H)
                    return d.centroid - d.centre
        return self._delta

    def _plausible_partial(self, cands: list[Blob], assign: Array, pred: Array, gate: float) -> Array:
        """Which tracked landmarks of a partial set to trust: each blob must match the disk image
        predicted by a homography in area, shape and position: first the one predicted for
        this frame, then that of the measured pixels of the blobs trusted so far (predicted
        for the others); without a predicted homography, its area must match the area it had
        when last seen."""
        n = len(assign)
        ok = assign >= 0
        if not ok.any():
            return ok
        idf = self.identifier
        if self._H_pred is not None:
            at = self._pixels_of(self._H_pred)
            meas, area, cov = blob_arrays([cands[j] for j in assign[ok]])
            full_meas = np.full((n, 2), np.nan)
            full_area, full_cov = np.ones(n), np.tile(np.eye(2), (n, 1, 1))
            full_meas[ok], full_area[ok], full_cov[ok] = meas, area, cov
            # pass 1: H of the predicted pixels; pass 2: H of the measured (bias-corrected)
            # pixels of the blobs pass 1 trusted and the predicted ones of the others
            trusted = np.zeros(n, bool)
            H = self._H_pred
            for _ in range(2):
                if trusted.any():
                    best = at.copy()
                    best[trusted] = self.lens.undistort(full_meas[trusted] - self._delta[trusted])
                    if not np.isfinite(best).all():
                        break
                    H = homography(idf.xy, best)
                    if not idf.in_front(H):
                        return np.zeros(n, bool)
                trusted = idf.check_each(full_meas, full_area, full_cov, H, gate)
            return trusted
        ok &= np.isfinite(self._area)
        ratio = np.ones(n)
        ratio[ok] = [cands[j].area for j in assign[ok]] / self._area[ok]
        return ok & (np.abs(np.log(ratio)) <= 0.15)
