"""Shared plots of the truth-fed episodes (PNG, matplotlib Agg; in the spirit of the thesis's figures).

Each function writes one figure to ``path`` and returns the path.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

Array = np.ndarray


def _pyplot() -> Any:
    """matplotlib's pyplot on the Agg backend, imported on the first plot: importing it costs seconds,
    which a study's run process (it imports the episode kinds, and never plots) need not pay."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig: Any, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    _pyplot().close(fig)
    return path


def plot_trajectory_3d(
    path: Path,
    p: Array,
    p_ref: Array | None = None,
    title: str = "trajectory",
    labels: tuple[str, str] = ("vehicle", "reference"),
    points: Array | None = None,
    points_label: str = "landmarks",
) -> Path:
    """3-D trajectory ``p`` (N, 3) [m], optionally against a reference ``p_ref`` (M, 3) or a point (3,),
    and fixed ``points`` (K, 3) such as landmarks; equal axis scales."""
    fig = _pyplot().figure(figsize=(6, 5))
    ax = fig.add_subplot(projection="3d")
    p = np.asarray(p)
    ax.plot(p[:, 0], p[:, 1], p[:, 2], lw=1.2, label=labels[0])
    ax.scatter(*p[0], marker="o", color="k", s=15, label="start")
    shown = [p]
    if p_ref is not None:
        r = np.atleast_2d(np.asarray(p_ref))
        shown.append(r)
        if len(r) == 1:
            ax.scatter(*r[0], marker="*", color="r", s=60, label=labels[1])
        else:
            ax.plot(r[:, 0], r[:, 1], r[:, 2], "r--", lw=1.0, label=labels[1])
    if points is not None:
        q = np.atleast_2d(np.asarray(points))
        shown.append(q)
        ax.scatter(q[:, 0], q[:, 1], q[:, 2], marker="^", color="g", s=20, label=points_label)
    allp = np.vstack(shown)
    centre = 0.5 * (allp.min(axis=0) + allp.max(axis=0))
    half = max(0.5 * float(np.max(allp.max(axis=0) - allp.min(axis=0))), 1e-3)
    for setter, c in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), centre, strict=True):
        setter(c - half, c + half)
    ax.set_box_aspect((1, 1, 1))
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.set_title(title)
    ax.legend(loc="best", fontsize=8)
    return _save(fig, path)


def plot_series(
    path: Path,
    t: Array,
    series: Mapping[str, Array],
    ylabel: str,
    title: str = "",
    bounds: Mapping[str, float] | None = None,
    logy: bool = False,
) -> Path:
    """Time series on one axis: each entry (N,) or (N, k) (components drawn as name[i]);
    optional horizontal ``bounds`` (label -> value) drawn dashed."""
    fig, ax = _pyplot().subplots(figsize=(7, 3.6))
    for name, y in series.items():
        y = np.asarray(y)
        if y.ndim == 1:
            ax.plot(t, y, lw=1.0, label=name)
        else:
            for k in range(y.shape[1]):
                ax.plot(t, y[:, k], lw=1.0, label=f"{name}[{k}]")
    for name, value in (bounds or {}).items():
        ax.axhline(value, ls="--", color="k", lw=0.8)
        ax.text(t[0], value, f" {name}", va="bottom", fontsize=8)
    if logy:
        ax.set_yscale("log")
    ax.set_xlabel("t [s]")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    return _save(fig, path)


def plot_errors(
    path: Path, t: Array, errors: Mapping[str, Array], ylabel: str = "error", title: str = "errors"
) -> Path:
    """Error signals against time (norms or components)."""
    return plot_series(path, t, errors, ylabel, title)


def plot_actuations(
    path: Path,
    t: Array,
    actuations: Mapping[str, Array],
    bounds: Mapping[str, float] | None = None,
    ylabel: str = "actuation",
    title: str = "actuation",
) -> Path:
    """Actuation components and/or norms against time, with the law's bounds drawn dashed."""
    return plot_series(path, t, actuations, ylabel, title, bounds)
