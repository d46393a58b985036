"""Bright-blob extraction: threshold + findContours + grey-level moments.

Centroids are grey-level weighted moments over each blob's bounding box grown by one
pixel, with weights w = clip((I - background) / (plateau - background), 0, 1): the
area coverage of each pixel for an anti-aliased or interpolated edge, 0/1 for an
aliased one. Coordinates are in the (distorted) image, OpenCV convention: the centre
of the top-left pixel is (0, 0).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from vision_hover.errors import DataError

Array = np.ndarray


@dataclass(frozen=True)
class Blob:
    """One bright blob in the distorted image.

    u, v: weighted centroid [px]; area: sum of weights [px^2]; cov: (2, 2) second central
    moments / area [px^2]; bbox: (x, y, w, h) of the thresholded contour [px]; level:
    plateau grey level; touches_border: the contour reaches the image (or window) edge.
    """

    u: float
    v: float
    area: float
    cov: Array
    bbox: tuple[int, int, int, int]
    level: float
    touches_border: bool

    @property
    def uv(self) -> Array:
        return np.array([self.u, self.v])

    @property
    def ellipse_ratio(self) -> float:
        """area / (4 pi sqrt(det cov)): 1 for a uniform ellipse, < 1 for other shapes."""
        det = float(np.linalg.det(self.cov))
        return self.area / (4.0 * np.pi * np.sqrt(det)) if det > 0 else 0.0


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


def background_level(image: Array, stride: int = 8) -> float:
    """Ground grey level: median of a strided subsample (the ground covers most of the image)."""
    sub = image[::stride, ::stride]
    return float(np.median(sub))


def extract_blobs(
    image: Array,
    threshold: float,
    background: float,
    *,
    window: tuple[int, int, int, int] | None = None,
    min_area: float = 3.0,
    max_area: float | None = None,
) -> list[Blob]:
    """Blobs brighter than ``threshold`` in ``image`` (uint8, H x W), optionally only inside
    ``window`` = (x0, y0, x1, y1) [px, exclusive end]; returned coordinates are in the full
    image. Contours with fewer than ``min_area`` / more than ``max_area`` pixels are dropped."""
    h, w = image.shape
    x0, y0, x1, y1 = (0, 0, w, h) if window is None else window
    sub = image[y0:y1, x0:x1]
    _, binary = cv2.threshold(sub, threshold, 255, cv2.THRESH_BINARY)
    contours, _ = cv2.findContours(binary, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    sh, sw = sub.shape
    boxes = [cv2.boundingRect(c) for c in contours]
    blobs = []
    for i, (c, (bx, by, bw, bh)) in enumerate(zip(contours, boxes, strict=True)):
        if bw * bh < min_area or (max_area is not None and bw * bh > 4 * max_area):
            continue
        gx0, gy0 = max(bx - 1, 0), max(by - 1, 0)
        gx1, gy1 = min(bx + bw + 1, sw), min(by + bh + 1, sh)
        roi = sub[gy0:gy1, gx0:gx1]
        level = float(roi.max())
        span = max(level - background, 1.0)
        wts = np.clip((roi.astype(np.float32) - np.float32(background)) * np.float32(1.0 / span), 0.0, 1.0)
        if _crowded(i, boxes):
            mask = np.zeros(roi.shape, np.uint8)
            cv2.drawContours(mask, [c], -1, 1, -1, offset=(-gx0, -gy0))
            wts *= cv2.dilate(mask, np.ones((3, 3), np.uint8))
        m = cv2.moments(wts)
        area = m["m00"]
        if area < min_area or (max_area is not None and area > max_area):
            continue
        cu, cv_ = m["m10"] / area, m["m01"] / area
        cov = np.array([[m["mu20"], m["mu11"]], [m["mu11"], m["mu02"]]]) / area
        border = bx == 0 or by == 0 or bx + bw == sw or by + bh == sh
        blobs.append(Blob(cu + gx0 + x0, cv_ + gy0 + y0, area, cov, (bx + x0, by + y0, bw, bh), level, border))
    return blobs


def _crowded(i: int, boxes: list[tuple[int, int, int, int]]) -> bool:
    """Whether box i, grown by 2 px, overlaps another box."""
    x, y, w, h = boxes[i]
    for j, (bx, by, bw, bh) in enumerate(boxes):
        if j != i and bx < x + w + 2 and x - 2 < bx + bw and by < y + h + 2 and y - 2 < by + bh:
            return True
    return False
