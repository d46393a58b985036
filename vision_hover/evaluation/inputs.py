"""What an evaluation needs, loaded from a run folder, a recorded dataset or a process output.

The one reader of a run for evaluation: :func:`read_run` opens a run folder (its ``log.npz`` and
``scenario.yaml``) and :func:`logged_measurements` takes from a vision run's log what its onboard
estimator read; ``vision-hover evaluate`` (:func:`load_evaluation_input`) and the estimator
comparison (:mod:`vision_hover.evaluation.estimator_comparison`) both read runs through them.

All rotations body B -> world W; truth is taken at the estimate and frame stamps: exactly where
the stamps coincide (recordings: ground truth at every gyro sample), else by slerp between the
neighbouring truth samples (frames between gyro samples, other datasets); estimates outside the
truth's time span are left out (noted).
"""

from __future__ import annotations

import json
import zipfile
import zlib
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from vision_hover.camera.gimbal import R_BC
from vision_hover.datasets import layout
from vision_hover.datasets.estimates import ESTIMATES_CSV, Estimates, read_estimates
from vision_hover.datasets.reader import Dataset, Series, read_dataset
from vision_hover.errors import DataError
from vision_hover.geometry.rotations import rotation_from_quat

Array = np.ndarray


@dataclass
class EvaluationInput:
    """Per estimate (N): ns, t [s], R_est/R_true (N, 3, 3), b_est/b_true [rad/s] (N, 3), raw gyro
    omega_r [rad/s] (N, 3); per frame (M): t [s], undistorted uv (M, 4, 2), valid (M, 4), camera
    mounting R_BC (M, 3, 3), R_true (M, 3, 3); the calibration K and landmarks X_W (4, 3)."""

    source: str
    ns: Array
    t: Array
    R_est: Array
    b_est: Array
    R_true: Array
    b_true: Array
    omega_r: Array
    frame_t: Array
    uv: Array
    valid: Array
    R_BC: Array
    R_true_frames: Array
    K: Array
    X_W: Array
    notes: list[str] = field(default_factory=list)


def _truth_at(truth_ns: Array, R: Array, ns: Array) -> tuple[Array, Array]:
    """Truth rotations at stamps ``ns``: exact where stamps match, slerp between; (R (K, 3, 3),
    mask (len(ns),) of stamps inside the truth's span)."""
    inside = (ns >= truth_ns[0]) & (ns <= truth_ns[-1])
    q = ns[inside]
    idx = np.searchsorted(truth_ns, q)
    exact = (idx < len(truth_ns)) & (truth_ns[np.minimum(idx, len(truth_ns) - 1)] == q)
    out = np.empty((len(q), 3, 3))
    out[exact] = R[idx[exact]]
    if (~exact).any():
        t0 = truth_ns[0]
        slerp = Slerp((truth_ns - t0).astype(float), Rotation.from_matrix(R))
        out[~exact] = slerp((q[~exact] - t0).astype(float)).as_matrix()
    return out, inside


def _interp_rows(x_ns: Array, values: Array, ns: Array) -> Array:
    return np.column_stack([np.interp(ns.astype(float), x_ns.astype(float), values[:, k])
                            for k in range(values.shape[1])])


def _from_series(source: str, est: Estimates, truth: Series, gyro: Series, K: Array, X_W: Array,
                 mount: Array | None) -> EvaluationInput:
    """``mount``: a fixed R_BC (fixed camera), or None: R_BC(alpha, beta) of each frame row."""
    R_truth = np.array([rotation_from_quat(q) for q in truth.values[:, 3:7]])
    notes: list[str] = []
    R_true, inside = _truth_at(truth.ns, R_truth, est.ns)
    if (~inside).any():
        notes.append(f"{int((~inside).sum())} estimates outside the ground truth's time span left out")
    if not inside.any():
        raise DataError(f"{source}: no estimate lies within the ground truth's time span")
    ns = est.ns[inside]
    b_true = _interp_rows(truth.ns, truth.values[:, 10:13], ns)
    gyro_index = {int(n): i for i, n in enumerate(gyro.ns)}
    missing = [n for n in ns if int(n) not in gyro_index]
    if missing:
        raise DataError(f"{source}: {len(missing)} estimates lack a gyro sample at their stamp (first {missing[0]} ns)")
    omega_r = gyro.values[[gyro_index[int(n)] for n in ns], :3]
    Rf, f_inside = _truth_at(truth.ns, R_truth, est.frame_ns)
    if mount is not None:
        R_BCs = np.repeat(mount[None], len(Rf), axis=0)
    else:
        R_BCs = np.array([R_BC(a, b) for a, b in est.angles[f_inside]]).reshape(-1, 3, 3)
    return EvaluationInput(source, ns, est.t[inside], est.R_WB[inside], est.bias_B[inside], R_true, b_true,
                           omega_r, est.frame_t[f_inside], est.uv[f_inside], est.valid[f_inside], R_BCs, Rf,
                           K, X_W, notes)


def _from_dataset(dataset: Dataset, est: Estimates, source: str) -> EvaluationInput:
    if dataset.truth is None or len(dataset.truth) == 0:
        raise DataError(f"{source}: the dataset has no ground truth ({layout.TRUTH_CSV}); estimates cannot be scored")
    mount = dataset.camera.R_BS if dataset.fixed_camera else None
    ev = _from_series(source, est, dataset.truth, dataset.imu, dataset.camera.profile.K, dataset.board.points_W,
                      mount)
    ev.notes += [f"dataset item skipped: {m}" for m in dataset.issues.skipped]
    return ev


@dataclass(frozen=True)
class RunFolder:
    """A vision run folder read back: its signal log and its resolved, validated scenario."""

    folder: Path
    log: Any
    config: Any


VISION_CHANNELS = ("meas.gyro_B", "truth.R_WB", "meas.uv", "meas.valid", "meas.encoders")
"""What :func:`logged_measurements` reads of a vision run's log."""


def read_run(folder: Path, needed: Sequence[str] = ()) -> RunFolder:
    """The run in ``folder``; DataError (one line) unless it is a run folder whose ``log.npz`` is
    readable, whose scenario is a vision scenario and whose log holds :data:`VISION_CHANNELS` and
    the channels ``needed``."""
    from vision_hover.scenarios.loader import load_scenario
    from vision_hover.signal_log import SignalLog

    folder = Path(folder)
    if not (folder / "log.npz").is_file() or not (folder / "scenario.yaml").is_file():
        raise DataError(f"'{folder}' is not a run folder (log.npz and scenario.yaml)")
    try:
        log = SignalLog.load(folder / "log.npz")
    except (zipfile.BadZipFile, zlib.error, EOFError) as exc:  # a truncated or damaged archive
        raise DataError(f"{folder / 'log.npz'}: not a readable .npz signal log (truncated or damaged: "
                        f"{' '.join(str(exc).split())})") from exc
    config = load_scenario(str(folder / "scenario.yaml")).config  # the run's resolved, validated scenario
    if config.kind != "vision":
        raise DataError(f"{folder}: not a vision run (scenario kind '{config.kind}')")
    missing = [name for name in (*VISION_CHANNELS, *needed) if name not in log]
    if missing:
        raise DataError(f"{folder / 'log.npz'}: a vision run log lacks {', '.join(missing)}")
    return RunFolder(folder, log, config)


@dataclass(frozen=True)
class LoggedMeasurements:
    """What the onboard estimator of a vision run read, as its log holds it. Gyro samples (N):
    t [s], omega_r [rad/s] in B, the truth R_true (N, 3, 3) at them; frames (M): t [s], the
    undistorted landmark pixels uv (M, L, 2) (NaN where untrusted), valid (M, L), the mounting
    R_BC (M, 3, 3) from the encoders; the calibration K and the landmarks X_W (L, 3)."""

    t: Array
    omega_r: Array
    R_true: Array
    frame_t: Array
    uv: Array
    valid: Array
    R_BC: Array
    K: Array
    X_W: Array


def logged_measurements(log: Any, config: Any) -> LoggedMeasurements:
    """:class:`LoggedMeasurements` of a vision run from its signal log and validated scenario."""
    from vision_hover.camera.profile import load_profile
    from vision_hover.scenarios.vision import landmark_board

    t, gyro = log.get("meas.gyro_B")
    _, R_true = log.get("truth.R_WB")
    tf, uv = log.get("meas.uv")
    _, valid = log.get("meas.valid")
    _, enc = log.get("meas.encoders")
    return LoggedMeasurements(
        t=np.asarray(t, dtype=float), omega_r=np.asarray(gyro, dtype=float), R_true=R_true.reshape(-1, 3, 3),
        frame_t=np.asarray(tf, dtype=float), uv=uv.reshape(len(tf), -1, 2), valid=valid.astype(bool),
        R_BC=np.array([R_BC(a, b) for a, b in enc]).reshape(-1, 3, 3),
        K=np.asarray(load_profile(config.camera.profile).K, dtype=float), X_W=landmark_board(config).points_W)


def _from_run(folder: Path) -> EvaluationInput:
    run = read_run(folder, ("est.R_WB", "est.bias_B", "truth.bias_B"))
    m = logged_measurements(run.log, run.config)
    t, R_est = run.log.get("est.R_WB")
    _, b_est = run.log.get("est.bias_B")
    _, b_true = run.log.get("truth.bias_B")
    ns = np.round(t * 1e9).astype(np.int64)
    Rf, inside = _truth_at(ns, m.R_true, np.round(m.frame_t * 1e9).astype(np.int64))
    return EvaluationInput(str(folder), ns, t, R_est.reshape(-1, 3, 3), b_est, m.R_true, b_true, m.omega_r,
                           m.frame_t[inside], m.uv[inside], m.valid[inside], m.R_BC[inside], Rf, m.K, m.X_W)


def _processed_dataset(info_path: Path) -> Path:
    """The dataset a process output came from (``dataset`` in its ``process.json``)."""
    try:
        info = json.loads(info_path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise DataError(f"{info_path}: not a readable process summary ({' '.join(str(exc).split())})") from exc
    if not isinstance(info, dict) or not isinstance(info.get("dataset"), str):
        raise DataError(f"{info_path}: lacks 'dataset', the path of the processed dataset")
    return Path(info["dataset"])


def load_evaluation_input(path: Path) -> EvaluationInput:
    """From a run folder (``log.npz``), a process output (``process.json`` + estimates) or a
    recorded dataset (``mav0/`` + its online ``estimates/``)."""
    path = Path(path)
    if (path / "log.npz").is_file():
        return _from_run(path)
    if (path / "process.json").is_file() and (path / ESTIMATES_CSV).is_file():
        source = _processed_dataset(path / "process.json")
        if source.suffix in (".bag", ".mcap") or (source / "metadata.yaml").is_file():
            from vision_hover.datasets.bag_read import read_processed_bag

            dataset = read_processed_bag(path / "process.json", source)
        else:
            dataset = read_dataset(source, skip_bad=True)
        return _from_dataset(dataset, read_estimates(path, str(path)), str(path))
    if (path / layout.MAV).is_dir():
        est_dir = path / layout.ESTIMATES_DIR
        if not (est_dir / ESTIMATES_CSV).is_file():
            raise DataError(f"{path}: a dataset without estimates ({layout.ESTIMATES_DIR}/{ESTIMATES_CSV}); run "
                            f"'vision-hover process {path} --out DIR' (it evaluates when there is ground truth)")
        est = read_estimates(est_dir, layout.ESTIMATES_DIR)
        return _from_dataset(read_dataset(path, skip_bad=True), est, str(path))
    raise DataError(f"'{path}' is neither a run folder (log.npz), a process output (process.json) nor a dataset "
                    "(mav0/)")
