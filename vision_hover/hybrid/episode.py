"""The ``hybrid-slope`` episode kind: take-off / landing on a slope (Chapter 5)."""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from vision_hover.episode.base import EpisodeResult, Report, Simulation, run_stages
from vision_hover.hybrid import prop22
from vision_hover.hybrid.build import build, landing_spec
from vision_hover.hybrid.config import SlopeConfig
from vision_hover.hybrid.landing import approach
from vision_hover.hybrid.metrics import episode_metrics
from vision_hover.hybrid.model import Mode, gear_A, gear_B
from vision_hover.hybrid.params import Terrain, Vehicle
from vision_hover.hybrid.reference import Maneuver
from vision_hover.hybrid.simulator import HybridSimulator, SimResult
from vision_hover.signal_log import Channel, SignalLog

MODE_INDEX = {m: k for k, m in enumerate(Mode)}
THESIS_LANDING_TIMES_S = [8.0, 11.5, 12.0]  # Section 5.5.3: TLs ~8 s, TL 11.5 s, LL ~12 s


HYBRID_CHANNELS = (
    Channel("truth.q", (6,), "m, rad, m/s, rad/s", "inertial plane", "supervisor",
            "inertial planar state (x, z, theta, x', z', theta') of the centre of mass"),
    Channel("truth.y_native", (6,), "m, rad, m/s, rad/s", "mode", "supervisor",
            "the active mode's native state (Sec. 5.2.1: slope coordinates of gear A on the ground)"),
    Channel("mode", (), "1", "", "supervisor", "hybrid mode index (LL, LLs, TL, TLs, FF in Mode order)"),
    Channel("cmd.F", (2,), "N", "", "supervisor", "motor forces (F1, F2)"),
    Channel("ref.xi", (6,), "m, rad, m/s, rad/s", "slope", "supervisor",
            "the active maneuver's state reference, NaN-padded to 6"),
    Channel("truth.gear_height", (2,), "m", "slope", "supervisor", "height of gears A and B above the slope"),
)
"""What a hybrid-slope episode logs (declared once; docs/log_format.md)."""


def _num(x: float | None) -> str:
    return "n/a" if x is None else f"{x:.2f}"


def signal_log(res: SimResult, setup) -> SignalLog:
    """Every sample of the run: truth, mode, forces, reference (NaN-padded to 6 slots)."""
    log = SignalLog(HYBRID_CHANNELS)
    v, ter = setup.vehicle, setup.terrain
    for t, mode, q, y, info in zip(res.t, res.mode, res.q, res.y, res.info, strict=True):
        log.record("truth.q", t, q)
        log.record("truth.y_native", t, y[:6])
        log.record("mode", t, MODE_INDEX[mode])
        log.record("cmd.F", t, y[6:8])
        ref = np.full(6, np.nan)
        if "ref" in info:
            ref[: len(info["ref"])] = info["ref"]
        log.record("ref.xi", t, ref)
        log.record("truth.gear_height", t, [gear_A(v, ter, *q[:3])[1], gear_B(v, ter, *q[:3])[1]])
    return log


@dataclass(frozen=True)
class SlopeResults:
    """What ``score`` and ``report`` read of a flown episode besides its log, as plain data
    (picklable, like every kind's :class:`~vision_hover.episode.base.Simulation`): the simulator's
    samples, the vehicle, terrain and simulator parameters, the planned maneuvers (arrays; each
    rebuilds its spline when unpickled), the plan failures and the PyBullet cross-check. Not the
    supervisor that flew it: nothing after the flight needs it."""

    res: SimResult
    vehicle: Vehicle
    terrain: Terrain
    simulator: HybridSimulator
    maneuvers: dict[Mode, Maneuver]
    expected: list[str] | None
    plan_failures: dict[str, str]
    pybullet: dict[str, Any] | None = None


def maneuver_metrics(setup) -> dict[str, Any]:
    """Per-maneuver planning figures and the plan's status (``plan_success`` None: no plan)."""
    mvs = {mode.value: {"t_f_s": mv.t_f, "solve_time_s": mv.solve_time_s, "success": mv.success,
                        "solver": mv.solver, "status": mv.status, "nodes": len(mv.t)}
           for mode, mv in setup.maneuvers.items()}
    return {"maneuvers": mvs, "plan_success": (not setup.plan_failures) if mvs else None,
            "plan_failures": dict(setup.plan_failures), "flown": not setup.plan_failures}


class SlopeEpisode:
    """Kind ``hybrid-slope``: config :class:`SlopeConfig` and the three stages (:mod:`vision_hover.episode.base`)."""

    Config = SlopeConfig

    @staticmethod
    def simulate(config: SlopeConfig, progress: bool = False) -> Simulation:
        """Plan the maneuvers (collocation), fly the supervisor on the hybrid simulator and, with
        ``pybullet_check``, the same supervisor in PyBullet. ``results`` hold the simulator's result,
        the plans, model and terrain and the cross-check (:class:`SlopeResults`, under ``"flown"``)."""
        rng = np.random.default_rng(config.seed)
        t0 = time.perf_counter()
        setup = build(config)
        planning_s = time.perf_counter() - t0
        t1 = time.perf_counter()
        res = setup.simulator.run(setup.controller, setup.x0, config.duration, rng, progress=progress)
        wall = time.perf_counter() - t1
        pybullet = None
        if config.pybullet_check:
            from vision_hover.hybrid.pybullet_check import cross_check

            pybullet = cross_check(config, setup.maneuvers, res)
        flown = SlopeResults(res, setup.vehicle, setup.terrain, setup.simulator, setup.maneuvers, setup.expected,
                             dict(setup.plan_failures), pybullet)
        return Simulation(signal_log(res, setup), {"planning_time_s": planning_s, "wall_s": wall}, {"flown": flown})

    @staticmethod
    def score(config: SlopeConfig, simulation: Simulation) -> dict[str, Any]:
        """metrics.json (docs/chapter5.md)."""
        flown: SlopeResults = simulation.results["flown"]
        res = flown.res
        m = episode_metrics(flown.simulator, res, flown.vehicle, flown.terrain, config.tolerance, flown.expected,
                            simulation.timing["wall_s"], float(res.t[-1]))
        m["maneuver"] = config.maneuver
        m["planning_time_s"] = simulation.timing["planning_time_s"]
        m.update(maneuver_metrics(flown))
        if config.maneuver == "landing":
            m["thesis_transition_times_s"] = THESIS_LANDING_TIMES_S
        ff = approach(flown.vehicle, landing_spec(config)) if config.maneuver == "landing" else \
            flown.maneuvers.get(Mode.FF)
        if ff is not None:
            g = config.gains
            m["prop22"] = prop22.figures(ff, flown.vehicle.F_max, flown.vehicle.m, g.ff_K1, g.ff_K2, g.ff_lam1,
                                         g.ff_lam2)
        if flown.pybullet is not None:
            m["pybullet"] = flown.pybullet
        return m

    @staticmethod
    def report(config: SlopeConfig, simulation: Simulation, m: dict[str, Any], out_dir: Path | None) -> Report:
        """States, gear distances, trajectory (and the animation) into ``out_dir``; the summary."""
        flown: SlopeResults = simulation.results["flown"]
        res, v, ter = flown.res, flown.vehicle, flown.terrain
        title = f"{config.maneuver}: {' -> '.join(m['mode_sequence'])}"
        figures: list[Path] = []
        if out_dir is not None:
            from vision_hover.hybrid import plots  # matplotlib: only when a run writes its figures

            figures = [
                plots.state_figure(res, v, ter, m["mode_sequence"], m["transition_times_s"],
                                   out_dir / "states.png", title),
                plots.gear_figure(res, v, ter, m["mode_sequence"], m["transition_times_s"],
                                  out_dir / "gear_distance.png"),
                plots.trajectory_figure(res, v, ter, flown.simulator.obstacle, out_dir / "trajectory.png",
                                        title),
            ]
            if config.animation:
                figures.append(plots.animation(res, v, ter, flown.simulator.obstacle, out_dir / "animation.gif"))
        planning_s = m["planning_time_s"]
        times = ", ".join(f"{t:.2f}" for t in m["transition_times_s"])
        summary = [
            f"mode sequence: {' -> '.join(m['mode_sequence'])} at t = [{times}] s"
            + ("" if m["sequence_as_designed"] is None else
               f" ({'as designed' if m['sequence_as_designed'] else 'NOT as designed'})"),
            f"collided: {m['collided']}, min clearance: {m['min_clearance_m']}",
            f"max tracking error / eps (maneuver horizons): {_num(m['max_tracking_error_over_eps'])}, "
            f"hover after: {_num(m['hover_error_over_eps'])}, force bound violations: {m['force_bound_violations']}",
            f"planning {planning_s:.2f} s, real-time factor {m['real_time_factor']:.1f}",
        ]
        if flown.plan_failures:
            why = "; ".join(f"{k}: {status}" for k, status in flown.plan_failures.items())
            summary.insert(0, f"PLAN FAILED, take-off not flown (motors kept off): {why}")
        if m["zero_dwell_excursions"]:
            summary.append(f"zero-dwell guard crossings: {m['zero_dwell_excursions']} "
                           f"(first at t = {m['zero_dwell_excursion_list'][0]['t_s']:.3f} s, "
                           f"{m['zero_dwell_excursion_list'][0]['modes']})")
        if "pybullet" in m:
            summary.append(f"pybullet: {' -> '.join(m['pybullet']['mode_sequence'])} "
                           f"(matches: {m['pybullet']['matches']})")
        return Report(summary, figures)

    @staticmethod
    def run(config: SlopeConfig, out_dir: Path, progress: bool = True, **options: Any) -> EpisodeResult:
        return run_stages(SlopeEpisode, config, out_dir, progress)
