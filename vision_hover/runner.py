"""Run a scenario: load, validate, execute its episode kind, write the outputs.

Outputs in the run folder (docs/outputs.md): ``metrics.json``, ``log.npz``,
``scenario.yaml`` (the fully resolved scenario, enough to reproduce the run) and
the kind's plots (``*.png``).

Output folders and atomic writes: :mod:`vision_hover.outputs` (:func:`run_prepared` runs inside
its :func:`~vision_hover.outputs.removed_on_failure`).
"""

from __future__ import annotations

import contextlib
import os
import sys
import threading
import warnings
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

import numpy as np

from vision_hover.episode.base import DivergedError, EpisodeResult
from vision_hover.errors import EpisodeError, ScenarioError
from vision_hover.kinds import get_kind
from vision_hover.outputs import ensure_empty_out_dir, removed_on_failure, write_metrics, write_resolved_scenario
from vision_hover.scenarios.base import ScenarioBase
from vision_hover.scenarios.loader import load_scenario

if TYPE_CHECKING:
    from vision_hover.scenarios.vision import VisionScenario


@contextlib.contextmanager
def _native_stderr_silenced() -> Iterator[None]:
    """File descriptor 2 goes to /dev/null inside (what C extensions print while they load), so
    that a refusal is the one line the CLI prints. Python exceptions are unaffected. The
    descriptor is the process's: only the main thread silences it, and only before PyBullet
    (whose banner this is) has been loaded."""
    if "pybullet" in sys.modules or threading.current_thread() is not threading.main_thread():
        yield
        return
    sys.stderr.flush()
    try:
        saved = os.dup(2)
    except OSError:
        yield
        return
    try:
        with open(os.devnull, "wb") as devnull:
            os.dup2(devnull.fileno(), 2)
        yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)


@dataclass(frozen=True)
class PreparedScenario:
    """A validated scenario and the kind that runs it."""

    name: str
    kind: Any
    config: ScenarioBase
    overrides: tuple[str, ...] = ()


def prepare_scenario(name_or_path: str, overrides: list[str] | tuple[str, ...] = (),
                     seed: int | None = None) -> PreparedScenario:
    """Load ``name_or_path``, apply ``--set`` overrides and ``--seed``, validate
    (:func:`vision_hover.scenarios.loader.load_scenario`); with the kind that runs it."""
    loaded = load_scenario(name_or_path, overrides, seed)
    with _native_stderr_silenced():  # PyBullet prints a build-time banner on import
        kind = get_kind(loaded.config.kind)
    return PreparedScenario(loaded.name, kind, loaded.config, loaded.overrides)


def check_run_options(prepared: PreparedScenario, video: bool = False, exports: tuple[str, ...] = ()
                      ) -> dict[str, Any]:
    """The kind's run options, refused with one line where the scenario cannot honour them;
    ``exports``: formats of :data:`~vision_hover.datasets.run_export.EXPORT_FORMATS` to write
    into the run folder at the end (any kind; images only from a vision run that renders them)."""
    options: dict[str, Any] = {"exports": tuple(exports)} if exports else {}
    if not video:
        return options
    config = prepared.config
    if config.kind != "vision":
        raise ScenarioError(f"--video needs a vision scenario (kind: vision); '{prepared.name}' is kind "
                            f"'{config.kind}', which has no camera")
    if cast("VisionScenario", config).camera.renderer == "analytic":
        raise ScenarioError("--video needs images: camera.renderer = 'analytic' renders none "
                            "(choose tiny, egl, roi or opencv)")
    return {**options, "video": True}


NUMERICAL_FAILURES = (ArithmeticError, np.linalg.LinAlgError, ValueError)
"""What an episode raises when the scenario's values take its numbers outside the model's domain:
overflow, a singular or non-finite matrix, a law's precondition (e.g. (6.21) needs z > 0), a math
domain error or a NaN where an integer is needed. The CLI reports it as one line (EpisodeError)."""

def _values_hint(prepared: PreparedScenario) -> str:
    where = f"with --set {' --set '.join(prepared.overrides)}" if prepared.overrides else "with its file's values"
    return (f"scenario '{prepared.name}' {where} takes the model outside its domain (a diverging or crashing "
            "vehicle, an overflow); choose values nearer the built-in scenario's")


@contextlib.contextmanager
def episode_failures_as_errors(prepared: PreparedScenario) -> Iterator[list[warnings.WarningMessage]]:
    """Inside, :data:`NUMERICAL_FAILURES` become one EpisodeError line; the warnings raised inside
    are collected in the list yielded (the caller shows them after a run; a failure drops them,
    its one line says what happened)."""
    with warnings.catch_warnings(record=True) as caught:
        try:
            yield caught
        except DivergedError as exc:
            raise EpisodeError(f"the episode diverged: {exc}; {_values_hint(prepared)}") from exc
        except NUMERICAL_FAILURES as exc:
            raise EpisodeError(f"the episode failed: {exc.__class__.__name__}: {' '.join(str(exc).split())}; "
                               f"{_values_hint(prepared)}") from exc


def run_prepared(prepared: PreparedScenario, out_dir: Path, progress: bool = True, **options: Any) -> EpisodeResult:
    """Run a prepared scenario into ``out_dir`` (must be empty or absent); a run that fails or is
    interrupted leaves no folder behind (:func:`removed_on_failure`)."""
    exports = options.pop("exports", ())
    tap = None
    if exports and prepared.config.kind == "vision":
        from vision_hover.datasets.bag_write import SensorTap

        tap = SensorTap(keep_images=cast("VisionScenario", prepared.config).camera.renderer != "analytic")
        options["sinks"] = [tap]
    with removed_on_failure():
        ensure_empty_out_dir(out_dir)
        write_resolved_scenario(out_dir / "scenario.yaml", prepared.config)
        with episode_failures_as_errors(prepared) as caught:
            result: EpisodeResult = prepared.kind.run(prepared.config, out_dir, progress=progress, **options)
        for w in caught:
            warnings.showwarning(w.message, w.category, w.filename, w.lineno)
        metrics = {"scenario": prepared.name, "kind": prepared.config.kind, "seed": prepared.config.seed}
        metrics.update(result.metrics)
        result.metrics = metrics
        result.log.save(out_dir / "log.npz")
        write_metrics(out_dir / "metrics.json", metrics)
        if exports:
            from vision_hover.datasets.bag_write import OUTPUT_NAMES
            from vision_hover.datasets.run_export import export, run_content

            content = run_content(result.log, prepared.config, metrics, tap)
            for fmt in exports:
                export(content, fmt, out_dir / OUTPUT_NAMES[fmt])
    return result
