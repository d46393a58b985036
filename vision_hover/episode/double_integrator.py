"""Episode kind ``double-integrator``: the bounded laws of Appendix A.1 / Proposition 13 fly the vehicle.

The fully actuated rigid body of the truth-fed loop becomes three double integrators: per
world axis i, x1 = p_i - p*_i, x2 = v_i (mocap: measured position, backward-difference
velocity) and u_i = the chosen bounded law (:mod:`vision_hover.control.double_integrator`).
The commanded world force is m (u + g e3) (simulator world W, z up), sent as the body force
R^T m (u + g e3); a bounded attitude PD holds R_WB at the identity. The laws are frame-free, so
no thesis-frame conversion is needed. The controller is
:class:`vision_hover.control.double_integrator.DoubleIntegratorAgent`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from vision_hover.control.double_integrator import DoubleIntegratorAgent, NestedDI, QuadraticTail, SaturatedPD
from vision_hover.control.sigmoid import AlgebraicSigmoid
from vision_hover.episode import truth_fed_metrics as tm
from vision_hover.episode import truth_fed_plots as tp
from vision_hover.episode.base import EpisodeResult, Report, Simulation, run_stages
from vision_hover.episode.truth_fed import TruthFedResult, run_truth_fed
from vision_hover.messages import RigidBodyState
from vision_hover.scenarios.double_integrator import Config, DIControllerConfig

Array = np.ndarray
Vec3 = tuple[float, float, float]


def build_law(c: DIControllerConfig) -> SaturatedPD | NestedDI:
    """The bounded law the scenario names."""
    if c.law == "appendix-a":
        a = c.appendix_a
        return SaturatedPD(a.k1, a.k2, AlgebraicSigmoid(a.sigma_max, a.sigma_slope))
    n = c.prop13
    return NestedDI(
        AlgebraicSigmoid(n.sigma_max, n.sigma_slope),
        AlgebraicSigmoid(n.rho_max, n.rho_slope),
        QuadraticTail(2.0 * n.sigma_max, n.omega_k),
    )


def controller(config: Config) -> DoubleIntegratorAgent:
    """The agent of the scenario: the bounded law it names per axis, gravity compensation, attitude hold."""
    c = config.controller
    return DoubleIntegratorAgent(build_law(c), c, config.vehicle.mass_kg, config.vehicle.gravity_m_s2)


def finish(config: Config, res: TruthFedResult) -> Simulation:
    """The simulation of a flown loop: its log with the Lyapunov function along the true state (``eval.V``)."""
    c = config.controller
    log = res.log
    t, p = log.get("truth.p_W")
    _, v = log.get("truth.v_W")
    V_truth = np.sum(build_law(c).V(p - np.array(c.target_p_W), v), axis=1)
    log.extend("eval.V", t, V_truth)
    return Simulation(log, {"real_time_factor": res.real_time_factor})


def simulate(config: Config, progress: bool = False, initial: RigidBodyState | None = None) -> Simulation:
    """The closed loop (:func:`controller` on the truth-fed loop), then :func:`finish`; a study flies several in
    lockstep (:mod:`vision_hover.episode.truth_fed_batch`)."""
    return finish(config, run_truth_fed(config, controller(config), progress=progress, initial=initial))


def score(config: Config, simulation: Simulation) -> dict[str, Any]:
    """metrics.json: errors over the steady-state window, convergence, the bound of Prop. 13 and
    the decrease of V."""
    c, m, log = config.controller, config.metrics, simulation.log
    law = build_law(c)
    t, p = log.get("truth.p_W")
    _, V_truth = log.get("eval.V")
    err = p - np.array(c.target_p_W)
    _, u = log.get("ctrl.u")
    _, u_bound = log.get("ctrl.u_bound")
    window = tm.steady_state_window(config.duration, m.steady_state_start_s)
    return {
        "law": c.law,
        "position_error_final_m": float(np.linalg.norm(err[-1])),
        "position_error_rms_m": tm.position_error_rms_m(t, err, window),
        "position_error_max_m": tm.position_error_max_m(t, err, window),
        "steady_state_window_s": list(window),
        "convergence_time_s": tm.convergence_time_s(t, err, m.converged_position_m),
        "convergence_threshold_m": m.converged_position_m,
        "bound_violations": int(np.count_nonzero(np.any(np.abs(u) >= u_bound, axis=1))),
        "max_abs_u": float(np.max(np.abs(u))),
        "u_bound_global": float(law.bound if isinstance(law, SaturatedPD) else law.global_bound()),
        "lyapunov_increase_steps": int(np.count_nonzero(np.diff(V_truth) > 1e-9 * V_truth[0])),
        "lyapunov_final_over_initial": float(V_truth[-1] / V_truth[0]) if V_truth[0] > 0 else 0.0,
        "real_time_factor": simulation.timing["real_time_factor"],
        "plant_engine": config.plant.engine,
    }


def report(config: Config, simulation: Simulation, metrics: dict[str, Any], out_dir: Path | None) -> Report:
    """Position error, input and bound, V and the trajectory into ``out_dir`` (None: none); the summary."""
    c, log = config.controller, simulation.log
    t, p = log.get("truth.p_W")
    _, V_truth = log.get("eval.V")
    target = np.array(c.target_p_W)
    tc, u = log.get("ctrl.u")
    _, u_bound = log.get("ctrl.u_bound")
    figures: list[Path] = []
    if out_dir is not None:
        figures = [
            tp.plot_errors(out_dir / "position_error.png", t, {"p - p*": p - target}, "m", f"Position error ({c.law})"),
            tp.plot_actuations(
                out_dir / "u.png", tc, {"u": u, "bound": u_bound[:, 0]}, None, "m/s^2", "Bounded input u per axis"
            ),
            tp.plot_series(
                out_dir / "lyapunov.png", t, {"V": np.maximum(V_truth, 1e-16)}, "V", "Lyapunov function", logy=True
            ),
            tp.plot_trajectory_3d(out_dir / "trajectory.png", p, target, "Trajectory", ("vehicle", "target")),
        ]
    summary = [
        f"{c.law}: final position error {metrics['position_error_final_m']:.4f} m, converged at "
        f"{metrics['convergence_time_s']:.2f} s; max |u| {metrics['max_abs_u']:.3f} (bound violations "
        f"{metrics['bound_violations']})",
        f"V decreased {V_truth[0]:.3g} -> {V_truth[-1]:.3g} ({metrics['lyapunov_increase_steps']} increasing steps); "
        f"real-time factor {metrics['real_time_factor']:.1f}",
    ]
    return Report(summary, figures)


def run(
    config: Config, out_dir: Path | None, progress: bool = True, initial: RigidBodyState | None = None, **_: Any
) -> EpisodeResult:
    """The three stages; plots into ``out_dir`` (None: no plots)."""
    return run_stages(DoubleIntegratorEpisode, config, out_dir, progress, initial=initial)


class DoubleIntegratorEpisode:
    """Registry entry (:mod:`vision_hover.kinds`)."""

    Config = Config
    simulate = staticmethod(simulate)
    controller = staticmethod(controller)
    finish = staticmethod(finish)
    score = staticmethod(score)
    report = staticmethod(report)
    run = staticmethod(run)
