"""Episode kind ``path-following``: Chapter 4's global path-following controllers (Section 4.4).

The controller (:mod:`vision_hover.control.path_following`: torque law (4.12) or rate law
(4.13), thrust (4.5), timing law (4.23), yaw (4.27)/(4.28)) flies a path on the truth-fed
loop (:mod:`vision_hover.episode.truth_fed`), PyBullet or the numpy model, reading only the
mocap sample. Paths (thesis frame T, z down): the unit-speed lemniscate of Section 4.4.1,
or a straight line (with V = 0: hover at a point of it, the fan experiment of Section 4.4.2).

The thrust may be zero or negative (Section 4.4.3): that is not a violation. The one
property whose failure would make the law undefined, F_d != 0 (kept by the timing law,
Lemma 19), is counted in ``bound_violations``.

The laws are continuous-time results; sampled at ``controller.rate_hz`` with the command held, they
diverge from starts where their fast attitude mode outruns the hold (docs/chapter4.md, "Sampling").
Such a run is a result, not an error: ``diverged`` true, ``diverged_at_s``, ``divergence_reason``
(:class:`SampledLoopGuard`), the log up to that time, the end-of-run metrics n/a.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from vision_hover.control.path_following import PathGains, RatePathFollower, TorquePathFollower
from vision_hover.episode import truth_fed_metrics as tm
from vision_hover.episode import truth_fed_plots as tp
from vision_hover.episode.base import EpisodeResult, Report, Simulation, first_non_finite_state, run_stages
from vision_hover.episode.tracking import plot_panels, signal
from vision_hover.episode.truth_fed import run_truth_fed
from vision_hover.errors import EpisodeError
from vision_hover.geometry.frames import F_THESIS_FROM_WORLD as F
from vision_hover.messages import Actuation, MocapSample
from vision_hover.scenarios.path_following import Config
from vision_hover.scenarios.tracking import with_thesis_disturbance
from vision_hover.signal_log import Channel, SignalLog

Array = np.ndarray
Vec3 = tuple[float, float, float]


def build_controller(config: Config) -> TorquePathFollower | RatePathFollower:
    c, vehicle = config.controller, config.vehicle
    gains = PathGains(c.k2, c.k3, c.k4, c.ka, c.kb1, c.kb2, c.l1, c.l2, c.sigma.build())
    J_T = F @ np.diag(vehicle.inertia_diag_kg_m2) @ F
    cls = TorquePathFollower if c.actuation == "torque" else RatePathFollower
    return cls(config.path.build(), gains, c.timing.build(), vehicle.mass_kg, J_T, c.rate_hz, vehicle.gravity_m_s2,
               c.timing.gamma0, c.timing.gamma_dot0)


def _or_none(x: float) -> float | None:
    return x if np.isfinite(x) else None


def _metrics(config: Config, log: Any, rtf: float) -> dict[str, Any]:
    """metrics.json of a path-following run (docs/chapter4.md)."""
    t, z1 = signal(log, "ctrl.z1")
    window = tm.steady_state_window(config.duration, config.metrics.steady_state_start_s)
    _, thrust = signal(log, "ctrl.thrust")
    _, Td = signal(log, "ctrl.T_d")
    _, z3 = signal(log, "ctrl.z3")
    _, gdot = signal(log, "ctrl.gamma_dot")
    _, b1 = signal(log, "ctrl.b1_hat")
    _, sz0 = signal(log, "ctrl.sigma_z0")
    b_true = np.array(config.thesis_disturbance.b)
    err = np.linalg.norm(z1, axis=1)
    V = config.controller.timing.V
    after = t >= config.thesis_disturbance.start_s
    metrics: dict[str, Any] = {
        "steady_state_window_s": list(window),
        "position_error_rms_m": tm.position_error_rms_m(t, z1, window),
        "position_error_max_m": tm.position_error_max_m(t, z1, window),
        "position_error_final_m": float(err[-1]),
        "attitude_error_final_deg": float(np.degrees(2 * np.arcsin(min(1.0, np.linalg.norm(z3[-1]) / 2)))),
        # n/a (None) where it never settles: a study's `present` condition reads None, not nan, as n/a
        "convergence_time_s": _or_none(tm.convergence_time_s(t, z1, config.metrics.converged_position_m)),
        "convergence_threshold_m": config.metrics.converged_position_m,
        "errors_settled_s": _or_none(errors_settled_s(log, config.metrics.settled_fraction)),
        "errors_settled_fraction": config.metrics.settled_fraction,
        "bound_violations": int(np.count_nonzero(Td <= 1e-9)),
        "bound_violations_detail": {"F_d_zero (law undefined, Lemma 19)": int(np.count_nonzero(Td <= 1e-9))},
        "min_T_d_n": float(Td.min()),
        "disturbance_estimate_error": float(np.linalg.norm(b1[-1] - b_true)),
        "integral_term_error": float(np.linalg.norm(sz0[-1] - b_true)),
        "sigma_z0_final": sz0[-1].tolist(),
        "b1_hat_final": b1[-1].tolist(),
        "b2_hat_final": signal(log, "ctrl.b2_hat")[1][-1].tolist(),
        "disturbance_estimate_error_b2": float(np.linalg.norm(signal(log, "ctrl.b2_hat")[1][-1] - b_true)),
        "b_true": b_true.tolist(),
        "min_thrust_n": tm.min_thrust_n(thrust),
        "thrust_initially_negative": bool(thrust[0] < 0),
        "gamma_dot_final": float(gdot[-1]),
        "gamma_dot_error_final": float(abs(gdot[-1] - V)),
        "position_error_peak_after_disturbance_m": (
            float(err[after].max()) if np.any(b_true) and np.any(after) else None
        ),
        "real_time_factor": rtf,
        "actuation": config.controller.actuation,
        "timing_trigger": config.controller.timing.trigger,
    }
    if "ctrl.yaw_error" in log:
        metrics["yaw_error_final"] = float(signal(log, "ctrl.yaw_error")[1][-1])
    for key, value in config.thesis_figures.items():
        metrics[f"thesis_{key}"] = value
    return metrics


def errors_settled_s(log: Any, fraction: float) -> float:
    """First time [s] after which every error of the backstepping, z1, z2, z3 and (torque law) z4, stays
    below ``fraction`` of its own peak norm: Sec. 4.4.3's "all errors ... are negligible after the 15 seconds
    mark" read as a settling time (Fig. 4.9 plots z1..z4); nan if one never settles."""
    times = []
    for name in ("ctrl.z1", "ctrl.z2", "ctrl.z3", "ctrl.z4"):
        if name in log:
            t, z = signal(log, name)
            peak = float(np.linalg.norm(z, axis=1).max())
            times.append(float(t[0]) if peak == 0.0 else tm.convergence_time_s(t, z, fraction * peak))
    return max(times)


def flow_tilt_deg(log: SignalLog, axis_T: Array) -> tuple[Array, Array]:
    """(t, tilt) of the thrust axis towards ``axis_T`` (a horizontal unit vector of T), degrees: the angle of the
    thesis's r3 (body z, down) from the vertical in the plane of ``axis_T``; positive where the vehicle leans so
    that its thrust pushes against a force along ``axis_T`` (Fig. 4.8's pitch, for the fan's axis)."""
    t, R_W = signal(log, "truth.R_WB")
    r3_T = np.einsum("ij,njk,k->ni", F, R_W, np.array([0.0, 0.0, -1.0]))
    return t, np.degrees(np.arctan2(r3_T @ axis_T, r3_T[:, 2]))


def _experiment_metrics(config: Config, log: SignalLog, results: dict[str, Any]) -> dict[str, Any]:
    """metrics.json ``experiment`` of a run with a command link or a gust (Sec. 4.4): the mean and max error over
    the steady-state window (Sec. 4.4.1's figures) and, with a gust, its peak, half-return time and the tilt
    towards the fan's axis before and with the fan (Sec. 4.4.2, Figs. 4.7, 4.8)."""
    t, z1 = signal(log, "ctrl.z1")
    err = np.linalg.norm(z1, axis=1)
    lo, hi = tm.steady_state_window(config.duration, config.metrics.steady_state_start_s)
    inside = (t >= lo) & (t <= hi)
    out: dict[str, Any] = {
        "position_error_mean_m": float(err[inside].mean()) if inside.any() else None,
        "position_error_max_m": float(err[inside].max()) if inside.any() else None,
        "link_saturated_fraction": results.get("link_saturated_fraction"),
    }
    gust = config.gust
    if gust is not None and np.any(gust.b) and t[-1] > gust.start_s:
        b = np.array(gust.b, dtype=float)
        axis = np.array([b[0], b[1], 0.0]) / max(float(np.hypot(b[0], b[1])), 1e-300)
        on = t >= gust.start_s
        ip = int(np.argmax(np.where(on, err, -np.inf)))
        peak = float(err[ip])
        back = np.nonzero((t > t[ip]) & (err < 0.5 * peak))[0]
        tt, tilt = flow_tilt_deg(log, axis)
        before = (tt >= gust.start_s - 5.0) & (tt < gust.start_s)
        last = tt >= max(gust.start_s, tt[-1] - 10.0)
        out.update({
            "gust_peak_m": peak,
            "gust_time_to_peak_s": float(t[ip] - gust.start_s),
            "gust_half_return_s": float(t[back[0]] - gust.start_s) if len(back) else None,
            "gust_error_10s_after_m": float(err[np.searchsorted(t, gust.start_s + 10.0) - 1])
            if t[-1] >= gust.start_s + 10.0 else None,
            "tilt_before_gust_deg": float(tilt[before].mean()) if before.any() else None,
            "tilt_with_gust_deg": float(tilt[last].mean()),
            "tilt_with_gust_std_deg": float(tilt[last].std()),
        })
    return out


def _summary(config: Config, metrics: dict[str, Any]) -> list[str]:
    """The terminal lines of a path-following run, from its metrics."""
    window = metrics["steady_state_window_s"]
    conv = metrics["convergence_time_s"]
    summary = [
        f"steady state ({window[0]:.0f}-{window[1]:.0f} s): RMS {100 * metrics['position_error_rms_m']:.2f} cm, "
        f"max {100 * metrics['position_error_max_m']:.2f} cm; final {100 * metrics['position_error_final_m']:.2f} cm",
        f"converged below {100 * config.metrics.converged_position_m:.0f} cm at "
        + (f"{conv:.1f} s" if conv is not None else "never")
        + (f" (thesis: about {config.thesis_figures['convergence_time_s']:.0f} s)"
           if "convergence_time_s" in config.thesis_figures else ""),
        f"gamma' final {metrics['gamma_dot_final']:.4f} (V = {config.controller.timing.V}); "
        f"thrust min {metrics['min_thrust_n']:.3f} N"
        + (" (initially negative)" if metrics["thrust_initially_negative"] else "")
        + f"; min |F_d| {metrics['min_T_d_n']:.3f} N",
        f"sigma(z0) -> {np.round(metrics['sigma_z0_final'], 3).tolist()}, "
        f"b1_hat -> {np.round(metrics['b1_hat_final'], 3).tolist()}, "
        f"b2_hat -> {np.round(metrics['b2_hat_final'], 3).tolist()} "
        f"(b = {metrics['b_true']}); real-time factor {metrics['real_time_factor']:.2f}",
    ]
    return summary


def _plots(out_dir: Path, log: Any, config: Config) -> list[Path]:
    figs: list[Path] = []
    _, p_W = signal(log, "truth.p_W")
    t, p_d_T = signal(log, "ctrl.p_d")
    figs.append(tp.plot_trajectory_3d(out_dir / "trajectory.png", p_W, (F @ p_d_T.T).T, "path vs vehicle (W)"))
    comps = {"z1 [m]": signal(log, "ctrl.z1")[1], "z2 [m/s]": signal(log, "ctrl.z2")[1],
             "z3": signal(log, "ctrl.z3")[1]}
    if "ctrl.z4" in log:
        comps["z4"] = signal(log, "ctrl.z4")[1]
    figs.append(plot_panels(out_dir / "errors.png", t, comps, "path-following errors, thesis frame (Fig. 4.9)"))
    act_t, f_B = signal(log, "cmd.f_B")
    acts: dict[str, Array] = {"thrust T [N]": f_B[:, 2]}
    if "cmd.omega_B" in log:
        acts["omega_cmd (T) [rad/s]"] = (F @ signal(log, "cmd.omega_B")[1].T).T
    else:
        acts["n (T) [N m] x10"] = 10 * (F @ signal(log, "cmd.n_B")[1].T).T
    figs.append(tp.plot_actuations(out_dir / "actuation.png", act_t, acts, {"T = 0": 0.0},
                                   title="actuation (Fig. 4.10)"))
    figs.append(tp.plot_series(out_dir / "gamma_dot.png", t,
                               {"gamma'": signal(log, "ctrl.gamma_dot")[1],
                                "gamma_r'": signal(log, "ctrl.gamma_dot_ref")[1],
                                "Psi(trigger)": signal(log, "ctrl.psi_timing")[1]},
                               "", "path parameter derivative (Fig. 4.11)"))
    est = {"sigma(z0)": signal(log, "ctrl.sigma_z0")[1], "b1_hat": signal(log, "ctrl.b1_hat")[1]}
    if "ctrl.z4" in log:
        est["b2_hat"] = signal(log, "ctrl.b2_hat")[1]
    bounds = {f"b[{i}]": v for i, v in enumerate(config.thesis_disturbance.b)}
    figs.append(tp.plot_series(out_dir / "disturbance_estimate.png", t, est, "m/s^2",
                               "integral term and disturbance estimate (Fig. 4.7)", bounds))
    tt, R_W = signal(log, "truth.R_WB")
    r3_T = np.einsum("ij,njk,k->ni", F, R_W, np.array([0.0, 0.0, -1.0]))  # thesis r3 = F R_WB (-e3)... in T
    tilt = {"roll (T) [deg]": np.degrees(np.arctan2(-r3_T[:, 1], r3_T[:, 2])),
            "pitch (T) [deg]": np.degrees(np.arctan2(r3_T[:, 0], r3_T[:, 2]))}
    figs.append(tp.plot_series(out_dir / "tilt.png", tt, tilt, "deg", "tilt of the thrust axis (Fig. 4.8)"))
    return figs


def _all_finite(values: list[Any]) -> bool:
    """Whether every entry of every value (numbers, arrays of any shape) is finite: the numbers one by one,
    the arrays in one ``isfinite``."""
    arrays = []
    for v in values:
        if isinstance(v, float):  # Python floats and numpy float64 scalars
            if not math.isfinite(v):
                return False
        elif isinstance(v, np.ndarray):
            arrays.append(v if v.ndim == 1 else v.reshape(-1))
        else:
            arrays.append(np.ravel(v))
    return not arrays or bool(np.isfinite(np.concatenate(arrays)).all())


class SampledLoopGuard:
    """The controller protocol around a Chapter 4 controller, ending the run where the sampled loop has left
    the region in which the law can be sampled (docs/chapter4.md, "Sampling").

    Lemma 17 and Lemma 18 are continuous-time results. Far from the path the laws' attitude loop has a
    closed-loop mode of about k_a |(T_d/m) dV_DI/dz2 + k3 r3d| (up to ~1.4e3 1/s for the printed gains from
    the ch4-global starts), which a zero-order hold of ``hold_s`` resolves only while that rate times hold_s
    stays below 2; beyond, the sampled loop diverges, the body rate growing 5-10 times per update. Near
    lambda hold_s = 2 the hold can also ring and recover (a ch4-global start peaked at 829 rad/s, 3.3 rad per
    250 Hz update, and then converged), so the guard waits for a rate no recovering run comes near: it
    declares the run diverged at the first update whose sample has |omega_B| hold_s > ``TURNS`` x 2 pi
    (the body turns more than five revolutions between two updates), or whose command or signals are not
    finite; from then on it commands zero thrust and torque (zero rate) and leaves the controller alone.
    The episode keeps the log before that time and reports the run as diverged."""

    TURNS = 5.0

    def __init__(self, controller: TorquePathFollower | RatePathFollower, hold_s: float) -> None:
        self.controller = controller
        self.rate_hz = controller.rate_hz
        self.hold_s = float(hold_s)
        self.limit_rad_s = float(self.TURNS * 2.0 * np.pi / self.hold_s)
        self.diverged_at_s: float | None = None
        self.reason: str | None = None
        self._signals: Mapping[str, Array] = {}
        self._fast_check = getattr(controller, "last_update_finite", None)  # the same check, on the law's output

    def update(self, sample: MocapSample) -> Actuation:
        if self.diverged_at_s is None:
            w = np.asarray(sample.omega_B, dtype=float).reshape(-1)
            spin = math.sqrt(w.dot(w))  # = np.linalg.norm, bit for bit
            cmd = self.controller.update(sample)
            self._signals = self.controller.log_signals()
            fast = self._fast_check
            if fast is not None:
                finite = bool(fast())
            else:
                values = [v for k, v in self._signals.items() if k != "yaw_error"]  # nan by design on yaw fallback
                finite = _all_finite([cmd.f_B, cmd.n_B, *values,
                                      *(() if cmd.omega_cmd_B is None else (cmd.omega_cmd_B,))])
            if spin <= self.limit_rad_s and finite:
                return cmd
            self.diverged_at_s = float(sample.t)
            self.reason = (
                f"the sampled loop diverged at t = {sample.t:.3f} s: "
                + (f"|omega_B| = {spin:.3g} rad/s turns the body {spin * self.hold_s / (2 * np.pi):.3g} revolutions "
                   f"between two updates ({1.0 / self.hold_s:g} Hz)" if spin > self.limit_rad_s
                   else "the law's command or signals are not finite")
                + "; the law's fast attitude mode is not resolved by this sampling (docs/chapter4.md, Sampling)")
        rate = None if self.controller.torque else np.zeros(3)
        return Actuation(np.zeros(3), np.zeros(3), rate)

    def log_signals(self) -> Mapping[str, Array]:
        return self._signals

    @property
    def signals(self) -> tuple[Channel, ...]:
        """The guarded controller's declared signals."""
        return tuple(self.controller.signals)


def _before(log: SignalLog, t_end: float) -> SignalLog:
    """The samples of ``log`` with t < t_end (with its declarations)."""
    out = SignalLog(log.channels.values())
    for name in log.names():
        t, v = log.get(name)
        keep = t < t_end
        if keep.any():
            out.extend(name, t[keep], v[keep])
    return out


DIVERGED_NA = ("convergence_time_s", "position_error_final_m", "attitude_error_final_deg", "position_error_rms_m",
               "position_error_max_m", "disturbance_estimate_error", "integral_term_error",
               "disturbance_estimate_error_b2", "gamma_dot_final", "gamma_dot_error_final", "yaw_error_final",
               "position_error_peak_after_disturbance_m", "errors_settled_s")
"""The metrics that are n/a (None) for a diverged run: they describe how a finished run ends."""


PathFollowingConfig = Config  # the name in annotations inside the class, whose attribute Config shadows it


class PathFollowingEpisode:
    """Kind ``path-following``: ``Config`` and the three stages (:mod:`vision_hover.episode.base`).

    A run whose sampled loop diverges (:class:`SampledLoopGuard`) ends as a result, not an error: its log
    stops where the guard stopped the law, ``diverged`` is true with ``diverged_at_s`` and
    ``divergence_reason``, and the metrics of :data:`DIVERGED_NA` are n/a."""

    Config = Config

    @staticmethod
    def simulate(config: PathFollowingConfig, progress: bool = False) -> Simulation:
        """The guarded closed loop (:class:`SampledLoopGuard`) with the thesis disturbance; a diverged
        run's log stops where the guard stopped the law. results: ``diverged_at_s`` (None: it did
        not diverge) and ``divergence_reason``."""
        ctl = build_controller(config)
        guard = SampledLoopGuard(ctl, max(1.0 / config.controller.rate_hz, 1.0 / config.mocap.rate_hz))
        loop_config = with_thesis_disturbance(config, config.thesis_disturbance)
        result = run_truth_fed(loop_config, guard, progress=progress)
        log = result.log
        bad = first_non_finite_state(log)
        if bad is not None and (guard.diverged_at_s is None or bad[1] < guard.diverged_at_s):
            guard.diverged_at_s = bad[1]  # between two updates, before the guard saw it
            guard.reason = (f"the sampled loop diverged at t = {bad[1]:.3f} s: the true state is not finite from "
                            "then on; the law's fast attitude mode is not resolved by this sampling "
                            "(docs/chapter4.md, Sampling)")
        if guard.diverged_at_s is not None:
            if guard.diverged_at_s <= 0.0:
                raise EpisodeError(f"{guard.reason}: the initial state is outside what this sampling resolves")
            log = _before(log, guard.diverged_at_s)
        results: dict[str, Any] = {"diverged_at_s": guard.diverged_at_s, "divergence_reason": guard.reason}
        counts = result.link_counts
        if counts is not None:
            results["link_saturated_fraction"] = counts.saturated_steps / max(counts.steps, 1)
        return Simulation(log, {"real_time_factor": result.real_time_factor}, results)

    @staticmethod
    def score(config: PathFollowingConfig, simulation: Simulation) -> dict[str, Any]:
        metrics = _metrics(config, simulation.log, simulation.timing["real_time_factor"])
        diverged_at = simulation.results["diverged_at_s"]
        metrics["diverged"] = diverged_at is not None
        metrics["diverged_at_s"] = diverged_at
        metrics["divergence_reason"] = simulation.results["divergence_reason"]
        if config.command_link is not None or config.gust is not None:
            x = _experiment_metrics(config, simulation.log, simulation.results)
            if diverged_at is not None:  # figures of how a finished run behaves: n/a
                x = {k: (v if k == "link_saturated_fraction" else None) for k, v in x.items()}
            metrics["experiment"] = x
        if diverged_at is not None:
            metrics["position_error_at_divergence_m"] = metrics["position_error_final_m"]
            metrics.update(dict.fromkeys(DIVERGED_NA))
        return metrics

    @staticmethod
    def report(config: PathFollowingConfig, simulation: Simulation, metrics: dict[str, Any],
               out_dir: Path | None) -> Report:
        figures = [] if out_dir is None else _plots(out_dir, simulation.log, config)
        if metrics["diverged"]:
            return Report([f"DIVERGED: {metrics['divergence_reason']}",
                           f"position error {metrics['position_error_at_divergence_m']:.2f} m at the last update "
                           "before"], figures)
        lines = _summary(config, metrics)
        x = metrics.get("experiment")
        if x is not None:
            lines.append(f"experiment figures: steady-state mean {100 * x['position_error_mean_m']:.2f} cm, max "
                         f"{100 * x['position_error_max_m']:.2f} cm"
                         + ("" if x["link_saturated_fraction"] is None
                            else f"; link saturated {100 * x['link_saturated_fraction']:.1f} % of the steps"))
            if "gust_peak_m" in x:
                half = x["gust_half_return_s"]
                lines.append(f"gust: peak {100 * x['gust_peak_m']:.2f} cm at +{x['gust_time_to_peak_s']:.2f} s, "
                             "half-way back " + ("never" if half is None else f"at +{half:.2f} s")
                             + f"; tilt towards the fan {x['tilt_before_gust_deg'] or float('nan'):.2f} -> "
                             f"{x['tilt_with_gust_deg']:.2f} deg (std {x['tilt_with_gust_std_deg']:.2f})")
        return Report(lines, figures)

    @staticmethod
    def run(config: PathFollowingConfig, out_dir: Path, progress: bool = True, **options: Any) -> EpisodeResult:
        return run_stages(PathFollowingEpisode, config, out_dir, progress)
