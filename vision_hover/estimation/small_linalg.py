"""Fixed-size linear algebra kernels (numba) for the per-frame and per-gyro-sample estimator math.

numpy's per-call overhead (a few microseconds per SVD, solve or small product) dominates
matrices this small; these kernels do the same arithmetic in closed form, without allocation
beyond their outputs. They are checked against the numpy formulations in tests/test_small_linalg.py.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

Array = np.ndarray


@njit(cache=True, error_model="numpy")
def solve3_into(A: Array, b: Array, x: Array) -> None:  # pragma: no cover - compiled
    """x = A^-1 b for a 3x3 A and b of shape (3, m): Gaussian elimination with partial pivoting
    (as LAPACK's gesv); ``x`` (3, m) is written."""
    a = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            a[i, j] = A[i, j]
    m = b.shape[1]
    for i in range(3):
        for j in range(m):
            x[i, j] = b[i, j]
    for k in range(2):
        p = k
        for i in range(k + 1, 3):
            if abs(a[i, k]) > abs(a[p, k]):
                p = i
        if p != k:
            for j in range(3):
                a[k, j], a[p, j] = a[p, j], a[k, j]
            for j in range(m):
                x[k, j], x[p, j] = x[p, j], x[k, j]
        for i in range(k + 1, 3):
            f = a[i, k] / a[k, k]
            for j in range(k + 1, 3):
                a[i, j] -= f * a[k, j]
            for j in range(m):
                x[i, j] -= f * x[k, j]
    for j in range(m):
        x[2, j] = x[2, j] / a[2, 2]
        x[1, j] = (x[1, j] - a[1, 2] * x[2, j]) / a[1, 1]
        x[0, j] = (x[0, j] - a[0, 1] * x[1, j] - a[0, 2] * x[2, j]) / a[0, 0]


@njit(cache=True, error_model="numpy")
def _det3(a00, a01, a02, a10, a11, a12, a20, a21, a22):  # pragma: no cover - compiled
    return a00 * (a11 * a22 - a12 * a21) - a01 * (a10 * a22 - a12 * a20) + a02 * (a10 * a21 - a11 * a20)


@njit(cache=True, error_model="numpy")
def null_vector_3x4(M: Array, out: Array) -> None:  # pragma: no cover - compiled
    """Unit vector spanning ker M of a rank-3 (3, 4) matrix: the signed 3x3 minors (generalized
    cross product of the rows), normalized. Equals the last right singular vector up to sign."""
    d0 = _det3(M[0, 1], M[0, 2], M[0, 3], M[1, 1], M[1, 2], M[1, 3], M[2, 1], M[2, 2], M[2, 3])
    d1 = _det3(M[0, 0], M[0, 2], M[0, 3], M[1, 0], M[1, 2], M[1, 3], M[2, 0], M[2, 2], M[2, 3])
    d2 = _det3(M[0, 0], M[0, 1], M[0, 3], M[1, 0], M[1, 1], M[1, 3], M[2, 0], M[2, 1], M[2, 3])
    d3 = _det3(M[0, 0], M[0, 1], M[0, 2], M[1, 0], M[1, 1], M[1, 2], M[2, 0], M[2, 1], M[2, 2])
    out[0], out[1], out[2], out[3] = d0, -d1, d2, -d3
    n2 = d0 * d0 + d1 * d1 + d2 * d2 + d3 * d3
    n = math.sqrt(n2)
    for j in range(4):
        out[j] /= n


@njit(cache=True, error_model="numpy")
def landmark_directions_into(uv: Array, K: Array, rho: Array, out: Array) -> None:  # pragma: no cover - compiled
    """Lemma 24 / (6.5) for N = 4: the columns (3, 4) of ``out`` are {}^C x_bar_i, from pixels uv (4, 2),
    calibration K and rho spanning ker [X; 1^T] (see :func:`landmark_attitude.camera_landmark_directions`)."""
    Y = np.empty((3, 4))
    for i in range(4):
        Y[0, i] = uv[i, 0]
        Y[1, i] = uv[i, 1]
        Y[2, i] = 1.0
    sigma = np.empty(4)
    null_vector_3x4(Y, sigma)
    Yn = np.empty((3, 4))
    solve3_into(K, Y, Yn)
    ratio = np.empty(4)
    for i in range(4):
        w = sigma[i] / rho[i]
        ratio[i] = rho[i] / sigma[i]
        for r in range(3):
            Yn[r, i] *= w
    # M = Yn D (I - 11^T / N): subtract the row means
    for r in range(3):
        mean = (Yn[r, 0] + Yn[r, 1] + Yn[r, 2] + Yn[r, 3]) / 4.0
        for i in range(4):
            out[r, i] = Yn[r, i] - mean
    ratio.sort()
    med = 0.5 * (ratio[1] + ratio[2])
    sign_mu = 1.0 if med > 0 else (-1.0 if med < 0 else (med if med != med else 0.0))
    for i in range(4):
        n = math.sqrt(out[0, i] * out[0, i] + out[1, i] * out[1, i] + out[2, i] * out[2, i])
        for r in range(3):
            out[r, i] = sign_mu * out[r, i] / n


@njit(cache=True, error_model="numpy")
def attitude_from_bars(I_bar: Array, C: Array, R: Array) -> bool:  # pragma: no cover - compiled
    """R = I_bar C_bar^dagger with C_bar = [C, c_1 x c_2] (3, 5) of full row rank, by
    C_bar^dagger = C_bar^T (C_bar C_bar^T)^-1. Returns False (R unset) when C_bar C_bar^T is
    near singular, where the caller falls back to the SVD pseudo-inverse."""
    Cb = np.empty((3, 5))
    for r in range(3):
        for i in range(4):
            Cb[r, i] = C[r, i]
    Cb[0, 4] = C[1, 0] * C[2, 1] - C[2, 0] * C[1, 1]
    Cb[1, 4] = C[2, 0] * C[0, 1] - C[0, 0] * C[2, 1]
    Cb[2, 4] = C[0, 0] * C[1, 1] - C[1, 0] * C[0, 1]
    G = np.zeros((3, 3))
    A = np.zeros((3, 3))
    for r in range(3):
        for c in range(3):
            g = 0.0
            a = 0.0
            for k in range(5):
                g += Cb[r, k] * Cb[c, k]
                a += I_bar[r, k] * Cb[c, k]
            G[r, c] = g
            A[r, c] = a
    # adjugate of the symmetric G
    i00 = G[1, 1] * G[2, 2] - G[1, 2] * G[2, 1]
    i01 = G[0, 2] * G[2, 1] - G[0, 1] * G[2, 2]
    i02 = G[0, 1] * G[1, 2] - G[0, 2] * G[1, 1]
    i11 = G[0, 0] * G[2, 2] - G[0, 2] * G[2, 0]
    i12 = G[0, 2] * G[1, 0] - G[0, 0] * G[1, 2]
    i22 = G[0, 0] * G[1, 1] - G[0, 1] * G[1, 0]
    det = G[0, 0] * i00 + G[0, 1] * i01 + G[0, 2] * i02
    tr = G[0, 0] + G[1, 1] + G[2, 2]
    if not det > 1e-9 * tr * tr * tr:
        return False
    inv = np.empty((3, 3))
    inv[0, 0], inv[0, 1], inv[0, 2] = i00 / det, i01 / det, i02 / det
    inv[1, 0], inv[1, 1], inv[1, 2] = i01 / det, i11 / det, i12 / det
    inv[2, 0], inv[2, 1], inv[2, 2] = i02 / det, i12 / det, i22 / det
    for r in range(3):
        for c in range(3):
            R[r, c] = A[r, 0] * inv[0, c] + A[r, 1] * inv[1, c] + A[r, 2] * inv[2, c]
    return True


@njit(cache=True, error_model="numpy")
def exp_so3_into(w0: float, w1: float, w2: float, E: Array) -> None:  # pragma: no cover - compiled
    """E = exp(S(w)) by the Rodrigues formula (as :func:`vision_hover.geometry.rotations.exp_so3`)."""
    theta = math.sqrt(w0 * w0 + w1 * w1 + w2 * w2)
    # K = S(w); K @ K = w w^T - |w|^2 I
    k01, k02, k10, k12, k20, k21 = -w2, w1, w2, -w0, -w1, w0
    q00 = k01 * k10 + k02 * k20
    q01 = k02 * k21
    q02 = k01 * k12
    q10 = k12 * k20
    q11 = k10 * k01 + k12 * k21
    q12 = k10 * k02
    q20 = k21 * k10
    q21 = k20 * k01
    q22 = k20 * k02 + k21 * k12
    if theta < 1e-8:
        a, b = 1.0, 0.5
    else:
        a, b = math.sin(theta) / theta, (1.0 - math.cos(theta)) / theta**2
    E[0, 0] = 1.0 + b * q00
    E[0, 1] = a * k01 + b * q01
    E[0, 2] = a * k02 + b * q02
    E[1, 0] = a * k10 + b * q10
    E[1, 1] = 1.0 + b * q11
    E[1, 2] = a * k12 + b * q12
    E[2, 0] = a * k20 + b * q20
    E[2, 1] = a * k21 + b * q21
    E[2, 2] = 1.0 + b * q22


@njit(cache=True, error_model="numpy")
def _mul3_into(A: Array, B: Array, C: Array) -> None:  # pragma: no cover - compiled
    for r in range(3):
        for c in range(3):
            C[r, c] = A[r, 0] * B[0, c] + A[r, 1] * B[1, c] + A[r, 2] * B[2, c]


@njit(cache=True, error_model="numpy")
def observer_step(
    R_hat: Array,
    b_hat: Array,
    R_meas: Array,
    omega_r: Array,
    dt: float,
    dt_meas: float,
    k_omega: float,
    k_b: float,
    corrected: bool,
    carry: bool,
    R_out: Array,
    b_out: Array,
    R_meas_out: Array,
) -> None:  # pragma: no cover - compiled
    """One gyro step of (6.3), (6.7), (6.8) (see :meth:`AttitudeObserver.update_gyro`): writes
    R_hat exp(S(omega_hat dt)), b_hat + k_b s_omega dt and, if ``carry``, R_m exp(S((omega_r - b) dt_meas))."""
    s0 = s1 = s2 = 0.0
    if corrected:
        # s_omega = S^-1(A - A^T), A = R_m^T R_hat: only A's off-diagonal entries are needed
        a01 = R_meas[0, 0] * R_hat[0, 1] + R_meas[1, 0] * R_hat[1, 1] + R_meas[2, 0] * R_hat[2, 1]
        a02 = R_meas[0, 0] * R_hat[0, 2] + R_meas[1, 0] * R_hat[1, 2] + R_meas[2, 0] * R_hat[2, 2]
        a10 = R_meas[0, 1] * R_hat[0, 0] + R_meas[1, 1] * R_hat[1, 0] + R_meas[2, 1] * R_hat[2, 0]
        a12 = R_meas[0, 1] * R_hat[0, 2] + R_meas[1, 1] * R_hat[1, 2] + R_meas[2, 1] * R_hat[2, 2]
        a20 = R_meas[0, 2] * R_hat[0, 0] + R_meas[1, 2] * R_hat[1, 0] + R_meas[2, 2] * R_hat[2, 0]
        a21 = R_meas[0, 2] * R_hat[0, 1] + R_meas[1, 2] * R_hat[1, 1] + R_meas[2, 2] * R_hat[2, 1]
        s0 = 0.5 * ((a21 - a12) - (a12 - a21))
        s1 = 0.5 * ((a02 - a20) - (a20 - a02))
        s2 = 0.5 * ((a10 - a01) - (a01 - a10))
    E = np.empty((3, 3))
    exp_so3_into(
        (omega_r[0] - b_hat[0] - k_omega * s0) * dt,
        (omega_r[1] - b_hat[1] - k_omega * s1) * dt,
        (omega_r[2] - b_hat[2] - k_omega * s2) * dt,
        E,
    )
    _mul3_into(R_hat, E, R_out)
    b_out[0] = b_hat[0] + k_b * s0 * dt
    b_out[1] = b_hat[1] + k_b * s1 * dt
    b_out[2] = b_hat[2] + k_b * s2 * dt
    if carry:
        h = max(dt_meas, 0.0)
        exp_so3_into((omega_r[0] - b_out[0]) * h, (omega_r[1] - b_out[1]) * h, (omega_r[2] - b_out[2]) * h, E)
        _mul3_into(R_meas, E, R_meas_out)


@njit(cache=True, error_model="numpy")
def velocity_lsq(s: Array, s_dot: Array, w: Array) -> None:  # pragma: no cover - compiled
    """Least-squares w of (6.19) (see :func:`image_geometry.velocity_over_height`) by the normal
    equations of its (2N, 3) system A = [[-1, 0, s_x], [0, -1, s_y]] per point."""
    n = s.shape[0]
    sx = sy = ss = bx = by = sb = 0.0
    for i in range(n):
        sx += s[i, 0]
        sy += s[i, 1]
        ss += s[i, 0] * s[i, 0] + s[i, 1] * s[i, 1]
        bx += s_dot[i, 0]
        by += s_dot[i, 1]
        sb += s[i, 0] * s_dot[i, 0] + s[i, 1] * s_dot[i, 1]
    N = np.empty((3, 3))
    N[0, 0], N[0, 1], N[0, 2] = n, 0.0, -sx
    N[1, 0], N[1, 1], N[1, 2] = 0.0, n, -sy
    N[2, 0], N[2, 1], N[2, 2] = -sx, -sy, ss
    rhs = np.empty((3, 1))
    rhs[0, 0], rhs[1, 0], rhs[2, 0] = -bx, -by, sb
    out = np.empty((3, 1))
    solve3_into(N, rhs, out)
    w[0], w[1], w[2] = out[0, 0], out[1, 0], out[2, 0]


@njit(cache=True, error_model="numpy")
def virtual_camera_into(y_n: Array, R_LC: Array, s: Array) -> None:  # pragma: no cover - compiled
    """s_i of (6.18) for normalized rows y_n (N, 3) into s (N, 3): R_LC y_i / (u3^T R_LC y_i)."""
    for r in range(y_n.shape[0]):
        x0, x1, x2 = y_n[r, 0], y_n[r, 1], y_n[r, 2]
        a = x0 * R_LC[0, 0] + x1 * R_LC[0, 1] + x2 * R_LC[0, 2]
        b = x0 * R_LC[1, 0] + x1 * R_LC[1, 1] + x2 * R_LC[1, 2]
        c = x0 * R_LC[2, 0] + x1 * R_LC[2, 1] + x2 * R_LC[2, 2]
        s[r, 0], s[r, 1], s[r, 2] = a / c, b / c, c / c


@njit(cache=True, error_model="numpy")
def virtual_images_into(uv: Array, y_bar: Array, K: Array, R_LC: Array, s: Array) -> None:  # pragma: no cover
    """Virtual-camera images (6.18) of undistorted pixels uv (N, 2) and y_bar (2,) into s (N + 1, 3)
    (last row: y_bar's): normalized coordinates K^-1 [y; 1] (:func:`solve3_into`), then
    :func:`virtual_camera_into`."""
    n = uv.shape[0]
    Y = np.ones((3, n + 1))
    for r in range(n):
        Y[0, r], Y[1, r] = uv[r, 0], uv[r, 1]
    Y[0, n], Y[1, n] = y_bar[0], y_bar[1]
    X = np.empty((3, n + 1))
    solve3_into(K, Y, X)
    virtual_camera_into(X.T, R_LC, s)
