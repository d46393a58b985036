"""Compiled (numba, ``nopython``, ``cache=True``) geometry of the per-frame perception path.

The tracked path checks one landmark assignment per frame (``Identifier.verify`` with
0 iterations): undistort 4 centroids, a homography, the metric / side checks, the predicted
disk images (an M-gon per disk through H and the lens, Green's-theorem moments) and the
shape residuals, then undistort again. In numpy each step is a handful of small-array
calls (~1 us each, ~125 us in all); compiled, the arithmetic is well under 10 us and the
cost is the dispatch (~1-2 us per call), so :func:`verify_track` runs the whole check in
one call. The pieces are also exposed one by one (:func:`undistort_px`,
:func:`homography4`, :func:`disk_images`, :func:`shape_residuals`) for ``Lens``,
``homography`` and ``DiskImager``.

Plain loops over float64 arrays, no fastmath (IEEE results, deterministic). Lens
parameters travel as one array ``lp`` = (k1, k2, p1, p2, k3, fx, fy, cx, cy, width, height,
Newton iterations) (:func:`lens_params`); acceptance limits as ``tol`` = (metric, metric_px, area_log, area_px,
cov, cov_px, blur_px) (:func:`tolerance_params`). The first call of a process loads the
machine code from numba's cache (``__pycache__``); the very first compiles it (seconds).
"""

from __future__ import annotations

import math

import numba
import numpy as np

Array = np.ndarray

_NEWTON_STEP = 1e-13  # normalized coordinates
_LU_EPS = 100.0 * np.finfo(np.float64).eps  # OpenCV's pivot limit for its LU solve (double)
_IN_FRONT_EPS = 1e-12
_DELTA_STEP = 0.005  # [px]: bias offsets converged
_OFFSET_SLACK_PX = 1.0  # added to the blob's major axis in offset_plausible

# verify_track status codes
OK, REJECT, REJECT_SCORED, FALLBACK = 0, 1, 2, 3


def lens_params(
    k1: float,
    k2: float,
    p1: float,
    p2: float,
    k3: float,
    fx: float,
    fy: float,
    cx: float,
    cy: float,
    width: int,
    height: int,
    newton_iterations: int = 30,
) -> Array:
    """The ``lp`` array of the kernels."""
    return np.array([k1, k2, p1, p2, k3, fx, fy, cx, cy, float(width), float(height), float(newton_iterations)])


def tolerance_params(
    metric: float, metric_px: float, area_log: float, area_px: float, cov: float, cov_px: float, blur_px: float
) -> Array:
    """The ``tol`` array of the kernels."""
    return np.array([metric, metric_px, area_log, area_px, cov, cov_px, blur_px])


# -- lens ---------------------------------------------------------------------------------
@numba.njit(cache=True, inline="always")
def _distort_xy(x, y, k1, k2, p1, p2, k3):
    """Radial-tangential distortion of normalized (x, y)."""
    r2 = x * x + y * y
    radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
    xy2 = 2.0 * x * y
    return x * radial + p1 * xy2 + p2 * (r2 + 2.0 * x * x), y * radial + p1 * (r2 + 2.0 * y * y) + p2 * xy2


@numba.njit(cache=True)
def undistort_one(u, v, lp):
    """Undistorted pixel of distorted pixel (u, v) inside the image: Newton's method on the
    exact model from the distorted point (<= lp[11] steps, until a step < 1e-13);
    ok False outside the image or for NaN."""
    w, h = lp[9], lp[10]
    if not (0.0 <= u <= w - 1.0 and 0.0 <= v <= h - 1.0):
        return math.nan, math.nan, False
    k1, k2, p1, p2, k3, fx, fy, cx, cy = lp[0], lp[1], lp[2], lp[3], lp[4], lp[5], lp[6], lp[7], lp[8]
    xd, yd = (u - cx) / fx, (v - cy) / fy
    x, y = xd, yd
    for _ in range(int(lp[11])):
        r2 = x * x + y * y
        radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
        dr = k1 + r2 * (2.0 * k2 + 3.0 * k3 * r2)
        fx_ = x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x) - xd
        fy_ = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y - yd
        a = radial + 2.0 * x * x * dr + 2.0 * p1 * y + 6.0 * p2 * x
        b = 2.0 * x * y * dr + 2.0 * p1 * x + 2.0 * p2 * y
        d = radial + 2.0 * y * y * dr + 6.0 * p1 * y + 2.0 * p2 * x
        det = a * d - b * b
        sx, sy = (d * fx_ - b * fy_) / det, (a * fy_ - b * fx_) / det
        x, y = x - sx, y - sy
        if max(abs(sx), abs(sy)) < _NEWTON_STEP:
            break
    return x * fx + cx, y * fy + cy, True


@numba.njit(cache=True)
def undistort_px(uv_d, lp, out):
    """Undistorted pixels of distorted pixels uv_d (M, 2) into out (M, 2); returns the
    (M,) bool mask of points outside the image (or NaN), left NaN in out."""
    n = uv_d.shape[0]
    outside = np.zeros(n, np.bool_)
    for i in range(n):
        u, v, ok = undistort_one(uv_d[i, 0], uv_d[i, 1], lp)
        out[i, 0], out[i, 1] = u, v
        outside[i] = not ok
    return outside


# -- homography ---------------------------------------------------------------------------
@numba.njit(cache=True)
def homography4(src, dst):
    """3x3 H (h33 = 1) mapping 4 points src (4, 2) to dst (4, 2): OpenCV's
    getPerspectiveTransform system (8x8, Gaussian elimination with partial pivoting) in
    float64. A singular system gives H = diag(0, 0, 1) like OpenCV's failed solve."""
    A = np.zeros((8, 9))  # augmented [A | b]
    for i in range(4):
        x, y, u, v = src[i, 0], src[i, 1], dst[i, 0], dst[i, 1]
        A[i, 0] = x
        A[i, 1] = y
        A[i, 2] = 1.0
        A[i, 6] = -x * u
        A[i, 7] = -y * u
        A[i, 8] = u
        A[i + 4, 3] = x
        A[i + 4, 4] = y
        A[i + 4, 5] = 1.0
        A[i + 4, 6] = -x * v
        A[i + 4, 7] = -y * v
        A[i + 4, 8] = v
    H = np.zeros((3, 3))
    for k in range(8):
        p = k
        for r in range(k + 1, 8):
            if abs(A[r, k]) > abs(A[p, k]):
                p = r
        if abs(A[p, k]) < _LU_EPS:
            H[2, 2] = 1.0
            return H
        if p != k:
            for c in range(k, 9):
                A[k, c], A[p, c] = A[p, c], A[k, c]
        inv = 1.0 / A[k, k]
        for r in range(k + 1, 8):
            f = A[r, k] * inv
            if f != 0.0:
                for c in range(k + 1, 9):
                    A[r, c] -= f * A[k, c]
    h = np.empty(8)
    for k in range(7, -1, -1):
        s = A[k, 8]
        for c in range(k + 1, 8):
            s -= A[k, c] * h[c]
        h[k] = s / A[k, k]
    for k in range(8):
        H[k // 3, k % 3] = h[k]
    H[2, 2] = 1.0
    return H


@numba.njit(cache=True, inline="always")
def _kinv_h(Kinv, H):
    """Kinv @ H (3x3)."""
    M = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            M[i, j] = Kinv[i, 0] * H[0, j] + Kinv[i, 1] * H[1, j] + Kinv[i, 2] * H[2, j]
    return M


@numba.njit(cache=True)
def metric_side(M, xy):
    """For M = Kinv H = lambda [r1 r2 t]: (hypot(|r1|/|r2| - 1, cos(r1, r2)), camera above
    the board, every board point xy (N, 2) in front (one sign of homogeneous scale, finite, and
    M non-degenerate: a zero r1 or r2 -- e.g. the failed solve of coincident points -- is no
    view, whose disk images would divide by zero))."""
    a1, a2, a3 = M[0, 0], M[1, 0], M[2, 0]
    b1, b2, b3 = M[0, 1], M[1, 1], M[2, 1]
    t1, t2, t3 = M[0, 2], M[1, 2], M[2, 2]
    front = True
    pos = True
    neg = True
    for k in range(xy.shape[0]):
        w = xy[k, 0] * a3 + xy[k, 1] * b3 + t3
        if not math.isfinite(w):
            front = False
        pos = pos and w > _IN_FRONT_EPS
        neg = neg and w < -_IN_FRONT_EPS
    front = front and (pos or neg)
    n1, n2 = math.sqrt(a1 * a1 + a2 * a2 + a3 * a3), math.sqrt(b1 * b1 + b2 * b2 + b3 * b3)
    if n1 <= 0.0 or n2 <= 0.0:  # degenerate (homography4's failed solve): no camera, nothing in front
        return math.inf, False, False
    cos12 = (a1 * b1 + a2 * b2 + a3 * b3) / (n1 * n2)
    s = 1.0 if t3 > 0 else -1.0
    height = -((a2 * b3 - a3 * b2) * t1 + (a3 * b1 - a1 * b3) * t2 + (a1 * b2 - a2 * b1) * t3) * s
    return math.hypot(n1 / n2 - 1.0, cos12), height > 0.0, front


@numba.njit(cache=True, inline="always")
def _through(G, X, Y, lp):
    """Distorted pixel of board point (X, Y) under G = Kinv H."""
    qz = G[2, 0] * X + G[2, 1] * Y + G[2, 2]
    x = (G[0, 0] * X + G[0, 1] * Y + G[0, 2]) / qz
    y = (G[1, 0] * X + G[1, 1] * Y + G[1, 2]) / qz
    xd, yd = _distort_xy(x, y, lp[0], lp[1], lp[2], lp[3], lp[4])
    return xd * lp[5] + lp[7], yd * lp[6] + lp[8]


@numba.njit(cache=True)
def metric_check(H, Kinv, xy):
    """:func:`metric_side` of Kinv H."""
    return metric_side(_kinv_h(Kinv, H), xy)


# -- disk images --------------------------------------------------------------------------
@numba.njit(cache=True, inline="always")
def _green_sums(pu, pv, step):
    """Green's-theorem edge sums of the polygon through every ``step``-th vertex of (pu, pv):
    (2 A, 6 A c_x, 6 A c_y, 12 A E[x^2], 12 A E[y^2], 24 A E[xy]) with A the signed area."""
    m = pu.shape[0]
    a = sx = sy = sxx = syy = sxy = 0.0
    for j in range(0, m, step):
        x, y = pu[j], pv[j]
        jn = j + step if j + step < m else 0
        x1, y1 = pu[jn], pv[jn]
        c = x * y1 - x1 * y
        a += c
        sx += (x + x1) * c
        sy += (y + y1) * c
        sxx += (x * x + x * x1 + x1 * x1) * c
        syy += (y * y + y * y1 + y1 * y1) * c
        sxy += (x * y1 + 2.0 * x * y + 2.0 * x1 * y1 + x1 * y) * c
    return a, sx, sy, sxx, syy, sxy


@numba.njit(cache=True)
def disk_images(H, Kinv, bx, by, cxy, lp, inscribed, area, centroid, cov, centre):
    """Predicted blob of each disk under H into area (N,), centroid (N, 2), cov (N, 2, 2),
    centre (N, 2): the boundary M-gon bx, by (N, M) [m] and centre cxy (N, 2) mapped through
    Kinv H and the distortion; Green's-theorem moments of the M-gon and of its
    every-other-vertex M/2-gon; centroid (4 c_M - c_{M/2}) / 3; area and covariance of the
    M-gon divided by the inscribed-area factor ``inscribed``."""
    n, m = bx.shape
    G = _kinv_h(Kinv, H)
    pu = np.empty(m)
    pv = np.empty(m)
    for i in range(n):
        for j in range(m):
            pu[j], pv[j] = _through(G, bx[i, j], by[i, j], lp)
        a, sx, sy, sxx, syy, sxy = _green_sums(pu, pv, 1)
        ah, hx, hy, _, _, _ = _green_sums(pu, pv, 2)  # the every-other-vertex M/2-gon
        a *= 0.5
        ah *= 0.5
        ccx, ccy = sx / (6.0 * a), sy / (6.0 * a)
        centroid[i, 0] = (4.0 * ccx - hx / (6.0 * ah)) / 3.0
        centroid[i, 1] = (4.0 * ccy - hy / (6.0 * ah)) / 3.0
        area[i] = abs(a) / inscribed
        vxy = (sxy / (24.0 * a) - ccx * ccy) / inscribed
        cov[i, 0, 0] = (sxx / (12.0 * a) - ccx * ccx) / inscribed
        cov[i, 0, 1] = vxy
        cov[i, 1, 0] = vxy
        cov[i, 1, 1] = (syy / (12.0 * a) - ccy * ccy) / inscribed
        centre[i, 0], centre[i, 1] = _through(G, cxy[i, 0], cxy[i, 1], lp)


@numba.njit(cache=True)
def shape_residuals(p_area, p_cov, area, cov, tol, out):
    """Per disk, max(area, covariance residual) of measured blobs (area (N,), cov (N, 2, 2))
    against predicted ones (p_area, p_cov), in units of their tolerance, into out (N,); the
    covariance first loses the best isotropic excess in [0, blur_px^2]."""
    area_log, area_px, cov_tol, cov_px, blur_px = tol[2], tol[3], tol[4], tol[5], tol[6]
    for i in range(area.shape[0]):
        sq = math.sqrt(p_area[i])
        e_area = abs(math.log(area[i] / p_area[i])) / (area_log + area_px / sq)
        d0 = cov[i, 0, 0] - p_cov[i, 0, 0]
        d1 = cov[i, 0, 1] - p_cov[i, 0, 1]
        d2 = cov[i, 1, 0] - p_cov[i, 1, 0]
        d3 = cov[i, 1, 1] - p_cov[i, 1, 1]
        iso = min(max(0.5 * (d0 + d3), 0.0), blur_px * blur_px)
        d0 -= iso
        d3 -= iso
        e_cov = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2 + d3 * d3) / (p_cov[i, 0, 0] + p_cov[i, 1, 1])
        e_cov /= cov_tol + cov_px / sq
        out[i] = e_area if (e_area >= e_cov or math.isnan(e_area)) else e_cov  # np.maximum: NaN wins


@numba.njit(cache=True, inline="always")
def _nanmax(a, b):
    """max(a, b) with NaN propagating (numpy's max)."""
    if math.isnan(a) or math.isnan(b):
        return math.nan
    return a if a >= b else b


# -- the tracked check --------------------------------------------------------------------
@numba.njit(cache=True)
def offset_plausible(dx, dy, c):
    """Whether a bias offset (dx, dy) [px] (disk-image centroid minus image of the disk centre)
    can belong to the measured blob of covariance c (2, 2) [px^2]: both points lie inside the
    disk's image, which an assignment that passes must match in area and covariance (to a
    few %), so |delta| is at most its major axis, 4 sqrt(lambda_max) for a uniform ellipse
    (+ 1 px). True views stay below 0.06 of it (random views, both profiles); offsets beyond
    it come from homographies of wrong assignments (up to 1e5 axes). False for NaN."""
    a, b, d = c[0, 0], c[0, 1], c[1, 1]
    lam = 0.5 * (a + d) + math.sqrt(0.25 * (a - d) * (a - d) + b * b)
    lim = 4.0 * math.sqrt(max(lam, 0.0)) + _OFFSET_SLACK_PX
    return dx * dx + dy * dy <= lim * lim


@numba.njit(cache=True, inline="always")
def _corrected_homography(meas, delta, q, lp, uv, xy):
    """uv = undistort(meas - delta) (q: scratch) and the homography board -> uv: (True, H), or
    (False, zeros) when a point lies outside the image or is NaN."""
    for k in range(meas.shape[0]):
        q[k, 0] = meas[k, 0] - delta[k, 0]
        q[k, 1] = meas[k, 1] - delta[k, 1]
    if undistort_px(q, lp, uv).any():
        return False, np.zeros((3, 3))
    return True, homography4(xy, uv)


@numba.njit(cache=True)
def verify_track(meas, area, cov, delta0, iterations, xy, bx, by, Kinv, lp, tol, inscribed):
    """``Identifier.verify`` for 4 landmarks in one call (xy (4, 2): the board points, which are
    the disk centres): returns (status, score, H, uv, delta).

    status OK: passed (H of the corrected centroids, the refined uv and delta); REJECT: side
    or in-front check failed, or an offset of the iterations not :func:`offset_plausible`
    (such an H would send the corrected points anywhere, often out of the image: without
    this check every one went to the caller's slow path); REJECT_SCORED: a residual beyond
    its limit (score);
    FALLBACK: a point to undistort lies outside the image (or is NaN) or N != 4 -- the
    caller runs the numpy/cv2 path."""
    n = meas.shape[0]
    H = np.zeros((3, 3))
    uv = np.empty((n, 2))
    delta = delta0.copy()
    if n != 4:
        return FALLBACK, math.inf, H, uv, delta
    q = np.empty((n, 2))
    p_area = np.empty(n)
    p_cen = np.empty((n, 2))
    p_cov = np.empty((n, 2, 2))
    p_ctr = np.empty((n, 2))
    for _ in range(iterations):
        inside, H = _corrected_homography(meas, delta, q, lp, uv, xy)
        if not inside:
            return FALLBACK, math.inf, H, uv, delta
        if not metric_side(_kinv_h(Kinv, H), xy)[2]:
            return REJECT, math.inf, H, uv, delta
        disk_images(H, Kinv, bx, by, xy, lp, inscribed, p_area, p_cen, p_cov, p_ctr)
        step = 0.0
        for k in range(n):
            for c in range(2):
                d = p_cen[k, c] - p_ctr[k, c]
                step = _nanmax(step, abs(d - delta[k, c]))
                delta[k, c] = d
            if not offset_plausible(delta[k, 0], delta[k, 1], cov[k]):
                return REJECT, math.inf, H, uv, delta
        if step < _DELTA_STEP:
            break
    inside, H = _corrected_homography(meas, delta, q, lp, uv, xy)
    if not inside:
        return FALLBACK, math.inf, H, uv, delta
    residual, above, front = metric_side(_kinv_h(Kinv, H), xy)
    if not above or not front:
        return REJECT, math.inf, H, uv, delta
    umin, umax, vmin, vmax = uv[0, 0], uv[0, 0], uv[0, 1], uv[0, 1]
    for k in range(1, n):
        umin, umax = min(umin, uv[k, 0]), max(umax, uv[k, 0])
        vmin, vmax = min(vmin, uv[k, 1]), max(vmax, uv[k, 1])
    extent = (umax - umin) * (vmax - vmin)
    metric_tol = tol[0] + tol[1] / math.sqrt(max(extent, 1e-9))
    if residual > metric_tol:
        return REJECT_SCORED, residual / metric_tol, H, uv, delta
    disk_images(H, Kinv, bx, by, xy, lp, inscribed, p_area, p_cen, p_cov, p_ctr)
    e = np.empty(n)
    shape_residuals(p_area, p_cov, area, cov, tol, e)
    worst = e[0]
    for k in range(1, n):
        worst = _nanmax(worst, e[k])
    r = residual / metric_tol
    if r > worst:  # Python's max(worst, r)
        worst = r
    if not worst <= 1.0:  # NaN fails
        return REJECT_SCORED, worst, H, uv, delta
    for k in range(n):
        for c in range(2):
            delta[k, c] = p_cen[k, c] - p_ctr[k, c]
            q[k, c] = meas[k, c] - delta[k, c]
    uv2 = np.empty((n, 2))
    if undistort_px(q, lp, uv2).any():
        return FALLBACK, math.inf, H, uv, delta
    return OK, worst, H, uv2, delta
