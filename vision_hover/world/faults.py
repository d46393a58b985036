"""Sensor faults injected while flying (scenario section ``faults``, docs/faults.md).

Each fault is a small object owned by the sensor it corrupts, drawing from its own seeded
stream (:func:`vision_hover.randomness.rng_for`), so switching one fault on changes no
other draw, and a scenario without faults runs exactly as before:

- :class:`ImageFaults` (camera): occlusions of chosen landmarks over time windows (a dark disk
  over each landmark's image) and spurious bright blobs moving across the image, drawn into the
  noise-free image before the sensor noise; for the analytic camera, occluded landmarks are
  dropped from the observation (:meth:`ImageFaults.occlude`).
- :class:`FrameFaults` (camera link): frames lost, and frames delivered late (in order).
- :class:`GyroFaults`: spikes and saturation of the rate gyros.
- :class:`AltimeterFaults`: altimeter samples lost.

Times are simulation seconds; windows are [start, end).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from vision_hover.camera.profile import CameraProfile
from vision_hover.messages import GyroSample, LandmarkBoard, LandmarkObservation
from vision_hover.world.analytic_camera import circle_points_W, fill_polygon, to_camera

Array = np.ndarray
Window = tuple[float, float]


def in_windows(t: float, windows: tuple[Window, ...]) -> bool:
    """Whether time t [s] lies in one of the [start, end) windows."""
    return any(start <= t < end for start, end in windows)


@dataclass(frozen=True)
class Occlusion:
    """Landmarks ``landmarks`` hidden during ``windows`` by an object of grey ``level``."""

    landmarks: tuple[int, ...]
    windows: tuple[Window, ...]
    level: float = 20.0


@dataclass(frozen=True)
class SpuriousBlobs:
    """``count`` bright disks of grey ``level``, radii uniform in ``radius_px`` [px], each moving
    at ``speed_px_s`` [px/s] in a random direction and bouncing off the image edges; present in
    ``windows`` (empty: always)."""

    count: int = 0
    radius_px: tuple[float, float] = (2.0, 5.0)
    speed_px_s: float = 0.0
    level: float = 255.0
    windows: tuple[Window, ...] = ()


def _bounce(x: Array, length: float) -> Array:
    """Positions x folded into [0, length] as by a ball bouncing between the walls."""
    if length <= 0:
        return np.zeros_like(x)
    m = np.mod(x, 2.0 * length)
    return np.where(m <= length, m, 2.0 * length - m)


class ImageFaults:
    """Occlusions and spurious blobs in the image of ``profile`` over ``board``."""

    def __init__(
        self,
        profile: CameraProfile,
        board: LandmarkBoard,
        occlusions: tuple[Occlusion, ...],
        blobs: SpuriousBlobs,
        rng: np.random.Generator,
        margin: float = 1.3,
    ) -> None:
        self.profile, self.board, self.occlusions, self.blobs = profile, board, occlusions, blobs
        self.margin = float(margin)
        n = blobs.count
        w, h = profile.width - 1, profile.height - 1
        self._start = np.column_stack([rng.uniform(0, w, n), rng.uniform(0, h, n)])
        heading = rng.uniform(0.0, 2.0 * np.pi, n)
        self._velocity = blobs.speed_px_s * np.column_stack([np.cos(heading), np.sin(heading)])
        self._radius = rng.uniform(blobs.radius_px[0], blobs.radius_px[1], n)
        self._rims = [circle_points_W(x, r, 64) for x, r in zip(board.points_W, board.radii, strict=True)]
        self._ring = np.linspace(0.0, 2.0 * np.pi, 64, endpoint=False)
        self.last_blob_contact = np.zeros(len(board.radii), bool)
        """After :meth:`apply`: the landmarks a blob touched or covered in that frame (truth)."""

    def occluded(self, t: float) -> Array:
        """(N,) bool: the landmarks hidden at time t."""
        out = np.zeros(len(self.board.radii), bool)
        for occ in self.occlusions:
            if in_windows(t, occ.windows):
                out[list(occ.landmarks)] = True
        return out

    def blobs_at(self, t: float) -> Array:
        """(count, 3): centre (u, v) [distorted px] and radius [px] of each blob shown at t (none
        outside the blobs' windows)."""
        b = self.blobs
        if b.count == 0 or (b.windows and not in_windows(t, b.windows)):
            return np.zeros((0, 3))
        p = self._start + self._velocity * t
        u = _bounce(p[:, 0], self.profile.width - 1)
        v = _bounce(p[:, 1], self.profile.height - 1)
        return np.column_stack([u, v, self._radius])

    def apply(self, image: Array, t: float, p_WC: Array, R_WC: Array) -> Array:
        """The noise-free image with the faults of time t drawn over it (a new uint8 array when
        anything is drawn): each hidden landmark's image covered by a dark disk ``margin`` x its
        image radius (plus 2 px) about its projected centre, then the blobs."""
        hidden = np.flatnonzero(self.occluded(t))
        blobs = self.blobs_at(t)
        self.last_blob_contact = np.zeros(len(self.board.radii), bool)
        if len(hidden) == 0 and len(blobs) == 0:
            return image
        img = image.astype(np.float32)
        ring = np.column_stack([np.cos(self._ring), np.sin(self._ring)])
        disks = self._disks_px(p_WC, R_WC)
        for i in hidden:
            hidden_disk = disks[i]
            if hidden_disk is None:
                continue
            centre, radius = hidden_disk
            level = next(o.level for o in self.occlusions if i in o.landmarks and in_windows(t, o.windows))
            fill_polygon(img, centre + (self.margin * radius + 2.0) * ring, level, supersample=4)
        for u, v, r in blobs:
            fill_polygon(img, np.array([u, v]) + r * ring, self.blobs.level, supersample=4)
            for j, disk in enumerate(disks):
                if disk is not None and np.hypot(u - disk[0][0], v - disk[0][1]) <= r + disk[1] + 1.0:
                    self.last_blob_contact[j] = True
        return np.clip(np.rint(img), 0, 255).astype(np.uint8)

    def _disks_px(self, p_WC: Array, R_WC: Array) -> list[tuple[Array, float] | None]:
        """Each landmark disk's image: its projected centre (distorted px) and the largest distance
        to its projected rim [px] (None: not wholly in front of the camera)."""
        out: list[tuple[Array, float] | None] = []
        for x_W, rim in zip(self.board.points_W, self._rims, strict=True):
            r_C = to_camera(np.vstack([x_W, rim]), R_WC, p_WC)
            if np.any(r_C[:, 2] <= 1e-3):
                out.append(None)
                continue
            uv = self.profile.project(r_C, distort=True)
            out.append((uv[0], float(np.max(np.linalg.norm(uv[1:] - uv[0], axis=1)))))
        return out

    def occlude(self, obs: LandmarkObservation) -> LandmarkObservation:
        """The analytic camera's observation without the landmarks hidden at its time."""
        hidden = self.occluded(obs.t) & obs.valid
        if not hidden.any():
            return obs
        uv = obs.uv.copy()
        uv[hidden] = np.nan
        return replace(obs, uv=uv, valid=obs.valid & ~hidden, n_blobs=obs.n_blobs - int(hidden.sum()))


class FrameFaults:
    """Lost and late frames: per frame, lost with ``drop_probability`` or inside ``drop_windows``;
    delivered ``latency_s`` after exposure, ``late_by_s`` more with ``late_probability``. Two
    uniform draws per frame, whatever the outcome."""

    def __init__(
        self,
        drop_probability: float,
        drop_windows: tuple[Window, ...],
        latency_s: float,
        late_probability: float,
        late_by_s: float,
        rng: np.random.Generator,
    ) -> None:
        self.drop_probability, self.drop_windows = float(drop_probability), tuple(drop_windows)
        self.latency_s, self.late_by_s = float(latency_s), float(late_by_s)
        self.late_probability = float(late_probability)
        self._rng = rng

    def draw(self, t: float) -> float | None:
        """The delay [s] from exposure at t to delivery, or None when the frame is lost."""
        u_drop, u_late = self._rng.random(2)
        if u_drop < self.drop_probability or in_windows(t, self.drop_windows):
            return None
        return self.latency_s + (self.late_by_s if u_late < self.late_probability else 0.0)


class GyroFaults:
    """Spikes: with probability min(1, ``spike_rate_hz`` / ``rate_hz``) per sample, one sample is off
    by ``magnitude`` [rad/s] in a uniformly random direction; saturation: each axis clipped to
    +-``saturation`` [rad/s] (None: no limit)."""

    def __init__(
        self, spike_rate_hz: float, magnitude: float, saturation: float | None, rate_hz: float,
        rng: np.random.Generator,
    ) -> None:
        self.p_spike = min(1.0, float(spike_rate_hz) / float(rate_hz))
        self.magnitude, self.saturation, self._rng = float(magnitude), saturation, rng

    def apply(self, sample: GyroSample) -> tuple[GyroSample, bool]:
        """The faulted sample and whether it carries a spike."""
        omega = sample.omega_B
        spiked = self.p_spike > 0 and self._rng.random() < self.p_spike
        if spiked:
            d = self._rng.normal(size=3)
            omega = omega + self.magnitude * d / np.linalg.norm(d)
        if self.saturation is not None:
            omega = np.clip(omega, -self.saturation, self.saturation)
        return (GyroSample(sample.t, omega) if omega is not sample.omega_B else sample), spiked


class AltimeterFaults:
    """Samples lost with ``dropout_probability`` or inside ``dropout_windows`` (one draw per sample)."""

    def __init__(self, dropout_probability: float, dropout_windows: tuple[Window, ...], rng: np.random.Generator):
        self.p, self.windows, self._rng = float(dropout_probability), tuple(dropout_windows), rng

    def dropped(self, t: float) -> bool:
        u = self._rng.random()
        return bool(u < self.p or in_windows(t, self.windows))
