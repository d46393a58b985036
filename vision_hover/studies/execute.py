"""The one seam between the study machinery and the simulator: run one scenario, get scalars.

A run is ``score(config, simulate(config))`` of its kind (:mod:`vision_hover.episode.base`): no
files, no plots (a scenario given as a mapping is written to a temporary file for the loader).
Everything else in :mod:`vision_hover.studies` depends only on :func:`execute_run`'s inputs and
outputs.
"""

from __future__ import annotations

import io
import tempfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from vision_hover.episode.base import TIMING_METRICS

Scalar = bool | int | float | str | None



@dataclass(frozen=True)
class RunOutput:
    """A finished run: its scalar metrics, and its ``log.npz`` bytes when asked for."""

    metrics: dict[str, Scalar]
    log_npz: bytes | None = None


def flatten_metrics(value: Any, prefix: str = "") -> dict[str, Scalar]:
    """Nested metrics as scalars: mapping keys and list positions joined with '.'; a list of strings
    (a mode sequence) becomes one comma-separated string; numpy scalars become Python numbers."""
    import numpy as np

    if isinstance(value, np.ndarray):
        value = value.tolist()
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, Mapping):
        out: dict[str, Scalar] = {}
        for k, v in value.items():
            out.update(flatten_metrics(v, f"{prefix}{k}."))
        return out
    if isinstance(value, list | tuple):
        if value and all(isinstance(v, str) for v in value):
            return {prefix[:-1]: ",".join(value)}
        out = {}
        for i, v in enumerate(value):
            out.update(flatten_metrics(v, f"{prefix}{i}."))
        return out
    if value is None or isinstance(value, bool | int | float | str):
        return {prefix[:-1]: value}
    return {prefix[:-1]: str(value)}


def execute_run(scenario: str | Mapping[str, Any], overrides: Sequence[str], seed: int,
                keep_log: bool = False, evaluate: Mapping[str, Any] | None = None) -> RunOutput:
    """Run ``scenario`` (a built-in name, a YAML file, or a scenario mapping) with ``--set`` texts
    ``overrides`` and ``seed``; raises what the run raises. ``evaluate``: a study's evaluations over
    the run's log (:mod:`.evaluators`), their metrics added under each evaluation's name."""
    from vision_hover.episode.base import simulate_checked

    prepared = _prepare(scenario, overrides, seed)
    simulation = simulate_checked(prepared.kind, prepared.config)
    metrics, log = prepared.kind.score(prepared.config, simulation), simulation.log
    log_npz = None
    if keep_log:
        buffer = io.BytesIO()
        log.save(buffer)
        log_npz = buffer.getvalue()
    if evaluate:
        from vision_hover.studies.evaluators import run_evaluations

        metrics = {**metrics, **run_evaluations(evaluate, log, prepared.config)}
    return RunOutput(flatten_metrics(metrics), log_npz)


WARM_UP_S = 0.2
"""Simulated seconds of :func:`warm_run`: a few control periods, frames and gyro samples of any kind."""


def warm_run(scenario: str | Mapping[str, Any], overrides: Sequence[str], seed: int) -> None:
    """Simulate the first :data:`WARM_UP_S` of a run and drop it, so that what a kind compiles or loads on
    first use in a process (its CasADi laws, compiled on a machine whose cache is empty; numba kernels;
    PyBullet) is done before the run's timeout starts (:mod:`.child`). The run itself then repeats from
    t = 0 in a fresh simulation: nothing of the warm-up reaches its result. Raises what preparing or
    simulating raises (the caller ignores it: the run reports its own errors)."""
    from vision_hover.episode.base import simulate_checked

    prepared = _prepare(scenario, overrides, seed)
    config = prepared.config
    duration = getattr(config, "duration", None)
    if isinstance(duration, int | float) and duration > WARM_UP_S:
        config = config.model_copy(update={"duration": WARM_UP_S})
    simulate_checked(prepared.kind, config)


def _prepare(scenario: str | Mapping[str, Any], overrides: Sequence[str], seed: int) -> Any:
    """The prepared run (:func:`vision_hover.runner.prepare_scenario`); a scenario mapping goes through a
    temporary file, the loader's one input."""
    from vision_hover.runner import prepare_scenario

    if isinstance(scenario, Mapping):
        with tempfile.TemporaryDirectory(prefix="vision-hover-run-") as tmp:
            source = Path(tmp) / "scenario.yaml"
            source.write_text(yaml.safe_dump(dict(scenario), sort_keys=False), encoding="utf-8")
            return prepare_scenario(str(source), list(overrides), seed)
    return prepare_scenario(scenario, list(overrides), seed)


def run_scenario(scenario: str | Mapping[str, Any], overrides: Sequence[str], seed: int) -> dict[str, Scalar]:
    """The scalar metrics of one run (see :func:`execute_run`)."""
    return execute_run(scenario, overrides, seed).metrics


def is_timing(metric: str) -> bool:
    """Whether a flattened metric name times the machine."""
    return metric.rsplit(".", 1)[-1] in TIMING_METRICS
