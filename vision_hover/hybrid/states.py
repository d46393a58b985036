"""Mode-native state vectors and their conversion to the inertial state.

A hybrid state is (mode, s, y) with y of length 8: six configuration/velocity slots
and the two motor forces (F1, F2), integrated by (5.11) in the landed modes.

- FF: y[:6] = (x, z, theta, xdot, zdot, thetadot) in {I};
- TL, TLs, LL, LLs: y[:6] = (alpha, 0, theta, alphadot, 0, thetadot), alpha the slope
  coordinate of gear A (zeta = 0); in LL/LLs theta = -beta and thetadot = 0.

``s`` is the sliding direction (sign(alphadot) in (5.5)/(5.9)), 0 when sticking.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vision_hover.hybrid.model import Mode, cm_from_contact, gear_A
from vision_hover.hybrid.params import Terrain, Vehicle

Array = np.ndarray


@dataclass(frozen=True)
class HybridState:
    """Discrete mode, sliding direction and the 8-slot continuous state."""

    mode: Mode
    s: float
    y: Array

    @property
    def F(self) -> Array:
        return self.y[6:8]


def inertial(v: Vehicle, t: Terrain, mode: Mode, y: Array) -> Array:
    """Inertial state (x, z, theta, xdot, zdot, thetadot) of a mode-native ``y``."""
    if mode is Mode.FF:
        return np.asarray(y[:6], dtype=float).copy()
    alpha, theta, alpha_dot, theta_dot = y[0], y[2], y[3], y[5]
    x, z, xd, zd = cm_from_contact(v, t, alpha, theta, alpha_dot, theta_dot)
    return np.array([x, z, theta, xd, zd, theta_dot])


def native(v: Vehicle, t: Terrain, mode: Mode, q: Array, F: Array) -> Array:
    """Mode-native 8-vector from an inertial state ``q`` (contact modes keep gear A's
    tangential coordinate and drop the normal one, which must be ~0)."""
    if mode is Mode.FF:
        return np.concatenate([q[:6], F]).astype(float)
    x, z, theta, xd, zd, thd = q
    if mode.landed:
        theta, thd = -t.beta, 0.0
    alpha, _, alpha_dot, _ = gear_A(v, t, x, z, theta, xd, zd, thd)
    return np.array([alpha, 0.0, theta, alpha_dot, 0.0, thd, F[0], F[1]], dtype=float)
