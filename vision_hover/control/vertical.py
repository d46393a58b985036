"""Vertical stabilization, (6.20)-(6.22) (Lemma 29), in the thesis's terms: z is the
height above the landmark plane (up), thrust T along the body's thrust axis."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class VerticalGains:
    """k1 [N/m], k2 [N s] > 0 of (6.21), reference height z_star [m] > 0."""

    k1: float
    k2: float
    z_star: float


def vertical_thrust(
    z: float, z_dot: float, thrust_axis_up: float, mass: float, gravity: float, gains: VerticalGains,
    min_axis: float = 0.2,
) -> float:
    """T [N] of (6.21): (m g - k1 (z - z*) - k2 z_dot / z) / (1 - 2 q1^2 - 2 q2^2).

    thrust_axis_up: 1 - 2 q1^2 - 2 q2^2, the vertical component of the thrust axis (R_33).
    The law is defined for z > 0 and an upright vehicle (Proposition 30 keeps it so);
    the denominator is floored at ``min_axis`` so that a transient tilt cannot ask for
    unbounded thrust (docs/deviations.md).
    """
    if z <= 0.0:
        raise ValueError(f"vertical law (6.21) needs z > 0, got z = {z:.3f} m")
    numerator = mass * gravity - gains.k1 * (z - gains.z_star) - gains.k2 * z_dot / z
    return numerator / max(thrust_axis_up, min_axis)
