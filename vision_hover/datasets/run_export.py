"""A run folder's exports: ``run.mcap`` / ``run_ros2/`` / ``run.bag`` (:mod:`bag_write`) and
``run.rrd`` (:mod:`rerun_write`), written at the end of ``vision-hover run --mcap/--ros2/--rerun``
(with the images of a :class:`~vision_hover.datasets.bag_write.SensorTap`) or later by
``vision-hover export RUN --format ...`` from the run's ``log.npz``, ``scenario.yaml`` and
``metrics.json`` (no images then: the log holds none); and a process output's
(``vision-hover process ... --mcap/--ros2/--rerun``: :func:`process_content`).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from vision_hover.datasets.bag_write import BAG_FORMATS, OUTPUT_NAMES, RunContent, SensorTap, write_bag
from vision_hover.errors import DataError
from vision_hover.signal_log import Channel, SignalLog

EXPORT_FORMATS = (*BAG_FORMATS, "rerun")


def run_content(log: SignalLog, config: Any, metrics: dict[str, Any] | None, tap: SensorTap | None = None
                ) -> RunContent:
    """What to export of a run: its log, resolved scenario, metrics, and for a vision run the
    camera profile, the landmark board and what ``tap`` kept."""
    scenario_yaml = yaml.safe_dump(config.model_dump(mode="json"), sort_keys=False)
    profile = board = None
    if getattr(config, "kind", None) == "vision":
        from vision_hover.camera.profile import load_profile
        from vision_hover.scenarios.vision import landmark_board

        profile, board = load_profile(config.camera.profile), landmark_board(config)
    return RunContent(log, scenario_yaml, metrics, profile, board, tap)


def export(content: RunContent, fmt: str, path: Path) -> Path:
    """Write ``content`` as ``fmt`` (:data:`EXPORT_FORMATS`) at ``path``."""
    if fmt == "rerun":
        from vision_hover.datasets.rerun_write import write_rerun

        write_rerun(path, content)
    else:
        write_bag(path, fmt, content)
    return path


def export_run_folder(run_dir: Path, fmt: str, config: Any, out: Path | None = None) -> Path:
    """``vision-hover export RUN``: ``RUN/<name>`` (:data:`~vision_hover.datasets.bag_write.OUTPUT_NAMES`,
    or ``out``) from the folder's ``log.npz`` and ``metrics.json``; refused if it exists."""
    run_dir = Path(run_dir)
    if fmt not in EXPORT_FORMATS:
        raise DataError(f"export format '{fmt}' is not allowed: one of {', '.join(EXPORT_FORMATS)}")
    log_path = run_dir / "log.npz"
    if not log_path.is_file():
        raise DataError(f"'{run_dir}' is not a run folder: no log.npz (vision-hover run ... --out DIR writes one)")
    log = SignalLog.load(log_path)
    if not log.channels:
        raise DataError(f"{log_path}: has no channel declarations (an older log); it cannot be mapped to topics")
    metrics = None
    if (run_dir / "metrics.json").is_file():
        try:
            metrics = json.loads((run_dir / "metrics.json").read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            raise DataError(f"{run_dir / 'metrics.json'}: not readable JSON ({exc})") from exc
    target = Path(out) if out is not None else run_dir / OUTPUT_NAMES[fmt]
    if target.exists():
        raise DataError(f"'{target}' exists already (choose another --out, or remove it)")
    return export(run_content(log, config, metrics), fmt, target)


_GYRO, _CAMERA = "gyro", "camera"
PROCESS_CHANNELS = (
    Channel("est.R_WB", (9,), "1", "W<-B", _GYRO, "observer attitude estimate R_hat, (6.3)-(6.8)"),
    Channel("est.bias_B", (3,), "rad/s", "B", _GYRO, "observer gyro-bias estimate b_hat"),
    Channel("est.corrected", (), "flag", "", _GYRO, "a fresh image measurement steers the estimate"),
    Channel("meas.gyro_B", (3,), "rad/s", "B", _GYRO, "rate gyro omega_r = omega_B + b + noise"),
    Channel("meas.uv", (-1,), "px", "undistorted image", _CAMERA,
            "perceived undistorted pixels per landmark, NaN where not trusted"),
    Channel("meas.valid", (-1,), "flag", "", _CAMERA, "landmark i identified and trusted in this frame"),
    Channel("meas.altitude", (), "m", "W", "altimeter", "absolute altitude (pressure-sensor-like)"),
    Channel("truth.p_W", (3,), "m", "W", _GYRO, "true position"),
    Channel("truth.R_WB", (9,), "1", "W<-B", _GYRO, "true attitude"),
)
"""The signals of a process output, declared as the vision episode declares them
(``tests/test_bags.py`` checks that they are the same declarations)."""


def process_content(out_dir: Path, dataset: Any, metrics: dict[str, Any] | None) -> RunContent:
    """What ``process --mcap/--ros2/--rerun`` exports: the estimates in ``out_dir``, the input's
    gyro, altimeter and ground truth, its calibration and board (no images)."""
    from vision_hover.datasets.estimates import read_estimates
    from vision_hover.geometry.rotations import rotation_from_quat

    est = read_estimates(out_dir)
    log = SignalLog(PROCESS_CHANNELS)
    log.extend("est.R_WB", est.t, est.R_WB.reshape(-1, 9))
    log.extend("est.bias_B", est.t, est.bias_B)
    log.extend("est.corrected", est.t, est.corrected.astype(float))
    log.extend("meas.uv", est.frame_t, est.uv.reshape(len(est.frame_t), -1))
    log.extend("meas.valid", est.frame_t, est.valid.astype(float))
    seconds = np.array([dataset.seconds(int(n)) for n in dataset.imu.ns])
    log.extend("meas.gyro_B", seconds, dataset.imu.values)
    if dataset.altimeter is not None and len(dataset.altimeter):
        log.extend("meas.altitude", np.array([dataset.seconds(int(n)) for n in dataset.altimeter.ns]),
                   dataset.altimeter.values[:, 0])
    if dataset.truth is not None and len(dataset.truth):
        t_truth = np.array([dataset.seconds(int(n)) for n in dataset.truth.ns])
        log.extend("truth.p_W", t_truth, dataset.truth.values[:, 0:3])
        log.extend("truth.R_WB", t_truth, np.array([rotation_from_quat(q).reshape(-1)
                                                    for q in dataset.truth.values[:, 3:7]]))
    scenario = yaml.safe_dump(dataset.scenario, sort_keys=False) if dataset.scenario is not None else ""
    return RunContent(log, scenario, metrics, dataset.camera.profile, dataset.board, None)
