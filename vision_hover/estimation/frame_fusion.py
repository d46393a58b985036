"""The onboard estimator's frame step in two compiled calls (:meth:`OnboardEstimator.update_frame` for a full set
of four landmarks, where numpy's small products round in a way the kernels reproduce:
:func:`~vision_hover.geometry.small_products.blas_rounding`).

- :func:`frame_attitude`: the camera attitude of Lemma 24 / (6.5) (:func:`small_linalg.landmark_directions_into`,
  :func:`small_linalg.attitude_from_bars`) and the measured body attitude R_m = R_WC R_BC(alpha, beta)^T;
- :func:`frame_image`: the virtual camera (6.18) with R_LC = F R_WB F R_BC_thesis(alpha, beta)
  (:func:`small_linalg.virtual_images_into`), the rate filter of the image channels
  (:func:`rate_filters.cv_filter_update`) and the velocity over height (6.19) (:func:`small_linalg.velocity_lsq`).

The same operations in the same order as the numpy steps they replace (``OnboardEstimator.update_frame``'s
reference path, kept for the other cases): the hover's log is unchanged bit for bit (docs/rendering.md).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from vision_hover.estimation.rate_filters import cv_filter_update
from vision_hover.estimation.small_linalg import (
    attitude_from_bars,
    landmark_directions_into,
    velocity_lsq,
    virtual_images_into,
)
from vision_hover.geometry.small_products import mm3_into, mv3_into

Array = np.ndarray


@njit(cache=True, error_model="numpy")
def frame_attitude(uv: Array, K: Array, rho: Array, I_bar: Array, alpha: float, beta: float, fused: bool,
                   R_meas: Array) -> bool:  # pragma: no cover - compiled
    """R_m = R_WC R_BC(alpha, beta)^T into ``R_meas`` from four undistorted pixels ``uv`` (4, 2) (``camera_attitude``
    with the landmark terms rho, I_bar); False where C_bar C_bar^T is near singular (``R_meas`` unset: the caller
    takes the SVD pseudo-inverse)."""
    C, R_WC = np.empty((3, 4)), np.empty((3, 3))
    landmark_directions_into(uv, K, rho, C)
    if not attitude_from_bars(I_bar, C, R_WC):
        return False
    ca, sa, cb, sb = math.cos(alpha), math.sin(alpha), math.cos(beta), math.sin(beta)
    M = np.empty((3, 3))  # camera.gimbal.R_BC(alpha, beta)
    M[0, 0], M[0, 1], M[0, 2] = cb, 0.0, sb
    M[1, 0], M[1, 1], M[1, 2] = -sa * sb, -ca, sa * cb
    M[2, 0], M[2, 1], M[2, 2] = ca * sb, -sa, -ca * cb
    mm3_into(R_WC, M.T, R_meas, fused)
    return True


@njit(cache=True, error_model="numpy")
def frame_image(uv: Array, H: Array, K: Array, R_WB: Array, alpha: float, beta: float, fused: bool, y_bar: Array,
                s_all: Array, x: Array, P: Array, first: bool, dt: float, q: Array, r: float,
                w: Array) -> None:  # pragma: no cover - compiled
    """The centroid's image y_bar (2,) from the plane homography H (``image_geometry.centroid_image``: H (0, 0, 1)
    normalized); the virtual images (6.18) of the N landmarks and their centroid into ``s_all`` (N + 1, 3), with
    R_LC = world_to_thesis_rotation(R_WB) R_BC_thesis(alpha, beta); their x, y fused into the rate filter's
    state (x (2, 2N), P (4,): :func:`cv_filter_update` with ``first``, ``dt``, ``q``, ``r``); the velocity over
    height w (3,) by (6.19) from the filtered rates."""
    e3, h = np.zeros(3), np.empty(3)
    e3[2] = 1.0
    mv3_into(H, e3, h, fused)
    y_bar[0], y_bar[1] = h[0] / h[2], h[1] / h[2]
    ca, sa, cb, sb = math.cos(alpha), math.sin(alpha), math.cos(beta), math.sin(beta)
    M = np.empty((3, 3))  # camera.gimbal.R_BC_thesis(alpha, beta)
    M[0, 0], M[0, 1], M[0, 2] = cb, 0.0, sb
    M[1, 0], M[1, 1], M[1, 2] = sa * sb, ca, -sa * cb
    M[2, 0], M[2, 1], M[2, 2] = -ca * sb, sa, ca * cb
    T = np.empty((3, 3))  # F R_WB F, F = diag(1, -1, -1): entries 01, 02, 10, 20 times -1
    for i in range(3):
        for j in range(3):
            T[i, j] = R_WB[i, j] * (1.0 if (i == 0) == (j == 0) else -1.0)
    R_LC = np.empty((3, 3))
    mm3_into(T, M, R_LC, fused)
    virtual_images_into(uv, y_bar, K, R_LC, s_all)
    n = s_all.shape[0] - 1
    z = np.empty(2 * n)
    for i in range(n):
        z[2 * i], z[2 * i + 1] = s_all[i, 0], s_all[i, 1]
    cv_filter_update(x, P, z, first, dt, q, r)
    velocity_lsq(s_all[:n], x[1].reshape((n, 2)), w)
