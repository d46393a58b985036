"""What every episode kind shares: the scenario header, the limits of its clock, the stages.

A kind is three pure stages (docs/architecture.md, "A run in three stages"):

- ``simulate(config, progress=False) -> Simulation``: the closed loop; no files, no plots, no
  prints; the :class:`Simulation` (log, timing, kind-specific results) is what scoring needs;
- ``score(config, simulation) -> dict``: the metrics, from the log and those results only;
- ``report(config, simulation, metrics, out_dir) -> Report``: plots into ``out_dir`` (None: none)
  and the terminal summary.

:func:`run_stages` chains them for the runner, which alone writes ``metrics.json``, ``log.npz`` and
``scenario.yaml``.

Clock limits (checked for every kind that declares its clock, :meth:`ScenarioBase.clock_rates`):

- the physics rate is at most :data:`MAX_PHYSICS_HZ`;
- every event rate (sensors, controllers) is at most the physics rate: events happen on physics
  steps (docs/conventions.md), so a faster rate would silently run at the physics rate while the
  code that consumes it (a controller's integrator, a rate filter) assumed the rate it was given;
- ``duration`` x physics rate is at most :data:`MAX_PHYSICS_STEPS` steps; a kind without a fixed
  physics clock whose loop ticks every ``dt`` seconds (hybrid-slope) gets the same budget for
  ``duration`` / ``dt``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import Field, model_validator

from vision_hover.config import ConfigModel
from vision_hover.errors import ScenarioError
from vision_hover.signal_log import SignalLog

MAX_PHYSICS_HZ = 10_000.0
"""Upper bound of a physics rate [Hz]: ten times the fastest plant of the built-in scenarios (the
tracking kinds' 1 kHz) and 40 times PyBullet's 240 Hz design rate; every sensor and controller of
the scenarios runs at 250 Hz or less, so a finer step resolves nothing more, while each step
costs about 1 ms of wall time here (a 40 s episode at 10 kHz already takes ~7 min)."""

MAX_PHYSICS_STEPS = 1_000_000
"""Upper bound of ``duration`` x physics rate: each physics step costs ~1 ms and ~2 kB of
in-memory signal log here (measured on the double-integrator and tracking kinds), so the longest
run allowed takes ~20 min and ~2 GB; the built-in scenarios use at most 30 000 steps."""


TIMING_METRICS = frozenset({
    "real_time_factor", "wall_s", "setup_s", "render_ms_per_frame", "perception_ms_per_frame",
    "render_share_of_wall", "planning_time_s", "solve_time_s", "frames_per_s", "warm_up_s",
})
"""Metric names (the last dotted part) that time the machine, not the method: equal runs differ in
them; snapshots, study tables and comparisons leave them out."""


class ScenarioBase(ConfigModel):
    """Keys every scenario has."""

    kind: str
    description: str = ""
    seed: int = Field(0, ge=0, description="root of every random draw of the episode")
    duration: float = Field(..., gt=0, description="simulated time, s")

    def clock_rates(self) -> tuple[tuple[str, float], list[tuple[str, float]]] | None:
        """``((physics key, Hz), [(event key, Hz), ...])`` of a fixed-step kind, keys dotted as in
        the scenario; None for a kind without a fixed physics clock (hybrid-slope)."""
        return None

    @model_validator(mode="after")
    def _clock_limits(self) -> ScenarioBase:
        rates = self.clock_rates()
        if rates is None:
            return self._tick_limit()
        (physics_key, physics_hz), events = rates
        if physics_hz > MAX_PHYSICS_HZ:
            raise ScenarioError(
                f"scenario key '{physics_key}' = {physics_hz:g} Hz is not allowed: at most {MAX_PHYSICS_HZ:g} Hz "
                "(ten times the fastest plant of the built-in scenarios; a finer step resolves nothing more "
                "and costs ~1 ms per step)"
            )
        for key, hz in events:
            if hz > physics_hz:
                raise ScenarioError(
                    f"scenario key '{key}' = {hz:g} Hz is not allowed: at most {physics_key} = {physics_hz:g} Hz "
                    "(events happen on physics steps, so a faster rate would silently run at the physics rate); "
                    f"lower it or raise {physics_key}"
                )
        steps = self.duration * physics_hz
        if steps > MAX_PHYSICS_STEPS:
            raise ScenarioError(
                f"scenario key 'duration' = {self.duration:g} s is not allowed at {physics_key} = {physics_hz:g} Hz: "
                f"{steps:.3g} physics steps, at most {MAX_PHYSICS_STEPS:,} (~20 min and ~2 GB of log); "
                f"at this rate duration <= {MAX_PHYSICS_STEPS / physics_hz:g} s"
            )
        return self

    def _tick_limit(self) -> ScenarioBase:
        """A kind whose loop ticks every ``dt`` seconds (hybrid-slope's supervisor) gets the same
        step budget: ``duration`` / ``dt`` at most :data:`MAX_PHYSICS_STEPS`."""
        dt = getattr(self, "dt", None)
        if isinstance(dt, float) and dt > 0 and self.duration / dt > MAX_PHYSICS_STEPS:
            raise ScenarioError(
                f"scenario key 'dt' = {dt:g} s is not allowed with duration = {self.duration:g} s: "
                f"{self.duration / dt:.3g} steps, at most {MAX_PHYSICS_STEPS:,}; dt >= "
                f"{self.duration / MAX_PHYSICS_STEPS:g} s"
            )
        return self


@dataclass
class EpisodeResult:
    """What an episode returns: numbers, the signal log, and lines for the terminal."""

    metrics: dict[str, Any]
    log: SignalLog
    summary: list[str] = field(default_factory=list)
    figures: list[Path] = field(default_factory=list)


@dataclass
class Simulation:
    """What a kind's ``simulate`` returns: the signal log, the timing figures of the loop (machine
    dependent: real-time factor, wall seconds, per-stage costs) and ``results``, the kind-specific
    outcomes its ``score`` reads besides the log (an end reason, a plan's solver status)."""

    log: SignalLog
    timing: dict[str, Any] = field(default_factory=dict)
    results: dict[str, Any] = field(default_factory=dict)


@dataclass
class Report:
    """What a kind's ``report`` returns: lines for the terminal and the figures it wrote."""

    summary: list[str] = field(default_factory=list)
    figures: list[Path] = field(default_factory=list)


class DivergedError(ArithmeticError):
    """The simulated true state stopped being finite: nothing to score."""

    def __init__(self, signal: str, t: float) -> None:
        super().__init__(f"{signal} is not finite from t = {t:g} s on")
        self.signal, self.t = signal, t


STATE_SIGNALS = ("truth.p_W", "truth.v_W", "truth.R_WB", "truth.omega_B", "truth.q")
"""The logged true state of every kind (hybrid-slope: ``truth.q``)."""


def first_non_finite_state(log: Any) -> tuple[str, float] | None:
    """(signal, t) of the earliest non-finite sample of the true state in ``log``, or None."""
    first: tuple[str, float] | None = None
    for name in STATE_SIGNALS:
        if name not in log:
            continue
        t, values = log.get(name)
        bad = ~np.isfinite(np.asarray(values, dtype=float).reshape(len(t), -1)).all(axis=1)
        if bad.any() and (first is None or t[bad][0] < first[1]):
            first = (name, float(t[bad][0]))
    return first


def simulate_checked(kind: Any, config: Any, progress: bool = False, **options: Any) -> Simulation:
    """``kind.simulate``; raises :class:`DivergedError` when the true state stopped being finite
    (nothing to score then)."""
    simulation: Simulation = kind.simulate(config, progress=progress, **options)
    diverged = first_non_finite_state(simulation.log)
    if diverged is not None:
        raise DivergedError(*diverged)
    return simulation


def run_stages(kind: Any, config: Any, out_dir: Path | None, progress: bool = True,
               **options: Any) -> EpisodeResult:
    """:func:`simulate_checked`, ``score``, ``report`` of ``kind`` in a row (``options`` go to
    ``simulate``)."""
    simulation = simulate_checked(kind, config, progress, **options)
    metrics = kind.score(config, simulation)
    report = kind.report(config, simulation, metrics, out_dir)
    return EpisodeResult(metrics, simulation.log, report.summary, report.figures)
