"""Saturation functions used by the bounded control laws.

``sigma`` is the unit saturation of the nested-saturation law (6.31): a smooth,
odd, non-decreasing function with |sigma(s)| <= 1 and sigma'(0) = 1. The thesis
(after [IMS03]) only asks for a saturation function; we use the smooth
``tanh`` so that sigma' in the zeta_2 dynamics exists everywhere (docs/deviations.md).
"""

from __future__ import annotations

import numpy as np

Array = np.ndarray


def sigma(s: Array | float) -> Array:
    """Smooth unit saturation sigma(s) = tanh(s), elementwise; |sigma| < 1."""
    return np.tanh(s)


def sigma_prime(s: Array | float) -> Array:
    """Derivative of :func:`sigma`, elementwise."""
    return 1.0 / np.cosh(s) ** 2


def sat(s: Array | float, limit: float) -> Array:
    """Hard saturation: clip elementwise to [-limit, limit]."""
    return np.clip(s, -limit, limit)


def sat_vector(v: Array, limit: float) -> Array:
    """Scale ``v`` down so that ||v|| <= limit (direction preserved)."""
    v = np.asarray(v, dtype=float)
    n = float(np.linalg.norm(v))
    return v if n <= limit else v * (limit / n)
