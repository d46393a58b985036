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


def observer_schedule_condition(config: Any) -> float | None:
    """With a gain schedule (``observer.t_switch``), V_1(t0) / (4 min(1, k_b_after / k_b)): below 1, (6.10)
    holds at the start with k_b and at the switch with k_b_after whatever the first piece does
    (:func:`~vision_hover.estimation.attitude_observer.schedule_condition`, docs/observer.md). With
    b^(0) = 0, V_1(t0) = 2 (1 - cos theta) + |b|^2 / (2 k_b). Kind ``vision`` with a schedule only."""
    if getattr(config, "kind", None) != "vision" or config.observer.t_switch is None:
        return None
    o = config.observer
    theta = np.deg2rad(np.linalg.norm(np.asarray(config.initial.observer_attitude_error_deg, dtype=float)))
    bias_sq = float(np.sum(np.asarray(config.sensors.gyro.bias_B, dtype=float) ** 2))
    V1 = 2.0 * (1.0 - np.cos(theta)) + bias_sq / (2.0 * o.k_b)
    return float(V1 / (4.0 * min(1.0, o.k_b_after / o.k_b)))


DERIVED: dict[str, Callable[[Any], float | None]] = {
    "observer_condition_6_10": observer_condition_6_10,
    "observer_schedule_condition": observer_schedule_condition,
}
