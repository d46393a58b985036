"""Plots of a vision episode, in the spirit of Figs. 6.3-6.5, plus observer error vs truth."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from vision_hover.episode.vision_metrics import attitude_errors_deg
from vision_hover.geometry.frames import world_to_thesis_vector
from vision_hover.geometry.rotations import project_to_so3
from vision_hover.scenarios.vision import VisionScenario
from vision_hover.signal_log import SignalLog


def _save(fig: plt.Figure, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_vision_run(log: SignalLog, config: VisionScenario, out_dir: Path) -> list[Path]:
    """Write position_error.png, centroid_image.png, actuation.png, observer_error.png."""
    out_dir = Path(out_dir)
    figures = []
    t, p = log.get("truth.p_W")
    e_T = np.array([world_to_thesis_vector(pi - np.array([0, 0, config.hover.height])) for pi in p])
    fig, ax = plt.subplots(figsize=(7, 3.5))
    for i, name in enumerate("xyz"):
        ax.plot(t, e_T[:, i], label=f"e_{name}")
    ax.set(xlabel="t [s]", ylabel="position error [m]", title="Inertial position error (thesis frame, cf. Fig. 6.3)")
    ax.grid(True, alpha=0.3)
    ax.legend()
    figures.append(_save(fig, out_dir / "position_error.png"))

    if "est.y_bar_px" in log:
        ty, y = log.get("est.y_bar_px")
        from vision_hover.camera.profile import load_profile

        prof = load_profile(config.camera.profile)
        fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 3.8))
        a1.plot(y[:, 0] - prof.cx, y[:, 1] - prof.cy, "-", lw=1)
        a1.plot([0], [0], "k+", ms=12)
        a1.set(xlabel="u - c_x [px]", ylabel="v - c_y [px]", title="Centroid image (cf. Fig. 6.4)")
        a1.invert_yaxis()
        a1.set_aspect("equal", "datalim")
        a1.grid(True, alpha=0.3)
        a2.plot(ty, y[:, 0] - prof.cx, label="u - c_x")
        a2.plot(ty, y[:, 1] - prof.cy, label="v - c_y")
        a2.set(xlabel="t [s]", ylabel="[px]", title="Centroid image vs time")
        a2.grid(True, alpha=0.3)
        a2.legend()
        figures.append(_save(fig, out_dir / "centroid_image.png"))

    tc, T = log.get("cmd.thrust")
    _, n = log.get("cmd.torque_B")
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
    a1.plot(tc, T)
    a1.axhline(config.vehicle.mass_kg * config.vehicle.gravity_m_s2, color="k", lw=0.8, ls="--", label="m g")
    a1.set(ylabel="thrust T [N]", title="Actuation (cf. Fig. 6.5)")
    a1.legend()
    a1.grid(True, alpha=0.3)
    n_T = np.array([world_to_thesis_vector(ni) for ni in n])
    for i, name in enumerate("xyz"):
        a2.plot(tc, n_T[:, i], label=f"n_{name}")
    a2.set(xlabel="t [s]", ylabel="torque [N m] (thesis body)")
    a2.legend()
    a2.grid(True, alpha=0.3)
    figures.append(_save(fig, out_dir / "actuation.png"))

    te, R_est = log.get("est.R_WB")
    _, R_true = log.get("truth.R_WB")
    _, b_est = log.get("est.bias_B")
    _, b_true = log.get("truth.bias_B")
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
    a1.plot(te, attitude_errors_deg(R_est, R_true), label="observer")
    if "meas.R_WB_image" in log:
        ti, R_img = log.get("meas.R_WB_image")
        idx = np.clip(np.searchsorted(te, ti), 0, len(te) - 1)
        R_img_so3 = np.array([project_to_so3(R.reshape(3, 3)) for R in R_img])
        a1.plot(ti, attitude_errors_deg(R_img_so3, R_true[idx]), ".", ms=2, alpha=0.5, label="image only (R_m)")
    a1.set(ylabel="attitude error [deg]", title="Observer vs ground truth")
    a1.set_yscale("log")
    a1.legend()
    a1.grid(True, alpha=0.3)
    for i, name in enumerate("xyz"):
        a2.plot(te, b_est[:, i] - b_true[:, i], label=f"b~_{name}")
    a2.set(xlabel="t [s]", ylabel="bias error [rad/s]")
    a2.legend()
    a2.grid(True, alpha=0.3)
    figures.append(_save(fig, out_dir / "observer_error.png"))
    return figures
