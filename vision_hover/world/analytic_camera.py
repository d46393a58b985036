"""The analytic camera: landmark disks projected exactly, no PyBullet (for fast sweeps).

Two forms, both from the true camera pose (R_WC: camera C -> world W, p_WC [m]):
- :class:`AnalyticCamera`: skips images altogether and returns the perception output type,
  :class:`~vision_hover.perception.types.LandmarkObservation`: each landmark centre's true
  undistorted pixel plus Gaussian noise (sigma [px]), valid only when the whole disk is in
  front of the camera and inside the image (its lens-distorted boundary at least
  ``margin_px`` from the edges), like the image pipeline's border rule; optional random
  dropouts. Ids are always right: this is the idealized sensor.
- :class:`AnalyticRenderer`: ``render(p_WC, R_WC)`` draws the lens-distorted frame with
  OpenCV (:func:`vision_hover.perception.synthetic.render_board`, exact disk boundaries, area
  coverage per pixel) -- a drop-in for the PyBullet camera inside
  :class:`~vision_hover.world.sensors.CameraSensor` when the perception pipeline should run
  but PyBullet rendering is too slow.
"""

from __future__ import annotations

import numpy as np

from vision_hover.camera.profile import CameraProfile
from vision_hover.perception import synthetic as syn
from vision_hover.perception.types import LandmarkObservation
from vision_hover.world.scene import LandmarkBoard

Array = np.ndarray


class AnalyticCamera:
    """Noisy exact projections of the landmark centres as a LandmarkObservation."""

    def __init__(
        self,
        profile: CameraProfile,
        board: LandmarkBoard,
        rng: np.random.Generator,
        noise_px: float = 0.1,
        margin_px: float = 1.0,
        dropout: float = 0.0,
        boundary_points: int = 32,
    ) -> None:
        if noise_px < 0 or not 0.0 <= dropout <= 1.0:
            raise ValueError("AnalyticCamera: noise_px must be >= 0 and dropout in [0, 1]")
        self.profile, self.board, self.rng = profile, board, rng
        self.noise_px, self.margin_px, self.dropout = float(noise_px), float(margin_px), float(dropout)
        self._X = np.asarray(board.points_W, dtype=float)
        self._rings = np.stack(
            [syn.circle_points_W(x, r, boundary_points) for x, r in zip(self._X, board.radii, strict=True)]
        )

    def visible(self, p_WC: Array, R_WC: Array) -> Array:
        """(N,) bool: disk i entirely in front of the camera and inside the image."""
        prof, m = self.profile, self.margin_px
        n, k = self._rings.shape[:2]
        r_C = syn.to_camera(self._rings.reshape(-1, 3), R_WC, p_WC).reshape(n, k, 3)
        front = (r_C[..., 2] > 1e-3).all(axis=1)
        out = np.zeros(n, bool)
        for i in np.flatnonzero(front):
            uv = prof.project(r_C[i], distort=True)
            out[i] = (
                (uv.min(axis=0) >= m).all()
                and uv[:, 0].max() <= prof.width - 1 - m
                and (uv[:, 1].max() <= prof.height - 1 - m)
            )
        return out

    def observe(self, t: float, p_WC: Array, R_WC: Array) -> LandmarkObservation:
        """The observation at time t [s] from the true pose."""
        valid = self.visible(p_WC, R_WC)
        if self.dropout > 0:
            valid &= self.rng.random(len(valid)) >= self.dropout
        uv = np.full((len(valid), 2), np.nan)
        if valid.any():
            truth = self.profile.project(syn.to_camera(self._X[valid], R_WC, p_WC), distort=False)
            uv[valid] = truth + (self.rng.normal(0.0, self.noise_px, truth.shape) if self.noise_px > 0 else 0.0)
        n = int(valid.sum())
        return LandmarkObservation(t, uv, valid, n_blobs=n, n_rejected=0)


class AnalyticRenderer:
    """``render(p_WC, R_WC)``: the lens-distorted uint8 frame (H, W) drawn with OpenCV from the
    exact disk boundaries (``supersample`` x area coverage; 1: pixel-centre sampling)."""

    def __init__(self, profile: CameraProfile, board: LandmarkBoard, supersample: int = 4) -> None:
        self.profile, self.board, self.supersample = profile, board, int(supersample)

    def render(self, p_WC: Array, R_WC: Array) -> Array:
        return syn.render_board(self.profile, self.board, R_WC, p_WC, supersample=self.supersample)
