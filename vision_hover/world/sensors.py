"""Onboard sensors, each sampled at its own rate by the episode, with seeded noise.

Every sample carries the simulation time at which it was taken. Frames: gyro in the
simulator body frame B (x forward, y left, z up); altitude above the landmark plane
(z = 0 of W) [m]; gimbal angles (alpha, beta) [rad] of (6.1).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import ArrayLike

from vision_hover.messages import AltimeterSample, CameraFrame, EncoderSample, GyroSample

Array = np.ndarray


class _NoiseBlocks:
    """Gaussian noise of one sensor, ``width`` numbers per sample, drawn ``ahead`` samples at a time: the numbers
    and their order are those of one ``rng.normal(0, sigma, width)`` per sample (the Generator draws element by
    element), so only an rng that serves this sensor alone may draw ahead (``ahead`` > 1)."""

    def __init__(self, rng: np.random.Generator, sigma: float, width: int, ahead: int) -> None:
        self.rng, self.sigma, self.width, self.ahead = rng, float(sigma), int(width), max(int(ahead), 1)
        self._block = np.empty((0, self.width))
        self._next = 0

    def draw(self) -> Array:
        """The next sample's noise (width,) (a view into the block: not to be modified)."""
        if self.ahead == 1:
            return self.rng.normal(0.0, self.sigma, self.width)
        if self._next == len(self._block):
            self._block, self._next = self.rng.normal(0.0, self.sigma, (self.ahead, self.width)), 0
        self._next += 1
        return self._block[self._next - 1]


class RateGyro:
    """Rate gyros aligned with B: constant unknown bias b plus white noise (sigma per sample). ``draw_ahead``:
    where ``rng`` is this gyro's alone, its noise drawn that many samples at a time (the same numbers)."""

    def __init__(self, bias_B: ArrayLike, noise_sigma: float, rng: np.random.Generator, draw_ahead: int = 1) -> None:
        self.bias_B = np.asarray(bias_B, dtype=float)
        self.noise_sigma = float(noise_sigma)
        self._rng = rng
        self._noise = _NoiseBlocks(rng, self.noise_sigma, 3, draw_ahead)

    def sample(self, t: float, omega_B: Array) -> GyroSample:
        return GyroSample(t, np.asarray(omega_B, dtype=float) + self.bias_B + self.noise())

    def noise(self) -> Array:
        """The next sample's noise (3,) (for a caller that forms the sample (omega_B + bias_B) + noise itself, in
        a compiled call: the vision loop's gyro event; not to be modified)."""
        return self._noise.draw() if self.noise_sigma > 0 else np.zeros(3)


class Altimeter:
    """Absolute altitude with white noise; ``plane_altitude`` is h_0 of Section 6.4.1. ``draw_ahead``: as
    :class:`RateGyro`'s."""

    def __init__(self, noise_sigma: float, rng: np.random.Generator, plane_altitude: float = 0.0,
                 draw_ahead: int = 1) -> None:
        self.noise_sigma, self.plane_altitude, self._rng = float(noise_sigma), float(plane_altitude), rng
        self._noise = _NoiseBlocks(rng, self.noise_sigma, 1, draw_ahead)

    def sample(self, t: float, z_W: float) -> AltimeterSample:
        noise = float(self._noise.draw()[0]) if self.noise_sigma > 0 else 0.0
        return AltimeterSample(t, self.plane_altitude + float(z_W) + noise)


class GimbalEncoders:
    """Pan/tilt encoders with a constant error ``offset`` (alpha, beta) [rad] (measured - true, added
    before quantising), quantised to ``resolution`` [rad] (0: exact)."""

    def __init__(self, resolution: float, offset: tuple[float, float] = (0.0, 0.0)) -> None:
        self.resolution = float(resolution)
        self.offset = (float(offset[0]), float(offset[1]))

    def sample(self, t: float, alpha: float, beta: float) -> EncoderSample:
        if self.offset != (0.0, 0.0):
            alpha, beta = alpha + self.offset[0], beta + self.offset[1]
        if self.resolution > 0:
            alpha = round(alpha / self.resolution) * self.resolution
            beta = round(beta / self.resolution) * self.resolution
        return EncoderSample(t, float(alpha), float(beta))


@dataclass(frozen=True)
class ImageNoise:
    """Sensor noise model: Gaussian read noise [grey levels], shot noise gain [grey levels per
    sqrt(grey level)], optional Gaussian blur sigma [px], and exposure gain (1 = nominal)."""

    read_sigma: float = 0.0
    shot_gain: float = 0.0
    blur_sigma: float = 0.0
    exposure: float = 1.0


def apply_image_noise(image: Array, noise: ImageNoise, rng: np.random.Generator) -> Array:
    """The 8-bit image a real sensor would deliver for the noise-free irradiance ``image``."""
    img: Array = image.astype(np.float32) * noise.exposure
    if noise.blur_sigma > 0:
        img = cv2.GaussianBlur(img, (0, 0), noise.blur_sigma)
    if noise.shot_gain > 0 or noise.read_sigma > 0:
        sigma = np.sqrt(noise.read_sigma**2 + noise.shot_gain**2 * np.maximum(img, 0.0))
        img = img + rng.standard_normal(img.shape, dtype=np.float32) * sigma
    return np.clip(np.rint(img), 0, 255).astype(np.uint8)


class CameraSensor:
    """Renders a frame from the camera's true pose and mounting (any object with
    ``render(p_WC, R_WC, R_BC)``: R_BC camera -> body, for renderers that draw the vehicle
    themselves), draws the scenario's image faults into it (optional, any object with
    ``apply(image, t, p_WC, R_WC)``: :class:`vision_hover.world.faults.ImageFaults`), then adds
    sensor noise."""

    def __init__(self, renderer, noise: ImageNoise, rng: np.random.Generator, faults=None) -> None:
        self.renderer, self.noise, self._rng, self.faults = renderer, noise, rng, faults
        self._index = 0

    def capture(self, t: float, p_WC: Array, R_WC: Array, R_BC: Array | None = None) -> CameraFrame:
        image = self.renderer.render(p_WC, R_WC, R_BC)
        if self.faults is not None:
            image = self.faults.apply(image, t, p_WC, R_WC)
        image = apply_image_noise(image, self.noise, self._rng)
        frame = CameraFrame(t, self._index, image)
        self._index += 1
        return frame
