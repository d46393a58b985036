"""Actuator models between a controller's command and the plant."""

from __future__ import annotations

import numpy as np

Array = np.ndarray


class FirstOrderLag:
    """First-order lag y' = 2 pi f_c (u - y), discretised exactly for a held input.

    Models the motors of Section 3.6.1 (pole at 1.5 Hz), unknown to the controller.
    ``pole_hz = None`` passes the command through unchanged.
    """

    def __init__(self, pole_hz: float | None, initial: Array) -> None:
        self.pole_hz = pole_hz
        self.y = np.array(initial, dtype=float)

    def step(self, u: Array, dt: float) -> Array:
        """Advance by ``dt`` with command ``u``; returns the actuator output."""
        if self.pole_hz is None:
            self.y = np.array(u, dtype=float)
        else:
            a = np.exp(-2.0 * np.pi * self.pole_hz * dt)
            self.y = a * self.y + (1.0 - a) * np.asarray(u, dtype=float)
        return self.y

