"""Episode kind ``se3-landmark``: Chapter 2's bounded landmark-based SE(3) stabilization (Section 2.7).

A fully actuated rigid body (PyBullet or the numpy model) with arbitrary body force and
torque and the quadratic drag of Section 2.7 is driven by the law (2.15), written in the
landmark outputs (2.16)-(2.18). The controller reads the mocap sample (pose and velocities)
and a landmark sensor derived from it: Q = R^T (X - p 1^T) + N(0, sigma^2) per coordinate
(sigma = 0.3 m in the noisy variant of Section 2.7).

Frames: scenario values are in the simulator world W (z up); the law runs in Chapter 2's
frames (z down) and the controller,
:class:`vision_hover.control.se3_landmark.SE3LandmarkAgent`, converts at its boundary with
:mod:`vision_hover.geometry.frames`. The printed landmark set X of Section 2.7 is symmetric
under F = diag(1, -1, -1), so it reads the same in W and in the thesis frame.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from vision_hover.control.se3_landmark import SE3LandmarkAgent, SE3LandmarkLaw
from vision_hover.episode import truth_fed_metrics as tm
from vision_hover.episode import truth_fed_plots as tp
from vision_hover.episode.base import EpisodeResult, Report, Simulation, run_stages
from vision_hover.episode.truth_fed import TruthFedResult, run_truth_fed
from vision_hover.geometry.frames import F_THESIS_FROM_WORLD as F
from vision_hover.geometry.frames import world_to_thesis_rotation
from vision_hover.geometry.rotations import angle_between, rotation_from_rpy_deg
from vision_hover.messages import RigidBodyState
from vision_hover.randomness import rng_for
from vision_hover.scenarios.se3_landmark import Config

Array = np.ndarray
Vec3 = tuple[float, float, float]

def build_law(config: Config) -> tuple[SE3LandmarkLaw, Array]:
    """The law (2.15) for the scenario's target, in thesis frames, and the landmarks X_T (3, n)."""
    X_T = F @ np.array(config.landmarks_W, dtype=float).T
    R_star_T = world_to_thesis_rotation(rotation_from_rpy_deg(config.target.rpy_deg))
    p_star_T = F @ np.array(config.target.p_W, dtype=float)
    Q_star = R_star_T.T @ (X_T - p_star_T[:, None])
    c, vehicle = config.controller, config.vehicle
    law = SE3LandmarkLaw(
        Q_star=Q_star,
        down_D=R_star_T.T @ np.array([0.0, 0.0, 1.0]),
        mass=vehicle.mass_kg,
        gravity=vehicle.gravity_m_s2,
        M_tau=c.max_torque_nm,
        M_f=c.max_force_n,
        k_tau=c.k_tau,
        k_f=c.k_f,
        Kd_tau=np.diag(c.kd_tau),
        Kd_f=np.diag(c.kd_f),
    )
    return law, X_T


def truth_errors(config: Config, t: Array, p_W: Array, R_WB: Array) -> tuple[Array, Array]:
    """Position error ||p - p*|| [m] and attitude error angle of R_e [deg] along a logged run."""
    p_star = np.array(config.target.p_W, dtype=float)
    R_star = rotation_from_rpy_deg(config.target.rpy_deg)
    return np.linalg.norm(p_W - p_star, axis=1), np.degrees(angle_between(R_WB, R_star[None]))


def controller(config: Config) -> SE3LandmarkAgent:
    """The agent of the scenario: the law (2.15) behind its landmark sensor, drawing from the ``landmarks`` stream."""
    law, X_T = build_law(config)
    return SE3LandmarkAgent(
        law, X_T, config.controller.rate_hz, config.landmark_noise_sigma_m, rng_for(config.seed, "landmarks")
    )


def finish(config: Config, res: TruthFedResult) -> Simulation:
    """The simulation of a flown loop: its log with the truth-derived errors ``eval.position_error_m`` and
    ``eval.attitude_error_deg`` at every logged step."""
    log = res.log
    t, p = log.get("truth.p_W")
    _, R = log.get("truth.R_WB")
    e_p, e_R = truth_errors(config, t, p, R)
    log.extend("eval.position_error_m", t, e_p)
    log.extend("eval.attitude_error_deg", t, e_R)
    return Simulation(log, {"real_time_factor": res.real_time_factor})


def simulate(config: Config, progress: bool = False, initial: RigidBodyState | None = None) -> Simulation:
    """The closed loop (:func:`controller` on the truth-fed loop), then :func:`finish` (``initial`` overrides the
    scenario's state); a study flies several in lockstep (:mod:`vision_hover.episode.truth_fed_batch`)."""
    return finish(config, run_truth_fed(config, controller(config), progress=progress, initial=initial))


def score(config: Config, simulation: Simulation) -> dict[str, Any]:
    """metrics.json: errors over the steady-state window, convergence time, Prop. 6's bounds."""
    log = simulation.log
    t, e_p = log.get("eval.position_error_m")
    _, e_R = log.get("eval.attitude_error_deg")
    _, u_tau_n = log.get("ctrl.u_tau_norm")
    _, u_f_n = log.get("ctrl.u_f_norm")
    c, m = config.controller, config.metrics
    window = tm.steady_state_window(config.duration, m.steady_state_start_s)
    conv = max(
        tm.convergence_time_s(t, e_p, m.converged_position_m), tm.convergence_time_s(t, e_R, m.converged_attitude_deg)
    )
    violations = tm.bound_violations(u_tau_n, c.max_torque_nm) + tm.bound_violations(u_f_n, c.max_force_n)
    return {
        "position_error_final_m": float(e_p[-1]),
        "attitude_error_final_deg": float(e_R[-1]),
        "position_error_rms_m": tm.position_error_rms_m(t, e_p, window),
        "position_error_max_m": tm.position_error_max_m(t, e_p, window),
        "attitude_error_rms_deg": tm.position_error_rms_m(t, e_R, window),
        "steady_state_window_s": list(window),
        "convergence_time_s": conv,
        "convergence_thresholds": {"position_m": m.converged_position_m, "attitude_deg": m.converged_attitude_deg},
        "bound_violations": violations,
        "noise_guard_active_updates": int(np.sum(log.get("ctrl.guard_active")[1])),
        "max_torque_norm_nm": float(np.max(u_tau_n)),
        "max_force_norm_n": float(np.max(u_f_n)),
        "torque_bound_nm": c.max_torque_nm,
        "force_bound_n": c.max_force_n,
        "real_time_factor": simulation.timing["real_time_factor"],
        "plant_engine": config.plant.engine,
    }


def report(config: Config, simulation: Simulation, metrics: dict[str, Any], out_dir: Path | None) -> Report:
    """Figs. 2.2-2.5 and the trajectory into ``out_dir`` (None: none); the summary lines."""
    log, c = simulation.log, config.controller
    t, e_p = log.get("eval.position_error_m")
    _, e_R = log.get("eval.attitude_error_deg")
    tc, u_tau_n = log.get("ctrl.u_tau_norm")
    _, u_f_n = log.get("ctrl.u_f_norm")
    figures: list[Path] = []
    if out_dir is not None:
        _, p = log.get("truth.p_W")
        _, u_tau = log.get("ctrl.u_tau")
        _, u_f = log.get("ctrl.u_f")
        figures = [
            tp.plot_errors(out_dir / "attitude_error.png", t, {"angle(R_e)": e_R}, "deg", "Attitude error (Fig. 2.2)"),
            tp.plot_errors(out_dir / "position_error.png", t, {"||p - p*||": e_p}, "m", "Position error (Fig. 2.3)"),
            tp.plot_actuations(
                out_dir / "torque.png",
                tc,
                {"u_tau": u_tau, "||u_tau||": u_tau_n},
                {"M_tau": c.max_torque_nm},
                "N m",
                "Torque actuation (Fig. 2.4)",
            ),
            tp.plot_actuations(
                out_dir / "force.png",
                tc,
                {"u_f": u_f, "||u_f||": u_f_n},
                {"M_f": c.max_force_n},
                "N",
                "Force actuation (Fig. 2.5)",
            ),
            tp.plot_trajectory_3d(
                out_dir / "trajectory.png",
                p,
                np.array(config.target.p_W),
                "Trajectory",
                ("body", "target"),
                points=np.array(config.landmarks_W, dtype=float),
            ),
        ]
    conv, violations, rtf = metrics["convergence_time_s"], metrics["bound_violations"], metrics["real_time_factor"]
    summary = [
        f"final position error {e_p[-1]:.4f} m, attitude error {e_R[-1]:.3f} deg; converged at {conv:.2f} s",
        f"max ||u_tau|| {np.max(u_tau_n):.3f} < {c.max_torque_nm} N m, max ||u_f|| {np.max(u_f_n):.3f} < "
        f"{c.max_force_n} N; bound violations {violations}; real-time factor {rtf:.1f}",
    ]
    return Report(summary, figures)


def run(
    config: Config, out_dir: Path | None, progress: bool = True, initial: RigidBodyState | None = None, **_: Any
) -> EpisodeResult:
    """The three stages; plots into ``out_dir`` (None: no plots)."""
    return run_stages(SE3LandmarkEpisode, config, out_dir, progress, initial=initial)


class SE3LandmarkEpisode:
    """Registry entry (:mod:`vision_hover.kinds`)."""

    Config = Config
    simulate = staticmethod(simulate)
    controller = staticmethod(controller)
    finish = staticmethod(finish)
    score = staticmethod(score)
    report = staticmethod(report)
    run = staticmethod(run)
