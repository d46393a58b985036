"""The landmark perception pipeline: image -> blobs -> sub-pixel centroids -> undistortion
-> landmark ids (-> :class:`~vision_hover.perception.types.LandmarkObservation`).

Per frame: background = median of a strided subsample, threshold = background +
max(min_contrast, threshold_fraction * (peak - background)) (follows exposure changes);
blobs touching the image border, too small, too large or far from elliptic are rejected;
raw centroids are undistorted; landmarks are identified by tracking (gated to the predicted
pixels, then verified) or by the cold-start search (identify.py); the centroids of a full set
are corrected for the perspective and lens bias of the disk images (board_geometry.py):
the blob centroid is not the image of the disk centre (up to several px at 4 m range).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from vision_hover.camera.profile import CameraProfile
from vision_hover.perception.blobs import Blob, background_level, check_image, extract_blobs
from vision_hover.perception.board_geometry import disk_images, homography
from vision_hover.perception.identify import Identifier, IdTolerances, Verdict
from vision_hover.perception.types import CameraFrame, LandmarkObservation
from vision_hover.world.scene import LandmarkBoard

Array = np.ndarray


@dataclass(frozen=True)
class PerceptionConfig:
    """Tuning of the pipeline (pixel quantities are for the profile at hand).

    threshold_fraction, min_contrast: segmentation threshold above background (grey levels);
    min_area_px / max_area_fraction: blob area limits [px^2] / [fraction of the image];
    ellipse_ratio: accepted range of area / (4 pi sqrt(det cov)) (1 for an ellipse), widened
    by (1.5, 2) / area for small, pixel-quantized blobs;
    gate_fraction: tracking gate as a fraction of the image width; track_without_prediction:
    use the previous frame's pixels when no prediction is given; correct_bias: apply the
    perspective/lens bias correction; max_candidates: blobs searched at cold start.
    """

    threshold_fraction: float = 0.25
    min_contrast: float = 25.0
    min_area_px: float = 2.0
    max_area_fraction: float = 0.05
    ellipse_ratio: tuple[float, float] = (0.85, 1.12)
    gate_fraction: float = 0.04
    track_without_prediction: bool = True
    correct_bias: bool = True
    max_candidates: int = 10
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
        self.identifier = Identifier(profile, board, self.config.tolerances)
        n = self.identifier.n
        self._uv = np.full((n, 2), np.nan)  # best estimate of every landmark's pixel at the last frame
        self._delta = np.zeros((n, 2))
        self._area = np.full(n, np.nan)
        self.last_blobs: list[Blob] = []
        self.last_verdict: Verdict | None = None

    def predict(self, R_C1_C0: Array) -> Array:
        """Predicted undistorted pixels (N, 2) of every landmark in the next frame, given the
        camera rotation since the last processed frame (b_C1 = R_C1_C0 b_C0, e.g. from the
        bias-corrected gyros and gimbal encoders): :func:`predict_uv` of the pipeline's own
        estimate, which also holds landmarks not seen in the last frame (NaN before the first
        lock). Pass the result to :meth:`update`."""
        return predict_uv(self.profile, self._uv, R_C1_C0)

    @property
    def n_landmarks(self) -> int:
        return self.identifier.n

    def reset(self) -> None:
        """Forget the track (the next frame starts cold)."""
        self.__init__(self.profile, self.board, self.config)

    def update(self, frame: CameraFrame, predicted_uv: Array | None = None) -> LandmarkObservation:
        """Process one frame; see the class docstring."""
        cfg, prof = self.config, self.profile
        image = check_image(frame.image, (prof.height, prof.width))
        n = self.n_landmarks
        bg = background_level(image)
        peak = float(image.max())
        blobs: list[Blob] = []
        if peak - bg >= cfg.min_contrast:
            thr = bg + max(cfg.min_contrast, cfg.threshold_fraction * (peak - bg))
            max_area = cfg.max_area_fraction * prof.width * prof.height
            blobs = extract_blobs(image, thr, bg, min_area=cfg.min_area_px, max_area=max_area)
        self.last_blobs = blobs
        lo, hi = cfg.ellipse_ratio
        cands = [b for b in blobs if not b.touches_border and lo - 1.5 / b.area <= b.ellipse_ratio <= hi + 2.0 / b.area]
        uv_raw = prof.undistort_pixels(np.array([b.uv for b in cands]).reshape(-1, 2))

        pred = None
        if predicted_uv is not None:
            pred = np.asarray(predicted_uv, dtype=float)
            if pred.shape != (n, 2):
                raise ValueError(f"predicted_uv must have shape ({n}, 2) (one row per landmark), got {pred.shape}")
        if pred is None and cfg.track_without_prediction:
            pred = self._uv
        assign = np.full(n, -1)
        verdict = Verdict(False)
        if pred is not None and np.isfinite(pred).any():
            gate = cfg.gate_fraction * prof.width
            assign = self.identifier.associate(uv_raw, pred, gate)
            if np.all(assign >= 0):
                verdict = self.identifier.verify(cands, uv_raw, assign)
        if not verdict.ok and len(cands) >= n:
            found, v = self.identifier.cold_start(cands, uv_raw, cfg.max_candidates)
            if found is not None:
                assign, verdict = found, v
        self.last_verdict = verdict

        uv = np.full((n, 2), np.nan)
        valid = np.zeros(n, dtype=bool)
        if verdict.ok:
            valid[:] = True
            if cfg.correct_bias:
                uv = verdict.uv
                self._delta = verdict.delta
            else:
                uv = uv_raw[assign]
        elif pred is not None and np.isfinite(pred).any():
            assign = self.identifier.associate(uv_raw, pred, cfg.gate_fraction * prof.width, strict=True)
            valid = self._plausible_partial(cands, assign)
            if valid.any():
                meas = np.array([cands[j].uv for j in assign[valid]])
                corr = self._partial_delta(pred)[valid] if cfg.correct_bias else 0.0
                uv[valid] = prof.undistort_pixels(meas - corr)
        if valid.any():
            self._area[valid] = [cands[j].area for j in assign[valid]]
        if verdict.ok:
            self._uv = verdict.uv.copy()
        elif pred is not None:
            self._uv = np.where(valid[:, None], uv, pred)
        return LandmarkObservation(frame.t, uv, valid, n_blobs=len(blobs), n_rejected=len(blobs) - int(valid.sum()))

    def _partial_delta(self, pred: Array) -> Array:
        """Bias offsets (N, 2) [distorted px] for a partial set: from the disk images under the
        homography of the predicted pixels when every landmark has one, else the last full set's."""
        idf = self.identifier
        if np.isfinite(pred).all():
            H = homography(idf.xy, pred)
            if idf.in_front(H):
                d = disk_images(H, self.profile, idf.xy, idf.radii)
                return d.centroid - d.centre
        return self._delta

    def _plausible_partial(self, cands: list[Blob], assign: Array) -> Array:
        """Accept tracked landmarks of a partial set whose blob area is consistent with the area
        the landmark had when last seen (allowing one common scale change when >= 2 are seen)."""
        ok = (assign >= 0) & np.isfinite(self._area)
        if not ok.any():
            return ok
        ratio = np.ones(len(assign))
        ratio[ok] = [cands[j].area for j in assign[ok]] / self._area[ok]
        log_r = np.log(ratio)
        ref = float(np.median(log_r[ok])) if ok.sum() >= 2 else 0.0
        tol = 0.25 if ok.sum() >= 2 else 0.4
        return ok & (np.abs(log_r - ref) <= tol)
