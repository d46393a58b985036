"""Vehicle and terrain parameters of the planar slope model (Section 5.2, Fig. 5.2)."""

from __future__ import annotations

import math
from dataclasses import dataclass

G_ACC = 9.81


@dataclass(frozen=True)
class Vehicle:
    """Planar quadrotor: mass m [kg], inertia J [kg m^2], gear offset l_g = l cos(gamma) [m],
    gear angle gamma [rad], motor arm r [m], motor force bounds [F_min, F_max] [N]."""

    m: float
    J: float
    l_g: float
    gamma: float
    r: float
    F_min: float = 0.0
    F_max: float = 10.0
    g: float = G_ACC

    @property
    def ell(self) -> float:
        """Distance CM -> contact point, l = l_g / cos(gamma)."""
        return self.l_g / math.cos(self.gamma)

    @property
    def h(self) -> float:
        """Height of the CM above the gear line, l sin(gamma)."""
        return self.ell * math.sin(self.gamma)

    @property
    def weight(self) -> float:
        return self.m * self.g


@dataclass(frozen=True)
class Terrain:
    """Slope angle beta [rad] (rising towards +x) and Coulomb friction coefficient mu."""

    beta: float
    mu: float
