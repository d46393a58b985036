"""The onboard estimator of the vision loop: what the Chapter 6 controllers are fed.

It owns the attitude observer (6.3)-(6.9), the image quantities of (6.18)-(6.19) and the
rate filters, and reads only sensor data: gyro samples, altimeter samples, gimbal encoder
samples and landmark observations -- never ground truth. The same object serves online
(inside an episode) and offline (over a recorded dataset).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from vision_hover.camera.gimbal import R_BC, R_BC_thesis
from vision_hover.camera.profile import CameraProfile
from vision_hover.estimation.attitude_observer import AttitudeObserver
from vision_hover.estimation.frame_fusion import frame_attitude, frame_image
from vision_hover.estimation.image_geometry import centroid_image, plane_homography, plane_points
from vision_hover.estimation.landmark_attitude import camera_attitude, landmark_terms
from vision_hover.estimation.position_measurement import PositionAwareMeasurement
from vision_hover.estimation.rate_filters import ConstantVelocityKF
from vision_hover.estimation.small_linalg import velocity_lsq, virtual_images_into
from vision_hover.geometry.frames import world_to_thesis_rotation
from vision_hover.geometry.small_products import blas_rounding
from vision_hover.messages import (
    AltimeterSample,
    AttitudeEstimate,
    EncoderSample,
    FrameResult,
    GyroSample,
    ImageState,
    LandmarkObservation,
)

Array = np.ndarray


class OnboardEstimator:
    """Fuses gyros, altimeter, encoders and landmark observations (sensor data only)."""

    def __init__(
        self,
        profile: CameraProfile,
        landmarks_W: Array,
        observer: AttitudeObserver,
        image_filter: ConstantVelocityKF,
        height_filter: ConstantVelocityKF,
        plane_altitude: float = 0.0,
        position_measurement: PositionAwareMeasurement | None = None,
    ) -> None:
        self.profile = profile
        self._K = np.ascontiguousarray(profile.K, dtype=float)
        self.landmarks_W = np.asarray(landmarks_W, dtype=float)
        self.observer = observer
        self.image_filter = image_filter
        self.height_filter = height_filter
        self.plane_altitude = plane_altitude
        self.attitude: AttitudeEstimate | None = None
        self.image: ImageState | None = None
        self.height: tuple[float, float] | None = None
        self.encoders: EncoderSample | None = None
        self._rounding: int | None = None  # small_products.blas_rounding, probed at the first frame
        self._terms: Any = None  # the landmarks' terms of Lemma 24 (landmark_attitude.landmark_terms)
        self._plane = plane_points(self.landmarks_W)
        self.position_measurement = position_measurement
        """With it, the observer reads the position-aware measurement (``observer.measurement =
        position_aware``, :class:`~vision_hover.estimation.position_measurement.PositionAwareMeasurement`) instead of
        R_m; it needs the commanded thrust (:meth:`update_command`)."""

    def update_gyro(self, sample: GyroSample) -> AttitudeEstimate:
        self.attitude = self.observer.update_gyro(sample.t, sample.omega_B)
        return self.attitude

    def update_altimeter(self, sample: AltimeterSample) -> tuple[float, float]:
        """Height z above the landmark plane [m] and its rate [m/s]."""
        value, rate = self.height_filter.update_values(sample.t, [float(sample.altitude) - self.plane_altitude])
        self.height = (float(value[0]), float(rate[0]))
        return self.height

    def update_encoders(self, sample: EncoderSample) -> None:
        self.encoders = sample

    def update_command(self, sample: GyroSample, thrust_N: float, mass_kg: float) -> None:
        """After the command of the gyro sample ``sample`` is issued: the position filter of the position-aware
        measurement propagated to the sample, then told the thrust now commanded (nothing without one)."""
        m = self.position_measurement
        if m is not None:
            m.on_gyro(sample.t, sample.omega_B, thrust_N / mass_kg)

    def _observe(self, obs: LandmarkObservation, encoders: EncoderSample, R_m: Array | None) -> None:
        """The observer's measurement of a frame: R_m (Lemma 24), or the position-aware measurement, whose
        filter reads every frame (also those without a full set, ``R_m`` None)."""
        m = self.position_measurement
        if m is None:
            if R_m is not None:
                self.observer.update_image(obs.t, R_m)
            return
        R_fed = m.on_frame(obs.t, obs.uv, obs.valid, R_BC(encoders.alpha, encoders.beta), R_m)
        if R_fed is not None:
            self.observer.update_image(obs.t, R_fed)

    def update_frame(self, obs: LandmarkObservation, encoders: EncoderSample) -> FrameResult:
        """Fuse a frame's landmarks (taken with gimbal angles ``encoders``)."""
        self.encoders = encoders
        if not obs.full_set:
            if self.position_measurement is not None:
                self._observe(obs, encoders, None)
            return FrameResult(None, None)
        if self._rounding is None:
            self._rounding = blas_rounding()
        if self._rounding >= 0 and len(self.landmarks_W) == 4:  # both steps compiled, numpy's products' bits
            result = self._compiled_frame(obs, encoders, bool(self._rounding))
            if result is not None:
                return result
        R_WC = camera_attitude(obs.uv, self.profile.K, self.landmarks_W)
        R_meas = R_WC @ R_BC(encoders.alpha, encoders.beta).T
        self._observe(obs, encoders, R_meas)
        if self.attitude is None:
            return FrameResult(R_meas, None)
        # virtual camera (6.18) with the estimated attitude, thesis axes
        R_LC = world_to_thesis_rotation(self.attitude.R_WB) @ R_BC_thesis(encoders.alpha, encoders.beta)
        uv = np.asarray(obs.uv, dtype=float)
        y_bar = centroid_image(uv, self.landmarks_W)
        s_all = self._virtual_images(uv, y_bar, R_LC)
        s = s_all[:-1]
        _, s_dot = self.image_filter.update_values(obs.t, s[:, :2])
        w = np.empty(3)
        velocity_lsq(s, s_dot.reshape(-1, 2), w)  # velocity_over_height for N >= 2 landmarks, (6.19)
        self.image = ImageState(obs.t, y_bar, -s_all[-1, :2], w)
        return FrameResult(R_meas, self.image)

    def _compiled_frame(self, obs: LandmarkObservation, encoders: EncoderSample, fused: bool) -> FrameResult | None:
        """:meth:`update_frame`'s steps for four landmarks in two compiled calls (:mod:`frame_fusion`); None where
        the closed-form pseudo-inverse does not apply (nothing done: the caller takes the numpy steps)."""
        terms = self._terms
        if terms is None:
            self._terms = terms = landmark_terms(self.landmarks_W)
        uv = np.ascontiguousarray(obs.uv, dtype=float)
        alpha, beta = encoders.alpha, encoders.beta
        R_meas = np.empty((3, 3))
        if not frame_attitude(uv, self._K, terms.rho, terms.I_bar, alpha, beta, fused, R_meas):
            return None
        self._observe(obs, encoders, R_meas)
        if self.attitude is None:
            return FrameResult(R_meas, None)
        H = np.ascontiguousarray(plane_homography(uv, self._plane), dtype=float)
        y_bar, s_all, w = np.empty(2), np.empty((len(uv) + 1, 3)), np.empty(3)
        f = self.image_filter
        x, P = f.packed
        first, dt, q = f.step_inputs(obs.t)
        R_WB = np.ascontiguousarray(self.attitude.R_WB, dtype=float)
        frame_image(uv, H, self._K, R_WB, alpha, beta, fused, y_bar, s_all, x, P, first, dt, q, f.meas_var, w)
        self.image = ImageState(obs.t, y_bar, -s_all[-1, :2], w)
        return FrameResult(R_meas, self.image)

    def _virtual_images(self, uv: Array, y_bar: Array, R_LC: Array) -> Array:
        """Virtual-camera images (6.18) of the landmarks, rows 0..N-1 (N, 3), and of their centroid,
        the last row, from undistorted pixels uv (N, 2) and y_bar (2,): one batch of N + 1 rays."""
        s_all = np.empty((len(uv) + 1, 3))
        virtual_images_into(uv, np.asarray(y_bar, dtype=float), self._K, R_LC, s_all)
        return s_all
