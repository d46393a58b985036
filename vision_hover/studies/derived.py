"""Quantities computed from a run's validated scenario, for the study table (``derived.NAME``).

Each takes the scenario config and returns a float (None where it does not apply). A study names
the ones it wants in ``derived``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np


def observer_condition_6_10(config: Any) -> float | None:
    """The left side of (6.10) over its bound: ||b~(t0)||^2 / (8 - ||R~(t0) - I||_F^2) / k_b.

    Theorem 25 guarantees convergence of the observer where this is below 1. With b^(0) = 0 the bias
    error is the gyro bias, and ||R~ - I||_F^2 = 4 (1 - cos theta) for the initial attitude error angle
    theta (``initial.observer_attitude_error_deg`` is its rotation vector). Kind ``vision`` only.
    """
    if getattr(config, "kind", None) != "vision":
        return None
    theta = np.deg2rad(np.linalg.norm(np.asarray(config.initial.observer_attitude_error_deg, dtype=float)))
    frobenius_sq = 4.0 * (1.0 - np.cos(theta))
    bias_sq = float(np.sum(np.asarray(config.sensors.gyro.bias_B, dtype=float) ** 2))
    return float(bias_sq / (8.0 - frobenius_sq) / config.observer.k_b)


DERIVED: dict[str, Callable[[Any], float | None]] = {
    "observer_condition_6_10": observer_condition_6_10,
}
