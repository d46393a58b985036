"""Compiled (numba) cold-start search of :meth:`~vision_hover.perception.identify.Identifier.cold_start`.

Every 4-subset of the candidate blobs in strictly convex position, every cyclic shift of its
hull order (docs/perception.md, "Identification"): the homography of the raw undistorted
centroids (closed form, :func:`square_to_quad` and :func:`shift_maps`), the side and in-front
checks, two cheap pre-checks, then the full
:func:`~vision_hover.perception.geometry_kernels.verify_track` (which solves its own
homographies as the tracked path does). In Python each hypothesis cost
~50 us of glue (ten small numpy calls) and a wrong one whose offsets left the image went to the
numpy / cv2 verification (~4 ms); with 20 spurious blobs or heavy noise that was 0.5-1.3 s per
cold start, tried every frame without a lock.

Subsets with two blobs whose distance does not fit their sizes (:func:`pairs_possible`) are
skipped. The pre-checks reject a hypothesis before the bias iterations when it is far from passing:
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
    metric_side,
    shape_residuals,
    verify_track,
)

PRE_METRIC = 3.0  # metric residual of the raw homography / its limit
PRE_SHAPE = 4.0  # shape residual under the raw homography / its limit
COLD_START_ITERATIONS = 6  # bias iterations of the cold start's verification

_jit = numba.njit(cache=True, nogil=True)


@_jit
def hull_ring(raw, sub, ring, ang, order):
    """The candidates ``sub`` (4,) by increasing atan2 about their mean (clockwise on screen,
    image y down), reversed, into ``ring`` (4,); False unless strictly convex in that order
    (as :func:`~vision_hover.perception.identify.image_cycle`). ang, order: scratch (4,)."""
    n = sub.shape[0]
    mx, my = 0.0, 0.0
    for m in range(n):
        mx += raw[sub[m], 0]
        my += raw[sub[m], 1]
    mx, my = mx / n, my / n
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
def square_to_quad(p, ring, B):
    """B (3, 3): the projective map of the unit square's corners (0, 0), (1, 0), (1, 1), (0, 1)
    to the points p[ring[0]] ... p[ring[3]] (closed form, Heckbert 1989), up to scale."""
    x0, y0 = p[ring[0], 0], p[ring[0], 1]
    x1, y1 = p[ring[1], 0], p[ring[1], 1]
    x2, y2 = p[ring[2], 0], p[ring[2], 1]
    x3, y3 = p[ring[3], 0], p[ring[3], 1]
    sx, sy = x0 - x1 + x2 - x3, y0 - y1 + y2 - y3
    dx1, dx2, dy1, dy2 = x1 - x2, x3 - x2, y1 - y2, y3 - y2
    den = dx1 * dy2 - dx2 * dy1
    g = (sx * dy2 - dx2 * sy) / den
    h = (dx1 * sy - sx * dy1) / den
    B[0, 0], B[0, 1], B[0, 2] = x1 - x0 + g * x1, x3 - x0 + h * x3, x0
    B[1, 0], B[1, 1], B[1, 2] = y1 - y0 + g * y1, y3 - y0 + h * y3, y0
    B[2, 0], B[2, 1], B[2, 2] = g, h, 1.0


def shift_maps(board_xy: np.ndarray, cycle: np.ndarray) -> np.ndarray:
    """C (4, 3, 3): for each cyclic shift s, the map with H_s = B C[s], where B maps the unit
    square's corners to the image points in ring order and H_s is the homography of the
    hypothesis that gives landmark cycle[q] the ring's point (q - s) mod 4 (up to scale):
    C[s] = Q^-s S^-1, S the square's map to the board points in cycle order, Q the square's
    corner rotation e_q -> e_(q+1)."""
    xy = np.asarray(board_xy, dtype=np.float64)[:, :2]
    S = np.empty((3, 3))
    square_to_quad(np.ascontiguousarray(xy), np.ascontiguousarray(cycle, dtype=np.int64), S)
    Q = np.array([[0.0, -1.0, 1.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])  # (u, v) -> (1 - v, u)
    S_inv = np.linalg.inv(S)
    Q_inv = np.linalg.inv(Q)
    return np.ascontiguousarray([np.linalg.matrix_power(Q_inv, s) @ S_inv for s in range(4)])


@_jit
def _matmul3(A, B, out):
    for i in range(3):
        for j in range(3):
            out[i, j] = A[i, 0] * B[0, j] + A[i, 1] * B[1, j] + A[i, 2] * B[2, j]


@_jit
def _shape_pre_check(H, Kinv, xy, area, cov, bx, by, lp, tol, inscribed):
    """Shape residuals of the blobs (area, cov) against the disk images under H all within
    PRE_SHAPE (NaN: no)."""
    n = area.shape[0]
    p_area, p_cen, p_cov, p_ctr = np.empty(n), np.empty((n, 2)), np.empty((n, 2, 2)), np.empty((n, 2))
    disk_images(H, Kinv, bx, by, xy, lp, inscribed, p_area, p_cen, p_cov, p_ctr)
    e = np.empty(n)
    shape_residuals(p_area, p_cov, area, cov, tol, e)
    worst = 0.0
    for k in range(n):
        worst = max(worst, e[k]) if e[k] == e[k] else math.inf  # NaN: rejected
    return worst <= PRE_SHAPE


PAIR_MARGIN = 2.0  # factor on the pair limits of pair_limits


def pair_limits(board_xy: np.ndarray, radii: np.ndarray) -> np.ndarray:
    """(upper, lower) of :func:`pairs_possible`: PAIR_MARGIN * (largest landmark distance / smallest
    radius) and (smallest distance / largest radius) / PAIR_MARGIN."""
    xy = np.asarray(board_xy, dtype=float)[:, :2]
    d = np.linalg.norm(xy[:, None] - xy[None], axis=2)[np.triu_indices(len(xy), 1)]
    r = np.asarray(radii, dtype=float)
    return np.array([PAIR_MARGIN * d.max() / r.min(), d.min() / r.max() / PAIR_MARGIN])


@_jit
def pairs_possible(raw, cov, idx, limits, blur_px):
    """(M, M) bool over the candidates idx: whether two blobs can be two landmarks of one view,
    by scale. A disk of radius r imaged with semi-axes (a, b) (2 sqrt of the covariance's
    eigenvalues) is seen at a local scale between b / r and a / r [px/m], so two landmarks D m
    apart lie between about D min(b) / r_max and D max(a) / r_min px apart: true pairs reach 1.07
    of the upper and 1.3 of the lower bound (random views, aliased, anti-aliased, noisy, blurred;
    b without blur_px^2); ``limits`` (:func:`pair_limits`) keep a factor PAIR_MARGIN either way.
    A subset with an impossible pair cannot pass the shape check (its homography would image the
    disks at another scale than the blobs): it is skipped before its hull and homography."""
    m = idx.shape[0]
    a_max, b_min = np.empty(m), np.empty(m)
    b2 = blur_px * blur_px
    for q in range(m):
        c = cov[idx[q]]
        half, diff = 0.5 * (c[0, 0] + c[1, 1]), math.sqrt(0.25 * (c[0, 0] - c[1, 1]) ** 2 + c[0, 1] * c[0, 1])
        a_max[q] = 2.0 * math.sqrt(max(half + diff, 0.0))
        b_min[q] = 2.0 * math.sqrt(max(half - diff - b2, 0.0))
    ok = np.empty((m, m), np.bool_)
    for q in range(m):
        ok[q, q] = False
        for r in range(q + 1, m):
            d = math.hypot(raw[idx[q], 0] - raw[idx[r], 0], raw[idx[q], 1] - raw[idx[r], 1])
            ok[q, r] = ok[r, q] = limits[1] * min(b_min[q], b_min[r]) <= d <= limits[0] * max(a_max[q], a_max[r])
    return ok


@_jit
def cold_start_search(raw, meas, area, cov, idx, cycle, shifts, pairs, xy, bx, by, Kinv, lp, tol, inscribed):
    """Every hypothesis over the candidates ``idx`` (sorted, int64) of the blobs (raw undistorted
    centroids raw (M, 2), distorted centroids meas (M, 2), area (M,), cov (M, 2, 2)); cycle:
    the board's counter-clockwise order; shifts: :func:`shift_maps`; pairs: :func:`pair_limits`
    (subsets with a pair that fails :func:`pairs_possible` are skipped); the rest as
    :func:`verify_track`. Per subset one closed-form map of the square to its hull; per shift
    the raw homography is that times shifts[s] (27 products instead of an 8 x 8 solve).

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
    sub, ring, order, assign = (
        np.empty(n, np.int64),
        np.empty(n, np.int64),
        np.empty(n, np.int64),
        np.empty(n, np.int64),
    )
    ang = np.empty(n)
    B, KB, H, M = np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3))
    ms, ar, cv = np.empty((n, 2)), np.empty(n), np.empty((n, 2, 2))
    zero = np.zeros((n, 2))
    possible = pairs_possible(raw, cov, idx, pairs, tol[6])
    pos = np.arange(n)  # positions in idx of the subset, lexicographic (itertools.combinations)
    while True:
        for q in range(n):
            sub[q] = idx[pos[q]]
        fits = True
        for q in range(n):
            for r in range(q + 1, n):
                fits = fits and possible[pos[q], pos[r]]
        if fits and hull_ring(raw, sub, ring, ang, order):
            square_to_quad(raw, ring, B)
            _matmul3(Kinv, B, KB)
            umin, umax, vmin, vmax = raw[sub[0], 0], raw[sub[0], 0], raw[sub[0], 1], raw[sub[0], 1]
            for q in range(1, n):
                umin, umax = min(umin, raw[sub[q], 0]), max(umax, raw[sub[q], 0])
                vmin, vmax = min(vmin, raw[sub[q], 1]), max(vmax, raw[sub[q], 1])
            metric_tol = tol[0] + tol[1] / math.sqrt(max((umax - umin) * (vmax - vmin), 1e-9))
            for shift in range(n):
                _matmul3(KB, shifts[shift], M)
                residual, above, front = metric_side(M, xy)
                if not above or not front or not residual <= PRE_METRIC * metric_tol:
                    continue
                for q in range(n):
                    assign[cycle[q]] = ring[(q - shift) % n]
                for q in range(n):
                    b = assign[q]
                    ms[q, 0], ms[q, 1], ar[q] = meas[b, 0], meas[b, 1], area[b]
                    for r in range(2):
                        for c in range(2):
                            cv[q, r, c] = cov[b, r, c]
                _matmul3(B, shifts[shift], H)
                if not _shape_pre_check(H, Kinv, xy, ar, cv, bx, by, lp, tol, inscribed):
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
