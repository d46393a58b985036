"""Baselines for the observer: what the image alone and what the gyros alone give.

- ``pnp``: per frame with all four landmarks identified, R_WB = R_WC R_BC^T with R_WC from
  :func:`vision_hover.estimation.pnp_baseline.pnp_camera_attitude` (the previous frame's solution
  resolves the two-fold ambiguity); no filtering, no gyro.
- ``gyro_only``: the raw (biased) gyro integrated from the observer's initial estimate,
  R_k = R_{k-1} exp(S(omega_r,k) dt_k) (the observer's discretisation without correction).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vision_hover.estimation.pnp_baseline import pnp_camera_attitude
from vision_hover.geometry.rotations import exp_so3

Array = np.ndarray


@dataclass(frozen=True)
class Track:
    """Attitude estimates R_WB (K, 3, 3) at times t (K,) [s], with the indices of the input
    samples they belong to."""

    t: Array
    R_WB: Array
    index: Array


def pnp_track(t: Array, uv: Array, valid: Array, R_BC: Array, K: Array, X_W: Array) -> Track:
    """The PnP baseline over frames (t (M,), uv (M, 4, 2), valid (M, 4), R_BC (M, 3, 3))."""
    out_t, out_R, out_i = [], [], []
    prior = None
    for k in range(len(t)):
        if not valid[k].all():
            continue
        R_WC = pnp_camera_attitude(uv[k], K, X_W, prior)
        if R_WC is None:
            continue
        prior = R_WC
        out_t.append(t[k])
        out_R.append(R_WC @ R_BC[k].T)
        out_i.append(k)
    return Track(np.asarray(out_t, dtype=float), np.asarray(out_R).reshape(-1, 3, 3), np.asarray(out_i, dtype=int))


def gyro_only_track(t: Array, omega_r: Array, R0: Array) -> Track:
    """The gyro-only baseline over samples (t (N,), omega_r (N, 3) [rad/s]) from R0."""
    R = np.empty((len(t), 3, 3))
    current = np.asarray(R0, dtype=float)
    for k in range(len(t)):
        if k > 0:
            current = current @ exp_so3(omega_r[k] * (t[k] - t[k - 1]))
        R[k] = current
    return Track(np.asarray(t, dtype=float), R, np.arange(len(t)))
