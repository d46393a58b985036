"""The pan-tilt servos both vision plants share: their limits and the rate limit.

The gimbal of ``rendering/quadrotor.urdf`` is two revolute joints (pan ``alpha`` about the
pan frame's x axis, tilt ``beta`` about its y axis, (6.1)), each velocity-commanded and
limited to +-:data:`JOINT_LIMIT_RAD` by the URDF. This module holds what both plants read
(:class:`GimbalSpec`, :func:`clip_rates`) so the numpy plant needs no PyBullet.
"""

from __future__ import annotations

from dataclasses import dataclass

JOINT_LIMIT_RAD = 1.5
"""|alpha|, |beta| <= this [rad]: the ``<limit lower upper>`` of both joints in rendering/quadrotor.urdf."""


@dataclass(frozen=True)
class GimbalSpec:
    """Pan/tilt servo limits: max rate [rad/s] and the initial angles (alpha, beta) [rad]."""

    max_rate: float = 0.3
    initial_alpha: float = 0.0
    initial_beta: float = 0.0


def clip_rates(spec: GimbalSpec, alpha_dot: float, beta_dot: float) -> tuple[float, float]:
    """The commanded pan/tilt rates after the servo rate limit |rate| <= ``spec.max_rate``."""
    m = spec.max_rate
    return min(max(float(alpha_dot), -m), m), min(max(float(beta_dot), -m), m)
