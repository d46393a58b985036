"""Per-frame PnP baseline for the attitude observer: the camera attitude from one frame's four
coplanar landmarks by ``cv2.solvePnP`` with IPPE (infinitesimal plane-based pose estimation).

IPPE returns the two poses a planar target admits (the two-fold ambiguity; both reproject
nearly equally well for a small or distant board); each is then refined by Levenberg-Marquardt
(``cv2.solvePnPRefineLM``). We keep the one nearest a prior attitude
when one is given (e.g. the previous frame's solution), else the one with the smaller
reprojection error; candidates that put the camera below the landmark plane (z_W < 0) are
dropped. No gyro, no filtering: this is what the image alone says, frame by frame.
"""

from __future__ import annotations

import cv2
import numpy as np

Array = np.ndarray


def _angle(R_a: Array, R_b: Array) -> float:
    c = (np.trace(R_a @ R_b.T) - 1.0) / 2.0
    return float(np.arccos(np.clip(c, -1.0, 1.0)))


def pnp_candidates(uv_undistorted: Array, K: Array, X_W: Array) -> list[tuple[Array, Array, float]]:
    """Both IPPE solutions as (R_WC, p_WC [m], RMS reprojection error [px]), best first; [] if the
    solver fails. Inputs as for :func:`pnp_camera_attitude`."""
    uv = np.ascontiguousarray(np.asarray(uv_undistorted, dtype=np.float64).reshape(-1, 1, 2))
    X = np.ascontiguousarray(np.asarray(X_W, dtype=np.float64).reshape(-1, 1, 3))
    try:
        n, rvecs, tvecs, _ = cv2.solvePnPGeneric(X, uv, np.asarray(K, dtype=np.float64), None,
                                                     flags=cv2.SOLVEPNP_IPPE)
    except cv2.error:
        return []
    out = []
    Kf = np.asarray(K, dtype=np.float64)
    for k in range(int(n)):
        # IPPE's closed form is not the reprojection optimum (0.3-0.5 px left at 0.1 px noise, degrees
        # of attitude error): polish each candidate by Levenberg-Marquardt.
        rvec, tvec = cv2.solvePnPRefineLM(X, uv, Kf, None, rvecs[k].copy(), tvecs[k].copy())
        proj = cv2.projectPoints(X, rvec, tvec, Kf, None)[0].reshape(-1, 2)
        rms = float(np.sqrt(np.mean(np.sum((proj - uv.reshape(-1, 2)) ** 2, axis=1))))
        R_WC = cv2.Rodrigues(rvec)[0].T
        out.append((R_WC, -R_WC @ tvec.reshape(3), rms))
    out.sort(key=lambda c: c[2])
    return out


def pnp_camera_attitude(uv_undistorted: Array, K: Array, X_W: Array, R_prior_WC: Array | None = None) -> Array | None:
    """Camera attitude R_WC (camera C to world W) from one frame, or None.

    uv_undistorted: (4, 2) undistorted (ideal pinhole) pixels of landmarks 0..3 (OpenCV pixel
    convention); K: (3, 3) calibration; X_W: (4, 3) landmark centres in W [m], coplanar
    (z = 0, world z up); R_prior_WC: an attitude to resolve the planar two-fold ambiguity with
    (the candidate nearest it in geodesic angle wins), None: the smaller reprojection error wins.
    Returns None if any pixel is not finite or no candidate puts the camera above the plane.
    """
    uv = np.asarray(uv_undistorted, dtype=float)
    if uv.shape != (len(X_W), 2) or not np.isfinite(uv).all():
        return None
    cands = [c for c in pnp_candidates(uv, K, X_W) if c[1][2] > 0.0]
    if not cands:
        return None
    if R_prior_WC is not None:
        return min(cands, key=lambda c: _angle(c[0], R_prior_WC))[0]
    return cands[0][0]
