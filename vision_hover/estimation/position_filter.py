"""The thrust-driven landmark MEKF of :mod:`vision_hover.estimation.position_aware` compiled for the loop
(docs/estimators.md, "A position-aware measurement"), and the position-aware attitude measurement
:func:`~vision_hover.estimation.position_aware.attitude_from_position` as a kernel.

:class:`CompiledThrustMEKF` is :class:`~vision_hover.estimation.position_aware.ThrustLandmarkMEKF` (same
constructor, same prior, same transition, same pixel model, Jacobian, Joseph-form update, injection and reset)
with its state in numpy arrays that numba kernels update in place: the nominal state ``x`` (21,) = [R_WB row by
row, b_hat, p_hat, v_hat, d_hat], the error covariance ``P`` (15, 15) and ``aux`` (8,) = [t, has t, f, omega (3),
has omega, last residual]. The kernels call no BLAS or LAPACK:

- the propagation P <- Phi P Phi^T + Q row block by row block (Phi is the identity but for the attitude block
  exp(S(omega_bar h))^T, the -h I of the bias, the h I and h^2/2 I of the velocity and the external
  acceleration, and the attitude-to-translation blocks (h^2/2, h) (-f R_hat S(e_3)));
- the update with the innovation covariance S = H P H^T + sigma^2 I (2n x 2n for n landmarks) factored by
  Cholesky, the gain K = P H^T S^-1 by its triangular solves, P <- (I - K H) P (I - K H)^T + sigma^2 K K^T
  (Joseph form, as filterpy's ExtendedKalmanFilter) with H's six nonzero columns only;
- Wahba's rotation (:func:`wahba_rotation_into`) by Davenport's q method: the unit quaternion of the largest
  eigenvalue of the symmetric 4x4 K(B), B = sum_i w_i a_i b_i^T, by cyclic Jacobi rotations. It maximizes
  tr(B^T R) over SO(3), as the reference's U diag(1, 1, det U det V) V^T does, so a B with negative determinant
  (the reflection case) gives the same proper rotation.

The numbers are the reference's up to rounding (tests/test_position_filter.py: every nominal state and P within
1e-9 relative over 40 s synthetic and logged runs). The first frame's position
(:func:`~vision_hover.estimation.mekf.position_from_bearings`, once per filter) stays in Python.
"""

from __future__ import annotations

import math
from typing import overload

import numpy as np
from numba import njit

from vision_hover.estimation.mekf import MEKFEstimate, MEKFNoise, MEKFPrior, position_from_bearings
from vision_hover.estimation.position_aware import ThrustLandmarkMEKF
from vision_hover.estimation.small_linalg import exp_so3_into

Array = np.ndarray

# aux (8,): the filter's clock, the specific thrust, the last gyro rate, the health figure
_T, _HAS_T, _F, _OMEGA, _HAS_OMEGA, _RESIDUAL = 0, 1, 2, 3, 6, 7
# params (6,): the squared noise densities, the squared pixel sigma, gravity
_QG, _QB, _QA, _QD, _R2, _G = 0, 1, 2, 3, 4, 5


@njit(cache=True, error_model="numpy")
def _propagate_to(x: Array, P: Array, aux: Array, params: Array, W: Array, t: float) -> None:  # pragma: no cover
    """ThrustLandmarkMEKF._propagate to ``t`` with the stored rate aux[_OMEGA] and thrust aux[_F] (nothing where
    the clock or the rate is unset or t is not ahead); the clock then advances to max(clock, t). ``W`` (18, 15):
    workspace (Phi P in rows 0-14; exp(S(omega_bar h)) and the attitude-to-translation blocks in rows 15-17), so
    that the step allocates nothing."""
    if aux[_HAS_T] != 0.0 and aux[_HAS_OMEGA] != 0.0 and t > aux[_T]:
        h = t - aux[_T]
        f, g = aux[_F], params[_G]
        # the held acceleration f R e3 - g e3 + d, from the state before the step
        a0 = f * x[2] + x[18]
        a1 = f * x[5] + x[19]
        a2 = (f * x[8] - g) + x[20]
        M, E, A1, A2 = W[0:15], W[15:18, 0:3], W[15:18, 3:5], W[15:18, 5:7]
        exp_so3_into((aux[3] - x[9]) * h, (aux[4] - x[10]) * h, (aux[5] - x[11]) * h, E)
        # A1 = h dA, A2 = (h^2 / 2) dA with dA = -f R S(e3) = [-f R[:, 1], f R[:, 0], 0]
        c2 = 0.5 * h * h
        nf = -f
        for i in range(3):
            dA0 = nf * x[3 * i + 1]
            dA1 = -f * -x[3 * i]
            A1[i, 0], A1[i, 1] = h * dA0, h * dA1
            A2[i, 0], A2[i, 1] = c2 * dA0, c2 * dA1
        # M = Phi P, column by column
        for j in range(15):
            p0, p1, p2 = P[0, j], P[1, j], P[2, j]
            for i in range(3):
                M[i, j] = (E[0, i] * p0 + E[1, i] * p1 + E[2, i] * p2) - h * P[3 + i, j]
                M[3 + i, j] = P[3 + i, j]
                M[6 + i, j] = (A2[i, 0] * p0 + A2[i, 1] * p1) + P[6 + i, j] + h * P[9 + i, j] + c2 * P[12 + i, j]
                M[9 + i, j] = (A1[i, 0] * p0 + A1[i, 1] * p1) + P[9 + i, j] + h * P[12 + i, j]
                M[12 + i, j] = P[12 + i, j]
        # P = M Phi^T, row by row
        for j in range(15):
            m0, m1, m2 = M[j, 0], M[j, 1], M[j, 2]
            for i in range(3):
                P[j, i] = (E[0, i] * m0 + E[1, i] * m1 + E[2, i] * m2) - h * M[j, 3 + i]
                P[j, 3 + i] = M[j, 3 + i]
                P[j, 6 + i] = (A2[i, 0] * m0 + A2[i, 1] * m1) + M[j, 6 + i] + h * M[j, 9 + i] + c2 * M[j, 12 + i]
                P[j, 9 + i] = (A1[i, 0] * m0 + A1[i, 1] * m1) + M[j, 9 + i] + h * M[j, 12 + i]
                P[j, 12 + i] = M[j, 12 + i]
        qa = params[_QA]
        q_pp, q_pv, q_vv = qa * math.pow(h, 3.0) / 3.0, qa * math.pow(h, 2.0) / 2.0, qa * h
        q_g, q_b, q_d = params[_QG] * h, params[_QB] * h, params[_QD] * h
        for i in range(3):
            P[i, i] += q_g
            P[3 + i, 3 + i] += q_b
            P[6 + i, 6 + i] += q_pp
            P[6 + i, 9 + i] += q_pv
            P[9 + i, 6 + i] += q_pv
            P[9 + i, 9 + i] += q_vv
            P[12 + i, 12 + i] += q_d
        # the nominal state: R <- R E, p <- p + v h + (h^2 / 2) a, v <- v + h a
        for i in range(3):
            r0, r1, r2 = x[3 * i], x[3 * i + 1], x[3 * i + 2]
            for j in range(3):
                M[0, j] = r0 * E[0, j] + r1 * E[1, j] + r2 * E[2, j]
            x[3 * i], x[3 * i + 1], x[3 * i + 2] = M[0, 0], M[0, 1], M[0, 2]
        x[12] = (x[12] + x[15] * h) + c2 * a0
        x[13] = (x[13] + x[16] * h) + c2 * a1
        x[14] = (x[14] + x[17] * h) + c2 * a2
        x[15] = x[15] + h * a0
        x[16] = x[16] + h * a1
        x[17] = x[17] + h * a2
    if aux[_HAS_T] == 0.0 or t > aux[_T]:
        aux[_T] = t
        aux[_HAS_T] = 1.0


@njit(cache=True, error_model="numpy")
def thrust_propagate(x: Array, P: Array, aux: Array, params: Array, W: Array, t: float, omega: Array,
                     f: float) -> None:  # pragma: no cover - compiled
    """One gyro sample: the specific thrust ``f`` [m/s^2] for the interval ending at ``t``, the propagation to
    ``t`` with ``omega`` (3,) [rad/s], which becomes the rate a later frame propagates with (state x (21,), P (15, 15),
    aux (8,), params (6,) as the module docstring lays them out; W (18, 15) workspace)."""
    aux[_F] = f
    aux[_OMEGA], aux[_OMEGA + 1], aux[_OMEGA + 2] = omega[0], omega[1], omega[2]
    aux[_HAS_OMEGA] = 1.0
    _propagate_to(x, P, aux, params, W, t)


@njit(cache=True, error_model="numpy")
def _cholesky_solve_into(S: Array, B: Array, m: int) -> bool:  # pragma: no cover - compiled
    """B (m, k) <- S^-1 B for a symmetric positive definite S (m, m) (its lower triangle is overwritten by
    the Cholesky factor L, S = L L^T). False (B partly overwritten) where S is not positive definite."""
    for j in range(m):
        s = S[j, j]
        for k in range(j):
            s -= S[j, k] * S[j, k]
        if not s > 0.0:
            return False
        d = math.sqrt(s)
        S[j, j] = d
        for i in range(j + 1, m):
            s = S[i, j]
            for k in range(j):
                s -= S[i, k] * S[j, k]
            S[i, j] = s / d
    n = B.shape[1]
    for c in range(n):
        for i in range(m):  # L y = b
            s = B[i, c]
            for k in range(i):
                s -= S[i, k] * B[k, c]
            B[i, c] = s / S[i, i]
        for i in range(m - 1, -1, -1):  # L^T x = y
            s = B[i, c]
            for k in range(i + 1, m):
                s -= S[k, i] * B[k, c]
            B[i, c] = s / S[i, i]
    return True


@njit(cache=True, error_model="numpy")
def thrust_update(x: Array, P: Array, aux: Array, params: Array, W: Array, K: Array, X_W: Array, o_B: Array,
                  t: float, uv: Array, valid: Array, R_BC: Array, position_known: bool) -> int:  # pragma: no cover
    """A frame taken at ``t`` (ThrustLandmarkMEKF.update_landmarks): the propagation to ``t`` with the last rate,
    then, with >= 2 valid landmarks of finite pixels uv (N, 2) and a known position, the EKF update, the
    injection into the nominal state and the covariance reset. Returns -1 (fewer than two landmarks: nothing
    more done), 0 (the position is not known yet: the caller sets it from the bearings) or 1 (updated)."""
    _propagate_to(x, P, aux, params, W, t)
    M = W[0:15]
    N = uv.shape[0]
    idx = np.empty(N, dtype=np.int64)
    n = 0
    for i in range(N):
        if valid[i] and math.isfinite(uv[i, 0]) and math.isfinite(uv[i, 1]):
            idx[n] = i
            n += 1
    if n < 2:
        return -1
    if not position_known:
        return 0
    m = 2 * n
    # C = K R_BC^T: d hom / d r_B; the pixels and the Jacobian's nonzero columns (attitude, position) per landmark
    C = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            C[i, j] = K[i, 0] * R_BC[j, 0] + K[i, 1] * R_BC[j, 1] + K[i, 2] * R_BC[j, 2]
    H = np.empty((m, 6))  # columns: dtheta (3), dp (3)
    y = np.empty(m)
    ss = 0.0
    for r in range(n):
        li = idx[r]
        e0, e1, e2 = X_W[li, 0] - x[12], X_W[li, 1] - x[13], X_W[li, 2] - x[14]
        a0 = e0 * x[0] + e1 * x[3] + e2 * x[6]  # a = R^T (X - p)
        a1 = e0 * x[1] + e1 * x[4] + e2 * x[7]
        a2 = e0 * x[2] + e1 * x[5] + e2 * x[8]
        rb0, rb1, rb2 = a0 - o_B[0], a1 - o_B[1], a2 - o_B[2]
        rc0 = rb0 * R_BC[0, 0] + rb1 * R_BC[1, 0] + rb2 * R_BC[2, 0]
        rc1 = rb0 * R_BC[0, 1] + rb1 * R_BC[1, 1] + rb2 * R_BC[2, 1]
        rc2 = rb0 * R_BC[0, 2] + rb1 * R_BC[1, 2] + rb2 * R_BC[2, 2]
        hu = rc0 * K[0, 0] + rc1 * K[0, 1] + rc2 * K[0, 2]
        hv = rc0 * K[1, 0] + rc1 * K[1, 1] + rc2 * K[1, 2]
        hw = rc0 * K[2, 0] + rc1 * K[2, 1] + rc2 * K[2, 2]
        y0, y1 = uv[li, 0] - hu / hw, uv[li, 1] - hv / hw
        y[2 * r], y[2 * r + 1] = y0, y1
        ss += y0 * y0 + y1 * y1
        du, dv, iw = -hu / hw**2, -hv / hw**2, 1.0 / hw
        for k in range(2):
            # D = d (u/w, v/w) / d r_B, row k: iw C[k] + (du or dv) C[2]
            dk = du if k == 0 else dv
            D0 = iw * C[k, 0] + dk * C[2, 0]
            D1 = iw * C[k, 1] + dk * C[2, 1]
            D2 = iw * C[k, 2] + dk * C[2, 2]
            row = 2 * r + k
            H[row, 0] = D1 * a2 - D2 * a1  # D S(a)
            H[row, 1] = D2 * a0 - D0 * a2
            H[row, 2] = D0 * a1 - D1 * a0
            for j in range(3):  # D (-R^T)
                H[row, 3 + j] = -(D0 * x[3 * j] + D1 * x[3 * j + 1] + D2 * x[3 * j + 2])
    aux[_RESIDUAL] = math.sqrt(ss / m)
    # PHT = P H^T (15, m); S = H PHT + sigma^2 I
    PHT = np.empty((15, m))
    for i in range(15):
        for r in range(m):
            PHT[i, r] = (P[i, 0] * H[r, 0] + P[i, 1] * H[r, 1] + P[i, 2] * H[r, 2]
                         + P[i, 6] * H[r, 3] + P[i, 7] * H[r, 4] + P[i, 8] * H[r, 5])
    S = np.empty((m, m))
    r2 = params[_R2]
    for r in range(m):
        for c in range(m):
            S[r, c] = (H[r, 0] * PHT[0, c] + H[r, 1] * PHT[1, c] + H[r, 2] * PHT[2, c]
                       + H[r, 3] * PHT[6, c] + H[r, 4] * PHT[7, c] + H[r, 5] * PHT[8, c])
        S[r, r] += r2
    Kt = np.empty((m, 15))  # K^T = S^-1 PHT^T
    for r in range(m):
        for i in range(15):
            Kt[r, i] = PHT[i, r]
    if not _cholesky_solve_into(S, Kt, m):
        return -1
    dx = np.zeros(15)
    for i in range(15):
        s = 0.0
        for r in range(m):
            s += Kt[r, i] * y[r]
        dx[i] = s
    # Joseph form: KH (15, 6) on H's nonzero columns; T = (I - K H) P into M; P = T (I - K H)^T + sigma^2 K K^T
    KH = np.empty((15, 6))
    for i in range(15):
        for c in range(6):
            s = 0.0
            for r in range(m):
                s += Kt[r, i] * H[r, c]
            KH[i, c] = s
    for i in range(15):
        for j in range(15):
            M[i, j] = P[i, j] - (KH[i, 0] * P[0, j] + KH[i, 1] * P[1, j] + KH[i, 2] * P[2, j]
                                 + KH[i, 3] * P[6, j] + KH[i, 4] * P[7, j] + KH[i, 5] * P[8, j])
    for i in range(15):
        for j in range(15):
            s = 0.0
            for r in range(m):
                s += Kt[r, i] * Kt[r, j]
            P[i, j] = (M[i, j] - (M[i, 0] * KH[j, 0] + M[i, 1] * KH[j, 1] + M[i, 2] * KH[j, 2]
                                  + M[i, 6] * KH[j, 3] + M[i, 7] * KH[j, 4] + M[i, 8] * KH[j, 5])) + r2 * s
    _inject(x, P, dx)
    return 1


@njit(cache=True, error_model="numpy")
def _inject(x: Array, P: Array, dx: Array) -> None:  # pragma: no cover - compiled
    """ThrustLandmarkMEKF.inject: the error dx (15,) into the nominal state (R <- R exp(S(dtheta)), the rest
    added), and P <- G P G^T with G = diag(I - S(dtheta) / 2, I) (rows, then columns 0-2 only)."""
    E = np.empty((3, 3))
    exp_so3_into(dx[0], dx[1], dx[2], E)
    R = np.empty(3)
    for i in range(3):
        r0, r1, r2 = x[3 * i], x[3 * i + 1], x[3 * i + 2]
        for j in range(3):
            R[j] = r0 * E[0, j] + r1 * E[1, j] + r2 * E[2, j]
        x[3 * i], x[3 * i + 1], x[3 * i + 2] = R[0], R[1], R[2]
    for i in range(3, 15):
        x[9 + i - 3] += dx[i]
    h0, h1, h2 = 0.5 * dx[0], 0.5 * dx[1], 0.5 * dx[2]
    # G3 = I - S(dtheta) / 2 = [[1, h2, -h1], [-h2, 1, h0], [h1, -h0, 1]]
    for j in range(15):
        p0, p1, p2 = P[0, j], P[1, j], P[2, j]
        P[0, j] = p0 + h2 * p1 - h1 * p2
        P[1, j] = -h2 * p0 + p1 + h0 * p2
        P[2, j] = h1 * p0 - h0 * p1 + p2
    for i in range(15):
        p0, p1, p2 = P[i, 0], P[i, 1], P[i, 2]
        P[i, 0] = p0 + h2 * p1 - h1 * p2
        P[i, 1] = -h2 * p0 + p1 + h0 * p2
        P[i, 2] = h1 * p0 - h0 * p1 + p2


@njit(cache=True, error_model="numpy")
def _jacobi_top_eigenvector(A: Array, q: Array) -> None:  # pragma: no cover - compiled
    """The unit eigenvector ``q`` (4,) of the largest eigenvalue of the symmetric 4x4 ``A`` (overwritten) by
    cyclic Jacobi rotations until the off-diagonal part vanishes against the diagonal."""
    V = np.eye(4)
    for _sweep in range(32):
        off = 0.0
        diag = 0.0
        for i in range(4):
            diag += A[i, i] * A[i, i]
            for j in range(i + 1, 4):
                off += A[i, j] * A[i, j]
        if off <= 1e-36 * diag or off == 0.0:
            break
        for p in range(3):
            for r in range(p + 1, 4):
                apr = A[p, r]
                if apr == 0.0:
                    continue
                theta = (A[r, r] - A[p, p]) / (2.0 * apr)
                tt = 1.0 / (abs(theta) + math.sqrt(theta * theta + 1.0))
                if theta < 0.0:
                    tt = -tt
                c = 1.0 / math.sqrt(tt * tt + 1.0)
                s = tt * c
                for k in range(4):  # A <- A J (columns p, r), then J^T A (rows p, r)
                    akp, akr = A[k, p], A[k, r]
                    A[k, p], A[k, r] = c * akp - s * akr, s * akp + c * akr
                for k in range(4):
                    apk, ark = A[p, k], A[r, k]
                    A[p, k], A[r, k] = c * apk - s * ark, s * apk + c * ark
                A[p, r] = A[r, p] = 0.0
                for k in range(4):
                    vkp, vkr = V[k, p], V[k, r]
                    V[k, p], V[k, r] = c * vkp - s * vkr, s * vkp + c * vkr
    best = 0
    for i in range(1, 4):
        if A[i, i] > A[best, best]:
            best = i
    nrm = math.sqrt(V[0, best] ** 2 + V[1, best] ** 2 + V[2, best] ** 2 + V[3, best] ** 2)
    for k in range(4):
        q[k] = V[k, best] / nrm


@njit(cache=True, error_model="numpy")
def _wahba_from_profile(B: Array, R: Array) -> None:  # pragma: no cover - compiled
    """R (3, 3) in SO(3) maximizing tr(B^T R) (Davenport's q method): R(q) for the top eigenvector q = (w, v) of
    K = [[tr B, z^T], [z, B + B^T - tr(B) I]], z = (B21 - B12, B02 - B20, B10 - B01)."""
    tr = B[0, 0] + B[1, 1] + B[2, 2]
    A = np.empty((4, 4))
    A[0, 0] = tr
    A[0, 1] = A[1, 0] = B[2, 1] - B[1, 2]
    A[0, 2] = A[2, 0] = B[0, 2] - B[2, 0]
    A[0, 3] = A[3, 0] = B[1, 0] - B[0, 1]
    for i in range(3):
        for j in range(3):
            A[1 + i, 1 + j] = B[i, j] + B[j, i]
        A[1 + i, 1 + i] -= tr
    q = np.empty(4)
    _jacobi_top_eigenvector(A, q)
    w, v0, v1, v2 = q[0], q[1], q[2], q[3]
    R[0, 0] = w * w + v0 * v0 - v1 * v1 - v2 * v2
    R[1, 1] = w * w - v0 * v0 + v1 * v1 - v2 * v2
    R[2, 2] = w * w - v0 * v0 - v1 * v1 + v2 * v2
    R[0, 1], R[1, 0] = 2.0 * (v0 * v1 - w * v2), 2.0 * (v0 * v1 + w * v2)
    R[0, 2], R[2, 0] = 2.0 * (v0 * v2 + w * v1), 2.0 * (v0 * v2 - w * v1)
    R[1, 2], R[2, 1] = 2.0 * (v1 * v2 - w * v0), 2.0 * (v1 * v2 + w * v0)


@njit(cache=True, error_model="numpy")
def wahba_rotation_into(b: Array, a: Array, w: Array, R: Array) -> None:  # pragma: no cover - compiled
    """:func:`~vision_hover.estimation.position_aware.wahba_rotation` into ``R`` (3, 3): the rotation minimizing
    sum_i w_i |a_i - R b_i|^2 for b, a (N, 3), weights w (N,), N >= 2 not all parallel (a proper rotation, also
    where B = sum_i w_i a_i b_i^T has a negative determinant)."""
    B = np.zeros((3, 3))
    for k in range(b.shape[0]):
        for i in range(3):
            wa = a[k, i] * w[k]
            for j in range(3):
                B[i, j] += wa * b[k, j]
    _wahba_from_profile(B, R)


@njit(cache=True, error_model="numpy")
def attitude_from_position_into(uv: Array, K: Array, R_BC: Array, X_W: Array, p_W: Array, o_B: Array,
                                R_offset: Array, R: Array) -> None:  # pragma: no cover - compiled
    """:func:`~vision_hover.estimation.position_aware.attitude_from_position` into ``R`` (3, 3): Wahba's rotation
    of the body bearings R_BC K^-1 [y_i; 1] / |.| of pixels uv (N, 2) onto the unit directions from the camera
    centre p_W + R_offset o_B to the landmarks X_W (N, 3)."""
    # K^-1 of an upper-triangular calibration [[fx, s, cx], [0, fy, cy], [0, 0, 1]] would do; any K is solved
    Ki = np.empty((3, 3))
    c00 = K[1, 1] * K[2, 2] - K[1, 2] * K[2, 1]
    c01 = K[0, 2] * K[2, 1] - K[0, 1] * K[2, 2]
    c02 = K[0, 1] * K[1, 2] - K[0, 2] * K[1, 1]
    det = K[0, 0] * c00 + K[1, 0] * c01 + K[2, 0] * c02
    Ki[0, 0], Ki[0, 1], Ki[0, 2] = c00 / det, c01 / det, c02 / det
    Ki[1, 0] = (K[1, 2] * K[2, 0] - K[1, 0] * K[2, 2]) / det
    Ki[1, 1] = (K[0, 0] * K[2, 2] - K[0, 2] * K[2, 0]) / det
    Ki[1, 2] = (K[0, 2] * K[1, 0] - K[0, 0] * K[1, 2]) / det
    Ki[2, 0] = (K[1, 0] * K[2, 1] - K[1, 1] * K[2, 0]) / det
    Ki[2, 1] = (K[0, 1] * K[2, 0] - K[0, 0] * K[2, 1]) / det
    Ki[2, 2] = (K[0, 0] * K[1, 1] - K[0, 1] * K[1, 0]) / det
    pc = np.empty(3)
    for i in range(3):
        pc[i] = p_W[i] + (R_offset[i, 0] * o_B[0] + R_offset[i, 1] * o_B[1] + R_offset[i, 2] * o_B[2])
    B = np.zeros((3, 3))
    for k in range(uv.shape[0]):
        u, v = uv[k, 0], uv[k, 1]
        r0 = Ki[0, 0] * u + Ki[0, 1] * v + Ki[0, 2]
        r1 = Ki[1, 0] * u + Ki[1, 1] * v + Ki[1, 2]
        r2 = Ki[2, 0] * u + Ki[2, 1] * v + Ki[2, 2]
        nr = math.sqrt(r0 * r0 + r1 * r1 + r2 * r2)
        r0, r1, r2 = r0 / nr, r1 / nr, r2 / nr
        b0 = R_BC[0, 0] * r0 + R_BC[0, 1] * r1 + R_BC[0, 2] * r2
        b1 = R_BC[1, 0] * r0 + R_BC[1, 1] * r1 + R_BC[1, 2] * r2
        b2 = R_BC[2, 0] * r0 + R_BC[2, 1] * r1 + R_BC[2, 2] * r2
        d0, d1, d2 = X_W[k, 0] - pc[0], X_W[k, 1] - pc[1], X_W[k, 2] - pc[2]
        nd = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        d0, d1, d2 = d0 / nd, d1 / nd, d2 / nd
        B[0, 0] += d0 * b0
        B[0, 1] += d0 * b1
        B[0, 2] += d0 * b2
        B[1, 0] += d1 * b0
        B[1, 1] += d1 * b1
        B[1, 2] += d1 * b2
        B[2, 0] += d2 * b0
        B[2, 1] += d2 * b1
        B[2, 2] += d2 * b2
    _wahba_from_profile(B, R)


class _StateView:
    """A part of the filter's nominal state ``_x``: read, the live view (reshaped to ``shape``); assigned, written
    into the state in place."""

    def __init__(self, start: int, shape: tuple[int, ...], what: str) -> None:
        self.start, self.stop, self.shape = start, start + int(np.prod(shape)), shape
        self.__doc__ = f"{what}: a view of the live state"

    @overload
    def __get__(self, obj: None, objtype: type | None = None) -> _StateView: ...
    @overload
    def __get__(self, obj: CompiledThrustMEKF, objtype: type | None = None) -> Array: ...
    def __get__(self, obj: CompiledThrustMEKF | None, objtype: type | None = None) -> Array | _StateView:
        if obj is None:
            return self
        return obj._x[self.start:self.stop].reshape(self.shape)

    def __set__(self, obj: CompiledThrustMEKF, value: Array) -> None:
        obj._x[self.start:self.stop].reshape(self.shape)[...] = value


class CompiledThrustMEKF:
    """:class:`~vision_hover.estimation.position_aware.ThrustLandmarkMEKF` on compiled kernels: the same constructor
    (arguments, defaults, validation: it builds the reference once for its checks and initial state), the same
    ``set_specific_thrust``, ``update_gyro``, ``update_landmarks`` and ``estimate``, and :meth:`propagate` for the
    loop (thrust and gyro sample in one call, no estimate built).

    ``R_hat``, ``b_hat``, ``p_hat``, ``v_hat``, ``d_hat`` and ``P`` are views of the live state, updated in place
    by every call (the reference rebinds new arrays): copy what must be kept. Assigning to them writes into the
    state."""

    dim_x = 15

    def __init__(self, K: Array, X_W: Array, o_B: Array, noise: MEKFNoise | None = None,
                 R0_WB: Array | None = None, prior: MEKFPrior | None = None, gravity: float = 9.81,
                 disturbance_W: Array | None = None, disturbance_walk: float = 0.0,
                 disturbance_prior: float = 0.1) -> None:
        ref = ThrustLandmarkMEKF(K, X_W, o_B, noise, R0_WB, prior, gravity, disturbance_W, disturbance_walk,
                                 disturbance_prior)
        self.K = np.ascontiguousarray(ref.K)
        self.X_W = np.ascontiguousarray(ref.X_W)
        self.o_B = np.ascontiguousarray(ref.o_B)
        if self.X_W.ndim != 2 or self.X_W.shape[1] != 3 or self.o_B.shape != (3,) or self.K.shape != (3, 3):
            raise ValueError(f"landmarks X_W must be (N, 3), o_B (3,) and K (3, 3) (got {self.X_W.shape}, "
                             f"{self.o_B.shape}, {self.K.shape})")
        self.noise = ref.noise
        self.gravity = ref.gravity
        self.disturbance_walk = ref.disturbance_walk
        self.disturbance_prior = ref.disturbance_prior
        n = ref.noise
        self._params = np.array([n.gyro_noise**2, n.bias_walk**2, n.accel_noise**2, ref.disturbance_walk**2,
                                 n.pixel_sigma**2, ref.gravity])
        self._x = np.zeros(21)
        self.R_hat = ref.R_hat
        self.d_hat = ref.d_hat
        self._P = np.ascontiguousarray(ref.ekf.P, dtype=float)
        self._aux = np.zeros(8)
        self._aux[_F] = ref.specific_thrust
        self._aux[_RESIDUAL] = np.nan
        self._W = np.empty((18, 15))
        self.position_known = False
        self.updates = 0

    # --- the state: views of the arrays the kernels update ---------------------------------------------------
    R_hat = _StateView(0, (3, 3), "R_WB")
    b_hat = _StateView(9, (3,), "the gyro bias [rad/s] in B")
    p_hat = _StateView(12, (3,), "the position p_W [m]")
    v_hat = _StateView(15, (3,), "the velocity v_W [m/s]")
    d_hat = _StateView(18, (3,), "the external acceleration d [m/s^2] in W")

    @property
    def P(self) -> Array:
        """The error covariance (15, 15) over [dtheta, db, dp, dv, dd]."""
        return self._P

    @property
    def specific_thrust(self) -> float:
        return float(self._aux[_F])

    @property
    def last_residual_px(self) -> float:
        """RMS over the coordinates of the pixel innovation z - h(x) [px] of the last update, before it (nan
        before the first; a frame that does not update leaves it)."""
        return float(self._aux[_RESIDUAL])

    # --- the filter ----------------------------------------------------------------------------------------
    def inflate_covariance(self, factor: float) -> None:
        """P <- factor P, as the reference's."""
        self._P *= float(factor)

    def add_covariance(self, start: int, variance: float) -> None:
        """P[start:start+3, start:start+3] += variance I, as the reference's."""
        for i in range(start, start + 3):
            self._P[i, i] += float(variance)

    def set_specific_thrust(self, f: float) -> None:
        """The specific thrust f = T / m [m/s^2] along +z_B over the next propagation."""
        self._aux[_F] = float(f)

    def propagate(self, t: float, omega_r_B: Array, f: float) -> None:
        """:meth:`set_specific_thrust` (f) and :meth:`update_gyro` (t, omega_r_B) in one kernel call, without
        building the estimate."""
        thrust_propagate(self._x, self._P, self._aux, self._params, self._W, float(t),
                         np.asarray(omega_r_B, dtype=np.float64), float(f))

    def update_gyro(self, t: float, omega_r_B: Array) -> MEKFEstimate:
        """Propagate to ``t`` with the sample ``omega_r_B`` (the rate of the interval ending at t)."""
        self.propagate(t, omega_r_B, self._aux[_F])
        return self.estimate()

    def estimate(self) -> MEKFEstimate:
        t = float(self._aux[_T]) if self._aux[_HAS_T] else 0.0
        return MEKFEstimate(t, self.R_hat.copy(), self.b_hat.copy(), self.p_hat.copy(), self.v_hat.copy())

    def update_landmarks(self, t: float, uv: Array, valid: Array, R_BC: Array) -> bool:
        """A frame taken at ``t``: undistorted pixels uv (N, 2) of landmarks 0..N-1, ``valid`` (N,) which to use,
        camera mounting R_BC (camera -> body). Returns whether the state was updated (False: fewer than two
        landmarks, or the first frame, which sets p_hat), as ThrustLandmarkMEKF.update_landmarks."""
        uv = np.ascontiguousarray(uv, dtype=np.float64)
        valid = np.ascontiguousarray(valid, dtype=np.bool_)
        R_BC = np.ascontiguousarray(R_BC, dtype=np.float64)
        N = self.X_W.shape[0]
        if uv.shape != (N, 2) or valid.shape != (N,) or R_BC.shape != (3, 3):
            raise ValueError(f"update_landmarks: uv must be ({N}, 2), valid ({N},) and R_BC (3, 3) "
                             f"(got {uv.shape}, {valid.shape}, {R_BC.shape})")
        status = thrust_update(self._x, self._P, self._aux, self._params, self._W, self.K, self.X_W, self.o_B,
                               float(t), uv, valid, R_BC, self.position_known)
        if status == 1:
            self.updates += 1
            return True
        if status == 0:  # the first frame: the position from the bearings (Python, once)
            use = valid & np.isfinite(uv).all(axis=1)
            p = position_from_bearings(self.R_hat, uv[use], R_BC, self.o_B, self.K, self.X_W[use])
            if p is not None:
                self.p_hat = p
                self.position_known = True
        return False
