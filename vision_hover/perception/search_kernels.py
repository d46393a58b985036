"""Compiled (numba) cold-start search of :meth:`~vision_hover.perception.identify.Identifier.cold_start`.

Every 4-subset of the candidate blobs in strictly convex position, every cyclic shift of its
hull order (docs/perception.md, "Identification"): the homography of the raw undistorted
centroids, the side and in-front checks, two cheap pre-checks, then the full
:func:`~vision_hover.perception.geometry_kernels.verify_track`. In Python each hypothesis cost
~50 us of glue (ten small numpy calls) and a wrong one whose offsets left the image went to the
numpy / cv2 verification (~4 ms); with 20 spurious blobs or heavy noise that was 0.5-1.3 s per
cold start, tried every frame without a lock.

The pre-checks reject a hypothesis before the bias iterations when it is far from passing:
the metric residual of the raw homography beyond ``PRE_METRIC`` times its limit, or (after the
first disk images) a shape residual beyond ``PRE_SHAPE`` times its limit. True views stay below
0.95 and 1.75 of those limits (random views 4-13 m, aliased, anti-aliased, noisy and blurred,
both profiles): the margins are ~3 and ~2.3.

A hypothesis whose verification needs the slow path (a corrected point outside the image)
is returned to the caller, which verifies it with numpy / cv2 as before. Apart from the
pre-checks the result is that of checking every hypothesis in Python (tests/test_search_kernels.py
keeps that reference).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from vision_hover.perception.geometry_kernels import (
    FALLBACK,
    OK,
    disk_images,
    homography4,
    metric_check,
    shape_residuals,
    verify_track,
)

PRE_METRIC = 3.0  # metric residual of the raw homography / its limit
PRE_SHAPE = 4.0  # shape residual under the raw homography / its limit
COLD_START_ITERATIONS = 6  # bias iterations of the cold start's verification

_jit = numba.njit(cache=True, nogil=True)


@_jit
def hull_ring(raw, sub, ring):
    """The candidates ``sub`` (4,) by increasing atan2 about their mean (clockwise on screen,
    image y down), reversed, into ``ring`` (4,); False unless strictly convex in that order
    (as :func:`~vision_hover.perception.identify.image_cycle`)."""
    n = sub.shape[0]
    mx, my = 0.0, 0.0
    for m in range(n):
        mx += raw[sub[m], 0]
        my += raw[sub[m], 1]
    mx, my = mx / n, my / n
    ang = np.empty(n)
    order = np.empty(n, np.int64)
    for m in range(n):
        ang[m] = math.atan2(raw[sub[m], 1] - my, raw[sub[m], 0] - mx)
        order[m] = m
    for m in range(1, n):  # insertion sort (stable, as numpy's sort of a short array)
        k = order[m]
        j = m - 1
        while j >= 0 and ang[order[j]] > ang[k]:
            order[j + 1] = order[j]
            j -= 1
        order[j + 1] = k
    for m in range(n):
        a, b, c = sub[order[m]], sub[order[(m + 1) % n]], sub[order[(m + 2) % n]]
        e1x, e1y = raw[b, 0] - raw[a, 0], raw[b, 1] - raw[a, 1]
        e2x, e2y = raw[c, 0] - raw[b, 0], raw[c, 1] - raw[b, 1]
        if not e1x * e2y - e1y * e2x > 0:
            return False
    for m in range(n):
        ring[m] = sub[order[n - 1 - m]]
    return True


@_jit
def _pre_check(H, Kinv, xy, uv, area, cov, bx, by, lp, tol, inscribed):
    """Side, in-front and the pre-checks of one hypothesis (raw H of the undistorted centroids
    uv (4, 2); the blobs' area, cov): True when it goes on to the full verification."""
    residual, above, front = metric_check(H, Kinv, xy)
    if not above or not front:
        return False
    n = uv.shape[0]
    umin, umax, vmin, vmax = uv[0, 0], uv[0, 0], uv[0, 1], uv[0, 1]
    for k in range(1, n):
        umin, umax = min(umin, uv[k, 0]), max(umax, uv[k, 0])
        vmin, vmax = min(vmin, uv[k, 1]), max(vmax, uv[k, 1])
    metric_tol = tol[0] + tol[1] / math.sqrt(max((umax - umin) * (vmax - vmin), 1e-9))
    if not residual <= PRE_METRIC * metric_tol:
        return False
    p_area, p_cen, p_cov, p_ctr = np.empty(n), np.empty((n, 2)), np.empty((n, 2, 2)), np.empty((n, 2))
    disk_images(H, Kinv, bx, by, xy, lp, inscribed, p_area, p_cen, p_cov, p_ctr)
    e = np.empty(n)
    shape_residuals(p_area, p_cov, area, cov, tol, e)
    worst = 0.0
    for k in range(n):
        worst = max(worst, e[k]) if e[k] == e[k] else math.inf  # NaN: rejected
    return worst <= PRE_SHAPE


@_jit
def cold_start_search(raw, meas, area, cov, idx, cycle, xy, bx, by, Kinv, lp, tol, inscribed):
    """Every hypothesis over the candidates ``idx`` (sorted, int64) of the blobs (raw undistorted
    centroids raw (M, 2), distorted centroids meas (M, 2), area (M,), cov (M, 2, 2)); cycle:
    the board's counter-clockwise order; the rest as :func:`verify_track`.

    Returns (passing, assign (4,), H, uv, delta, score, pending (K, 4)): the number of
    hypotheses that passed (stops at 2), the assignment (assign[i] = blob of landmark i) and
    verdict of the first, and the hypotheses the caller must verify on the slow path
    (:data:`~vision_hover.perception.geometry_kernels.FALLBACK`), in search order."""
    n = xy.shape[0]
    m = idx.shape[0]
    best = np.full(n, -1, np.int64)
    H_best, uv_best, d_best = np.zeros((3, 3)), np.full((n, 2), np.nan), np.zeros((n, 2))
    score_best = math.inf
    passing = 0
    pending = np.empty((0, n), np.int64)
    n_pending = 0
    if m < n or n != 4:
        return passing, best, H_best, uv_best, d_best, score_best, pending.copy()
    sub = np.empty(n, np.int64)
    ring = np.empty(n, np.int64)
    assign = np.empty(n, np.int64)
    uv = np.empty((n, 2))
    ms, ar, cv = np.empty((n, 2)), np.empty(n), np.empty((n, 2, 2))
    zero = np.zeros((n, 2))
    pos = np.arange(n)  # positions in idx of the subset, lexicographic (itertools.combinations)
    while True:
        for q in range(n):
            sub[q] = idx[pos[q]]
        if hull_ring(raw, sub, ring):
            for shift in range(n):
                for q in range(n):
                    assign[cycle[q]] = ring[(q - shift) % n]
                for q in range(n):
                    b = assign[q]
                    uv[q, 0], uv[q, 1] = raw[b, 0], raw[b, 1]
                    ms[q, 0], ms[q, 1], ar[q] = meas[b, 0], meas[b, 1], area[b]
                    for r in range(2):
                        for c in range(2):
                            cv[q, r, c] = cov[b, r, c]
                H = homography4(xy, uv)
                if not _pre_check(H, Kinv, xy, uv, ar, cv, bx, by, lp, tol, inscribed):
                    continue
                status, score, Hv, uvv, dv = verify_track(
                    ms, ar, cv, zero, COLD_START_ITERATIONS, xy, bx, by, Kinv, lp, tol, inscribed
                )
                if status == OK:
                    passing += 1
                    if passing > 1:
                        return passing, best, H_best, uv_best, d_best, score_best, pending[:n_pending].copy()
                    best[:] = assign
                    H_best, uv_best, d_best, score_best = Hv, uvv, dv, score
                elif status == FALLBACK:
                    if n_pending == pending.shape[0]:
                        grown = np.empty((max(8, 2 * n_pending), n), np.int64)
                        grown[:n_pending] = pending[:n_pending]
                        pending = grown
                    pending[n_pending] = assign
                    n_pending += 1
        q = n - 1  # next subset
        while q >= 0 and pos[q] == m - n + q:
            q -= 1
        if q < 0:
            break
        pos[q] += 1
        for r in range(q + 1, n):
            pos[r] = pos[r - 1] + 1
    return passing, best, H_best, uv_best, d_best, score_best, pending[:n_pending].copy()
