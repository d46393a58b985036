"""Bright-blob extraction: threshold, 8-connected components, grey-level moments.

Centroids are grey-level weighted moments over each blob's bounding box grown by one
pixel, with weights w = clip((I - background) / (plateau - background), 0, 1): the
area coverage of each pixel for an anti-aliased or interpolated edge, 0/1 for an
aliased one. Coordinates are in the (distorted) image, OpenCV convention: the centre
of the top-left pixel is (0, 0). The per-pixel work is compiled (:mod:`blob_kernels`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vision_hover.errors import DataError
from vision_hover.perception import blob_kernels as bk
from vision_hover.perception import window_kernels as wk
from vision_hover.perception.blob_kernels import N_MEASURED, blobs_in_window

Array = np.ndarray


@dataclass(frozen=True)
class Blob:
    """One bright blob in the distorted image.

    u, v: weighted centroid [px]; area: sum of weights [px^2]; cov: (2, 2) second central
    moments / area [px^2]; bbox: (x, y, w, h) of the thresholded contour [px]; level:
    plateau grey level; touches_border: the contour reaches the image (or window) edge;
    rim_dev_px: how far [px] the thresholded outline strays from the blob's own moment
    ellipse (``blob_kernels._rim_deviation``; 0 for blobs under 3 px radius): a disk cut by an
    occluder or merged with a neighbour has a flat or bulging stretch of rim, a hole adds an
    inner rim; crowded: another blob lies within 2 px of its bounding box (its moments are then
    taken over its own pixels dilated by 1 px only).
    """

    u: float
    v: float
    area: float
    mu20: float
    mu11: float
    mu02: float
    bbox: tuple[int, int, int, int]
    level: float
    touches_border: bool
    rim_dev_px: float = 0.0
    crowded: bool = False

    @property
    def uv(self) -> Array:
        return np.array([self.u, self.v])

    @property
    def cov(self) -> Array:
        """(2, 2) covariance [px^2]: second central moments / area."""
        return np.array([[self.mu20, self.mu11], [self.mu11, self.mu02]])

    @property
    def ellipse_ratio(self) -> float:
        """area / (4 pi sqrt(det cov)): 1 for a uniform ellipse, < 1 for other shapes."""
        return wk.ellipse_ratio(self.area, self.mu20, self.mu11, self.mu02)

    def elliptic(self, lo: float, hi: float, blur_px: float = 0.0) -> bool:
        """Whether the blob can be a uniform ellipse seen through a blur of sigma up to
        ``blur_px`` (:func:`~vision_hover.perception.window_kernels.elliptic`: the ellipse ratio
        of cov - s^2 I in [lo, hi] for some s in [0, blur_px], widened for small blobs)."""
        return wk.elliptic(self.area, self.mu20, self.mu11, self.mu02, float(lo), float(hi), float(blur_px))


def blob_arrays(blobs: list[Blob]) -> tuple[Array, Array, Array]:
    """Centroids (M, 2) [px], areas (M,) [px^2] and covariances (M, 2, 2) [px^2] of blobs."""
    a = np.array([(b.u, b.v, b.area, b.mu20, b.mu11, b.mu02) for b in blobs], dtype=float).reshape(-1, 6)
    return a[:, :2], a[:, 2], a[:, _COV_COLUMNS].reshape(-1, 2, 2)


_COV_COLUMNS = np.array([3, 4, 4, 5])  # mu20, mu11, mu11, mu02: the flattened 2x2 covariance


def check_image(image: object, shape: tuple[int, int] | None = None) -> Array:
    """The image as a 2-D uint8 array, or one DataError naming what is wrong and what is allowed."""
    if not isinstance(image, np.ndarray):
        raise DataError(f"camera image must be a numpy array (uint8, H x W), got {type(image).__name__}")
    if image.dtype != np.uint8:
        raise DataError(f"camera image must be uint8 grayscale (H x W), got dtype {image.dtype}")
    if image.ndim != 2:
        raise DataError(
            f"camera image must be 2-D grayscale (H x W), got shape {image.shape} "
            "(convert colour images with cv2.cvtColor(..., cv2.COLOR_RGB2GRAY))"
        )
    if shape is not None and image.shape != shape:
        raise DataError(
            f"camera image must be {shape[1]}x{shape[0]} (W x H) for this profile, got "
            f"{image.shape[1]}x{image.shape[0]}"
        )
    return image


def background_level(image: Array, samples: int = 600) -> tuple[float, float]:
    """Ground grey level and its noise: (median, 1.4826 * median absolute deviation) of a
    strided subsample of about ``samples`` pixels (the ground covers most of the image), as
    whole grey levels (lower medians: the ceil(n/2)-th smallest value; :func:`blob_kernels.grey_levels`)."""
    h, w = image.shape
    stride = max(1, round(math.sqrt(h * w / samples)))
    med, mad = bk.grey_levels(image, stride)
    return float(med), 1.4826 * float(mad)


def kernel_levels(threshold: float, background: float, floor: float) -> tuple[int, int, int]:
    """Whole grey levels for the kernels: foreground above floor(threshold) (as cv2.threshold
    on uint8), the background subtracted, the noise floor lifted (0 under half a level)."""
    return math.floor(threshold), round(background), round(floor) if floor >= 0.5 else 0


def blobs_of_rows(rows: Array) -> list[Blob]:
    """The Blobs of kernel rows (M, >= N_MEASURED)."""
    return [_blob(r) for r in rows.tolist()]


def _blob(row: list[float]) -> Blob:
    """The Blob of one kernel row (a Python list: the rows are converted once per call)."""
    u, v, area, mu20, mu11, mu02, bx, by, bw, bh, level, border, rim, crowded = row[:N_MEASURED]
    return Blob(u, v, area, mu20, mu11, mu02, (int(bx), int(by), int(bw), int(bh)), level, border > 0, rim, crowded > 0)


def extract_blobs(
    image: Array,
    threshold: float,
    background: float,
    *,
    window: tuple[int, int, int, int] | None = None,
    min_area: float = 3.0,
    max_area: float | None = None,
    floor: float = 0.0,
) -> list[Blob]:
    """Blobs brighter than ``threshold`` in ``image`` (uint8, H x W), optionally only inside
    ``window`` = (x0, y0, x1, y1) [px, exclusive end]; returned coordinates are in the full
    image. Weights: (I - background - floor)^+ for the centroid and covariance, (I -
    background)^+ for the area (blur-invariant; see :mod:`blob_kernels`). Blobs with an area
    below ``min_area`` / above ``max_area`` [px^2] are dropped; ``touches_border``: the blob
    reaches the edge of the image or of the window."""
    h, w = image.shape
    x0, y0, x1, y1 = (0, 0, w, h) if window is None else window
    thr, base, lift = kernel_levels(threshold, background, floor)
    rows = blobs_in_window(image, x0, y0, x1, y1, thr, base, lift, float(min_area), float(max_area or 0.0))
    return blobs_of_rows(rows)
