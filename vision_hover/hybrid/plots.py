"""Figures in the spirit of Figs. 5.7 and 5.13-5.16, a trajectory sketch and an animation."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from vision_hover.hybrid.model import Mode, body_points, gear_A, gear_B
from vision_hover.hybrid.params import Terrain, Vehicle
from vision_hover.hybrid.simulator import Obstacle, SimResult

Array = np.ndarray


def _mark_transitions(ax, times: list[float], modes: list[str]) -> None:
    for t in times:
        ax.axvline(t, color="0.6", lw=0.8, ls="--")
    edges = [0.0, *times]
    for k, m in enumerate(modes):
        ax.text(edges[k], 1.0, f" {m}", transform=ax.get_xaxis_transform(), va="top", fontsize=8,
                color="0.3")


def _ref_series(res: SimResult, v: Vehicle, ter: Terrain) -> dict[str, Array]:
    """Reference alpha (of gear A), theta and forces at every sample (NaN when undefined)."""
    n = len(res.t)
    out = {k: np.full(n, np.nan) for k in ("alpha", "theta", "F1", "F2")}
    for k, (mode, info) in enumerate(zip(res.mode, res.info, strict=True)):
        if "ref" not in info:
            continue
        x = info["ref"]
        if mode is Mode.TL:
            out["theta"][k] = x[0]
        elif mode is Mode.TLs:
            out["alpha"][k], out["theta"][k] = x[0], x[1]
        elif mode is Mode.FF:
            out["alpha"][k] = gear_A(v, ter, *x[:3])[0]
            out["theta"][k] = x[2]
        if not mode.landed:
            out["F1"][k], out["F2"][k] = info["ref_u"]
        else:
            out["F1"][k], out["F2"][k] = x
    return out


def state_figure(res: SimResult, v: Vehicle, ter: Terrain, modes: list[str], times: list[float],
                 path: Path, title: str) -> Path:
    """Fig. 5.7 / 5.13-5.15: gear-A position along the slope, tilt and motor forces vs reference."""
    t = np.asarray(res.t)
    q = np.asarray(res.q)
    F = np.asarray([y[6:8] for y in res.y])
    alpha = np.array([gear_A(v, ter, *qq[:3])[0] for qq in q])
    ref = _ref_series(res, v, ter)
    fig, axes = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
    axes[0].plot(t, alpha, label="alpha (gear A along slope)")
    axes[0].plot(t, ref["alpha"], "--", label="reference")
    axes[0].set_ylabel("m")
    axes[1].plot(t, np.degrees(q[:, 2]), label="theta")
    axes[1].plot(t, np.degrees(ref["theta"]), "--", label="reference")
    axes[1].axhline(np.degrees(-ter.beta), color="k", lw=0.6, label="-beta (level with slope)")
    axes[1].set_ylabel("deg")
    axes[2].plot(t, F[:, 0], label="F1")
    axes[2].plot(t, F[:, 1], label="F2")
    axes[2].plot(t, ref["F1"], "--", lw=0.8, label="F1*")
    axes[2].plot(t, ref["F2"], "--", lw=0.8, label="F2*")
    for b in (v.F_min, v.F_max):
        axes[2].axhline(b, color="r", lw=0.6)
    axes[2].set_ylabel("N")
    axes[2].set_xlabel("t [s]")
    for ax in axes:
        _mark_transitions(ax, times, modes)
        ax.legend(fontsize=7, loc="lower right")
        ax.grid(alpha=0.3)
    axes[0].set_title(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def gear_figure(res: SimResult, v: Vehicle, ter: Terrain, modes: list[str], times: list[float],
                path: Path) -> Path:
    """Fig. 5.16: distance of both landing-gear extremities to the slope."""
    t = np.asarray(res.t)
    q = np.asarray(res.q)
    fig, ax = plt.subplots(figsize=(8, 3.2))
    ax.plot(t, [gear_A(v, ter, *qq[:3])[1] for qq in q], label="gear A")
    ax.plot(t, [gear_B(v, ter, *qq[:3])[1] for qq in q], label="gear B")
    _mark_transitions(ax, times, modes)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("distance to slope [m]")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _draw_scene(ax, v: Vehicle, ter: Terrain, obstacle: Obstacle | None, xlim: tuple[float, float]) -> None:
    xs = np.array(xlim)
    ax.fill_between(xs, xs * np.tan(ter.beta), xs * np.tan(ter.beta) - 2.0, color="0.85")
    ax.plot(xs, xs * np.tan(ter.beta), "k", lw=1)
    if obstacle is not None:
        zb = obstacle.x_min * np.tan(ter.beta) - 2.0
        ax.add_patch(plt.Rectangle((obstacle.x_min, zb), obstacle.x_max - obstacle.x_min,
                                   obstacle.z_max - zb, color="tab:red", alpha=0.5))


def _draw_vehicle(ax, v: Vehicle, q: Array, **kw) -> list:
    p = body_points(v, q[0], q[1], q[2])
    c = np.array(q[:2])
    arts = ax.plot(*np.array([p["M1"], p["M2"]]).T, lw=2, **kw)
    arts += ax.plot(*np.array([p["B"], c, p["A"]]).T, lw=1, **kw)
    return arts


def _limits(q: Array, v: Vehicle) -> tuple[tuple[float, float], tuple[float, float]]:
    pad = v.r + 0.3
    x0, x1 = q[:, 0].min() - pad, q[:, 0].max() + pad
    z0, z1 = q[:, 1].min() - pad, q[:, 1].max() + pad
    return (x0, x1), (z0, z1)


def trajectory_figure(res: SimResult, v: Vehicle, ter: Terrain, obstacle: Obstacle | None,
                      path: Path, title: str) -> Path:
    """The x-z path with the slope, the obstacle and vehicle snapshots (Fig. 5.5/5.12)."""
    q = np.asarray(res.q)
    xlim, zlim = _limits(q, v)
    if obstacle is not None:
        xlim = (min(xlim[0], obstacle.x_min - 0.2), xlim[1])
    fig, ax = plt.subplots(figsize=(7, 5))
    _draw_scene(ax, v, ter, obstacle, xlim)
    ax.plot(q[:, 0], q[:, 1], color="tab:blue", lw=1)
    for k in np.linspace(0, len(q) - 1, 9).astype(int):
        _draw_vehicle(ax, v, q[k], color="tab:blue", alpha=0.35 + 0.65 * k / max(len(q) - 1, 1))
    ax.set_xlim(*xlim)
    ax.set_ylim(*zlim)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("z [m]")
    ax.set_title(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def animation(res: SimResult, v: Vehicle, ter: Terrain, obstacle: Obstacle | None, path: Path,
              fps: int = 20, max_frames: int = 200) -> Path:
    """Animated GIF of the maneuver (imageio), one frame every 1/fps s of simulated time."""
    import imageio.v2 as imageio

    t = np.asarray(res.t)
    q = np.asarray(res.q)
    xlim, zlim = _limits(q, v)
    if obstacle is not None:
        xlim = (min(xlim[0], obstacle.x_min - 0.2), xlim[1])
    frame_t = np.arange(0.0, t[-1] + 1e-9, 1.0 / fps)[:max_frames]
    idx = np.minimum(np.searchsorted(t, frame_t), len(t) - 1)
    fig, ax = plt.subplots(figsize=(5, 4), dpi=80)
    frames = []
    for k, i in enumerate(idx):
        ax.clear()
        _draw_scene(ax, v, ter, obstacle, xlim)
        ax.plot(q[: i + 1, 0], q[: i + 1, 1], color="tab:blue", lw=0.8)
        _draw_vehicle(ax, v, q[i], color="k")
        ax.set_xlim(*xlim)
        ax.set_ylim(*zlim)
        ax.set_aspect("equal")
        ax.set_title(f"t = {frame_t[k]:.2f} s   mode {res.mode[i].value}", fontsize=9)
        fig.canvas.draw()
        # the Agg canvas (matplotlib.use("Agg")); matplotlib's stubs type fig.canvas as the base class
        frames.append(np.asarray(fig.canvas.buffer_rgba())[..., :3].copy())  # type: ignore[attr-defined]
    plt.close(fig)
    imageio.mimsave(path, frames, duration=1.0 / fps, loop=0)
    return path
