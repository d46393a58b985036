"""What every episode kind shares: the stages and what they return.

A kind is three pure stages (docs/architecture.md, "A run in three stages"):

- ``simulate(config, progress=False) -> Simulation``: the closed loop; no files, no plots, no
  prints; the :class:`Simulation` (log, timing, kind-specific results) is what scoring needs;
- ``score(config, simulation) -> dict``: the metrics, from the log and those results only;
- ``report(config, simulation, metrics, out_dir) -> Report``: plots into ``out_dir`` (None: none)
  and the terminal summary.

:func:`run_stages` chains them for the runner, which alone writes ``metrics.json``, ``log.npz`` and
``scenario.yaml``.

The scenario header and its clock limits: :mod:`vision_hover.scenarios.base`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from vision_hover.signal_log import SignalLog

TIMING_METRICS = frozenset({
    "real_time_factor", "wall_s", "setup_s", "render_ms_per_frame", "perception_ms_per_frame",
    "render_share_of_wall", "planning_time_s", "solve_time_s", "frames_per_s", "warm_up_s",
})
"""Metric names (the last dotted part) that time the machine, not the method: equal runs differ in
them; snapshots, study tables and comparisons leave them out."""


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
    return check_finite(simulation)


def check_finite(simulation: Simulation) -> Simulation:
    """``simulation``; raises :class:`DivergedError` when its true state stopped being finite."""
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
