"""Episode kind ``tracking``: Chapter 3's adaptive backstepping trackers (Section 3.6, 3.6.1).

The controller (:mod:`vision_hover.control.tracking`, rate law (3.19) or torque law
(3.23)) flies the inclined lemniscate of Section 3.6 on the truth-fed loop
(:mod:`vision_hover.episode.truth_fed`), PyBullet or the numpy model. It reads only the
mocap sample and converts to the thesis's z-down frames at its boundary.

Scenario values: the vehicle and initial sections are in simulator frames (W z up); the disturbance ``b``
and the reference are the thesis's (frame T, z down, m/s^2): the world force is m F b.
Motor lag (Section 3.6.1, pole 1.5 Hz, unknown to the controller) is the loop's
``actuators`` section: ``channels: force`` lags the thrust only (our reading of Section
3.6.1, which reproduces its figures; docs/chapter3.md), ``all`` lags thrust and torque.

Assumption 14: if the thrust state falls below ``controller.thrust_floor_n`` the run goes
on with M(T_min) and reports it (``on_thrust_floor: warn``, the default), or stops with one
clear message (``stop``).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from vision_hover.control.projection import SmoothProjection
from vision_hover.control.references import inclined_lemniscate
from vision_hover.control.tracking import RateTracker, TorqueTracker, TrackingGains, TrackingModel
from vision_hover.episode import truth_fed_metrics as tm
from vision_hover.episode import truth_fed_plots as tp
from vision_hover.episode.base import EpisodeResult, Report, Simulation, run_stages
from vision_hover.episode.truth_fed import run_truth_fed
from vision_hover.errors import VisionHoverError
from vision_hover.geometry.frames import F_THESIS_FROM_WORLD as F
from vision_hover.messages import Actuation, MocapSample
from vision_hover.scenarios.command_link import CommandLinkConfig
from vision_hover.scenarios.tracking import Config, with_thesis_disturbance
from vision_hover.signal_log import Channel

Array = np.ndarray
Vec3 = tuple[float, float, float]


def signal(log: Any, name: str) -> tuple[Array, Array]:
    """(t, values) of a logged signal."""
    return log.get(name)


def plot_panels(path: Path, t: Array, panels: dict[str, Array], title: str) -> Path:
    """One subplot per entry (components drawn as name[i]), shared time axis; PNG."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(panels), 1, figsize=(7, 1.9 * len(panels) + 0.6), sharex=True, squeeze=False)
    for ax, (name, y) in zip(axes[:, 0], panels.items(), strict=True):
        y = np.asarray(y)
        for k in range(1 if y.ndim == 1 else y.shape[1]):
            ax.plot(t, y if y.ndim == 1 else y[:, k], lw=1.0, label=name if y.ndim == 1 else f"{name}[{k}]")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper right", fontsize=7)
    axes[-1, 0].set_xlabel("t [s]")
    axes[0, 0].set_title(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


class StopOnThrustFloor:
    """Controller proxy that refuses to go on below T_min (``on_thrust_floor: stop``)."""

    def __init__(self, inner: Any) -> None:
        self.inner, self.rate_hz = inner, inner.rate_hz

    def update(self, sample: MocapSample) -> Actuation:
        cmd = self.inner.update(sample)
        st = self.inner.status
        if st.thrust_floor_hits:
            raise VisionHoverError(
                f"tracking stopped at t = {st.first_floor_hit_t:.3f} s: the thrust state fell below "
                f"T_min = {self.inner.thrust_floor:.3f} N (Assumption 14 fails; Theorems 15/16 do not apply). "
                "Use a gentler reference or initial state, or controller.on_thrust_floor=warn to run on."
            )
        return cmd

    def log_signals(self) -> Mapping[str, Array | float]:
        return self.inner.log_signals()

    @property
    def signals(self) -> tuple[Channel, ...]:
        """The wrapped controller's declared signals."""
        return tuple(self.inner.signals)


def build_controller(config: Config) -> TorqueTracker | RateTracker:
    """The Chapter 3 controller the scenario describes."""
    c, vehicle = config.controller, config.vehicle
    gains = TrackingGains(c.k3, c.k4, c.kb1, c.kb2, c.sigma.build(), c.rho.build())
    J_T = F @ np.diag(vehicle.inertia_diag_kg_m2) @ F
    model = TrackingModel(vehicle.mass_kg, vehicle.gravity_m_s2, J_T)
    proj = SmoothProjection(c.B, c.eps, c.delta, c.n)
    cls = TorqueTracker if c.actuation == "torque" else RateTracker
    return cls(
        inclined_lemniscate(config.reference.speed_m_s), gains, model, proj, c.rate_hz, c.thrust_floor_n,
        c.initial_thrust_n,
    )


def _metrics(config: Config, log: Any, rtf: float) -> dict[str, Any]:
    """metrics.json of a tracking run (docs/chapter3.md)."""
    c = config.controller
    t, z1 = signal(log, "ctrl.z1")
    window = tm.steady_state_window(config.duration, config.metrics.steady_state_start_s)
    _, b1 = signal(log, "ctrl.b1_hat")
    _, thrust = signal(log, "ctrl.thrust")
    bound = c.B + c.eps
    n_b1 = tm.bound_violations(b1, bound, strict=False)
    n_b2 = tm.bound_violations(signal(log, "ctrl.b2_hat")[1], bound, strict=False) if "ctrl.b2_hat" in log else 0
    n_floor = int(np.count_nonzero(thrust < c.thrust_floor_n))
    b_true = np.array(config.thesis_disturbance.b)
    # attitude error: thrust axis vs the equilibrium direction of (3.7), g e3 - p_d'' + b (T frame)
    tt, R_W = signal(log, "truth.R_WB")
    R_T_last = F @ R_W[-1] @ F
    a_d = inclined_lemniscate(config.reference.speed_m_s).derivatives(float(tt[-1]), 2)[2]
    r3_eq = config.vehicle.gravity_m_s2 * np.array([0, 0, 1.0]) - a_d + b_true
    cosang = float(R_T_last[:, 2] @ r3_eq / np.linalg.norm(r3_eq))
    metrics: dict[str, Any] = {
        "steady_state_window_s": list(window),
        "position_error_rms_m": tm.position_error_rms_m(t, z1, window),
        "position_error_max_m": tm.position_error_max_m(t, z1, window),
        "attitude_error_final_deg": float(np.degrees(np.arccos(np.clip(cosang, -1, 1)))),
        "convergence_time_s": tm.convergence_time_s(t, z1, config.metrics.converged_position_m),
        "convergence_threshold_m": config.metrics.converged_position_m,
        "bound_violations": n_b1 + n_b2 + n_floor,
        "bound_violations_detail": {"projection_b1_hat": n_b1, "projection_b2_hat": n_b2, "thrust_floor": n_floor},
        "projection_bound": bound,
        "max_b1_hat_norm": float(np.max(np.linalg.norm(b1, axis=1))),
        "disturbance_estimate_error": float(np.linalg.norm(b1[-1] - b_true)),
        "b1_hat_final": b1[-1].tolist(),
        "b1_hat_mean_steady": b1[tm.window_mask(t, window)].mean(axis=0).tolist(),
        "disturbance_estimate_error_mean_steady": float(
            np.linalg.norm(b1[tm.window_mask(t, window)].mean(axis=0) - b_true)
        ),
        "b_true": b_true.tolist(),
        "min_thrust_n": tm.min_thrust_n(thrust),
        "thrust_floor_n": c.thrust_floor_n,
        "assumption_14_violated": bool(n_floor),
        "real_time_factor": rtf,
        "actuation": c.actuation,
        "actuators": config.actuators.model_dump(),
    }
    if config.command_link is not None:
        metrics["command_link"] = _link_metrics(config.command_link, log)
    for key, value in config.thesis_figures.items():
        metrics[f"thesis_{key}"] = value
    return metrics


def _link_metrics(link: CommandLinkConfig, log: Any) -> dict[str, Any]:
    """How often the controller's command left the link's ranges, and the thrust the vehicle produced."""
    _, f_cmd = signal(log, "cmd.f_B")
    _, f_applied = signal(log, "truth.f_B")
    out: dict[str, Any] = {"min_applied_thrust_n": float(np.min(f_applied[:, 2])),
                           "max_applied_thrust_n": float(np.max(f_applied[:, 2]))}
    if link.thrust_max_n is not None:
        u = f_cmd[:, 2] / link.thrust_max_n
        out["thrust_clipped_fraction"] = float(np.mean((u < 0.0) | (u > 1.0)))
    if link.rate_max_deg_s is not None and "cmd.omega_B" in log:
        u = signal(log, "cmd.omega_B")[1] / np.radians(np.array(link.rate_max_deg_s))
        out["rate_clipped_fraction"] = float(np.mean(np.any(np.abs(u) > 1.0, axis=1)))
    return out


def _summary(config: Config, metrics: dict[str, Any], first_floor_hit_t: float | None) -> list[str]:
    """The terminal lines of a tracking run, from its metrics."""
    c = config.controller
    window = metrics["steady_state_window_s"]
    b1_last, b_true = np.array(metrics["b1_hat_final"]), np.array(metrics["b_true"])
    bound, rtf = metrics["projection_bound"], metrics["real_time_factor"]
    n_floor = metrics["bound_violations_detail"]["thrust_floor"]
    summary = [
        f"steady state ({window[0]:.0f}-{window[1]:.0f} s): RMS {100 * metrics['position_error_rms_m']:.2f} cm, "
        f"max {100 * metrics['position_error_max_m']:.2f} cm"
        + (
            f" (thesis: {100 * config.thesis_figures['position_error_rms_m']:.1f} / "
            f"{100 * config.thesis_figures['position_error_max_m']:.1f} cm)"
            if {"position_error_rms_m", "position_error_max_m"} <= set(config.thesis_figures)
            else ""
        ),
        f"b1_hat = {np.round(b1_last, 3).tolist()} (b = {b_true.tolist()}); max |b1_hat| = "
        f"{metrics['max_b1_hat_norm']:.3f} <= B + eps = {bound:.3f}",
        f"min thrust {metrics['min_thrust_n']:.3f} N; real-time factor {rtf:.2f}",
    ]
    if n_floor:
        summary.append(
            f"WARNING: Assumption 14 violated: thrust below T_min = {c.thrust_floor_n} N on {n_floor} updates "
            f"from t = {first_floor_hit_t:.2f} s; the law ran on M(T_min) there (not covered by Thm 15/16)"
        )
    return summary


def _plots(out_dir: Path, log: Any, config: Config) -> list[Path]:
    figs: list[Path] = []
    _, p_W = signal(log, "truth.p_W")
    t, p_d_T = signal(log, "ctrl.p_d")
    figs.append(tp.plot_trajectory_3d(out_dir / "trajectory.png", p_W, (F @ p_d_T.T).T, "trajectory vs reference (W)"))
    series = {"|z1| [m]": np.linalg.norm(signal(log, "ctrl.z1")[1], axis=1),
              "|z2|": np.linalg.norm(signal(log, "ctrl.z2")[1], axis=1),
              "|z3|": np.linalg.norm(signal(log, "ctrl.z3")[1], axis=1)}
    if "ctrl.z4" in log:
        series["|z4|"] = np.linalg.norm(signal(log, "ctrl.z4")[1], axis=1)
    panels = {k: signal(log, f"ctrl.{k}")[1] for k in ("z1", "z2", "z3", "z4") if f"ctrl.{k}" in log}
    figs.append(plot_panels(out_dir / "errors.png", t, panels, "backstepping errors, thesis frame (Fig. 3.10/3.13)"))
    figs.append(tp.plot_series(out_dir / "error_norms.png", t, series, "error", "error norms", logy=True))
    figs.append(_position_plot(out_dir, log))
    act_t, f_B = signal(log, "truth.f_B")  # after the motor lag
    t_ctrl, T_cmd = signal(log, "ctrl.thrust")
    acts: dict[str, Array] = {"T applied [N]": f_B[:, 2], "T commanded [N]": np.interp(act_t, t_ctrl, T_cmd)}
    if "cmd.omega_B" in log:
        tw, w_B = signal(log, "cmd.omega_B")
        acts["omega_cmd (T) [rad/s]"] = np.column_stack([np.interp(act_t, tw, (F @ w_B.T).T[:, k]) for k in range(3)])
    else:
        acts["n applied (T) [N m] x100"] = 100 * (F @ signal(log, "truth.n_B")[1].T).T
    figs.append(tp.plot_actuations(out_dir / "actuation.png", act_t, acts, {"T_min": config.controller.thrust_floor_n},
                                   title="actuation (Fig. 3.9/3.15)"))
    est = {"b1_hat": signal(log, "ctrl.b1_hat")[1]}
    if "ctrl.b2_hat" in log:
        est["b2_hat"] = signal(log, "ctrl.b2_hat")[1]
    bounds = {f"b[{i}]": v for i, v in enumerate(config.thesis_disturbance.b)}
    bounds["B+eps"] = config.controller.B + config.controller.eps
    figs.append(tp.plot_series(out_dir / "disturbance_estimate.png", t, est, "m/s^2",
                               "disturbance estimates (Fig. 3.8/3.14)", bounds))
    return figs


def _position_plot(out_dir: Path, log: Any) -> Path:
    t, p_W = signal(log, "truth.p_W")
    tc, p_d_T = signal(log, "ctrl.p_d")
    series = {"p (T)": (F @ p_W.T).T}
    ref = {k: np.interp(t, tc, p_d_T[:, k]) for k in range(3)}
    series["p_d (T)"] = np.column_stack([ref[0], ref[1], ref[2]])
    return tp.plot_series(out_dir / "position.png", t, series, "m", "position and reference, thesis frame (Fig. 3.7)")


TrackingConfig = Config  # the name in annotations inside the class, whose attribute Config shadows it


class TrackingEpisode:
    """Kind ``tracking``: ``Config`` and the three stages (:mod:`vision_hover.episode.base`)."""

    Config = Config

    @staticmethod
    def simulate(config: TrackingConfig, progress: bool = False) -> Simulation:
        """The closed loop with the thesis disturbance; results: when the thrust first went below the
        floor of Assumption 14 (None: never)."""
        ctl = build_controller(config)
        loop_config = with_thesis_disturbance(config, config.thesis_disturbance)
        loop_ctl: Any = StopOnThrustFloor(ctl) if config.controller.on_thrust_floor == "stop" else ctl
        result = run_truth_fed(loop_config, loop_ctl, progress=progress)
        return Simulation(result.log, {"real_time_factor": result.real_time_factor},
                          {"first_floor_hit_t": ctl.status.first_floor_hit_t})

    @staticmethod
    def score(config: TrackingConfig, simulation: Simulation) -> dict[str, Any]:
        return _metrics(config, simulation.log, simulation.timing["real_time_factor"])

    @staticmethod
    def report(config: TrackingConfig, simulation: Simulation, metrics: dict[str, Any], out_dir: Path | None) -> Report:
        figures = [] if out_dir is None else _plots(out_dir, simulation.log, config)
        return Report(_summary(config, metrics, simulation.results["first_floor_hit_t"]), figures)

    @staticmethod
    def run(config: TrackingConfig, out_dir: Path, progress: bool = True, **options: Any) -> EpisodeResult:
        return run_stages(TrackingEpisode, config, out_dir, progress)
