"""The signals the truth-fed loop logs, declared once (docs/log_format.md); each controller
declares its own ``ctrl.*`` signals (:mod:`vision_hover.control.signals`).

Clocks: ``physics`` (every plant step), ``mocap`` (each mocap sample), ``controller`` (each
controller update). Rotations are 3 x 3 here (the vision episode stores them row-major as 9
numbers; the one runner of the architecture issue makes that one convention).
"""

from __future__ import annotations

from vision_hover.signal_log import Channel


def _truth(name: str, shape: tuple[int, ...], units: str, frame: str, text: str) -> Channel:
    return Channel(f"truth.{name}", shape, units, frame, "physics", text)


LOOP_CHANNELS = (
    _truth("p_W", (3,), "m", "W", "true position"),
    _truth("v_W", (3,), "m/s", "W", "true velocity"),
    _truth("R_WB", (3, 3), "1", "W<-B", "true attitude"),
    _truth("omega_B", (3,), "rad/s", "B", "true body rate"),
    _truth("f_B", (3,), "N", "B", "force applied by the actuators (after any lag)"),
    _truth("n_B", (3,), "N m", "B", "torque applied by the actuators (after any lag)"),
    _truth("f_W", (3,), "N", "W", "external force: disturbance and drag"),
    Channel("meas.p_W", (3,), "m", "W", "mocap", "mocap position"),
    Channel("meas.v_W", (3,), "m/s", "W", "mocap", "mocap velocity (backward difference, Sec. 3.5)"),
    Channel("meas.R_WB", (3, 3), "1", "W<-B", "mocap", "mocap attitude"),
    Channel("meas.omega_B", (3,), "rad/s", "B", "mocap", "mocap body rate"),
    Channel("cmd.f_B", (3,), "N", "B", "controller", "commanded body force"),
    Channel("cmd.n_B", (3,), "N m", "B", "controller", "commanded body torque"),
    Channel("cmd.omega_B", (3,), "rad/s", "B", "controller", "commanded body rate (angular-velocity actuation)"),
)
"""What :func:`vision_hover.episode.truth_fed.run_truth_fed` logs for every controller."""


EVAL_CHANNELS = (
    Channel("eval.position_error_m", (), "m", "", "physics", "|p - p*| from the truth (scoring only)"),
    Channel("eval.attitude_error_deg", (), "deg", "", "physics", "angle of R_e from the truth (scoring only)"),
    Channel("eval.V", (), "1", "", "physics", "Lyapunov function of App. A along the true state (scoring only)"),
)
"""Truth-derived scores some kinds add to the log after the run."""
