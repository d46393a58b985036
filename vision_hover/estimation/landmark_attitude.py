"""Camera attitude from the image of four coplanar landmarks: Lemma 24, (6.5), and the
relation {}^I_C R = {}^I X_bar {}^C X_bar^dagger of Section 6.2.1.

Inputs: undistorted pixel coordinates y_i (N=4, 2), the calibration A = K, and the
landmark coordinates x_i in the inertial frame (centroid at the origin, in the z = 0
plane, Assumption 23). Only image coordinates and known quantities are used.

For N = 4 the per-frame math runs in closed form (:mod:`small_linalg`: ker Y of the 3x4 Y by
its signed minors, X_bar^dagger = X_bar^T (X_bar X_bar^T)^-1); the landmark-only quantities
(rho, {}^I X_bar) are computed once per landmark set.
"""

from __future__ import annotations

import numpy as np

from vision_hover.estimation.small_linalg import attitude_from_bars, landmark_directions_into

Array = np.ndarray


def _null_vector(M: Array) -> Array:
    """Unit vector spanning the (numerical) null space of M (the last right singular vector)."""
    return np.linalg.svd(M)[2][-1]


def _with_cross(V: Array) -> Array:
    """[v_1 ... v_N, v_1 x v_2]: the extended matrix X_bar of Section 6.2.1."""
    return np.column_stack([V, np.cross(V[:, 0], V[:, 1])])


class _LandmarkTerms:
    """rho spanning ker [X; 1^T] (Lemma 24) and {}^I X_bar, for one landmark set."""

    __slots__ = ("I_bar", "key", "rho")

    def __init__(self, X: Array) -> None:
        self.key = X.tobytes()
        n = X.shape[0]
        self.rho = _null_vector(np.vstack([X.T, np.ones(n)]))
        self.I_bar = np.ascontiguousarray(_with_cross((X / np.linalg.norm(X, axis=1, keepdims=True)).T))


_terms: _LandmarkTerms | None = None


def landmark_terms(X: Array) -> _LandmarkTerms:
    """rho and {}^I X_bar of the landmark set X (N, 3) (kept for the last set asked for)."""
    global _terms
    if _terms is None or _terms.key != X.tobytes():
        _terms = _LandmarkTerms(X)
    return _terms


def camera_landmark_directions(uv: Array, K: Array, X_I: Array) -> Array:
    """The normalized readings {}^C x_bar_i = {}^I_C R^T {}^I x_bar_i of (6.5), as columns (3, N).

    Lemma 24: sigma spans ker Y, rho spans ker [X; 1^T]; then
    mu {}^I_C R^T X = A^-1 Y D_rho^-1 D_sigma (I - 11^T / N), and sign(mu) = sign(rho_i / sigma_i).
    """
    uv = np.asarray(uv, dtype=float)
    X = np.asarray(X_I, dtype=float)
    n = X.shape[0]
    if n == 4:
        out = np.empty((3, 4))
        landmark_directions_into(np.ascontiguousarray(uv), np.asarray(K, dtype=float), landmark_terms(X).rho, out)
        return out
    Y = np.vstack([uv.T, np.ones(n)])
    sigma = _null_vector(Y)
    rho = _null_vector(np.vstack([X.T, np.ones(n)]))
    Yn = np.linalg.solve(K, Y)
    centre = np.eye(n) - np.ones((n, n)) / n
    M = Yn @ np.diag(sigma / rho) @ centre  # columns: mu {}^I_C R^T x_i
    sign_mu = np.sign(np.median(rho / sigma))
    return sign_mu * M / np.linalg.norm(M, axis=0)


def camera_attitude(uv: Array, K: Array, X_I: Array) -> Array:
    """{}^I_C R = {}^I X_bar {}^C X_bar^dagger (Moore-Penrose inverse); exactly a rotation for
    noise-free measurements, close to one otherwise (not re-projected, as in the thesis)."""
    X = np.asarray(X_I, dtype=float)
    C = camera_landmark_directions(uv, K, X)
    if X.shape[0] == 4:
        I_bar = landmark_terms(X).I_bar
        R = np.empty((3, 3))
        if attitude_from_bars(I_bar, C, R):
            return R
    else:
        I_bar = _with_cross((X / np.linalg.norm(X, axis=1, keepdims=True)).T)
    return I_bar @ np.linalg.pinv(_with_cross(C))
