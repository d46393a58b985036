"""Bright-blob extraction: threshold + findContours + grey-level moments.

Centroids are grey-level weighted moments over each blob's bounding box grown by one
pixel, with weights w = clip((I - background) / (plateau - background), 0, 1): the
area coverage of each pixel for an anti-aliased or interpolated edge, 0/1 for an
aliased one. Coordinates are in the (distorted) image, OpenCV convention: the centre
of the top-left pixel is (0, 0).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from itertools import accumulate

import cv2
import numpy as np

from vision_hover.errors import DataError

Array = np.ndarray


@dataclass(frozen=True)
class Blob:
    """One bright blob in the distorted image.

    u, v: weighted centroid [px]; area: sum of weights [px^2]; cov: (2, 2) second central
    moments / area [px^2]; bbox: (x, y, w, h) of the thresholded contour [px]; level:
    plateau grey level; touches_border: the contour reaches the image (or window) edge;
    rim_dev_px: how far [px] the thresholded outline strays from the blob's own moment
    ellipse (:func:`rim_deviations`; 0 for blobs under 3 px radius): a disk cut by an occluder
    or merged with a neighbour has a flat or bulging stretch of rim; crowded: another blob lies
    within 2 px of its bounding box (its moments are taken over its own dilated outline only).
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
        det = self.mu20 * self.mu02 - self.mu11 * self.mu11
        return self.area / (4.0 * math.pi * math.sqrt(det)) if det > 0 else 0.0

    def elliptic(self, lo: float, hi: float, blur_px: float = 0.0) -> bool:
        """Whether the blob can be a uniform ellipse seen through a blur of sigma up to
        ``blur_px``: the ellipse ratio of cov - s^2 I lies in [lo, hi] for some s in [0, blur_px]
        (blur adds s^2 I to the covariance and keeps the area). Small, pixel-quantized blobs get
        (lo - 1.5 / area, hi + 2 / area)."""
        lo, hi = lo - 1.5 / self.area, hi + 2.0 / self.area
        r_sharp = self.ellipse_ratio  # s = 0: the smallest ratio
        if r_sharp > hi:
            return False
        if r_sharp >= lo:
            return True
        b2 = blur_px * blur_px
        det = (self.mu20 - b2) * (self.mu02 - b2) - self.mu11 * self.mu11
        if self.mu20 <= b2 or self.mu02 <= b2 or det <= 0:
            return True  # a blur this large could explain any small blob: leave it to the shape check
        return self.area / (4.0 * math.pi * math.sqrt(det)) >= lo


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


_LEVELS = np.arange(256)


def background_level(image: Array, samples: int = 600) -> tuple[float, float]:
    """Ground grey level and its noise: (median, 1.4826 * median absolute deviation) of a
    strided subsample of about ``samples`` pixels (the ground covers most of the image), as
    whole grey levels (lower medians: the ceil(n/2)-th smallest value, by np.partition)."""
    h, w = image.shape
    stride = max(1, round(math.sqrt(h * w / samples)))
    sub = image[::stride, ::stride].ravel()
    k = (sub.size - 1) // 2
    med = int(np.partition(sub, k)[k])
    dev = np.abs(sub.astype(np.int16) - med)
    return float(med), 1.4826 * float(np.partition(dev, k)[k])


def _measure(
    sub: Array, bbox: tuple[int, int, int, int], background: float, floor: float, contour: Array | None
) -> tuple:
    """Moments of the blob with contour bbox (x, y, w, h) in ``sub`` (grown by 1 px): centroid
    and covariance weigh (I - background - floor)^+ (the floor keeps background noise out of
    the sums), area = sum (I - background)^+ / (plateau - background) (blur-invariant); only
    the pixels of ``contour`` (dilated by 1 px) when given. Returns (u, v, area,
    (mu20, mu11, mu02), level) in ``sub`` coordinates."""
    sh, sw = sub.shape
    bx, by, bw, bh = bbox
    gx0, gy0 = max(bx - 1, 0), max(by - 1, 0)
    roi = sub[gy0 : min(by + bh + 1, sh), gx0 : min(bx + bw + 1, sw)]
    base = round(background)
    lift = round(floor) if floor >= 0.5 else 0
    above = cv2.LUT(roi, _subtract_lut(base))
    if contour is not None:
        mask = np.zeros(roi.shape, np.uint8)
        cv2.drawContours(mask, [contour], -1, 1, -1, offset=(-gx0, -gy0))
        above = above * cv2.dilate(mask, _KERNEL3)
    wts = above if not lift else cv2.LUT(above, _subtract_lut(lift))
    level = cv2.minMaxLoc(roi)[1]
    m = cv2.moments(wts)
    m00 = m["m00"]
    if m00 <= 0:
        return 0.0, 0.0, 0.0, (1.0, 0.0, 1.0), level
    total = m00 if wts is above else float(cv2.sumElems(above)[0])
    mom = (m["mu20"] / m00, m["mu11"] / m00, m["mu02"] / m00)
    return m["m10"] / m00 + gx0, m["m01"] / m00 + gy0, total / max(level - base, 1.0), mom, level


@lru_cache(maxsize=256)
def _subtract_lut(offset: int) -> Array:
    """Lookup table of the saturated uint8 subtraction I - offset (cv2.LUT is cheaper than cv2.subtract)."""
    return np.clip(_LEVELS - offset, 0, 255).astype(np.uint8)


_KERNEL3 = np.ones((3, 3), np.uint8)
RIM_MIN_RADIUS_PX = 3.0


def rim_deviations(contours: list[Array], shapes: list[tuple]) -> list[float]:
    """Per blob, the largest deviation [px] of outline points (contours[k] (M, 1, 2), same
    coordinates as its centroid; at most 64 of them, evenly spaced) from the blob's moment
    ellipse, about their mean: shapes[k] = (u, v, area, (mu20, mu11, mu02), ...); for each
    point the ellipse radius m = sqrt(d^T cov^-1 d) / 2 (1 on a uniform ellipse's rim),
    deviation = max |m - mean m| * sqrt(area / pi). 0 for blobs under RIM_MIN_RADIUS_PX
    radius (pixel steps dominate there), inf for a degenerate covariance. All blobs in one set
    of numpy calls."""
    out = [0.0] * len(contours)
    rows, pts, params = [], [], []
    for k, (contour, (u, v, area, (a, b, c), *_)) in enumerate(zip(contours, shapes, strict=True)):
        r_eff = math.sqrt(area / math.pi)
        if r_eff < RIM_MIN_RADIUS_PX or len(contour) < 8:
            continue
        det = a * c - b * b
        if det <= 0:
            out[k] = math.inf
            continue
        s = 0.25 / det
        rows.append(k)
        pts.append(contour.reshape(-1, 2)[:: max(1, len(contour) // 64)])
        params.append((u, v, c * s, -2.0 * b * s, a * s, r_eff))
    if not rows:
        return out
    counts = [len(q) for q in pts]
    xy = np.concatenate(pts)
    per_blob = np.array(params)
    u, v, qa, qb, qc, _ = np.repeat(per_blob, counts, axis=0).T  # per outline point
    x, y = xy[:, 0] - u, xy[:, 1] - v
    m = np.sqrt(x * (qa * x + qb * y) + qc * (y * y))
    starts = list(accumulate(counts[:-1], initial=0))
    mean = np.add.reduceat(m, starts) / counts
    hi, lo = np.maximum.reduceat(m, starts), np.minimum.reduceat(m, starts)
    dev = np.maximum(hi - mean, mean - lo) * per_blob[:, 5]
    for k, dev_k in zip(rows, dev.tolist(), strict=True):
        out[k] = dev_k
    return out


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
    image; ``background``, ``floor``: see :func:`_measure`. Blobs with an area below
    ``min_area`` / above ``max_area`` [px^2] are dropped;
    ``touches_border``: the contour reaches the edge of the image or of the window."""
    h, w = image.shape
    x0, y0, x1, y1 = (0, 0, w, h) if window is None else window
    sub = image[y0:y1, x0:x1]
    _, binary = cv2.threshold(sub, threshold, 255, cv2.THRESH_BINARY)
    contours, _ = cv2.findContours(binary, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    sh, sw = sub.shape
    boxes = [cv2.boundingRect(c) for c in contours]
    kept, measured = [], []
    for i, (c, box) in enumerate(zip(contours, boxes, strict=True)):
        bx, by, bw, bh = box
        if bw * bh < min_area or (max_area is not None and bw * bh > 4 * max_area):
            continue
        crowded = _crowded(i, boxes)
        meas = _measure(sub, box, background, floor, c if crowded else None)
        if meas[2] < min_area or (max_area is not None and meas[2] > max_area):
            continue
        kept.append((c, box, crowded))
        measured.append(meas)
    rims = rim_deviations([c for c, _, _ in kept], measured)
    blobs = []
    for (_, (bx, by, bw, bh), crowded), (u, v, area, cov, level), rim in zip(kept, measured, rims, strict=True):
        border = bx == 0 or by == 0 or bx + bw == sw or by + bh == sh
        blobs.append(Blob(u + x0, v + y0, area, *cov, (bx + x0, by + y0, bw, bh), level, border, rim, crowded))
    return blobs


def nearest_blobs(
    image: Array,
    threshold: float,
    background: float,
    windows: list[tuple[int, int, int, int]],
    targets: list[tuple[float, float]],
    gate: float,
    floor: float = 0.0,
) -> list[tuple[Blob | None, int]]:
    """Per window (x0, y0, x1, y1), the blob nearest its target (u, v) [px], measured only if it
    is unambiguous: within ``gate`` px of it, every other blob beyond 2 d + 3 px (by
    bounding-box centre), not touching the window edge. Returns (blob or None, number of
    blobs in the window) per window; the rim deviations of all found blobs in one pass."""
    found = [
        _nearest_in_window(image, threshold, background, w, t, gate, floor)
        for w, t in zip(windows, targets, strict=True)
    ]
    hits = [hit for hit, _ in found if hit is not None]
    rims = iter(rim_deviations([h[0] for h in hits], [h[1] for h in hits]))
    out = []
    for (hit, n), (x0, y0, _, _) in zip(found, windows, strict=True):
        if hit is None:
            out.append((None, n))
            continue
        _, (u, v, area, cov, level), (bx, by, bw, bh), crowded = hit
        blob = Blob(u + x0, v + y0, area, *cov, (bx + x0, by + y0, bw, bh), level, False, next(rims), crowded)
        out.append((blob, n))
    return out


def _nearest_in_window(
    image: Array,
    threshold: float,
    background: float,
    window: tuple[int, int, int, int],
    target: tuple[float, float],
    gate: float,
    floor: float,
) -> tuple[tuple | None, int]:
    """:func:`nearest_blobs` for one window, before the rim check: ((contour, _measure's tuple,
    bbox, crowded) in window coordinates, or None; number of blobs in the window)."""
    x0, y0, x1, y1 = window
    sub = image[y0:y1, x0:x1]
    _, binary = cv2.threshold(sub, threshold, 255, cv2.THRESH_BINARY)
    contours, _ = cv2.findContours(binary, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    if not contours:
        return None, 0
    tu, tv = target[0] - x0, target[1] - y0
    boxes = [cv2.boundingRect(c) for c in contours]
    d = sorted(
        (math.hypot(bx + 0.5 * (bw - 1) - tu, by + 0.5 * (bh - 1) - tv), k) for k, (bx, by, bw, bh) in enumerate(boxes)
    )
    k = d[0][1]
    bx, by, bw, bh = boxes[k]
    sh, sw = sub.shape
    if bx == 0 or by == 0 or bx + bw == sw or by + bh == sh:
        return None, len(boxes)
    crowded = _crowded(k, boxes)
    meas = _measure(sub, boxes[k], background, floor, contours[k] if crowded else None)
    dist = math.hypot(meas[0] - tu, meas[1] - tv)
    if dist > gate or meas[2] <= 0 or (len(d) > 1 and d[1][0] <= 2 * dist + 3.0):
        return None, len(boxes)
    return (contours[k], meas, boxes[k], crowded), len(boxes)


def _crowded(i: int, boxes: list[tuple[int, int, int, int]]) -> bool:
    """Whether box i, grown by 2 px, overlaps another box."""
    x, y, w, h = boxes[i]
    for j, (bx, by, bw, bh) in enumerate(boxes):
        if j != i and bx < x + w + 2 and x - 2 < bx + bw and by < y + h + 2 and y - 2 < by + bh:
            return True
    return False
