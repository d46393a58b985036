"""The messages floor: every frozen value type that crosses a stage of the system.

Sensors and the plant produce them (``world``), perception and the estimators consume and
produce them (``perception``, ``estimation``), controllers turn them into commands
(``control``), and the episode, dataset and study layers move them around. This module sits
at the bottom of the import picture (docs/architecture.md): it imports numpy and nothing
else, so a consumer of messages (an offline perception run, a future ROS 2 node) never loads
the simulator.

Conventions (docs/conventions.md): ``t`` is time in seconds on the episode clock; a suffix
names the frame of a vector or the pair of frames of a rotation (``p_W`` in W, ``omega_B``
in B, ``R_WB`` maps B coordinates to W); units are SI and stated in each docstring (pixels
for image quantities, radians for angles).

- sensor samples: :class:`GyroSample`, :class:`AltimeterSample`, :class:`EncoderSample`,
  :class:`MocapSample`;
- camera and perception: :class:`CameraFrame`, :class:`LandmarkObservation`,
  :class:`LandmarkBoard` (the known landmark positions);
- plant state: :class:`RigidBodyState`;
- estimates: :class:`AttitudeEstimate`, :class:`ImageState`, :class:`FrameResult`,
  :class:`FrameOutput`, :class:`OnboardEstimates` (the vision controller's input);
- commands: :class:`Actuation`, :class:`VisionCommand`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

Array = np.ndarray


@dataclass(frozen=True)
class CameraFrame:
    """One camera image: time t [s] of exposure, frame index, 8-bit grayscale image (H, W)
    as the sensor delivers it (lens-distorted, noisy)."""

    t: float
    index: int
    image: Array


@dataclass(frozen=True)
class LandmarkObservation:
    """Perception output for one frame.

    uv: (N, 2) undistorted (ideal pinhole) pixel coordinates of landmark i in row i, NaN
    where landmark i is not trusted in this frame; valid: (N,) bool; n_blobs: blobs found;
    n_rejected: blobs rejected (spurious, cut by the border, merged, ambiguous).
    """

    t: float
    uv: Array
    valid: Array
    n_blobs: int = 0
    n_rejected: int = 0

    @property
    def full_set(self) -> bool:
        """All landmarks identified: the observer may use this frame."""
        return bool(np.asarray(self.valid).all())  # the method: np.all's dispatch costs more than the test


@dataclass(frozen=True)
class LandmarkBoard:
    """Landmark centres x_i in W (shape (N, 3), z = 0) and each disk's radius [m]."""

    points_W: Array
    radii: tuple[float, ...]


@dataclass(frozen=True)
class GyroSample:
    """omega_r = omega_B + b + noise [rad/s] at time t [s], in B."""

    t: float
    omega_B: Array


@dataclass(frozen=True)
class AltimeterSample:
    """Absolute altitude h [m] at time t [s] (pressure-sensor-like: independent of the ground)."""

    t: float
    altitude: float


@dataclass(frozen=True)
class EncoderSample:
    """Measured pan and tilt angles [rad] at time t [s]."""

    t: float
    alpha: float
    beta: float


@dataclass(frozen=True)
class MocapSample:
    """One mocap-like measurement at time t [s]: position p_W [m], attitude R_WB,
    linear velocity v_W [m/s] (backward difference, Section 3.5) and body rate omega_B [rad/s]."""

    t: float
    p_W: Array
    R_WB: Array
    v_W: Array
    omega_B: Array


@dataclass(frozen=True)
class RigidBodyState:
    """Pose and velocity: p_W [m], v_W [m/s], R_WB (body->world), omega_B [rad/s]."""

    p_W: Array
    v_W: Array
    R_WB: Array
    omega_B: Array

    @staticmethod
    def at_rest(p_W: ArrayLike, R_WB: Array | None = None) -> RigidBodyState:
        """A state at rest at position ``p_W`` with attitude ``R_WB`` (identity by default)."""
        R = np.eye(3) if R_WB is None else np.asarray(R_WB, dtype=float)
        return RigidBodyState(np.asarray(p_W, dtype=float), np.zeros(3), R, np.zeros(3))

    def vector(self) -> Array:
        """The flat state (18,): p_W, v_W, R_WB row-major, omega_B."""
        return np.concatenate([np.ravel(self.p_W), np.ravel(self.v_W), np.ravel(self.R_WB), np.ravel(self.omega_B)])

    @staticmethod
    def from_vector(x: Array) -> RigidBodyState:
        """The state of a flat vector (copies)."""
        x = np.array(x, dtype=float)
        return RigidBodyState(x[0:3], x[3:6], x[6:15].reshape(3, 3), x[15:18])


@dataclass(frozen=True)
class AttitudeEstimate:
    """Observer output at time t [s]: R_WB, gyro bias b_hat [rad/s] and the bias-corrected
    body rate omega_r - b_hat [rad/s] (both in B); ``corrected``: a fresh image measurement
    is steering the estimate (False while coasting on gyros)."""

    t: float
    R_WB: Array
    bias_B: Array
    omega_B: Array
    corrected: bool


@dataclass(frozen=True)
class ImageState:
    """Image-derived quantities at time t of the last full-set frame (thesis axes):
    y_bar_px: centroid image (undistorted px); pos_over_height: (x, y)/z of the vehicle over
    the centroid; vel_over_height: (v_x, v_y, v_z)/z from (6.19)."""

    t: float
    y_bar_px: Array
    pos_over_height: Array
    vel_over_height: Array


@dataclass(frozen=True)
class FrameResult:
    """What one frame gave the estimator: the image-only attitude R_m (None without a full set)."""

    R_meas_WB: Array | None
    image: ImageState | None


@dataclass(frozen=True)
class FrameOutput:
    """What one frame produced: the observation, the estimator's use of it, and the
    gyro-propagated prediction handed to perception (None at a cold start)."""

    observation: LandmarkObservation
    result: FrameResult
    prediction: Array | None


@dataclass(frozen=True)
class OnboardEstimates:
    """What the onboard estimator hands the vision controller at one gyro sample: the attitude
    estimate, the latest image state (None before the first full frame), the height estimate
    (z [m], z_dot [m/s]) and the measured gimbal angles (alpha, beta) [rad]."""

    attitude: AttitudeEstimate
    image: ImageState | None
    height: tuple[float, float]
    gimbal: tuple[float, float]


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


@dataclass(frozen=True)
class VisionCommand:
    """One controller update: plant actuation (simulator frames), gimbal rate commands
    [rad/s], and the internal signals worth logging (thesis frame)."""

    actuation: Actuation
    gimbal_rates: tuple[float, float]
    q_star: Array
    zeta1: Array
    zeta2: Array
