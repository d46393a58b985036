"""The Chapter 6 controller set, fed by the onboard estimator only (Fig. 6.2):
pan-tilt (6.14), vertical (6.21), nested saturation (6.31) and attitude PD (6.27).

The laws are written in the thesis frame (z down); this module is their boundary:
it converts the estimator's simulator-frame attitude and rates in, and the torque out,
with :mod:`vision_hover.geometry.frames` -- no sign is flipped inside a law.
"""

from __future__ import annotations

import numpy as np

from vision_hover.control.nested_saturation import (
    NestedSaturationGains,
    attitude_pd_torque,
    attitude_reference,
    zeta_states,
)
from vision_hover.control.pan_tilt import pan_tilt_rates
from vision_hover.control.vertical import VerticalGains, vertical_thrust
from vision_hover.estimation.image_geometry import normalized
from vision_hover.geometry.frames import world_to_thesis_rotation, world_to_thesis_vector
from vision_hover.geometry.rotations import quat_from_rotation
from vision_hover.messages import Actuation, OnboardEstimates, VisionCommand

Array = np.ndarray


class VisionController:
    """Thrust, torque and pan/tilt rates from estimates and image quantities: an
    :class:`~vision_hover.control.contract.OnboardController` updated at ``rate_hz`` (the
    gyro's rate: the loop updates it at every gyro sample)."""

    def __init__(
        self, K: Array, mass: float, gravity: float, vertical: VerticalGains, lateral: NestedSaturationGains,
        K_P: float, K_D: float, k_c: float, rate_hz: float = 100.0,
    ) -> None:
        self.K = np.asarray(K, dtype=float)
        self.mass, self.gravity = mass, gravity
        self.vertical, self.lateral = vertical, lateral
        self.K_P, self.K_D, self.k_c = K_P, K_D, k_c
        self.rate_hz = float(rate_hz)

    def update(self, inputs: OnboardEstimates, /) -> VisionCommand:
        """Controls from the attitude estimate, the latest image state (None before the first
        full frame: hold level), height (z, z_dot) and measured gimbal angles (alpha, beta)."""
        attitude, image, height, gimbal = inputs.attitude, inputs.image, inputs.height, inputs.gimbal
        R_T = world_to_thesis_rotation(attitude.R_WB)
        omega_T = world_to_thesis_vector(attitude.omega_B)
        q_hat = quat_from_rotation(R_T)[1:]
        if image is None:
            zeta1 = zeta2 = np.zeros(2)
            q_star = np.zeros(3)
            rates = (0.0, 0.0)
        else:
            zeta1, zeta2 = zeta_states(
                image.pos_over_height, image.vel_over_height[:2], -image.vel_over_height[2], self.lateral
            )
            q_star = attitude_reference(zeta2, self.lateral)
            y_bar_n = normalized(image.y_bar_px, self.K)[0, :2]
            rates = pan_tilt_rates(y_bar_n, gimbal[0], gimbal[1], omega_T, self.k_c)
        n_T = attitude_pd_torque(q_star, q_hat, omega_T, self.K_P, self.K_D)
        z, z_dot = height
        T = vertical_thrust(z, z_dot, float(attitude.R_WB[2, 2]), self.mass, self.gravity, self.vertical)
        return VisionCommand(
            Actuation.thrust_torque(T, world_to_thesis_vector(n_T)), rates, q_star, zeta1, zeta2
        )
