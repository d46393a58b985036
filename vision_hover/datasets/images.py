"""Reading one dataset image: 8-bit grayscale PNG (or any format OpenCV decodes), checked
against the sensor's resolution (the decoding threads of :mod:`vision_hover.datasets.decode` call
:func:`decode_frame`)."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

Array = np.ndarray


def image_problem(path: Path, shape: tuple[int, int] | None = None) -> tuple[Array | None, str | None]:
    """(image, None) with the 8-bit grayscale image (H, W) at ``path``, or (None, reason) if it
    cannot be read or decoded, is not 8-bit grayscale, or has the wrong size (``shape``)."""
    name = path.name
    try:
        data = np.fromfile(path, dtype=np.uint8)
    except OSError as exc:
        return None, f"image '{name}' cannot be read ({exc.strerror or exc})"
    image = cv2.imdecode(data, cv2.IMREAD_UNCHANGED) if data.size else None
    if image is None:
        return None, f"image '{name}' is corrupt (cannot be decoded)"
    if image.dtype != np.uint8 or image.ndim != 2:
        return None, f"image '{name}' must be 8-bit grayscale, got {image.dtype} with shape {image.shape}"
    if shape is not None and image.shape != shape:
        return None, f"image '{name}' is {image.shape[1]}x{image.shape[0]}, sensor.yaml says {shape[1]}x{shape[0]}"
    return image, None


def decode_frame(path: Path, shape: tuple[int, int]) -> tuple[Array | None, str | None]:
    """:func:`image_problem`, with any other decoder failure reported as the frame's problem."""
    try:
        return image_problem(path, shape)
    except Exception as exc:  # reported as this frame's problem
        return None, f"image '{path.name}' cannot be decoded ({exc})"
