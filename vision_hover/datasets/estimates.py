"""The estimates format, written identically online (``record``) and offline (``process``).

``estimates.csv``  one row per gyro sample: ``#timestamp [ns], t [s], R_WB (9, row-major),
                   b_hat_B (3) [rad/s], omega_B (3) [rad/s] (bias-corrected rate), corrected (0/1)``
``frames.csv``     one row per camera frame: ``#timestamp [ns], t [s], index, n_blobs,
                   n_rejected, valid_0..3, u_0, v_0, ..., u_3, v_3`` (undistorted px, ``nan`` where
                   not valid), ``alpha, beta`` [rad] (``nan``: fixed camera), ``R_meas_WB`` (9, or
                   empty without a full landmark set)
``estimates.tum``  ``t tx ty tz qx qy qz qw`` (TUM, quaternion w last, of R_WB) for evo; the
                   translation is 0 (attitude-only estimates: compare with ``evo_ape -r angle_deg``
                   and no ``-a`` alignment)

All floats in round-trip form, so equal files mean bit-equal estimates.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from vision_hover.datasets.csvio import CsvAppender, Issues, read_rows
from vision_hover.datasets.layout import fmt, fmt_row
from vision_hover.errors import DataError
from vision_hover.messages import AttitudeEstimate, FrameOutput

Array = np.ndarray

ESTIMATES_CSV = "estimates.csv"
FRAMES_CSV = "frames.csv"
ESTIMATES_TUM = "estimates.tum"
N_LANDMARKS = 4

_R = [f"R_WB_{i}{j}" for i in range(3) for j in range(3)]
ESTIMATES_HEADER = ("#timestamp [ns]", "t [s]", *_R, "b_x [rad s^-1]", "b_y [rad s^-1]", "b_z [rad s^-1]",
                    "omega_x [rad s^-1]", "omega_y [rad s^-1]", "omega_z [rad s^-1]", "corrected")
FRAMES_HEADER = (
    "#timestamp [ns]", "t [s]", "index", "n_blobs", "n_rejected",
    *[f"valid_{i}" for i in range(N_LANDMARKS)],
    *[f"{c}_{i} [px]" for i in range(N_LANDMARKS) for c in ("u", "v")],
    "alpha [rad]", "beta [rad]", *[f"R_meas_WB_{i}{j}" for i in range(3) for j in range(3)],
)


def tum_time(ns: int) -> str:
    """Seconds of a ns stamp as an exact decimal (TUM's first column)."""
    sign, ns = ("-", -ns) if ns < 0 else ("", ns)
    return f"{sign}{ns // 1_000_000_000}.{ns % 1_000_000_000:09d}"


def quat_xyzw(R: Array) -> tuple[float, float, float, float]:
    """Unit quaternion (x, y, z, w) of a rotation matrix, w >= 0 (Shepperd's method; w last as
    in TUM and scipy). Pure Python: one call per gyro row must stay cheap."""
    return _quat_xyzw(*np.asarray(R, dtype=float).ravel().tolist())


def _quat_xyzw(
    r00: float, r01: float, r02: float, r10: float, r11: float, r12: float, r20: float, r21: float, r22: float
) -> tuple[float, float, float, float]:
    tr = r00 + r11 + r22
    if tr >= max(r00, r11, r22):
        s = 2.0 * math.sqrt(max(1.0 + tr, 0.0))
        q = ((r21 - r12) / s, (r02 - r20) / s, (r10 - r01) / s, 0.25 * s)
    elif r00 >= r11 and r00 >= r22:
        s = 2.0 * math.sqrt(max(1.0 + r00 - r11 - r22, 0.0))
        q = (0.25 * s, (r01 + r10) / s, (r02 + r20) / s, (r21 - r12) / s)
    elif r11 >= r22:
        s = 2.0 * math.sqrt(max(1.0 + r11 - r00 - r22, 0.0))
        q = ((r01 + r10) / s, 0.25 * s, (r12 + r21) / s, (r02 - r20) / s)
    else:
        s = 2.0 * math.sqrt(max(1.0 + r22 - r00 - r11, 0.0))
        q = ((r02 + r20) / s, (r12 + r21) / s, 0.25 * s, (r10 - r01) / s)
    x, y, z, w = q
    n = math.sqrt(x * x + y * y + z * z + w * w)
    sign = -1.0 if w < 0 else 1.0
    return (sign * x / n, sign * y / n, sign * z / n, sign * w / n)


_ZERO_TRANSLATION = fmt_row([0.0] * 3, " ")


def tum_line(ns: int, R: Array, p: Array | None = None) -> str:
    """One TUM line ``t tx ty tz qx qy qz qw`` (w last); translation 0 unless ``p`` is given."""
    p_text = _ZERO_TRANSLATION if p is None else fmt_row(np.asarray(p, dtype=float).tolist(), " ")
    return " ".join([tum_time(ns), p_text, fmt_row(quat_xyzw(R), " ")])


class EstimatesWriter:
    """Writes the three files of the estimates format into ``folder``, row by row (each row
    flushed at once and the files synced on close, unless ``flush`` is False: :class:`CsvAppender`)."""

    def __init__(self, folder: Path, flush: bool = True) -> None:
        folder.mkdir(parents=True, exist_ok=True)
        self.folder = folder
        self._est = CsvAppender(folder / ESTIMATES_CSV, ESTIMATES_HEADER, flush)
        self._frames = CsvAppender(folder / FRAMES_CSV, FRAMES_HEADER, flush)
        self._tum = CsvAppender(folder / ESTIMATES_TUM, ("# t tx ty tz qx qy qz qw",), flush)

    def gyro(self, ns: int, estimate: AttitudeEstimate) -> None:
        """One gyro row (and its TUM line)."""
        e = estimate
        R = e.R_WB.ravel().tolist()  # the observer's float64 arrays
        values = fmt_row([float(e.t), *R, *e.bias_B.tolist(), *e.omega_B.tolist()])
        self._est.text_line(f"{ns},{values},{'1' if e.corrected else '0'}")
        self._tum.text_line(f"{tum_time(ns)} {_ZERO_TRANSLATION} {fmt_row(_quat_xyzw(*R), ' ')}")

    def frame(self, ns: int, t: float, index: int, angles: tuple[float, float] | None, output: FrameOutput,
              R_meas_WB: Array | None = None) -> None:
        """One frame row; ``angles`` the encoder (alpha, beta) or None for a fixed camera;
        ``R_meas_WB`` overrides the output's image-only attitude (frame changes)."""
        obs = output.observation
        R_meas = output.result.R_meas_WB if R_meas_WB is None else R_meas_WB
        alpha, beta = angles if angles is not None else (float("nan"), float("nan"))
        valid = ",".join("1" if v else "0" for v in obs.valid)
        head = f"{ns},{fmt(t)},{index},{int(obs.n_blobs)},{int(obs.n_rejected)},{valid}"
        floats = [*np.asarray(obs.uv, dtype=float).ravel().tolist(), float(alpha), float(beta)]
        if R_meas is not None:
            self._frames.text_line(f"{head},{fmt_row(floats + np.asarray(R_meas, dtype=float).ravel().tolist())}")
        else:
            self._frames.text_line(f"{head},{fmt_row(floats)},,,,,,,,,")

    def close(self) -> None:
        for f in (self._est, self._frames, self._tum):
            f.close()


@dataclass(frozen=True)
class Estimates:
    """Estimates read back: per gyro sample ns (N,), t [s] (N,), R_WB (N, 3, 3), bias_B (N, 3),
    omega_B (N, 3), corrected (N,); per frame ns, t, uv (M, 4, 2), valid (M, 4), angles (M, 2)."""

    ns: Array
    t: Array
    R_WB: Array
    bias_B: Array
    omega_B: Array
    corrected: Array
    frame_ns: Array
    frame_t: Array
    uv: Array
    valid: Array
    angles: Array


def read_estimates(folder: Path, label: str = "") -> Estimates:
    """Read an estimates folder (written by :class:`EstimatesWriter`)."""
    issues = Issues(skip_bad=False)
    prefix = f"{label}/" if label else ""
    for name in (ESTIMATES_CSV, FRAMES_CSV):
        if not (folder / name).is_file():
            raise DataError(f"{prefix}{name}: missing (not an estimates folder: {folder})")
    rows = read_rows(folder / ESTIMATES_CSV, prefix + ESTIMATES_CSV, len(ESTIMATES_HEADER), issues)
    try:
        vals = np.array([[float(f) for f in r.fields] for r in rows]).reshape(-1, len(ESTIMATES_HEADER) - 1)
    except ValueError as exc:
        raise DataError(f"{prefix}{ESTIMATES_CSV}: {exc}") from exc
    frows = read_rows(folder / FRAMES_CSV, prefix + FRAMES_CSV, len(FRAMES_HEADER), issues)
    n = N_LANDMARKS
    try:
        f = np.array([[float(x) for x in r.fields[:2 + 2 + n + 2 * n + 2]] for r in frows]).reshape(-1, 6 + 3 * n)
    except ValueError as exc:
        raise DataError(f"{prefix}{FRAMES_CSV}: {exc}") from exc
    return Estimates(
        ns=np.array([r.ns for r in rows], dtype=np.int64),
        t=vals[:, 0],
        R_WB=vals[:, 1:10].reshape(-1, 3, 3),
        bias_B=vals[:, 10:13],
        omega_B=vals[:, 13:16],
        corrected=vals[:, 16].astype(bool),
        frame_ns=np.array([r.ns for r in frows], dtype=np.int64),
        frame_t=f[:, 0],
        uv=f[:, 4 + n:4 + 3 * n].reshape(-1, n, 2),
        valid=f[:, 4:4 + n].astype(bool),
        angles=f[:, 4 + 3 * n:6 + 3 * n],
    )
