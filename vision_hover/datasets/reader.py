"""Read a dataset (ours or another EuRoC-layout recording with a ``landmarks.yaml``).

Required: ``cam0/{data.csv, sensor.yaml}``, ``imu0/data.csv`` and ``landmarks.yaml``. Optional:
``gimbal0`` (without it the camera is fixed at ``T_BS``), ``altimeter0``, ground truth,
``clock0`` (exact float seconds; without it t = ns / 1e9) and ``scenario.yaml`` (the estimator's
settings; without it the defaults). Crash residue is tolerated: a truncated last CSV line and a
last camera row whose image is missing are ignored (and noted). Everything else that is wrong is
a bad item (:class:`~vision_hover.datasets.csvio.Issues`): one message naming file and line
(stamps outside 0..2^63-1 ns or out of order, non-finite values, empty files, ...); a dataset
left without a frame or a gyro row is refused.
Images are not decoded here (see :func:`decode_image`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from vision_hover.datasets import layout
from vision_hover.datasets.calibration import CameraCalibration, read_camera_yaml, read_landmarks_yaml
from vision_hover.datasets.csvio import CsvRow, Issues, parse_floats, read_rows
from vision_hover.datasets.images import image_problem
from vision_hover.errors import DataError
from vision_hover.messages import LandmarkBoard

Array = np.ndarray


@dataclass(frozen=True)
class FrameRef:
    """A listed camera frame: stamp [ns], its image file and where it is listed ('file:line')."""

    ns: int
    path: Path
    where: str


@dataclass(frozen=True)
class Series:
    """Time-stamped samples: ns (N,) int64 and values (N, k) float64."""

    ns: Array
    values: Array

    def __len__(self) -> int:
        return len(self.ns)


@dataclass(frozen=True)
class Dataset:
    """A dataset read back (images listed, not decoded); ``clock`` maps ns -> exact seconds."""

    root: Path
    camera: CameraCalibration
    board: LandmarkBoard
    frames: list[FrameRef]
    imu: Series  # gyro omega_r_B [rad/s] (3); the accelerometer columns are not used
    gimbal: Series | None  # alpha, beta [rad]
    altimeter: Series | None  # altitude [m]
    truth: Series | None  # p_W (3), q_WB (w, x, y, z), v_W (3), b_g (3), b_a (3)
    commands: Series | None  # thrust commanded at the gyro samples [N] (1)
    clock: dict[int, float]
    scenario: dict | None
    issues: Issues

    def seconds(self, ns: int) -> float:
        """The exact simulation time of a stamp (the episode's float), else ns / 1e9."""
        t = self.clock.get(ns)
        return ns / 1e9 if t is None else t

    @property
    def fixed_camera(self) -> bool:
        """No gimbal angles: the camera is fixed at T_BS."""
        return self.gimbal is None


def _series(root: Path, rel: str, n_values: int, issues: Issues, min_values: int | None = None) -> Series | None:
    path = root / rel
    if not path.is_file():
        return None
    rows = read_rows(path, rel, n_values + 1, issues, None if min_values is None else min_values + 1)
    ns, vals = [], []
    for row in rows:
        v = parse_floats(row, rel, issues)
        if v is not None:
            ns.append(row.ns)
            vals.append(v[:min_values] if min_values is not None else v)
    width = n_values if min_values is None else min_values
    return Series(np.array(ns, dtype=np.int64), np.array(vals, dtype=float).reshape(-1, width))


def _frames(root: Path, issues: Issues) -> list[FrameRef]:
    rows: list[CsvRow] = read_rows(root / layout.CAM_CSV, layout.CAM_CSV, 2, issues)
    images = root / layout.CAM_IMAGES
    frames: list[FrameRef] = []
    for k, row in enumerate(rows):
        where = f"{layout.CAM_CSV}:{row.line}"
        name = row.fields[0]
        path = images / name
        if not name or Path(name).is_absolute() or not layout.inside(images, path):
            issues.bad(where, f"image path '{name}' points outside the dataset's image folder {layout.CAM_IMAGES}/")
            continue
        if not path.is_file():
            if k == len(rows) - 1:
                issues.note(f"{where}: image '{name}' of the last listed frame is missing; ignored "
                            "-- an interrupted recording")
                continue
            issues.bad(where, f"image '{layout.CAM_IMAGES}/{name}' is missing")
            continue
        frames.append(FrameRef(row.ns, path, where))
    return frames


def _clock(root: Path, issues: Issues) -> dict[int, float]:
    s = _series(root, layout.CLOCK_CSV, 1, issues)
    return {} if s is None else {int(n): float(t) for n, t in zip(s.ns, s.values[:, 0], strict=True)}


def read_dataset(root: Path | str, skip_bad: bool = False) -> Dataset:
    """Read the dataset at ``root`` (the folder holding ``mav0``)."""
    root = Path(root)
    if not (root / layout.MAV).is_dir():
        raise DataError(f"'{root}' is not a dataset: no {layout.MAV}/ folder (EuRoC/ASL layout, datasets/README.md)")
    for rel in (layout.CAM_CSV, layout.CAM_YAML, layout.IMU_CSV):
        if not (root / rel).is_file():
            raise DataError(f"{root / rel}: missing (required: {layout.CAM_CSV}, {layout.CAM_YAML}, {layout.IMU_CSV})")
    if not (root / layout.LANDMARKS_YAML).is_file():
        raise DataError(f"{root / layout.LANDMARKS_YAML}: missing -- the observer needs the landmark board "
                        "(ids, positions in W, radii; datasets/README.md)")
    issues = Issues(skip_bad=skip_bad)
    camera = read_camera_yaml(root / layout.CAM_YAML, layout.CAM_YAML)
    board = read_landmarks_yaml(root / layout.LANDMARKS_YAML, layout.LANDMARKS_YAML, issues)
    scenario = None
    if (root / layout.SCENARIO_YAML).is_file():
        from vision_hover.config import read_yaml_mapping

        scenario = read_yaml_mapping(root / layout.SCENARIO_YAML)
    imu = _series(root, layout.IMU_CSV, 6, issues, min_values=3)
    frames = _frames(root, issues)
    if imu is None or len(imu) == 0:
        raise DataError(f"{layout.IMU_CSV}: no gyro rows (a dataset needs at least one)")
    if not frames:
        raise DataError(f"{layout.CAM_CSV}: no frames listed with their image (a dataset needs at least one)")
    return Dataset(
        root=root,
        camera=camera,
        board=board,
        frames=frames,
        imu=imu,
        gimbal=_series(root, layout.GIMBAL_CSV, 2, issues),
        altimeter=_series(root, layout.ALTIMETER_CSV, 1, issues),
        truth=_series(root, layout.TRUTH_CSV, 16, issues, min_values=13),
        commands=_series(root, layout.COMMAND_CSV, 1, issues),
        clock=_clock(root, issues),
        scenario=scenario,
        issues=issues,
    )


def decode_image(frame: FrameRef, shape: tuple[int, int] | None = None) -> Array:
    """The frame's image, or one DataError naming the image and its CSV line
    (:func:`~vision_hover.datasets.images.image_problem`)."""
    image, reason = image_problem(frame.path, shape)
    if image is None:
        raise DataError(f"{frame.where}: {reason}")
    return image
