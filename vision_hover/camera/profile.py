"""Camera calibration profiles and the pinhole + radial-tangential lens model.

Pixel convention (OpenCV): pixel (u, v) = (column, row) with the centre of the
top-left pixel at (0, 0); camera frame C: z the optical axis, x image right,
y image down. The projection of a point r_C is (6.2): [y; 1] = delta A r_C with
A = K and delta = 1 / z_C, followed by OpenCV's distortion model.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import cv2
import numpy as np

from vision_hover import yaml_loader
from vision_hover.errors import DataError, ScenarioError
from vision_hover.resources import data_dir

Array = np.ndarray

UNDISTORT_CRITERIA = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-12)
"""Iteration criterion for undistortion: up to 100 iterations, stop below 1e-12 (the
default of cv2.undistortPoints, 5 iterations, leaves > 0.5 px in the corners)."""


def _undistort_points(pts: Array, K: Array, dist: Array) -> Array:
    """cv2 undistortion with P = K and :data:`UNDISTORT_CRITERIA`. OpenCV 4.x passes the
    criterion through ``undistortPointsIter``; 5.x through ``undistortPoints(criteria=...)``."""
    if hasattr(cv2, "undistortPointsIter"):  # OpenCV 4.x
        return cv2.undistortPointsIter(pts, K, dist, None, K, UNDISTORT_CRITERIA)
    return cv2.undistortPoints(pts, K, dist, R=None, P=K, criteria=UNDISTORT_CRITERIA)


@dataclass(frozen=True)
class CameraProfile:
    """Intrinsics [px], distortion (k1, k2, p1, p2, k3), resolution [px] and frame rate [Hz]."""

    name: str
    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    distortion: tuple[float, ...]
    rate_hz: float

    @cached_property
    def K(self) -> Array:
        """Calibration matrix A of (6.2)."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @cached_property
    def dist(self) -> Array:
        """Distortion coefficients as OpenCV expects them."""
        return np.asarray(self.distortion, dtype=float)

    def project(self, r_C: Array, distort: bool = True) -> Array:
        """Pixels (N, 2) of camera-frame points r_C (N, 3) with z > 0, optionally distorted."""
        r = np.atleast_2d(np.asarray(r_C, dtype=float))
        xn = r[:, :2] / r[:, 2:3]
        if distort:
            xn = self.distort_normalized(xn)
        return np.column_stack([self.fx * xn[:, 0] + self.cx, self.fy * xn[:, 1] + self.cy])

    def distort_normalized(self, xn: Array) -> Array:
        """Apply the radial-tangential model to normalized coordinates (N, 2)."""
        k1, k2, p1, p2, k3 = (list(self.distortion) + [0.0] * 5)[:5]
        x, y = xn[:, 0], xn[:, 1]
        r2 = x * x + y * y
        radial = 1 + k1 * r2 + k2 * r2**2 + k3 * r2**3
        xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
        yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y
        return np.column_stack([xd, yd])

    def distort_pixels(self, uv: Array) -> Array:
        """Distorted pixels of ideal (pinhole) pixels uv (N, 2)."""
        uv = np.atleast_2d(np.asarray(uv, dtype=float))
        xn = np.column_stack([(uv[:, 0] - self.cx) / self.fx, (uv[:, 1] - self.cy) / self.fy])
        return self.project(np.column_stack([xn, np.ones(len(xn))]), distort=True)

    def undistort_pixels(self, uv: Array) -> Array:
        """Ideal pinhole pixels of distorted pixels uv (N, 2): OpenCV's iterative undistortion with
        P = K and :data:`UNDISTORT_CRITERIA` (OpenCV 4.x and 5.x), polished by Gauss-Newton."""
        uv = np.atleast_2d(np.asarray(uv, dtype=float))
        if len(uv) == 0:
            return uv.reshape(0, 2)
        ideal = _undistort_points(uv.reshape(-1, 1, 2), self.K, self.dist).reshape(-1, 2)
        return self._newton_polish(ideal, uv)

    def _newton_polish(self, ideal_px: Array, distorted_px: Array, steps: int = 3) -> Array:
        """Gauss-Newton steps on distort(x) = target in normalized coordinates: the fixed-point
        iteration of OpenCV converges slowly where the lens compresses most (image corners)."""
        f = np.array([self.fx, self.fy])
        c = np.array([self.cx, self.cy])
        x = (ideal_px - c) / f
        target = (distorted_px - c) / f
        hx, hy = np.array([1e-7, 0.0]), np.array([0.0, 1e-7])
        for _ in range(steps):
            r = self.distort_normalized(x) - target
            jx = (self.distort_normalized(x + hx) - self.distort_normalized(x - hx)) / 2e-7
            jy = (self.distort_normalized(x + hy) - self.distort_normalized(x - hy)) / 2e-7
            det = jx[:, 0] * jy[:, 1] - jy[:, 0] * jx[:, 1]
            dx = (jy[:, 1] * r[:, 0] - jy[:, 0] * r[:, 1]) / det
            dy = (-jx[:, 1] * r[:, 0] + jx[:, 0] * r[:, 1]) / det
            x = x - np.column_stack([dx, dy])
        return x * f + c

    def scaled(self, factor: float, name: str | None = None) -> CameraProfile:
        """The same lens on a sensor scaled by ``factor`` (pixel centres scale about -0.5)."""
        return CameraProfile(
            name or f"{self.name}x{factor:g}",
            round(self.width * factor),
            round(self.height * factor),
            self.fx * factor,
            self.fy * factor,
            (self.cx + 0.5) * factor - 0.5,
            (self.cy + 0.5) * factor - 0.5,
            self.distortion,
            self.rate_hz,
        )


_FIELDS = ("width", "height", "fx", "fy", "cx", "cy", "distortion", "rate_hz")


def builtin_profile_names() -> list[str]:
    """Names of the camera profiles shipped in camera/."""
    return sorted(p.stem for p in data_dir("camera").glob("*.yaml"))


def _profile_number(path: Path, data: dict, key: str, positive: bool = False) -> float:
    value = data[key]
    try:
        x = float(value) if not isinstance(value, bool) and isinstance(value, int | float | str) else math.nan
    except (ValueError, OverflowError):
        x = math.nan
    if not math.isfinite(x) or (positive and x <= 0):
        allowed = "a finite number > 0" if positive else "a finite number"
        raise DataError(f"camera profile '{path}': {key} = {value!r} is not allowed: {allowed}")
    return x


def _profile_size(path: Path, data: dict, key: str) -> int:
    value = data[key]
    if isinstance(value, float) and value.is_integer():
        value = int(value)
    if isinstance(value, bool) or not isinstance(value, int) or value <= 0:
        raise DataError(f"camera profile '{path}': {key} = {data[key]!r} is not allowed: a positive integer [px]")
    return value


def load_profile(name_or_path: str) -> CameraProfile:
    """A built-in profile by name, or a profile YAML file. A bad file is one DataError naming the
    file, the key and what is allowed: width, height positive integers [px]; fx, fy, rate_hz
    finite and > 0; cx, cy finite; distortion a list of at most 5 finite numbers."""
    from vision_hover.config import YAML_ERRORS

    path = Path(name_or_path)
    if name_or_path in builtin_profile_names():
        path = data_dir("camera") / f"{name_or_path}.yaml"
    elif not path.is_file():
        raise ScenarioError(
            f"camera.profile = '{name_or_path}' is not allowed; built-in profiles: "
            f"{', '.join(builtin_profile_names())} (or a profile .yaml file)"
        )
    try:
        data = yaml_loader.load(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as exc:
        raise DataError(f"camera profile '{path}' cannot be read ({' '.join(str(exc).split())})") from exc
    except YAML_ERRORS as exc:
        raise DataError(f"camera profile '{path}' is not valid YAML ({' '.join(str(exc).split())})") from exc
    missing = [k for k in _FIELDS if not isinstance(data, dict) or k not in data]
    if missing:
        raise DataError(f"camera profile '{path}' lacks {', '.join(missing)}")
    dist = data["distortion"]
    if not isinstance(dist, list | tuple) or len(dist) > 5:
        raise DataError(f"camera profile '{path}': distortion = {dist!r} is not allowed: a list of at most 5 "
                        "numbers k1, k2, p1, p2, k3")
    distortion = tuple(_profile_number(path, {"distortion": d}, "distortion") for d in dist)
    return CameraProfile(
        name=str(data.get("name", path.stem)),
        width=_profile_size(path, data, "width"),
        height=_profile_size(path, data, "height"),
        fx=_profile_number(path, data, "fx", positive=True),
        fy=_profile_number(path, data, "fy", positive=True),
        cx=_profile_number(path, data, "cx"),
        cy=_profile_number(path, data, "cy"),
        distortion=distortion,
        rate_hz=_profile_number(path, data, "rate_hz", positive=True),
    )
