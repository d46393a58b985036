"""The dataset layout, column headers and number formats (datasets/README.md).

Layout under the dataset root (EuRoC/ASL, ``mav0/<sensor>/data.csv`` with ``#timestamp [ns],...``)::

    scenario.yaml                                  resolved scenario (recorded datasets only)
    mav0/cam0/{data.csv, data/<ns>.png, sensor.yaml}
    mav0/imu0/{data.csv, sensor.yaml}              gyro [rad/s] + specific force [m/s^2] in B
    mav0/state_groundtruth_estimate0/data.csv      pose of B in W (quaternion w first), v_W, biases
    mav0/gimbal0/data.csv                          pan/tilt encoder angles [rad]    (ours)
    mav0/altimeter0/data.csv                       absolute altitude [m]            (ours)
    mav0/clock0/data.csv                           exact float seconds of each ns stamp (ours)
    mav0/command0/data.csv                         thrust commanded at each gyro sample [N] (ours)
    mav0/landmarks.yaml                            landmark ids, W coordinates [m], radii [m]
    estimates/                                     online estimates (:mod:`estimates` format)

Floats are written in their shortest round-trip form (:func:`fmt_row`), so a reader gets the
same bits.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import orjson

Array = np.ndarray

MAV = "mav0"
CAM_DIR = f"{MAV}/cam0"
CAM_CSV = f"{CAM_DIR}/data.csv"
CAM_IMAGES = f"{CAM_DIR}/data"
CAM_YAML = f"{CAM_DIR}/sensor.yaml"
IMU_DIR = f"{MAV}/imu0"
IMU_CSV = f"{IMU_DIR}/data.csv"
IMU_YAML = f"{IMU_DIR}/sensor.yaml"
TRUTH_CSV = f"{MAV}/state_groundtruth_estimate0/data.csv"
GIMBAL_CSV = f"{MAV}/gimbal0/data.csv"
ALTIMETER_CSV = f"{MAV}/altimeter0/data.csv"
CLOCK_CSV = f"{MAV}/clock0/data.csv"
COMMAND_CSV = f"{MAV}/command0/data.csv"
LANDMARKS_YAML = f"{MAV}/landmarks.yaml"
SCENARIO_YAML = "scenario.yaml"
ESTIMATES_DIR = "estimates"

CAM_HEADER = ("#timestamp [ns]", "filename")
IMU_HEADER = (
    "#timestamp [ns]",
    "w_RS_S_x [rad s^-1]", "w_RS_S_y [rad s^-1]", "w_RS_S_z [rad s^-1]",
    "a_RS_S_x [m s^-2]", "a_RS_S_y [m s^-2]", "a_RS_S_z [m s^-2]",
)
TRUTH_HEADER = (
    "#timestamp",
    "p_RS_R_x [m]", "p_RS_R_y [m]", "p_RS_R_z [m]",
    "q_RS_w []", "q_RS_x []", "q_RS_y []", "q_RS_z []",
    "v_RS_R_x [m s^-1]", "v_RS_R_y [m s^-1]", "v_RS_R_z [m s^-1]",
    "b_w_RS_S_x [rad s^-1]", "b_w_RS_S_y [rad s^-1]", "b_w_RS_S_z [rad s^-1]",
    "b_a_RS_S_x [m s^-2]", "b_a_RS_S_y [m s^-2]", "b_a_RS_S_z [m s^-2]",
)
GIMBAL_HEADER = ("#timestamp [ns]", "alpha [rad]", "beta [rad]")
ALTIMETER_HEADER = ("#timestamp [ns]", "altitude [m]")
CLOCK_HEADER = ("#timestamp [ns]", "t [s]")
COMMAND_HEADER = ("#timestamp [ns]", "thrust [N]")

ACCEL_NOISE_SIGMA = 0.02
"""White noise of the recorded accelerometer per sample [m/s^2] (no scenario key: the vision
loop does not use it; it makes imu0 a standard EuRoC IMU file)."""


def ns_of(t: float) -> int:
    """Nanosecond stamp of a simulation time t [s] (rounded to the nearest ns)."""
    return round(float(t) * 1e9)


def fmt(x: float) -> str:
    """A float in its shortest round-trip form (reading it back gives the same bits)."""
    return fmt_row((float(x),))


def _plain_number(value: object) -> float | int:
    """numpy scalars as Python numbers, for orjson (float32 widened exactly, as ``float()`` does)."""
    if isinstance(value, np.floating):
        return float(value)
    if isinstance(value, np.integer):
        return int(value)
    raise TypeError(f"{type(value).__name__} is not a number")


def fmt_row(values, sep: str = ",") -> str:
    """Ints (as is) and floats in their shortest round-trip form, joined by ``sep`` (no newline);
    ``nan``, ``inf``, ``-inf`` as Python writes them.

    orjson formats the numbers: the shortest digits that read back to the same double, as
    ``repr`` gives them (``tests/test_number_formats.py``), exponents as ``1e-7``/``1e+16``, about
    ten times faster (R, b and omega of a gyro row of the estimates format, 15 floats: 0.75 us, against 7.2 us
    joined from ``repr``).
    """
    text = orjson.dumps(values, default=_plain_number)[1:-1].decode()
    if "null" in text:  # JSON has no nan/inf: orjson writes null
        text = ",".join(repr(float(v)) if part == "null" else part
                        for part, v in zip(text.split(","), values, strict=True))
    return text if sep == "," else text.replace(",", sep)


def image_name(ns: int) -> str:
    """Image file name of the frame stamped ``ns``."""
    return f"{ns}.png"


def inside(root: Path, path: Path) -> bool:
    """Whether ``path`` (symlinks resolved) lies inside ``root``."""
    try:
        path.resolve().relative_to(root.resolve())
    except (ValueError, OSError):  # outside; a NUL byte in the name; a symlink loop
        return False
    return True
