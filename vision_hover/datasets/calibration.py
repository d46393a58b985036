"""The dataset's calibration files: ``cam0/sensor.yaml`` (EuRoC camera file: intrinsics,
radial-tangential distortion, resolution, rate, T_BS) and ``landmarks.yaml`` (the board).

``T_BS`` is the camera pose in the body frame B (EuRoC's sensor-to-body transform, row-major
4x4). For a recording on the pan-tilt gimbal it is the extrinsic at alpha = beta = 0, and the
angles in ``gimbal0/data.csv`` turn it by (6.1). Safe YAML only; an OpenCV-style
``%YAML:1.0`` first line (as in the EuRoC files) is accepted.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from vision_hover import yaml_loader
from vision_hover.camera.profile import CameraProfile
from vision_hover.config import YAML_ERRORS
from vision_hover.datasets.csvio import Issues
from vision_hover.datasets.layout import fmt
from vision_hover.errors import DataError
from vision_hover.messages import LandmarkBoard

Array = np.ndarray


@dataclass(frozen=True)
class CameraCalibration:
    """A camera file: the profile (intrinsics [px], distortion, resolution [px], rate [Hz]) and
    T_BS (4x4, camera C to body B)."""

    profile: CameraProfile
    T_BS: Array

    @property
    def R_BS(self) -> Array:
        return self.T_BS[:3, :3]


def yaml_float(x: float) -> str:
    """A float as YAML text that YAML 1.1 readers (PyYAML's safe_load) load back as the same float:
    round-trip digits (:func:`~vision_hover.datasets.layout.fmt`) with a point in the mantissa of
    an exponent form (``1e-07`` loads as a string, ``1.0e-07`` as a float); + 0.0: no signed
    zeros in a calibration."""
    text = fmt(float(x) + 0.0)
    mantissa, e, exponent = text.partition("e")
    return f"{mantissa}.0e{exponent}" if e and "." not in mantissa else text


def _floats(values) -> str:
    """A YAML flow list of :func:`yaml_float` numbers."""
    return "[" + ", ".join(yaml_float(v) for v in values) + "]"


def write_camera_yaml(path: Path, profile: CameraProfile, rate_hz: float, T_BS: Array, comment: str) -> None:
    """Write an EuRoC-style camera ``sensor.yaml`` (floats in round-trip form)."""
    dist = list(profile.distortion)
    if len(dist) == 5 and dist[4] == 0.0:
        dist = dist[:4]  # the standard radial-tangential model has four terms
    text = (
        "sensor_type: camera\n"
        f"comment: {comment}\n"
        "T_BS:\n  cols: 4\n  rows: 4\n"
        f"  data: {_floats(np.asarray(T_BS, dtype=float).reshape(-1))}\n"
        f"rate_hz: {yaml_float(rate_hz)}\n"
        f"resolution: [{profile.width}, {profile.height}]\n"
        "camera_model: pinhole\n"
        f"intrinsics: {_floats([profile.fx, profile.fy, profile.cx, profile.cy])}  # fu, fv, cu, cv [px]\n"
        "distortion_model: radial-tangential\n"
        f"distortion_coefficients: {_floats(dist)}  # k1, k2, p1, p2[, k3]\n"
        f"profile_name: {profile.name}\n"
    )
    path.write_text(text, encoding="utf-8")


def write_imu_yaml(path: Path, rate_hz: float, gyro_sigma: float, accel_sigma: float) -> None:
    """Write an EuRoC-style IMU ``sensor.yaml``: IMU frame = B, white-noise densities."""
    root = np.sqrt(rate_hz)
    text = (
        "sensor_type: imu\n"
        "comment: vision_hover rate gyros (constant bias, white noise) and accelerometer (specific force)\n"
        f"T_BS:\n  cols: 4\n  rows: 4\n  data: {_floats(np.eye(4).reshape(-1))}\n"
        f"rate_hz: {yaml_float(rate_hz)}\n"
        f"gyroscope_noise_density: {yaml_float(gyro_sigma / root)}  # [rad s^-1 Hz^-1/2]\n"
        "gyroscope_random_walk: 0.0  # constant bias\n"
        f"accelerometer_noise_density: {yaml_float(accel_sigma / root)}  # [m s^-2 Hz^-1/2]\n"
        "accelerometer_random_walk: 0.0\n"
    )
    path.write_text(text, encoding="utf-8")


def _load_yaml(path: Path, label: str):
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError as exc:
        raise DataError(f"{label}: missing") from exc
    except (OSError, UnicodeDecodeError) as exc:
        raise DataError(f"{label}: cannot be read ({exc})") from exc
    if text.startswith("%YAML:"):  # OpenCV FileStorage header of the EuRoC files
        text = "#" + text
    try:
        return yaml_loader.compose(text), yaml_loader.load(text)
    except YAML_ERRORS as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"{label}:{mark.line + 1}" if mark is not None else label
        problem = getattr(exc, "problem", None) or " ".join(str(exc).split())
        raise DataError(f"{where}: not valid YAML ({problem})") from exc


def _value_node(node, key: str):
    """The YAML node of ``key``'s value in mapping ``node`` (the last one, as the loader takes)."""
    found = None
    if isinstance(node, yaml.MappingNode):
        for k, v in node.value:
            if isinstance(k, yaml.ScalarNode) and k.value == key:
                found = (k, v)
    return found


def _line_of(node, key: str) -> int | None:
    found = _value_node(node, key)
    return None if found is None else found[0].start_mark.line + 1


def _finite_number(value) -> float | None:
    """A YAML number (or a number written as text, such as PyYAML's reading of ``1e-07``) as a
    finite float, else None."""
    if isinstance(value, bool) or not isinstance(value, int | float | str):
        return None
    try:
        x = float(value)
    except (ValueError, OverflowError):
        return None
    return x if math.isfinite(x) else None


def _finite_numbers(values, count: int | tuple[int, ...]) -> list[float] | None:
    """``values`` as a list of finite floats of one of the lengths ``count``, else None."""
    counts = (count,) if isinstance(count, int) else count
    if not isinstance(values, list | tuple) or len(values) not in counts:
        return None
    out = [x for x in (_finite_number(v) for v in values) if x is not None]
    return out if len(out) == len(values) else None


def _positive_integer(value) -> int | None:
    if isinstance(value, bool):
        return None
    if isinstance(value, float) and value.is_integer():
        value = int(value)
    return value if isinstance(value, int) and value > 0 else None


def read_camera_yaml(path: Path, label: str) -> CameraCalibration:
    """Read a camera ``sensor.yaml`` (ours or EuRoC's); one DataError naming file, line, key and
    what is allowed. Every number must be finite; ``rate_hz`` > 0; ``resolution`` two positive
    integers; fu, fv > 0; ``T_BS`` a rigid transform."""
    node, data = _load_yaml(path, label)
    if not isinstance(data, dict):
        raise DataError(f"{label}: must hold a mapping of keys")

    def fail(key: str, reason: str) -> DataError:
        line = _line_of(node, key)
        return DataError(f"{label}{'' if line is None else f':{line}'}: {key}: {reason}")

    for key in ("intrinsics", "resolution", "T_BS", "rate_hz"):
        if key not in data:
            raise DataError(f"{label}: lacks '{key}'")
    if data.get("camera_model", "pinhole") != "pinhole":
        raise fail("camera_model", f"'{data['camera_model']}' is not supported (pinhole only)")
    model = data.get("distortion_model", "radial-tangential")
    if model not in ("radial-tangential", "radtan", "plumb_bob"):
        raise fail("distortion_model", f"'{model}' is not supported (radial-tangential only)")
    intrinsics = _finite_numbers(data["intrinsics"], 4)
    if intrinsics is None or intrinsics[0] <= 0 or intrinsics[1] <= 0:
        raise fail("intrinsics", "must be four finite numbers fu, fv, cu, cv [px] with fu, fv > 0")
    fu, fv, cu, cv = intrinsics
    res = data["resolution"]
    size = [_positive_integer(v) for v in res] if isinstance(res, list | tuple) and len(res) == 2 else [None, None]
    width, height = size
    if width is None or height is None:
        raise fail("resolution", "must be [width, height], two positive integers [px]")
    dist = _finite_numbers(data.get("distortion_coefficients", [0.0] * 4), (4, 5))
    if dist is None:
        raise fail("distortion_coefficients", "must be 4 or 5 finite numbers k1, k2, p1, p2[, k3]")
    dist = dist + [0.0] * (5 - len(dist))
    rate = _finite_number(data["rate_hz"])
    if rate is None or rate <= 0:
        raise fail("rate_hz", f"{data['rate_hz']!r} is not allowed: the frame rate, a finite number > 0 [Hz]")
    T = data["T_BS"]
    flat = _finite_numbers(T.get("data") if isinstance(T, dict) else T, 16)
    if flat is None:
        raise fail("T_BS", "must be a 4x4 matrix of finite numbers: {cols: 4, rows: 4, data: [16 numbers]}")
    T_BS = np.asarray(flat).reshape(4, 4)
    R = T_BS[:3, :3]
    if not np.allclose(R @ R.T, np.eye(3), atol=1e-6) or np.linalg.det(R) < 0:
        raise fail("T_BS", "its rotation part is not a rotation")
    if not np.allclose(T_BS[3], [0.0, 0.0, 0.0, 1.0], atol=1e-9):
        raise fail("T_BS", "its last row must be 0, 0, 0, 1 (a rigid transform)")
    name = str(data.get("profile_name", path.parent.name))
    profile = CameraProfile(name, width, height, fu, fv, cu, cv, tuple(dist), rate)
    return CameraCalibration(profile, T_BS)


def write_landmarks_yaml(path: Path, board: LandmarkBoard) -> None:
    """Write the board: one entry per landmark, id = row of the board (0 is the anchor)."""
    lines = ["# landmark board: centres in W [m] (z up, centroid at the origin, z = 0), disk radii [m]",
             "frame: W", "landmarks:"]
    for i, (p, r) in enumerate(zip(board.points_W, board.radii, strict=True)):
        lines.append(f"  - {{id: {i}, position_W: {_floats(p)}, radius: {yaml_float(r)}}}")
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")


def read_landmarks_yaml(path: Path, label: str, issues: Issues, n_landmarks: int = 4) -> LandmarkBoard:
    """Read the board; ids must be 0..n-1 (each once). An unknown or repeated id, or an entry
    without an integer id, finite position_W [x, y, z] and finite radius > 0, is a bad item (file
    and line); the board must end up complete, coplanar in z = 0, centroid at the origin."""
    node, data = _load_yaml(path, label)
    found = _value_node(node, "landmarks")
    if not isinstance(data, dict) or not isinstance(data.get("landmarks"), list) or found is None \
            or not isinstance(found[1], yaml.SequenceNode):
        raise DataError(f"{label}: must hold 'landmarks:', a list of {{id, position_W, radius}}")
    items = found[1].value
    points: dict[int, tuple[Array, float]] = {}
    for entry, item_node in zip(data["landmarks"], items, strict=True):
        where = f"{label}:{item_node.start_mark.line + 1}"
        lid = entry.get("id") if isinstance(entry, dict) else None
        lid = lid if isinstance(lid, int) and not isinstance(lid, bool) else None
        if lid is None or "position_W" not in entry:
            issues.bad(where, "a landmark needs id (integer), position_W ([x, y, z] m) and radius (m)")
            continue
        p = _finite_numbers(entry["position_W"], 3)
        if p is None:
            issues.bad(where, f"landmark {lid}: position_W must be [x, y, z], three finite numbers in m")
            continue
        r = _finite_number(entry.get("radius"))
        if r is None or r <= 0:
            issues.bad(where, f"landmark {lid}: radius = {entry.get('radius')!r} is not allowed: the disk radius, "
                              "a finite number > 0 [m]")
            continue
        if not 0 <= lid < n_landmarks:
            issues.bad(where, f"unknown landmark id {lid} (the board's ids are 0..{n_landmarks - 1})")
            continue
        if lid in points:
            issues.bad(where, f"landmark id {lid} appears twice")
            continue
        points[lid] = (np.asarray(p, dtype=float), float(r))
    missing = [i for i in range(n_landmarks) if i not in points]
    if missing:
        raise DataError(f"{label}: landmark ids {missing} missing (the board needs ids 0..{n_landmarks - 1})")
    X = np.array([points[i][0] for i in range(n_landmarks)])
    if np.abs(X[:, 2]).max() > 1e-9 or np.linalg.norm(X.mean(axis=0)) > 1e-6:
        raise DataError(f"{label}: the landmarks must lie in z = 0 with their centroid at the origin (Section 6.1)")
    return LandmarkBoard(X, tuple(points[i][1] for i in range(n_landmarks)))
