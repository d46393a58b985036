"""Compiled (numba) blob labelling and measurement: the per-pixel part of :mod:`blobs`.

One call labels the 8-connected components brighter than a threshold inside a window of
the image and measures the blobs asked for -- grey-level moments over each blob's bounding
box grown by 1 px, plateau level, rim deviation from the moment ellipse, crowding -- so the
tracked path costs one compiled call per frame instead of ~25 small OpenCV/numpy calls per
landmark. Thresholding follows ``cv2.threshold(THRESH_BINARY)`` on uint8 (a pixel is
foreground when it exceeds the floor of the threshold) and the components are those of
``cv2.connectedComponentsWithStats(connectivity=8)``; tests/test_blob_kernels.py checks both
against OpenCV, and the moments against ``cv2.moments``.

Row layout of the measurement arrays (``COLUMNS``): u, v, area, mu20, mu11, mu02 (centroid
[px] in image coordinates, area [px^2], central second moments / weight [px^2]), bx, by,
bw, bh (bounding box of the thresholded component [px]), level (plateau grey level),
border (1: the component reaches the window edge), rim (rim deviation [px]), crowded (1:
another component lies within 2 px of its bounding box), then, for :func:`nearest_in_windows`,
found (1: the window's blob passed the checks), count (components in the window).
"""

from __future__ import annotations

import math

import numba
import numpy as np

COLUMNS = ("u", "v", "area", "mu20", "mu11", "mu02", "bx", "by", "bw", "bh", "level", "border", "rim", "crowded")
N_MEASURED = len(COLUMNS)
RIM_MIN_RADIUS_PX = 3.0  # below this radius pixel steps dominate the rim: deviation 0
_RIM_MIN_POINTS = 8

_jit = numba.njit(cache=True, nogil=True)


@_jit
def grey_levels(image, stride):
    """(lower median m, lower median of |x - m|) of image[::stride, ::stride] -- the
    ceil(n/2)-th smallest value of each, as np.partition gives it -- by histograms of the
    uint8 grey levels."""
    hist = np.zeros(256, np.int64)
    n = 0
    for y in range(0, image.shape[0], stride):
        for x in range(0, image.shape[1], stride):
            hist[image[y, x]] += 1
            n += 1
    k = (n - 1) // 2
    med, seen = 0, hist[0]
    while seen <= k:
        med += 1
        seen += hist[med]
    dev = np.zeros(256, np.int64)
    for v in range(256):
        dev[abs(v - med)] += hist[v]
    mad, seen = 0, dev[0]
    while seen <= k:
        mad += 1
        seen += dev[mad]
    return med, mad


@_jit
def _find(parent, a):
    """Root of run a in the union-find forest (with path halving)."""
    while parent[a] != a:
        parent[a] = parent[parent[a]]
        a = parent[a]
    return a


@_jit
def label_components(image, x0, y0, x1, y1, thr):
    """8-connected components of image[y0:y1, x0:x1] > thr: (labels (h, w) int32, 1-based, 0 =
    background, in raster order of each component's first pixel; boxes (n, 4) int64 of
    (x, y, w, h) in window coordinates; pixel counts (n,)). Run-length labelling: the
    foreground runs of each row, joined to the overlapping (or diagonally touching) runs of
    the row above by union-find."""
    h, w = y1 - y0, x1 - x0
    most = h * ((w + 1) // 2)  # runs in an h x w window
    ry, rs, re = np.empty(most, np.int64), np.empty(most, np.int64), np.empty(most, np.int64)
    parent = np.empty(most, np.int64)
    n_runs, above_start = 0, 0
    for j in range(h):
        row = image[y0 + j, x0:x1]
        row_start = n_runs
        i = 0
        while i < w:
            if row[i] <= thr:
                i += 1
                continue
            s = i
            while i < w and row[i] > thr:
                i += 1
            ry[n_runs], rs[n_runs], re[n_runs], parent[n_runs] = j, s, i - 1, n_runs
            for q in range(above_start, row_start):  # runs of the row above touching [s - 1, i]
                if ry[q] == j - 1 and rs[q] <= i and re[q] >= s - 1:
                    a, b = _find(parent, q), _find(parent, n_runs)
                    if a != b:
                        parent[max(a, b)] = min(a, b)  # the root stays the earliest run
            n_runs += 1
        above_start = row_start
    labels = np.zeros((h, w), np.int32)
    comp = np.zeros(n_runs, np.int64)  # root run -> 1-based component id
    boxes = np.empty((n_runs, 4), np.int64)
    counts = np.zeros(n_runs, np.int64)
    n = 0
    for r in range(n_runs):
        root = _find(parent, r)
        if comp[root] == 0:
            n += 1
            comp[root] = n
            boxes[n - 1, 0], boxes[n - 1, 1], boxes[n - 1, 2], boxes[n - 1, 3] = rs[r], ry[r], re[r], ry[r]
        k = comp[root]
        b = boxes[k - 1]
        b[0], b[2], b[3] = min(b[0], rs[r]), max(b[2], re[r]), ry[r]
        counts[k - 1] += re[r] - rs[r] + 1
        labels[ry[r], rs[r] : re[r] + 1] = k
    for k in range(n):
        boxes[k, 2] = boxes[k, 2] - boxes[k, 0] + 1
        boxes[k, 3] = boxes[k, 3] - boxes[k, 1] + 1
    return labels, boxes[:n].copy(), counts[:n].copy()


@_jit
def _crowded(k, boxes):
    """Whether box k, grown by 2 px, overlaps another box."""
    x, y, w, h = boxes[k, 0], boxes[k, 1], boxes[k, 2], boxes[k, 3]
    for j in range(boxes.shape[0]):
        if j == k:
            continue
        bx, by, bw, bh = boxes[j, 0], boxes[j, 1], boxes[j, 2], boxes[j, 3]
        if bx < x + w + 2 and x - 2 < bx + bw and by < y + h + 2 and y - 2 < by + bh:
            return True
    return False


@_jit
def _near(labels, lab, j, i):
    """Whether pixel (i, j) is within 1 px (8-neighbourhood) of component ``lab``."""
    h, w = labels.shape
    for qy in range(max(j - 1, 0), min(j + 2, h)):
        for qx in range(max(i - 1, 0), min(i + 2, w)):
            if labels[qy, qx] == lab:
                return True
    return False


@_jit
def _measure(image, x0, y0, labels, k, boxes, base, lift, crowded, out):
    """Fill out[:N_MEASURED] for component k (0-based) of ``labels`` (window at x0, y0).

    Weights over the bounding box grown by 1 px (clipped to the window): above = (I - base)^+
    (only pixels within 1 px of the component when crowded), w = (above - lift)^+; centroid
    and covariance weigh w, area = sum(above) / max(level - base, 1) with level the largest
    grey level in the grown box. A blob without weight gets area 0 and covariance I."""
    h, w = labels.shape
    bx, by, bw, bh = boxes[k, 0], boxes[k, 1], boxes[k, 2], boxes[k, 3]
    gx0, gy0 = max(bx - 1, 0), max(by - 1, 0)
    gx1, gy1 = min(bx + bw + 1, w), min(by + bh + 1, h)
    lab = k + 1
    # exact integer sums; per row first, then weighted by the row's y
    s0 = s1x = s1y = s2xx = s2xy = s2yy = total = level = 0
    for j in range(gy0, gy1):
        r0 = r1 = r2 = 0
        for i in range(gx0, gx1):
            g = np.int64(image[y0 + j, x0 + i])
            level = max(level, g)
            a = g - base
            if a <= 0 or (crowded and not _near(labels, lab, j, i)):
                continue
            total += a
            wt = a - lift
            if wt > 0:
                x = i - gx0
                r0 += wt
                r1 += wt * x
                r2 += wt * x * x
        y = j - gy0
        s0 += r0
        s1x += r1
        s2xx += r2
        s1y += y * r0
        s2xy += y * r1
        s2yy += y * y * r0
    out[6], out[7], out[8], out[9] = bx + x0, by + y0, bw, bh
    out[10] = level
    out[11] = 1.0 if (bx == 0 or by == 0 or bx + bw == w or by + bh == h) else 0.0
    out[13] = 1.0 if crowded else 0.0
    if s0 <= 0:
        out[0], out[1], out[2], out[3], out[4], out[5] = 0.0, 0.0, 0.0, 1.0, 0.0, 1.0
        out[12] = 0.0
        return
    m = float(s0)
    cx, cy = s1x / m, s1y / m
    out[0], out[1] = cx + gx0 + x0, cy + gy0 + y0
    out[2] = total / max(level - base, 1.0)
    out[3] = s2xx / m - cx * cx
    out[4] = s2xy / m - cx * cy
    out[5] = s2yy / m - cy * cy
    out[12] = _rim_deviation(labels, lab, gx0, gy0, gx1, gy1, cx, cy, out[2], out[3], out[4], out[5])


@_jit
def _rim_deviation(labels, lab, gx0, gy0, gx1, gy1, cx, cy, area, a, b, c):
    """Largest deviation [px] of the component's rim pixels (those with a 4-neighbour outside it)
    from its moment ellipse, about their mean: m = sqrt(d^T cov^-1 d) / 2 per rim pixel (d from
    the centroid; 1 on a uniform ellipse's rim), deviation = max |m - mean m| * sqrt(area / pi).
    0 under RIM_MIN_RADIUS_PX radius or 8 rim pixels, inf for a degenerate covariance."""
    r_eff = math.sqrt(area / math.pi)
    if r_eff < RIM_MIN_RADIUS_PX:
        return 0.0
    det = a * c - b * b
    h, w = labels.shape
    n, total, hi, lo = 0, 0.0, -1.0, math.inf
    for j in range(gy0, gy1):
        for i in range(gx0, gx1):
            if labels[j, i] != lab:
                continue
            inside = (
                j > 0 and labels[j - 1, i] == lab and j < h - 1 and labels[j + 1, i] == lab
                and i > 0 and labels[j, i - 1] == lab and i < w - 1 and labels[j, i + 1] == lab
            )  # fmt: skip
            if inside:
                continue
            if det <= 0:
                return math.inf
            x, y = float(i - gx0) - cx, float(j - gy0) - cy
            m = 0.5 * math.sqrt(max((c * x * x - 2.0 * b * x * y + a * y * y) / det, 0.0))
            n += 1
            total += m
            hi, lo = max(hi, m), min(lo, m)
    if n < _RIM_MIN_POINTS:
        return 0.0
    mean = total / n
    return max(hi - mean, mean - lo) * r_eff


@_jit
def blobs_in_window(image, x0, y0, x1, y1, thr, base, lift, min_area, max_area):
    """Every blob of image[y0:y1, x0:x1] > thr whose bounding box holds at least ``min_area``
    pixels (and at most 4 ``max_area``; max_area <= 0: no limit) and whose measured area lies
    in [min_area, max_area]: (M, N_MEASURED) rows, image coordinates."""
    labels, boxes, _ = label_components(image, x0, y0, x1, y1, thr)
    n = boxes.shape[0]
    out = np.empty((n, N_MEASURED))
    m = 0
    for k in range(n):
        box_area = boxes[k, 2] * boxes[k, 3]
        if box_area < min_area or (max_area > 0 and box_area > 4.0 * max_area):
            continue
        _measure(image, x0, y0, labels, k, boxes, base, lift, _crowded(k, boxes), out[m])
        if out[m, 2] < min_area or (max_area > 0 and out[m, 2] > max_area):
            continue
        m += 1
    return out[:m].copy()


@_jit
def nearest_in_windows(image, windows, targets, thr, base, lift, gate):
    """Per window (x0, y0, x1, y1) [px, exclusive end], the blob nearest its target (u, v) [px]
    by bounding-box centre, measured, and accepted (column ``found`` = 1) only if unambiguous:
    not touching the window edge, with weight, its centroid within ``gate`` px of the target and
    every other component's box centre beyond 2 d + 3 px. Returns (n, N_MEASURED + 2) rows;
    column N_MEASURED + 1 is the number of components in the window."""
    n = windows.shape[0]
    out = np.zeros((n, N_MEASURED + 2))
    for r in range(n):
        x0, y0, x1, y1 = windows[r, 0], windows[r, 1], windows[r, 2], windows[r, 3]
        labels, boxes, _ = label_components(image, x0, y0, x1, y1, thr)
        count = boxes.shape[0]
        out[r, N_MEASURED + 1] = count
        if count == 0:
            continue
        tu, tv = targets[r, 0] - x0, targets[r, 1] - y0
        best, d1, d2 = -1, math.inf, math.inf
        for k in range(count):
            d = math.hypot(boxes[k, 0] + 0.5 * (boxes[k, 2] - 1) - tu, boxes[k, 1] + 0.5 * (boxes[k, 3] - 1) - tv)
            if d < d1:
                best, d1, d2 = k, d, d1
            elif d < d2:
                d2 = d
        row = out[r]
        _measure(image, x0, y0, labels, best, boxes, base, lift, _crowded(best, boxes), row)
        if row[11] != 0.0 or row[2] <= 0.0:
            continue
        dist = math.hypot(row[0] - x0 - tu, row[1] - y0 - tv)
        if dist > gate or d2 <= 2.0 * dist + 3.0:
            continue
        row[N_MEASURED] = 1.0
    return out
