"""The Chapter 6 controller set, fed by the onboard estimator only (Fig. 6.2):
pan-tilt (6.14), vertical (6.21), nested saturation (6.31) and attitude PD (6.27).

The laws are written in the thesis frame (z down); this module is their boundary:
it converts the estimator's simulator-frame attitude and rates in, and the torque out,
with :mod:`vision_hover.geometry.frames` -- no sign is flipped inside a law.

:meth:`VisionController.update` runs the compiled form (:mod:`vision_hover.control.vision_kernel`,
one numba call on flat arrays); :meth:`VisionController.update_reference` is the readable form
with the laws' own functions, which the kernel is tested against (tests/test_vision_kernel.py).
"""

from __future__ import annotations

import numpy as np

from vision_hover.control import vision_kernel as vk
from vision_hover.control.nested_saturation import (
    P2,
    NestedSaturationGains,
    attitude_pd_torque,
    attitude_reference,
    zeta_states,
)
from vision_hover.control.pan_tilt import pan_tilt_rates
from vision_hover.control.vertical import VerticalGains, vertical_thrust
from vision_hover.estimation.image_geometry import normalized
from vision_hover.estimation.small_linalg import solve3_into
from vision_hover.geometry.frames import world_to_thesis_rotation, world_to_thesis_vector
from vision_hover.geometry.rotations import quat_from_rotation
from vision_hover.messages import Actuation, ImageState, OnboardEstimates, VisionCommand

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
        v, lat = vertical, lateral
        self._params = vk.pack_params(self.K, mass, gravity, v.k1, v.k2, v.z_star, lat.lambda1, lat.lambda2,
                                      lat.K1, lat.K2, K_P, K_D, k_c)
        self._image = np.zeros(9)
        self._image_of: ImageState | None = None
        self._Y, self._y_n = np.ones((3, 1)), np.zeros((3, 1))
        self._out = np.zeros(vk.N_OUT)

    def update(self, inputs: OnboardEstimates, /) -> VisionCommand:
        """Controls from the attitude estimate, the latest image state (None before the first
        full frame: hold level), height (z, z_dot) and measured gimbal angles (alpha, beta)."""
        attitude, out = inputs.attitude, self._out
        if not self.update_flat(attitude.R_WB, attitude.omega_B, inputs.image, inputs.height, inputs.gimbal, out):
            return self.update_reference(inputs)
        return VisionCommand(Actuation(np.array([0.0, 0.0, out[0]]), out[1:4].copy()),
                             (float(out[4]), float(out[5])), out[6:9].copy(), out[9:11].copy(), out[11:13].copy())

    def update_flat(self, R_WB: Array, omega_B: Array, image: ImageState | None, height: tuple[float, float],
                    gimbal: tuple[float, float], out: Array) -> bool:
        """:meth:`update` from the estimates' arrays, into ``out`` (13,) laid out as :data:`vision_kernel.OUT`
        (one compiled call; :meth:`image_block` once per new image state). False: the attitude estimate is
        not a rotation to within 5e-13, ``out`` is not written and :meth:`update_reference` must be used.
        Raises ValueError for a height z <= 0, as (6.21) does."""
        status = vk.vision_control(R_WB, omega_B, image is not None, self.image_terms(image), float(height[0]),
                                   float(height[1]), float(gimbal[0]), float(gimbal[1]), self._params, out)
        return self.accept(status, height[0])

    @property
    def params(self) -> Array:
        """The kernel's parameter vector (:func:`vision_kernel.pack_params`), for a caller that runs
        :func:`vision_kernel.vision_control` inside its own compiled call (the vision loop's gyro event)."""
        return self._params

    def image_terms(self, image: ImageState | None) -> Array:
        """The kernel's image input (9,) for ``image`` (:meth:`image_block`, computed once per new image state;
        not read by the kernel while ``image`` is None)."""
        if image is not None and image is not self._image_of:
            self.image_block(image, self._image)
            self._image_of = image
        return self._image

    @staticmethod
    def accept(status: int, z: float) -> bool:
        """Whether the kernel's status is OK (False: take :meth:`update_reference`); raises ValueError for a
        height z <= 0, as (6.21) does."""
        if status == vk.HEIGHT_NOT_POSITIVE:
            raise ValueError(f"vertical law (6.21) needs z > 0, got z = {z:.3f} m")
        return bool(status == vk.OK)

    def image_block(self, image: ImageState, out: Array) -> None:
        """What an image state gives the laws, into ``out`` (9,): zeta_1, zeta_2 (6.28)-(6.31), q* (6.31) and
        the normalized centroid image, with the laws' numpy functions (as :meth:`update_reference`)."""
        # zeta_states, attitude_reference and normalized inlined: np.tanh (sigma) on the same (2,) arrays, the
        # elementwise products and sums around it on Python floats (IEEE double: numpy's bits, entry by entry,
        # in the same order), without their argument conversions
        xy, v, lat = image.pos_over_height, image.vel_over_height, self.lateral
        lam1, lam2 = lat.lambda1, lat.lambda2
        z10, z11 = float(xy[1]), float(xy[0])  # zeta_1
        g1 = lat.K1 / lam1
        s1 = np.tanh(np.array([g1 * z10, g1 * z11]))
        rate = -float(v[2])
        z20 = float(v[1]) + lam1 * float(s1[0]) - rate * z10  # zeta_2
        z21 = float(v[0]) + lam1 * float(s1[1]) - rate * z11
        g2 = lat.K2 / lam2
        out[0], out[1], out[2], out[3] = z10, z11, z20, z21
        out[4:7] = -P2 @ (lam2 * np.tanh(np.array([g2 * z20, g2 * z21])))
        Y, y_n = self._Y, self._y_n
        Y[0, 0], Y[1, 0] = image.y_bar_px
        solve3_into(self.K, Y, y_n)
        out[7], out[8] = y_n[0, 0], y_n[1, 0]

    def update_reference(self, inputs: OnboardEstimates, /) -> VisionCommand:
        """:meth:`update` with the laws' numpy functions (the reference of the compiled kernel)."""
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
