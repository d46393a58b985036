"""What flows into and out of perception."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

Array = np.ndarray


@dataclass(frozen=True)
class CameraFrame:
    """One camera image: time t [s] of exposure, frame index, 8-bit grayscale image (H, W)
    as the sensor delivers it (lens-distorted, noisy)."""

    t: float
    index: int
    image: Array


@dataclass(frozen=True)
class LandmarkObservation:
    """Perception output for one frame.

    uv: (N, 2) undistorted (ideal pinhole) pixel coordinates of landmark i in row i, NaN
    where landmark i is not trusted in this frame; valid: (N,) bool; n_blobs: blobs found;
    n_rejected: blobs rejected (spurious, cut by the border, merged, ambiguous).
    """

    t: float
    uv: Array
    valid: Array
    n_blobs: int = 0
    n_rejected: int = 0

    @property
    def full_set(self) -> bool:
        """All landmarks identified: the observer may use this frame."""
        return bool(np.all(self.valid))
