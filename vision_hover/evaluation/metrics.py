"""Attitude and bias error statistics.

The attitude error of an estimate R_est against the truth R is the geodesic angle of
R^T R_est (what ``evo_ape -r angle_deg`` computes from TUM files); convergence time: the first
time after which the error stays below a threshold, from the first sample.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from vision_hover.episode.vision_metrics import attitude_error_summary, settling_time

Array = np.ndarray


def attitude_error_deg(R_est: Array, R_true: Array) -> Array:
    """Geodesic angle [deg] between stacks (N, 3, 3) of estimated and true rotations B -> W."""
    if len(R_est) == 0:
        return np.zeros(0)
    E = Rotation.from_matrix(R_true).inv() * Rotation.from_matrix(R_est)
    return np.rad2deg(E.magnitude())


def error_stats(err: Array) -> dict[str, Any]:
    """RMS, median and max [deg] of an error series, and its sample count (None when empty)."""
    if len(err) == 0:
        return {"rms_deg": None, "median_deg": None, "max_deg": None, "samples": 0}
    return {"rms_deg": float(np.sqrt(np.mean(err**2))), "median_deg": float(np.median(err)),
            "max_deg": float(np.max(err)), "samples": len(err)}


def convergence_time(t: Array, err: Array, threshold_deg: float) -> float | None:
    """Time [s] after the first sample from which ``err`` stays below ``threshold_deg`` (None: never)."""
    if len(t) == 0:
        return None
    t_settle = settling_time(t, err, threshold_deg)
    return None if t_settle is None else float(t_settle - t[0])


def window_stats(t: Array, err: Array, t_half: float, t_from: float | None) -> dict[str, Any]:
    """:func:`~vision_hover.episode.vision_metrics.attitude_error_summary` (second half from
    ``t_half``, and whole run) and ``attitude_error_after_convergence``: :func:`error_stats` from
    ``t_from`` on (absolute seconds; None: never converged, empty)."""
    after = error_stats(err[t >= t_from]) if t_from is not None else error_stats(np.zeros(0))
    return {**attitude_error_summary(t, err, t_half), "attitude_error_after_convergence": after}
