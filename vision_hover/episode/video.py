"""``--video``: an mp4 of the camera view with perception overlaid (imageio-ffmpeg, H.264).

Each frame shows the lens-distorted image (grey), upscaled by a whole factor for small
profiles; every identified landmark as a green circle with its id at its detected pixel;
the gyro-propagated prediction handed to perception as a yellow cross; and the time and
frame index. A frame without the full set of landmarks gets a red border and a red line
naming the missing ids and the number of rejected blobs, so the observer's coasting
frames stand out. Overlay positions are the observation's undistorted pixels mapped back
through the profile's lens model onto the distorted image.

:class:`VideoSink` is an episode sink (``on_frame(frame, encoders, output)``, see
:class:`vision_hover.episode.vision.EpisodeSink`); ``close()`` finishes the file.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import cv2
import numpy as np

from vision_hover.camera.profile import CameraProfile
from vision_hover.messages import CameraFrame, LandmarkObservation

if TYPE_CHECKING:
    from imageio.core.format import Format

Array = np.ndarray

GREEN, YELLOW, RED, WHITE = (60, 220, 60), (240, 220, 40), (230, 40, 40), (255, 255, 255)


class VideoSink:
    """Writes ``path`` (mp4) at ``fps`` (default: the profile's rate); ``scale``: whole-number
    upscaling (default: the smallest giving >= 560 px width)."""

    def __init__(self, path: str | Path, profile: CameraProfile, fps: float | None = None, scale: int | None = None):
        import imageio.v2 as imageio

        self.path, self.profile = Path(path), profile
        self.scale = int(scale or max(1, int(np.ceil(560 / profile.width))))
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._writer: Format.Writer | None = imageio.get_writer(
            str(self.path),
            fps=float(fps or profile.rate_hz),
            codec="libx264",
            quality=7,
            macro_block_size=1,
            pixelformat="yuv420p",
            ffmpeg_log_level="error",
        )
        self.frames = 0
        self.marked_frames = 0

    def __enter__(self) -> VideoSink:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def on_frame(self, frame: CameraFrame, encoders: Any, output: Any) -> None:
        """Episode-sink hook: ``output`` has ``observation`` and ``prediction``."""
        self.add(frame, output.observation, getattr(output, "prediction", None))

    def add(self, frame: CameraFrame, obs: LandmarkObservation, predicted_uv: Array | None = None) -> Array:
        """Draw and append one frame; returns the RGB picture written."""
        if self._writer is None:
            raise ValueError(f"{self.path}: the video is closed")
        pic = self.draw(frame, obs, predicted_uv)
        self._writer.append_data(pic)
        self.frames += 1
        self.marked_frames += int(not obs.full_set)
        return pic

    def draw(self, frame: CameraFrame, obs: LandmarkObservation, predicted_uv: Array | None = None) -> Array:
        """The overlay picture (RGB uint8, even width and height)."""
        s = self.scale
        img: Array = np.asarray(frame.image, dtype=np.uint8)
        if s > 1:
            img = cv2.resize(img, None, fx=s, fy=s, interpolation=cv2.INTER_NEAREST)
        pic = cv2.cvtColor(img, cv2.COLOR_GRAY2RGB)
        h, w = pic.shape[:2]
        pic = np.ascontiguousarray(np.pad(pic, ((0, h % 2), (0, w % 2), (0, 0))))

        def to_px(uv: Array) -> Array:
            d = self.profile.distort_pixels(uv)
            return (d + 0.5) * s - 0.5  # OpenCV pixel centres under an s x upscaling

        if predicted_uv is not None:
            pred = np.asarray(predicted_uv, dtype=float)
            for u, v in to_px(pred[np.isfinite(pred).all(axis=1)]):
                cv2.drawMarker(pic, (round(u), round(v)), YELLOW, cv2.MARKER_CROSS, 14, 1, cv2.LINE_AA)
        valid = np.asarray(obs.valid, dtype=bool)
        if valid.any():
            for i, (u, v) in zip(np.flatnonzero(valid), to_px(np.asarray(obs.uv)[valid]), strict=True):
                cv2.circle(pic, (round(u), round(v)), 9, GREEN, 1, cv2.LINE_AA)
                cv2.putText(
                    pic, str(i), (round(u) + 10, round(v) - 8), cv2.FONT_HERSHEY_SIMPLEX, 0.5, GREEN, 1, cv2.LINE_AA
                )
        cv2.putText(
            pic, f"t={frame.t:7.3f}s  #{frame.index}", (6, 16), cv2.FONT_HERSHEY_SIMPLEX, 0.45, WHITE, 1, cv2.LINE_AA
        )
        if not obs.full_set:
            missing = ",".join(str(i) for i in np.flatnonzero(~valid))
            cv2.rectangle(pic, (0, 0), (pic.shape[1] - 1, pic.shape[0] - 1), RED, 6)
            cv2.putText(
                pic,
                f"MISSING ids {missing}  rejected {obs.n_rejected}",
                (6, pic.shape[0] - 10),
                cv2.FONT_HERSHEY_SIMPLEX,
                0.45,
                RED,
                1,
                cv2.LINE_AA,
            )
        return pic

    def close(self) -> None:
        """Finish the mp4 (idempotent)."""
        if self._writer is not None:
            self._writer.close()
            self._writer = None
