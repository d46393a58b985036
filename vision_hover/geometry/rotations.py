"""Rotation helpers on SO(3).

Convention (docs/conventions.md): ``R_AB`` rotates coordinates from frame B to
frame A, so ``R_WB`` is the thesis's :math:`{}^I_B R`. Quaternions only appear
where the thesis uses them (Section 6.4); they are scalar-first ``(q0, q1, q2, q3)``
as in the thesis, and converted from/to scipy's scalar-last form here only.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from scipy.spatial.transform import Rotation

Array = np.ndarray


def skew(a: Array) -> Array:
    """S(a): the skew-symmetric matrix with S(a) b = a x b."""
    x, y, z = np.asarray(a, dtype=float)
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def vee(M: Array) -> Array:
    """S^{-1}: the vector of a skew-symmetric matrix (uses the antisymmetric part)."""
    M = np.asarray(M, dtype=float)
    return 0.5 * np.array([M[2, 1] - M[1, 2], M[0, 2] - M[2, 0], M[1, 0] - M[0, 1]])


def Rx(angle: float) -> Array:
    """Rotation about the x axis by ``angle`` rad."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def Ry(angle: float) -> Array:
    """Rotation about the y axis by ``angle`` rad."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def Rz(angle: float) -> Array:
    """Rotation about the z axis by ``angle`` rad."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rotation_from_rpy_deg(rpy_deg: Array | tuple[float, float, float]) -> Array:
    """R_WB = Rz(yaw) Ry(pitch) Rx(roll) from (roll, pitch, yaw) in degrees: the roll-pitch-yaw of
    every scenario's ``initial.rpy_deg`` (and the truth-fed ``target.rpy_deg``). Rotations about the
    fixed axes x, then y, then z (extrinsic x-y-z, scipy's ``Rotation.from_euler("xyz", ...)``; the
    two agree to a few 1e-16, tests/test_geometry.py)."""
    r, p, y = np.radians(np.asarray(rpy_deg, dtype=float))
    return Rz(y) @ Ry(p) @ Rx(r)


def project_to_so3(M: Array) -> Array:
    """Closest rotation to ``M`` in the Frobenius norm (SVD, det fixed to +1)."""
    U, _, Vt = np.linalg.svd(np.asarray(M, dtype=float))
    D = np.diag([1.0, 1.0, np.sign(np.linalg.det(U @ Vt))])
    return U @ D @ Vt


def angle_between(R_a: Array, R_b: Array) -> float | Array:
    """Geodesic angle (rad) of ``R_a R_b^T``; accepts stacks of shape (..., 3, 3)."""
    R_a, R_b = np.asarray(R_a), np.asarray(R_b)
    R_err = R_a @ np.swapaxes(R_b, -1, -2)
    cos = (np.trace(R_err, axis1=-2, axis2=-1) - 1.0) / 2.0
    return np.arccos(np.clip(cos, -1.0, 1.0))


_ORTHOGONAL_ATOL = 5e-13
"""Largest |R R^T - I| entry for which :func:`quat_from_rotation` uses its closed form; SciPy
orthogonalizes (SVD) from about 1e-12, so below half that both give the same bits."""


@njit(cache=True)
def shepperd_quat(m00: float, m01: float, m02: float, m10: float, m11: float, m12: float, m20: float, m21: float,
                  m22: float) -> tuple[bool, float, float, float, float]:  # pragma: no cover - compiled
    """``(ok, w, x, y, z)``: the unit quaternion of the rotation with these entries, scalar first, w >= 0,
    by SciPy's arithmetic (Shepperd's method: the largest of R00, R11, R22 and the trace picks the branch,
    the first on ties; then the same normalization); ``ok`` False, with zeros, where the matrix is further
    than :data:`_ORTHOGONAL_ATOL` from orthogonal or not a rotation (det <= 0, NaN), where SciPy would
    orthogonalize or raise. One source for :func:`quat_from_rotation` (as plain Python, ``py_func``) and
    the compiled controller (:mod:`vision_hover.control.vision_kernel`)."""
    e0 = m00 * m00 + m01 * m01 + m02 * m02 - 1.0
    e1 = m10 * m10 + m11 * m11 + m12 * m12 - 1.0
    e2 = m20 * m20 + m21 * m21 + m22 * m22 - 1.0
    e3 = m00 * m10 + m01 * m11 + m02 * m12
    e4 = m00 * m20 + m01 * m21 + m02 * m22
    e5 = m10 * m20 + m11 * m21 + m12 * m22
    det = m00 * (m11 * m22 - m12 * m21) - m01 * (m10 * m22 - m12 * m20) + m02 * (m10 * m21 - m11 * m20)
    worst = max(abs(e0), abs(e1), abs(e2), abs(e3), abs(e4), abs(e5))
    if not det > 0.0 or not worst <= _ORTHOGONAL_ATOL:
        return False, 0.0, 0.0, 0.0, 0.0
    tr = m00 + m11 + m22
    if m00 >= m11 and m00 >= m22 and m00 >= tr:
        x, y, z, w = 1.0 - tr + 2.0 * m00, m10 + m01, m20 + m02, m21 - m12
    elif m11 >= m22 and m11 >= tr:
        x, y, z, w = m10 + m01, 1.0 - tr + 2.0 * m11, m21 + m12, m02 - m20
    elif m22 >= tr:
        x, y, z, w = m20 + m02, m21 + m12, 1.0 - tr + 2.0 * m22, m10 - m01
    else:
        x, y, z, w = m21 - m12, m02 - m20, m10 - m01, 1.0 + tr
    n = math.sqrt(x * x + y * y + z * z + w * w)
    x, y, z, w = x / n, y / n, z / n, w / n
    if not w >= 0:
        return True, -w, -x, -y, -z
    return True, w, x, y, z


def quat_from_rotation(R: Array) -> Array:
    """Unit quaternion ``(q0, q1, q2, q3)``, scalar first, with q0 >= 0.

    SciPy's ``Rotation.from_matrix`` bit for bit, without its per-call overhead (~0.7 ms): the closed
    form :func:`shepperd_quat`, run as plain Python. A matrix further than :data:`_ORTHOGONAL_ATOL` from
    orthogonal (SciPy orthogonalizes it first), or not a rotation (SciPy raises), goes to SciPy."""
    ok, w, x, y, z = shepperd_quat.py_func(*np.asarray(R, dtype=float).ravel().tolist())
    if ok:
        return np.array([w, x, y, z])
    x, y, z, w = Rotation.from_matrix(R).as_quat()  # scipy: scalar last; also its checks and errors
    return np.array([w, x, y, z]) if w >= 0 else np.array([-w, -x, -y, -z])


def rotation_from_quat(q: Array) -> Array:
    """Rotation matrix of the scalar-first unit quaternion ``q``."""
    w, x, y, z = q
    return Rotation.from_quat([x, y, z, w]).as_matrix()  # scipy: scalar last


def exp_so3(w: Array) -> Array:
    """exp(S(w)) by the Rodrigues formula: the rotation by |w| rad about w (float arithmetic:
    I + a S(w) + b S(w)^2, S(w)^2 = w w^T - |w|^2 I)."""
    x, y, z = (float(v) for v in w)
    theta = math.sqrt(x * x + y * y + z * z)
    if theta < 1e-8:
        a, b = 1.0, 0.5
    else:
        a, b = math.sin(theta) / theta, (1.0 - math.cos(theta)) / theta**2
    xx, yy, zz = -(y * y) - z * z, -(x * x) - z * z, -(x * x) - y * y
    xy, xz, yz = x * y, x * z, y * z
    return np.array(
        [
            [1.0 + b * xx, -a * z + b * xy, a * y + b * xz],
            [a * z + b * xy, 1.0 + b * yy, -a * x + b * yz],
            [-a * y + b * xz, a * x + b * yz, 1.0 + b * zz],
        ]
    )
