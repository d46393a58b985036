"""Image quantities the controllers use: the image of the landmarks' centroid, the
virtual camera (6.18) and the velocity over height from (6.19) by least squares.

All from undistorted pixels, known landmark coordinates and the attitude estimate;
frames are the thesis's (L: the vehicle's position with the inertial orientation,
z down, so the virtual camera looks along +z).
"""

from __future__ import annotations

import cv2
import numpy as np

from vision_hover.estimation.small_linalg import solve3_into, velocity_lsq, virtual_camera_into

Array = np.ndarray


def centroid_image(uv: Array, X_I: Array) -> Array:
    """Pixel image y_bar of the landmarks' centroid (the inertial origin), exact under
    perspective: the plane-to-image homography H of the four landmarks applied to (0, 0).
    (The mean of the landmark images is not the image of their centroid.)"""
    h = plane_homography(uv, plane_points(X_I)) @ np.array([0.0, 0.0, 1.0])
    return h[:2] / h[2]


def plane_points(X_I: Array) -> Array:
    """The landmarks' plane coordinates (x, y) (N, 2) in single precision, as :func:`plane_homography` takes them."""
    return np.asarray(X_I, dtype=float)[:, :2].astype(np.float32)


def plane_homography(uv: Array, plane_f32: Array) -> Array:
    """OpenCV's homography (3, 3) from the plane points (:func:`plane_points`) to the pixels uv (4, 2) (single
    precision in, as OpenCV's ``getPerspectiveTransform`` takes them)."""
    return cv2.getPerspectiveTransform(plane_f32, np.asarray(uv, dtype=np.float32))


def normalized(uv: Array, K: Array) -> Array:
    """Normalized image coordinates A^-1 [y; 1] (rows (N, 3), last column 1)."""
    uv = np.atleast_2d(np.asarray(uv, dtype=float))
    Y = np.ones((3, len(uv)))
    Y[:2] = uv.T
    out = np.empty((3, len(uv)))
    solve3_into(np.asarray(K, dtype=float), Y, out)
    return out.T


def virtual_camera(y_n: Array, R_LC: Array) -> Array:
    """s_i of (6.18): R_LC [y_i; 1] / (u3^T R_LC [y_i; 1]) for normalized rows y_n (N, 3);
    returns (N, 3) with last column 1, i.e. (x_i/z, y_i/z, 1) of the landmark seen from the camera."""
    y_n = np.atleast_2d(np.asarray(y_n, dtype=float))
    out = np.empty((len(y_n), 3))
    virtual_camera_into(y_n, np.asarray(R_LC, dtype=float), out)
    return out


def velocity_over_height(s: Array, s_dot: Array) -> Array:
    """(v_x, v_y, v_z)/z of the vehicle (thesis axes, z the height) from (6.19) by least squares.

    With l_i = x_i - p the landmark seen from the vehicle and s_i = l_i / z, z = l_i,z > 0,
    the derivative is  s_dot_i,xy = -v_xy / z + s_i,xy v_z / z  (v the vehicle velocity,
    z-down axes), one pair of equations per landmark.
    """
    s = np.ascontiguousarray(np.atleast_2d(s)[:, :2], dtype=float)
    s_dot = np.ascontiguousarray(np.atleast_2d(s_dot)[:, :2], dtype=float)
    if len(s) < 2:  # under-determined: the minimum-norm solution
        A = np.zeros((2 * len(s), 3))
        A[0::2, 0], A[1::2, 1], A[0::2, 2], A[1::2, 2] = -1.0, -1.0, s[:, 0], s[:, 1]
        return np.linalg.lstsq(A, s_dot.reshape(-1), rcond=None)[0]
    w = np.empty(3)
    velocity_lsq(s, s_dot, w)  # the normal equations of the least-squares problem, in closed form
    return w
