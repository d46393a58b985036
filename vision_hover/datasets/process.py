"""``vision-hover process``: the estimates of a dataset, offline, and their evaluation when the
dataset has ground truth.

Writes into the output folder: the estimates format (:mod:`vision_hover.datasets.estimates`),
``process.json`` (counts, throughput, skipped items, notes) and, with ground truth, what
``vision-hover evaluate`` writes (metrics.json, plots, report.md).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from vision_hover.datasets import layout
from vision_hover.datasets.reader import read_dataset
from vision_hover.datasets.replay import replay
from vision_hover.outputs import ensure_empty_out_dir, write_metrics

NO_TRUTH_NOTE = (f"no ground truth ({layout.TRUTH_CSV}): the estimates were written but cannot be scored "
                 "(no metrics.json, plots or report)")


@dataclass
class ProcessResult:
    """What process did: its summary (``process.json``) and, with truth, the evaluation metrics."""

    out_dir: Path
    summary: dict[str, Any]
    metrics: dict[str, Any] | None = None
    lines: list[str] = field(default_factory=list)


def process_dataset(dataset_dir: Path, out_dir: Path, skip_bad: bool = False, progress: bool = True,
                    parallel: bool = True, evaluate: bool = True, exports: tuple[str, ...] = ()) -> ProcessResult:
    """Read ``dataset_dir``, replay it into ``out_dir`` (empty or absent) and evaluate with truth;
    ``exports``: also write the outputs as these formats (``process.mcap``, ``process_ros2/``,
    ``process.rrd``: :func:`~vision_hover.datasets.run_export.process_content`)."""
    dataset = read_dataset(dataset_dir, skip_bad=skip_bad)
    return _process(dataset, out_dir, progress, parallel, evaluate, exports=exports)


def process_bag(bag: Path, out_dir: Path, topics: Any = None, calibration: Path | None = None,
                landmarks: Path | None = None, skip_bad: bool = False, progress: bool = True,
                evaluate: bool = True, exports: tuple[str, ...] = ()) -> ProcessResult:
    """``vision-hover process BAG``: as :func:`process_dataset`, for a ROS 1/ROS 2 bag or an MCAP
    file (:func:`~vision_hover.datasets.bag_read.read_bag`); ``process.json`` also keeps the
    topics and files it was read with (``bag``), so ``evaluate`` can read it again."""
    from dataclasses import asdict

    from vision_hover.datasets.bag_read import BagTopics, read_bag

    topics = topics or BagTopics()
    dataset, images = read_bag(bag, topics, calibration, landmarks, skip_bad=skip_bad)
    bag_info = {"topics": asdict(topics),
                "calibration": None if calibration is None else str(Path(calibration).resolve()),
                "landmarks": None if landmarks is None else str(Path(landmarks).resolve())}
    return _process(dataset, out_dir, progress, False, evaluate, images, bag_info, exports)


PROCESS_EXPORT_NAMES = {"mcap": "process.mcap", "ros2": "process_ros2", "ros1": "process.bag", "rerun": "process.rrd"}


def _process(dataset: Any, out_dir: Path, progress: bool, parallel: bool, evaluate: bool, images: Any = None,
             bag_info: dict[str, Any] | None = None, exports: tuple[str, ...] = ()) -> ProcessResult:
    ensure_empty_out_dir(out_dir)
    s = replay(dataset, out_dir, progress=progress, parallel=parallel, images=images)
    issues = dataset.issues
    summary: dict[str, Any] = {
        "dataset": str(Path(dataset.root).resolve()),
        "camera_mount": "fixed at T_BS (no gimbal0)" if dataset.fixed_camera else "pan-tilt (gimbal0 angles)",
        "estimator_settings": "scenario.yaml" if dataset.scenario is not None else "defaults (no scenario.yaml)",
        "frames": s.frames,
        "frames_without_full_set": s.frames_without_full_set,
        "gyro_samples": s.gyro_samples,
        "altimeter_samples": s.altimeter_samples,
        "wall_s": s.wall_s,
        "setup_s": s.setup_s,
        "frames_per_s": s.frames / s.wall_s if s.wall_s > 0 else None,
        "skipped": list(issues.skipped),
        "notes": list(issues.notes),
        "scored": dataset.truth is not None and len(dataset.truth) > 0,
    }
    if bag_info is not None:
        summary["bag"] = bag_info
    lines = [f"processed {s.frames} frames ({s.frames_without_full_set} without the full landmark set), "
             f"{s.gyro_samples} gyro samples in {s.wall_s:.2f} s "
             f"({summary['frames_per_s'] or 0:.0f} frames/s, after {s.setup_s:.2f} s of set-up); "
             f"camera {summary['camera_mount']}"]
    lines += [f"skipped: {m}" for m in issues.skipped]
    lines += [f"note: {m}" for m in issues.notes]
    result = ProcessResult(out_dir, summary)
    if not summary["scored"]:
        note = NO_TRUTH_NOTE if bag_info is None else NO_TRUTH_NOTE.replace(
            layout.TRUTH_CSV, f"topic {bag_info['topics']['truth']}")
        summary["note"] = note
        lines.append(note)
    write_metrics(out_dir / "process.json", summary)
    if summary["scored"] and evaluate:
        from vision_hover.evaluation.evaluate import evaluate_folder

        ev = evaluate_folder(out_dir, out_dir)
        result.metrics = ev.metrics
        lines += ev.lines
    if exports:
        from vision_hover.datasets.run_export import export, process_content

        content = process_content(out_dir, dataset, result.metrics)
        for fmt in exports:
            lines.append(f"{fmt}: {export(content, fmt, out_dir / PROCESS_EXPORT_NAMES[fmt])}")
    result.lines = lines
    return result
