"""``vision-hover record``: run a vision episode and write it as a dataset (datasets/README.md).

SIGTERM is turned into an interrupt for the duration of the recording, so ``kill`` (like Ctrl-C)
leaves a dataset whose files are closed and synced; even SIGKILL leaves one that reads back whole
up to its last listed frame (:mod:`vision_hover.datasets.writer`). A recording that fails or is
interrupted before it recorded anything leaves no folder behind
(:func:`vision_hover.outputs.removed_on_failure`); an interrupted one that has data keeps it. A
failure of the episode (one EpisodeError line) leaves no folder.
"""

from __future__ import annotations

import signal
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, cast

from vision_hover.datasets import layout
from vision_hover.datasets.writer import DatasetRecorder
from vision_hover.errors import ScenarioError
from vision_hover.outputs import ensure_empty_out_dir, keep_out_dir, removed_on_failure, write_resolved_scenario
from vision_hover.runner import PreparedScenario, episode_failures_as_errors

if TYPE_CHECKING:
    from vision_hover.scenarios.vision import VisionScenario


@dataclass(frozen=True)
class RecordResult:
    """Where the dataset went and what it holds."""

    root: Path
    frames: int
    duration_s: float
    timing: dict


def _raise_interrupt(signum, frame) -> None:
    raise KeyboardInterrupt(f"signal {signum}")


def record(prepared: PreparedScenario, out_dir: Path, progress: bool = True, png_compression: int = 3) -> RecordResult:
    """Record ``prepared`` (a vision scenario) into ``out_dir`` (must be empty or absent)."""
    from vision_hover.episode.vision import run_vision_episode

    if prepared.config.kind != "vision":
        raise ScenarioError(f"record needs a vision scenario (kind: vision), '{prepared.name}' is kind "
                            f"'{prepared.config.kind}'")
    config = cast("VisionScenario", prepared.config)
    with removed_on_failure():
        ensure_empty_out_dir(out_dir)
        write_resolved_scenario(out_dir / layout.SCENARIO_YAML, config)
        recorder = DatasetRecorder(out_dir, config, png_compression)
        previous = signal.getsignal(signal.SIGTERM)
        try:
            signal.signal(signal.SIGTERM, _raise_interrupt)
        except ValueError:  # not the main thread: leave SIGTERM alone
            previous = None
        try:
            with episode_failures_as_errors(prepared) as caught:
                _, timing = run_vision_episode(config, progress, sinks=[recorder])
        except KeyboardInterrupt:
            recorder.close()
            if recorder.recorded_anything:
                keep_out_dir(out_dir)  # an interrupted recording reads back whole up to its last frame
            raise
        finally:
            recorder.close()
            if previous is not None:
                signal.signal(signal.SIGTERM, previous)
        for w in caught:
            warnings.showwarning(w.message, w.category, w.filename, w.lineno)
    return RecordResult(out_dir, recorder.frames, config.duration, timing)
