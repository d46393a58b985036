"""The dataset recorder: an episode sink (:class:`vision_hover.episode.vision.EpisodeSink`) that
writes every sensor event as it happens, crash-safely.

Order of writes for an event at time t: the clock row of t, the gimbal row of t, then the data:
an image is encoded to ``<ns>.png.part``, renamed to ``<ns>.png`` and only then listed in
``cam0/data.csv``; every CSV row is flushed as it is written. A killed recording therefore reads
back whole up to its last listed frame. The accelerometer (specific force
f_B = R_WB^T (a_W + g e3) plus white noise, :data:`~vision_hover.datasets.layout.ACCEL_NOISE_SIGMA`
from ``rng_for(seed, "accelerometer")``) takes a_W as the mean acceleration over the gyro interval
ending at the sample (the first sample: the interval after it, so its row waits one sample).
"""

from __future__ import annotations

import os
from pathlib import Path

import cv2
import numpy as np

from vision_hover.camera.gimbal import CAMERA_OFFSET_B, R_BC
from vision_hover.camera.profile import load_profile
from vision_hover.datasets import layout
from vision_hover.datasets.calibration import write_camera_yaml, write_imu_yaml, write_landmarks_yaml
from vision_hover.datasets.csvio import CsvAppender
from vision_hover.datasets.estimates import EstimatesWriter
from vision_hover.geometry.rotations import quat_from_rotation
from vision_hover.messages import (
    AltimeterSample,
    AttitudeEstimate,
    CameraFrame,
    EncoderSample,
    FrameOutput,
    GyroSample,
    RigidBodyState,
)
from vision_hover.randomness import rng_for
from vision_hover.scenarios.vision import VisionScenario, landmark_board

Array = np.ndarray


def camera_T_BS() -> Array:
    """Camera-to-body transform at gimbal zero (alpha = beta = 0): R_BC(0, 0), CAMERA_OFFSET_B."""
    T = np.eye(4)
    T[:3, :3] = R_BC(0.0, 0.0)
    T[:3, 3] = CAMERA_OFFSET_B
    return T


class DatasetRecorder:
    """Writes a dataset under ``root`` from an episode's events; call :meth:`close` at the end
    (also after an interrupt: it writes the one pending IMU row and syncs the files)."""

    def __init__(self, root: Path, config: VisionScenario, png_compression: int = 3) -> None:
        self.root = root
        self.config = config
        profile = load_profile(config.camera.profile)
        rate = config.camera.rate_hz or profile.rate_hz
        (root / layout.CAM_IMAGES).mkdir(parents=True, exist_ok=True)
        comment = f"vision_hover camera (profile {profile.name}) on the pan-tilt gimbal; T_BS at alpha = beta = 0"
        write_camera_yaml(root / layout.CAM_YAML, profile, rate, camera_T_BS(), comment)
        g = config.sensors.gyro
        (root / layout.IMU_DIR).mkdir(parents=True, exist_ok=True)
        write_imu_yaml(root / layout.IMU_YAML, g.rate_hz, g.noise_sigma_rad_s, layout.ACCEL_NOISE_SIGMA)
        write_landmarks_yaml(root / layout.LANDMARKS_YAML, landmark_board(config))
        self._clock = CsvAppender(root / layout.CLOCK_CSV, layout.CLOCK_HEADER)
        self._gimbal = CsvAppender(root / layout.GIMBAL_CSV, layout.GIMBAL_HEADER)
        self._alt = CsvAppender(root / layout.ALTIMETER_CSV, layout.ALTIMETER_HEADER)
        self._cam = CsvAppender(root / layout.CAM_CSV, layout.CAM_HEADER)
        self._imu = CsvAppender(root / layout.IMU_CSV, layout.IMU_HEADER)
        self._truth = CsvAppender(root / layout.TRUTH_CSV, layout.TRUTH_HEADER)
        self._command = CsvAppender(root / layout.COMMAND_CSV, layout.COMMAND_HEADER)
        self.estimates = EstimatesWriter(root / layout.ESTIMATES_DIR)
        self._png = [cv2.IMWRITE_PNG_COMPRESSION, int(png_compression)]
        self._accel_rng = rng_for(config.seed, "accelerometer")
        self._g = config.vehicle.gravity_m_s2
        self._bias = np.asarray(g.bias_B, dtype=float)
        self._last_clock = self._last_gimbal = -1
        self._gyro: GyroSample | None = None
        self._prev: tuple[int, GyroSample, RigidBodyState] | None = None  # last IMU sample and its truth
        self._pending_first: tuple[int, GyroSample, RigidBodyState] | None = None
        self.frames = 0
        self._closed = False

    @property
    def recorded_anything(self) -> bool:
        """Whether any event (a stamp of the clock) has been written."""
        return self._last_clock >= 0

    # -- helpers ------------------------------------------------------------------------
    def _stamp(self, t: float) -> int:
        ns = layout.ns_of(t)
        if ns > self._last_clock:
            self._clock.row([ns, float(t)])
            self._last_clock = ns
        return ns

    def _encoders(self, ns: int, enc: EncoderSample) -> None:
        if ns > self._last_gimbal:
            self._gimbal.row([ns, enc.alpha, enc.beta])
            self._last_gimbal = ns

    def _imu_row(self, ns: int, gyro: GyroSample, state: RigidBodyState, a_W: Array) -> None:
        f_B = state.R_WB.T @ (a_W + np.array([0.0, 0.0, self._g]))
        f_B = f_B + self._accel_rng.normal(0.0, layout.ACCEL_NOISE_SIGMA, 3)
        self._imu.row([ns, *gyro.omega_B, *f_B])

    # -- the sink -------------------------------------------------------------------------
    def on_altimeter(self, sample: AltimeterSample, height: tuple[float, float]) -> None:
        self._alt.row([self._stamp(sample.t), sample.altitude])

    def on_frame(self, frame: CameraFrame, encoders: EncoderSample, output: FrameOutput) -> None:
        ns = self._stamp(frame.t)
        self._encoders(ns, encoders)
        ok, png = cv2.imencode(".png", frame.image, self._png)
        if not ok:
            raise RuntimeError(f"PNG encoding of frame {frame.index} failed")
        final = self.root / layout.CAM_IMAGES / layout.image_name(ns)
        part = final.with_name(final.name + ".part")
        with open(part, "wb") as f:
            f.write(png.tobytes())
        os.replace(part, final)
        # the online estimate first: an interrupt between the two rows leaves the online estimates one
        # frame ahead of the dataset (a replay reproduces a prefix of them), never a frame without its estimate
        self.estimates.frame(ns, frame.t, frame.index, (encoders.alpha, encoders.beta), output)
        self._cam.text_row([str(ns), layout.image_name(ns)])
        self.frames += 1

    def on_gyro(self, sample: GyroSample, encoders: EncoderSample, estimate: AttitudeEstimate) -> None:
        ns = self._stamp(sample.t)
        self._encoders(ns, encoders)
        self._gyro = sample
        self.estimates.gyro(ns, estimate)

    def on_command(self, t: float, thrust_N: float) -> None:
        """The thrust commanded at the gyro sample of time t (what the position-aware measurement's filter reads:
        a replay of a dataset with it runs that filter as the episode did)."""
        self._command.row([self._stamp(t), thrust_N])

    def on_truth(self, t: float, state: RigidBodyState, gimbal: tuple[float, float]) -> None:
        ns = self._stamp(t)
        q = quat_from_rotation(state.R_WB)  # w first, as EuRoC
        self._truth.row([ns, *state.p_W, *q, *state.v_W, *self._bias, 0.0, 0.0, 0.0])
        gyro, self._gyro = self._gyro, None
        if gyro is None or layout.ns_of(gyro.t) != ns:
            return
        if self._prev is not None:
            p_ns, _, p_state = self._prev
            a_W = (state.v_W - p_state.v_W) / ((ns - p_ns) * 1e-9)
            if self._pending_first is not None:
                self._imu_row(*self._pending_first, a_W)
                self._pending_first = None
            self._imu_row(ns, gyro, state, a_W)
        else:
            self._pending_first = (ns, gyro, state)
        self._prev = (ns, gyro, state)

    def close(self) -> None:
        """Flush what is pending (a lone first IMU sample gets a_W = 0) and sync the files."""
        if self._closed:
            return
        self._closed = True
        if self._pending_first is not None:
            self._imu_row(*self._pending_first, np.zeros(3))
            self._pending_first = None
        for f in (self._clock, self._gimbal, self._alt, self._cam, self._imu, self._truth, self._command):
            f.close()
        self.estimates.close()
