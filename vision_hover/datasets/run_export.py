"""A run folder's exports: ``run.mcap`` / ``run_ros2/`` / ``run.bag`` (:mod:`bag_write`) and
``run.rrd`` (:mod:`rerun_write`), written at the end of ``vision-hover run --mcap/--ros2/--rerun``
(with the images of a :class:`~vision_hover.datasets.bag_write.SensorTap`) or later by
``vision-hover export RUN --format ...`` from the run's ``log.npz``, ``scenario.yaml`` and
``metrics.json`` (no images then: the log holds none).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import yaml

from vision_hover.datasets.bag_write import BAG_FORMATS, OUTPUT_NAMES, RunContent, SensorTap, write_bag
from vision_hover.errors import DataError
from vision_hover.signal_log import SignalLog

EXPORT_FORMATS = (*BAG_FORMATS, "rerun")


def run_content(log: SignalLog, config: Any, metrics: dict[str, Any] | None, tap: SensorTap | None = None
                ) -> RunContent:
    """What to export of a run: its log, resolved scenario, metrics, and for a vision run the
    camera profile, the landmark board and what ``tap`` kept."""
    scenario_yaml = yaml.safe_dump(config.model_dump(mode="json"), sort_keys=False)
    profile = board = None
    if getattr(config, "kind", None) == "vision":
        from vision_hover.camera.profile import load_profile
        from vision_hover.episode.vision_config import landmark_board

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
