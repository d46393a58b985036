"""Perception + estimation driven by sensor events: the one code path that runs online
(inside an episode) and offline (over a recorded dataset), so both give the same numbers.

Events must be fed in time order; within one time stamp the episode's order is altimeter,
camera frame, gyro (:data:`EVENT_ORDER`) and a replay must keep it.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from vision_hover.camera.gimbal import R_BC
from vision_hover.estimation.onboard import OnboardEstimator
from vision_hover.messages import (
    AltimeterSample,
    AttitudeEstimate,
    CameraFrame,
    EncoderSample,
    FrameOutput,
    GyroSample,
    LandmarkObservation,
)

Array = np.ndarray

EVENT_ORDER = ("altimeter", "frame", "gyro")
"""Processing order of events that share a time stamp."""


class OnboardPipeline:
    """Sensor events in, landmark observations and estimates out (no ground truth)."""

    def __init__(self, perception: Any, estimator: OnboardEstimator) -> None:
        self.perception = perception
        self.estimator = estimator
        # the estimated camera rotation R_WC at the last frame, or (R_WB, alpha, beta) to form it from
        self._last_camera: Array | tuple[Array, float, float] | None = None
        self.last_perception_s = 0.0

    def on_altimeter(self, sample: AltimeterSample) -> tuple[float, float]:
        """Height above the landmark plane and its rate [m, m/s]."""
        return self.estimator.update_altimeter(sample)

    def on_frame(self, frame: CameraFrame, encoders: EncoderSample) -> FrameOutput:
        """Perceive one frame (with the prediction from the gyro-propagated camera rotation
        since the previous frame) and fuse it."""
        prediction = None
        R_WC_hat = self._camera_rotation(encoders)
        if R_WC_hat is not None and self._last_camera is not None:
            last = self._last_camera
            R_last = last if isinstance(last, np.ndarray) else last[0] @ R_BC(last[1], last[2])
            prediction = self.perception.predict(R_WC_hat.T @ R_last)
        t0 = time.perf_counter()
        obs = self.perception.update(frame, prediction)
        self.last_perception_s = time.perf_counter() - t0
        out = self._fuse(obs, encoders, prediction)
        self._last_camera = R_WC_hat
        return out

    def on_observation(self, obs: LandmarkObservation, encoders: EncoderSample) -> FrameOutput:
        """Fuse an observation that needs no perception (the analytic camera)."""
        att = self.estimator.attitude
        # the estimated camera rotation, formed only if a later frame needs it for its prediction
        last = None if att is None else (att.R_WB, encoders.alpha, encoders.beta)
        self.last_perception_s = 0.0
        out = self._fuse(obs, encoders, None)
        self._last_camera = last
        return out

    def _camera_rotation(self, encoders: EncoderSample) -> Array | None:
        """R_WC of the attitude estimate and the encoders (None before the first gyro sample)."""
        att = self.estimator.attitude
        return None if att is None else att.R_WB @ R_BC(encoders.alpha, encoders.beta)

    def _fuse(self, obs: LandmarkObservation, encoders: EncoderSample, prediction: Array | None) -> FrameOutput:
        result = self.estimator.update_frame(obs, encoders)
        return FrameOutput(obs, result, prediction)

    def on_gyro(self, sample: GyroSample, encoders: EncoderSample) -> AttitudeEstimate:
        """Propagate the observer with one gyro sample."""
        self.estimator.update_encoders(encoders)
        return self.estimator.update_gyro(sample)

    def on_command(self, sample: GyroSample, thrust_N: float, mass_kg: float) -> None:
        """After the command of gyro sample ``sample`` is issued (thrust ``thrust_N``): what the estimator needs of
        it (the position-aware measurement's filter: :meth:`OnboardEstimator.update_command`)."""
        self.estimator.update_command(sample, thrust_N, mass_kg)

    def on_gyro_stepped(self, estimate: AttitudeEstimate, encoders: EncoderSample) -> None:
        """:meth:`on_gyro` where the caller has stepped the observer itself (its packed state, inside one
        compiled call with the controller: the vision loop's gyro event): records the encoders and the estimate."""
        self.estimator.update_encoders(encoders)
        self.estimator.attitude = estimate
