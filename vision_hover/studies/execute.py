"""The one seam between the study machinery and the simulator: run one scenario, get scalars.

A run is ``score(config, simulate(config))`` of its kind (:mod:`vision_hover.episode.base`): no
files, no plots (a scenario given as a mapping is written to a temporary file for the loader).
Everything else in :mod:`vision_hover.studies` depends only on :func:`execute_run`'s inputs and
outputs.
"""

from __future__ import annotations

import io
import tempfile
import time
import traceback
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
    return _output(prepared, simulate_checked(prepared.kind, prepared.config), keep_log, evaluate)


def _output(prepared: Any, simulation: Any, keep_log: bool, evaluate: Mapping[str, Any] | None) -> RunOutput:
    """The run's output from its checked simulation: the kind's metrics, the log's bytes, the evaluations."""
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


@dataclass
class Outcome:
    """One run of :func:`execute_batch`: its output or what it raised (with the traceback), its wall time."""

    output: RunOutput | None
    error: BaseException | None
    traceback: str
    wall_s: float


def execute_batch(requests: Sequence[Mapping[str, Any]]) -> list[Outcome]:
    """Several runs (each ``{"scenario", "overrides", "seed", "keep_log"}`` [+ ``"evaluate"``]), each with the
    output :func:`execute_run` gives it alone: the runs of a kind that flies in lockstep
    (:func:`vision_hover.episode.truth_fed_batch.simulate_batch`) are simulated together, the rest one by one. A
    run that raises fails alone; where the lockstep simulation itself raises, its runs are run again one by
    one (so each reports what it raises alone). A run's wall time: its own preparation and scoring and its
    share (1/N) of the lockstep simulation."""
    from vision_hover.episode.base import check_finite, simulate_checked
    from vision_hover.episode.truth_fed_batch import batchable, simulate_batch

    outcomes: list[Outcome | None] = [None] * len(requests)
    prepared: dict[int, Any] = {}
    own: dict[int, float] = {}
    for k, r in enumerate(requests):
        t0 = time.perf_counter()
        try:
            prepared[k] = _prepare(r["scenario"], r["overrides"], r["seed"])
            own[k] = time.perf_counter() - t0
        except Exception as exc:
            outcomes[k] = Outcome(None, exc, traceback.format_exc(), time.perf_counter() - t0)
    groups: dict[int, list[int]] = {}
    for k, p in prepared.items():
        groups.setdefault(id(p.kind) if batchable(p.kind) else -1 - k, []).append(k)
    for members in groups.values():
        kind = prepared[members[0]].kind
        simulations, share = None, 0.0
        if len(members) > 1:
            t0 = time.perf_counter()
            try:
                simulations = simulate_batch(kind, [prepared[k].config for k in members])
                share = (time.perf_counter() - t0) / len(members)
            except Exception:
                simulations = None  # each run alone: its row says what it raises alone
        for j, k in enumerate(members):
            r, p = requests[k], prepared[k]
            t0 = time.perf_counter()
            try:
                simulation = simulate_checked(kind, p.config) if simulations is None else check_finite(simulations[j])
                output, error, trace = _output(p, simulation, r["keep_log"], r.get("evaluate")), None, ""
            except Exception as exc:
                output, error, trace = None, exc, traceback.format_exc()
            outcomes[k] = Outcome(output, error, trace, time.perf_counter() - t0 + own[k] + share)
    return [o for o in outcomes if o is not None]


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
    from vision_hover.episode.truth_fed_batch import batchable, simulate_batch

    if batchable(prepared.kind):  # and the lockstep batch's compiled parts (two episodes of the same)
        simulate_batch(prepared.kind, [config, config])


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
