"""The ``faults`` section of a vision scenario, wired into the loop (docs/faults.md).

:func:`build_loop_faults` turns the scenario's keys into the sensor fault models of
:mod:`vision_hover.world.faults`, each on its own seeded stream (``faults.image``,
``faults.frames``, ``faults.gyro``, ``faults.altimeter``); a fault that is off is None, and the
loop then runs exactly as without the section. :class:`FrameLink` carries captured frames from
the camera to the onboard pipeline, in order, each delivered at its exposure time plus its delay.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from vision_hover.camera.profile import CameraProfile
from vision_hover.messages import EncoderSample, LandmarkBoard
from vision_hover.randomness import rng_for
from vision_hover.scenarios.vision import VisionScenario
from vision_hover.world.faults import (
    AltimeterFaults,
    FrameFaults,
    GyroFaults,
    ImageFaults,
    Occlusion,
    SpuriousBlobs,
)

Array = np.ndarray


@dataclass(frozen=True)
class LoopFaults:
    """The fault models of one episode (None: that fault is off)."""

    image: ImageFaults | None = None
    frames: FrameFaults | None = None
    gyro: GyroFaults | None = None
    altimeter: AltimeterFaults | None = None


def _windows(windows: list) -> tuple[tuple[float, float], ...]:
    return tuple((float(a), float(b)) for a, b in windows)


def build_loop_faults(config: VisionScenario, profile: CameraProfile, board: LandmarkBoard) -> LoopFaults:
    """The fault models the scenario switches on."""
    f, seed = config.faults, config.seed
    image = frames = gyro = altimeter = None
    if f.occlusions or f.spurious_blobs.count > 0:
        b = f.spurious_blobs
        image = ImageFaults(
            profile, board,
            tuple(Occlusion(tuple(o.landmarks), _windows(o.windows), o.level) for o in f.occlusions),
            SpuriousBlobs(b.count, b.radius_px, b.speed_px_s, b.level, _windows(b.windows)),
            rng_for(seed, "faults.image"),
        )
    fr = f.frames
    if fr.drop_probability > 0 or fr.drop_windows or fr.latency_s > 0 or (fr.late_probability > 0 and fr.late_by_s > 0):
        frames = FrameFaults(fr.drop_probability, _windows(fr.drop_windows), fr.latency_s, fr.late_probability,
                             fr.late_by_s, rng_for(seed, "faults.frames"))
    g = f.gyro
    if g.spike_rate_hz > 0 or g.saturation_rad_s is not None:
        gyro = GyroFaults(g.spike_rate_hz, g.spike_magnitude_rad_s, g.saturation_rad_s, config.sensors.gyro.rate_hz,
                          rng_for(seed, "faults.gyro"))
    a = f.altimeter
    if a.dropout_probability > 0 or a.dropout_windows:
        altimeter = AltimeterFaults(a.dropout_probability, _windows(a.dropout_windows),
                                    rng_for(seed, "faults.altimeter"))
    return LoopFaults(image, frames, gyro, altimeter)


@dataclass(frozen=True)
class CapturedFrame:
    """A frame on its way to the pipeline: exposure time t [s], delivery time [s], the encoder
    sample and the image (or the analytic camera's observation), and the truth taken at exposure
    (R_WB, the true undistorted landmark pixels, the landmarks hidden by the vehicle, and with
    image faults those a spurious blob touched)."""

    t: float
    due: float
    encoders: EncoderSample
    payload: Any
    R_WB: Array
    true_uv: Array
    hidden_by_vehicle: Array
    blob_contact: Array | None = None


class FrameLink:
    """First in, first out: a frame is delivered at its due time, never before one exposed earlier."""

    def __init__(self) -> None:
        self._queue: deque[CapturedFrame] = deque()
        self._last_due = -np.inf

    def push(self, frame: CapturedFrame) -> None:
        if frame.due < self._last_due:
            frame = replace(frame, due=self._last_due)
        self._last_due = frame.due
        self._queue.append(frame)

    def ready(self, t: float) -> list[CapturedFrame]:
        """The frames due by time t, in order."""
        out = []
        while self._queue and self._queue[0].due <= t:
            out.append(self._queue.popleft())
        return out

    def __len__(self) -> int:
        return len(self._queue)
