"""vision_hover from Python: load a scenario, simulate, score, report; process a dataset.

    from vision_hover import api

    scenario = api.load_scenario("hover", ["camera.renderer=analytic", "duration=10"], seed=3)
    simulation = api.simulate(scenario)          # the closed loop: log + timing, no files
    metrics = api.score(scenario, simulation)    # the numbers of metrics.json
    api.report(scenario, simulation, metrics, "out/")   # plots and summary lines (optional)
    t, R_hat = simulation.log.get("est.R_WB")    # any declared signal (docs/log_format.md)

The same stages the CLI runs (``vision-hover run`` = load, simulate, score, report and the files
of docs/outputs.md). A bad scenario key or value raises :class:`vision_hover.errors.ScenarioError`
with the one line the CLI prints. ``examples/`` has scripts built on this module.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from vision_hover.episode.base import Report, Simulation, simulate_checked
from vision_hover.runner import PreparedScenario, prepare_scenario

__all__ = ["PreparedScenario", "Report", "Simulation", "load_scenario", "process", "report", "score",
           "simulate"]


def load_scenario(name_or_path: str | Path, overrides: Sequence[str] = (), seed: int | None = None) -> PreparedScenario:
    """A built-in scenario (``vision-hover scenarios``) or a YAML file, with ``--set``-style
    overrides (``"camera.profile=ci"``, ``"initial.p_W=[1, 2, 6]"``) and a seed (None: the
    scenario's own)."""
    return prepare_scenario(str(name_or_path), list(overrides), seed)


def simulate(scenario: PreparedScenario, progress: bool = False) -> Simulation:
    """Run the closed loop; raises :class:`~vision_hover.episode.base.DivergedError` when the true
    state stops being finite."""
    return simulate_checked(scenario.kind, scenario.config, progress)


def score(scenario: PreparedScenario, simulation: Simulation) -> dict[str, Any]:
    """The metrics of a simulation (docs/outputs.md), the same numbers as ``metrics.json``."""
    metrics: dict[str, Any] = scenario.kind.score(scenario.config, simulation)
    return metrics


def report(scenario: PreparedScenario, simulation: Simulation, metrics: dict[str, Any],
           out_dir: str | Path | None = None) -> Report:
    """Summary lines, and the kind's plots into ``out_dir`` when given (created if absent)."""
    folder = None if out_dir is None else Path(out_dir)
    if folder is not None:
        folder.mkdir(parents=True, exist_ok=True)
    result: Report = scenario.kind.report(scenario.config, simulation, metrics, folder)
    return result


def process(dataset_dir: str | Path, out_dir: str | Path, skip_bad: bool = False) -> dict[str, Any]:
    """``vision-hover process``: replay a recorded dataset through the onboard pipeline into
    ``out_dir`` (empty or absent; estimates, TUM files, ``process.json``, and the evaluation when
    the dataset has ground truth); returns the summary of ``process.json``."""
    from vision_hover.datasets.process import process_dataset

    result = process_dataset(Path(dataset_dir), Path(out_dir), skip_bad=skip_bad, progress=False)
    return result.summary
