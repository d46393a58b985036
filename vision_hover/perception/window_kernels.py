"""Compiled (numba) window stage of the perception fast path (:meth:`LandmarkPerception._windowed`).

One call per frame: the window of each landmark around its predicted pixel (distorted by the
lens model), the nearest unambiguous blob in each (:func:`blob_kernels.nearest_in_windows`),
the blob checks -- area, elliptic (:func:`elliptic`), smooth rim and not crowded
(:func:`shape_ok`) -- and no blob taken twice; it returns the chosen blobs' arrays ready for
:meth:`Identifier.verify`. The shape rules live here only: :meth:`Blob.elliptic` and
:meth:`LandmarkPerception._shape_ok` call these kernels.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from vision_hover.perception.blob_kernels import N_MEASURED, nearest_in_windows
from vision_hover.perception.geometry_kernels import _distort_xy

_jit = numba.njit(cache=True, nogil=True)

# status of :func:`window_stage`
OK = 0
NO_WINDOW = 1  # a window under 3 px wide or high
NO_BLOB = 2  # missing, ambiguous, too small or badly shaped blob
DUPLICATE = 3  # one blob taken for two landmarks

NO_H = np.empty((0, 0))
"""The ``H`` of :func:`rotation_prediction` when there is no homography yet (2-D, like a real one)."""

SHAPE_COLUMNS = ("lo", "hi", "blur_px", "rim_tol_px", "rim_tol_fraction", "reject_crowded")
"""The ``shape`` array of :func:`shape_ok` (reject_crowded: 1.0 or 0.0)."""


@_jit
def ellipse_ratio(area, mu20, mu11, mu02):
    """area / (4 pi sqrt(det cov)): 1 for a uniform ellipse, < 1 for other shapes (0: degenerate)."""
    det = mu20 * mu02 - mu11 * mu11
    return area / (4.0 * math.pi * math.sqrt(det)) if det > 0 else 0.0


@_jit
def elliptic(area, mu20, mu11, mu02, lo, hi, blur_px):
    """Whether the blob can be a uniform ellipse seen through a blur of sigma up to ``blur_px``:
    the ellipse ratio of cov - s^2 I lies in [lo, hi] for some s in [0, blur_px] (blur adds s^2 I
    to the covariance and keeps the area). Small, pixel-quantized blobs get (lo - 1.5 / area,
    hi + 2 / area)."""
    lo, hi = lo - 1.5 / area, hi + 2.0 / area
    r_sharp = ellipse_ratio(area, mu20, mu11, mu02)  # s = 0: the smallest ratio
    if r_sharp > hi:
        return False
    if r_sharp >= lo:
        return True
    b2 = blur_px * blur_px
    det = (mu20 - b2) * (mu02 - b2) - mu11 * mu11
    if mu20 <= b2 or mu02 <= b2 or det <= 0:
        return True  # a blur this large could explain any small blob: leave it to the shape check
    return area / (4.0 * math.pi * math.sqrt(det)) >= lo


@_jit
def shape_ok(area, mu20, mu11, mu02, rim, crowded, shape):
    """Not crowded (when rejected), :func:`elliptic` and a smooth rim: rim deviation within
    rim_tol_px + rim_tol_fraction * radius; shape: (lo, hi, blur_px, rim_tol_px, rim_tol_fraction,
    reject_crowded) (:data:`SHAPE_COLUMNS`)."""
    if (crowded and shape[5] > 0) or not elliptic(area, mu20, mu11, mu02, shape[0], shape[1], shape[2]):
        return False
    return rim <= shape[3] + shape[4] * math.sqrt(area / math.pi)


@_jit
def window_stage(image, pred, last_area, lp, margin, gate, thr, base, lift, min_area, shape):
    """The fast path's windows, search and blob checks for predicted undistorted pixels pred
    (N, 2) and the blob areas when last seen (N,); lp: the lens array; shape: of :func:`shape_ok`.

    Window of landmark i: its distorted prediction (du, dv) +- half, half = margin + 1.2
    sqrt(area / pi), [int(d - half), int(d + half) + 2) clipped to the image. Returns (status,
    rows (N, N_MEASURED + 2) of :func:`nearest_in_windows`, meas (N, 2), area (N,), cov
    (N, 2, 2)); status OK when every landmark has its own acceptable blob."""
    n = pred.shape[0]
    h, w = image.shape
    k1, k2, p1, p2, k3, fx, fy, cx, cy = lp[0], lp[1], lp[2], lp[3], lp[4], lp[5], lp[6], lp[7], lp[8]
    windows = np.empty((n, 4), np.int64)
    targets = np.empty((n, 2))
    meas, area, cov = np.empty((n, 2)), np.empty(n), np.empty((n, 2, 2))
    for i in range(n):
        xd, yd = _distort_xy((pred[i, 0] - cx) / fx, (pred[i, 1] - cy) / fy, k1, k2, p1, p2, k3)
        du, dv = xd * fx + cx, yd * fy + cy
        half = margin + 1.2 * math.sqrt(last_area[i] / math.pi)
        x0, y0 = max(int(du - half), 0), max(int(dv - half), 0)
        x1, y1 = min(int(du + half) + 2, w), min(int(dv + half) + 2, h)
        if x1 - x0 < 3 or y1 - y0 < 3:
            return NO_WINDOW, np.zeros((0, N_MEASURED + 2)), meas, area, cov
        windows[i, 0], windows[i, 1], windows[i, 2], windows[i, 3] = x0, y0, x1, y1
        targets[i, 0], targets[i, 1] = du, dv
    rows = nearest_in_windows(image, windows, targets, thr, base, lift, gate)
    for i in range(n):
        r = rows[i]
        if r[N_MEASURED] == 0.0 or r[2] < min_area:
            return NO_BLOB, rows, meas, area, cov
        if not shape_ok(r[2], r[3], r[4], r[5], r[12], r[13] > 0, shape):
            return NO_BLOB, rows, meas, area, cov
        meas[i, 0], meas[i, 1], area[i] = r[0], r[1], r[2]
        cov[i, 0, 0], cov[i, 0, 1], cov[i, 1, 0], cov[i, 1, 1] = r[3], r[4], r[4], r[5]
    for i in range(n):
        for j in range(i):
            if meas[i, 0] == meas[j, 0] and meas[i, 1] == meas[j, 1]:
                return DUPLICATE, rows, meas, area, cov
    return OK, rows, meas, area, cov


@_jit
def rotation_prediction(K, R, Kinv, uv, H, pred, H_next):
    """Image motion of a pure camera rotation R (b_C1 = R b_C0): Hr = K R K^-1; pred (N, 2) the
    undistorted pixels uv (N, 2) mapped by Hr (NaN behind the camera), H_next = Hr H (3, 3)
    when H is given: H is always 2-D (numba types the indexing ``H[i, j]`` even where the branch
    is not taken, so a 1-D "none" does not compile) -- (3, 3), or (0, 0) for no homography
    (:data:`NO_H`), which leaves H_next untouched."""
    KR = np.empty((3, 3))
    Hr = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            KR[i, j] = K[i, 0] * R[0, j] + K[i, 1] * R[1, j] + K[i, 2] * R[2, j]
    for i in range(3):
        for j in range(3):
            Hr[i, j] = KR[i, 0] * Kinv[0, j] + KR[i, 1] * Kinv[1, j] + KR[i, 2] * Kinv[2, j]
    for r in range(uv.shape[0]):
        u, v = uv[r, 0], uv[r, 1]
        x = u * Hr[0, 0] + v * Hr[0, 1] + Hr[0, 2]
        y = u * Hr[1, 0] + v * Hr[1, 1] + Hr[1, 2]
        z = u * Hr[2, 0] + v * Hr[2, 1] + Hr[2, 2]
        if z <= 0:
            pred[r, 0], pred[r, 1] = np.nan, np.nan  # rotated behind the camera
        else:
            pred[r, 0], pred[r, 1] = x / z, y / z
    if H.shape[0] == 3 and H.shape[1] == 3:
        for i in range(3):
            for j in range(3):
                H_next[i, j] = Hr[i, 0] * H[0, j] + Hr[i, 1] * H[1, j] + Hr[i, 2] * H[2, j]
