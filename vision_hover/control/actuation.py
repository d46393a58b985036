"""What a controller hands to the plant, in simulator frames (docs/conventions.md)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

Array = np.ndarray


@dataclass(frozen=True)
class Actuation:
    """A plant command held until the controller's next update.

    f_B: body force [N] (a quadrotor: (0, 0, T), T the thrust along +z_B).
    n_B: body torque [N m] (torque actuation, (3.4)).
    omega_cmd_B: body angular-velocity command [rad/s] for angular-velocity actuation
    ((3.1)-(3.3)); when set, n_B is ignored by the plant.
    """

    f_B: Array
    n_B: Array
    omega_cmd_B: Array | None = None

    @staticmethod
    def thrust_torque(T: float, n_B: Array) -> Actuation:
        """A quadrotor command: thrust T [N] along +z_B and body torque n_B [N m]."""
        return Actuation(np.array([0.0, 0.0, float(T)]), np.asarray(n_B, dtype=float))
