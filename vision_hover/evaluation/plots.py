"""Figures of an evaluation: attitude error vs time (observer, PnP, gyro only), estimate vs
truth per axis (roll, pitch, yaw of R_WB, scipy 'xyz' Euler angles), gyro bias vs truth."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from scipy.spatial.transform import Rotation

Array = np.ndarray


def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _rpy_deg(R: Array) -> Array:
    if len(R) == 0:
        return np.zeros((0, 3))
    return np.rad2deg(np.unwrap(Rotation.from_matrix(R).as_euler("xyz"), axis=0))


def plot_errors(out: Path, t0: float, series: dict[str, tuple[Array, Array]], t_conv: float | None,
                threshold: float) -> Path:
    """``series``: label -> (t [s], error [deg])."""
    fig, ax = plt.subplots(figsize=(7.5, 3.6))
    styles: dict[str, dict[str, Any]] = {
        "observer": dict(lw=1.6), "PnP per frame": dict(ls="none", marker=".", ms=3),
        "gyro only": dict(lw=1.0, ls="--")}
    for label, (t, e) in series.items():
        ax.plot(t - t0, e, label=label, **styles.get(label, {}))
    ax.axhline(threshold, color="grey", lw=0.8, ls=":", label=f"threshold {threshold:g} deg")
    if t_conv is not None:
        ax.axvline(t_conv, color="k", lw=0.8, ls="-.", label=f"converged at {t_conv:.2f} s")
    ax.set(xlabel="t [s]", ylabel="attitude error [deg]", title="Attitude error against ground truth")
    ax.set_yscale("log")
    ax.grid(True, alpha=0.3, which="both")
    ax.legend(fontsize=8)
    return _save(fig, out / "attitude_error.png")


def plot_axes(out: Path, t0: float, t: Array, R_est: Array, R_true: Array, pnp: tuple[Array, Array]) -> Path:
    fig, axes = plt.subplots(3, 1, figsize=(7.5, 6.4), sharex=True)
    est, true, pnp_rpy = _rpy_deg(R_est), _rpy_deg(R_true), _rpy_deg(pnp[1])
    for i, (ax, name) in enumerate(zip(axes, ("roll", "pitch", "yaw"), strict=True)):
        ax.plot(t - t0, true[:, i], "k", lw=2.2, alpha=0.35, label="truth")
        ax.plot(t - t0, est[:, i], lw=1.2, label="observer")
        if len(pnp_rpy):
            ax.plot(pnp[0] - t0, pnp_rpy[:, i], ".", ms=2.5, label="PnP per frame")
        ax.set_ylabel(f"{name} [deg]")
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=8, ncol=3)
    axes[0].set_title("Attitude R_WB: estimate vs truth ('xyz' Euler angles)")
    axes[-1].set_xlabel("t [s]")
    return _save(fig, out / "attitude_axes.png")


def plot_bias(out: Path, t0: float, t: Array, b_est: Array, b_true: Array) -> Path:
    fig, ax = plt.subplots(figsize=(7.5, 3.4))
    for i, name in enumerate("xyz"):
        line = ax.plot(t - t0, b_est[:, i], label=f"b_hat_{name}")[0]
        ax.plot(t - t0, b_true[:, i], ls="--", color=line.get_color(), label=f"b_{name} (truth)")
    ax.set(xlabel="t [s]", ylabel="gyro bias [rad/s]", title="Gyro bias estimate vs truth (body frame)")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, ncol=3)
    return _save(fig, out / "gyro_bias.png")
