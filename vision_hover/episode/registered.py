"""The episode of every registered truth-fed controller (:mod:`vision_hover.control.registry`).

A scenario of kind ``<name>`` (a registry entry) has the truth-fed sections
(:class:`~vision_hover.episode.truth_fed.TruthFedScenario`: plant, mocap, actuators, disturbance,
drag, log), the controller's own ``controller`` section (the entry's schema) and ``metrics``.
``simulate`` builds the controller from its section and the vehicle and runs the truth-fed loop;
``score`` measures how well it holds its set point ``controller.target_p_W``:

- ``position_error_final_m``, ``position_error_rms_m``, ``position_error_max_m`` (|p - p*| over the
  steady-state window ``[metrics.steady_state_start_s, duration]``), ``position_error_rms_axis_m``
  (per W axis over the window), ``convergence_time_s`` (below ``metrics.converged_position_m`` for
  good), ``tilt_final_deg`` (angle between z_B and z_W at the end);
- ``controller``, ``plant_engine``, ``real_time_factor``.
"""

from __future__ import annotations

import functools
from pathlib import Path
from typing import Any

import numpy as np

from vision_hover.control.registry import get_factory
from vision_hover.episode import truth_fed_metrics as tm
from vision_hover.episode import truth_fed_plots as tp
from vision_hover.episode.base import EpisodeResult, Report, Simulation, run_stages
from vision_hover.episode.truth_fed import run_truth_fed
from vision_hover.messages import RigidBodyState
from vision_hover.scenarios.registered import registered_schema, vehicle


@functools.cache
def registered_kind(name: str) -> type:
    """The episode kind of registry entry ``name``: ``Config`` and the three stages."""
    factory = get_factory(name)
    config_model = registered_schema(name)

    class Kind:
        Config = config_model

        @staticmethod
        def simulate(config: Any, progress: bool = False, initial: RigidBodyState | None = None) -> Simulation:
            controller = factory.build(config.controller, vehicle(config))
            result = run_truth_fed(config, controller, progress=progress, initial=initial)
            return Simulation(result.log, {"real_time_factor": result.real_time_factor})

        @staticmethod
        def score(config: Any, simulation: Simulation) -> dict[str, Any]:
            return set_point_metrics(name, config, simulation)

        @staticmethod
        def report(config: Any, simulation: Simulation, metrics: dict[str, Any], out_dir: Path | None) -> Report:
            return set_point_report(name, config, simulation, metrics, out_dir)

        @staticmethod
        def run(config: Any, out_dir: Path | None, progress: bool = True,
                initial: RigidBodyState | None = None, **_: Any) -> EpisodeResult:
            return run_stages(Kind, config, out_dir, progress, initial=initial)

    Kind.__name__ = Kind.__qualname__ = f"{factory.__name__}Episode"
    return Kind


def set_point_metrics(name: str, config: Any, simulation: Simulation) -> dict[str, Any]:
    """metrics.json of a registered kind (module docstring)."""
    log, m = simulation.log, config.metrics
    t, p = log.get("truth.p_W")
    _, R = log.get("truth.R_WB")
    err = p - np.array(config.controller.target_p_W, dtype=float)
    window = tm.steady_state_window(config.duration, m.steady_state_start_s)
    inside = tm.window_mask(t, window)
    conv = tm.convergence_time_s(t, err, m.converged_position_m)
    return {
        "controller": name,
        "position_error_final_m": float(np.linalg.norm(err[-1])),
        "position_error_rms_m": tm.position_error_rms_m(t, err, window),
        "position_error_max_m": tm.position_error_max_m(t, err, window),
        "position_error_rms_axis_m": np.sqrt(np.mean(err[inside] ** 2, axis=0)).tolist(),
        "steady_state_window_s": list(window),
        "convergence_time_s": conv if np.isfinite(conv) else None,
        "convergence_threshold_m": m.converged_position_m,
        "tilt_final_deg": float(np.degrees(np.arccos(np.clip(R[-1][2, 2], -1.0, 1.0)))),
        "real_time_factor": simulation.timing["real_time_factor"],
        "plant_engine": config.plant.engine,
    }


def set_point_report(name: str, config: Any, simulation: Simulation, metrics: dict[str, Any],
                     out_dir: Path | None) -> Report:
    """The position error and the trajectory into ``out_dir`` (None: none); the summary lines."""
    figures: list[Path] = []
    if out_dir is not None:
        t, p = simulation.log.get("truth.p_W")
        target = np.array(config.controller.target_p_W, dtype=float)
        figures = [
            tp.plot_errors(out_dir / "position_error.png", t, {"p - p*": p - target}, "m", f"Position error ({name})"),
            tp.plot_trajectory_3d(out_dir / "trajectory.png", p, target, "Trajectory", ("vehicle", "target")),
        ]
    window = metrics["steady_state_window_s"]
    conv = metrics["convergence_time_s"]
    summary = [
        f"{name}: steady state ({window[0]:g}-{window[1]:g} s) RMS {100 * metrics['position_error_rms_m']:.2f} cm, "
        f"max {100 * metrics['position_error_max_m']:.2f} cm; final {100 * metrics['position_error_final_m']:.2f} cm",
        "converged " + (f"at {conv:.2f} s" if conv is not None else "never")
        + f"; real-time factor {metrics['real_time_factor']:.1f}",
    ]
    return Report(summary, figures)
