"""Common metrics of the truth-fed episodes (names as in metrics.json).

Every function takes plain arrays (time [s] of shape (N,), samples of shape (N,) or (N, k))
so that each episode kind computes its error signal its own way and reports it alike.
Vector samples are reduced to their Euclidean norm per row.
"""

from __future__ import annotations

import numpy as np

Array = np.ndarray


def _norms(x: Array) -> Array:
    x = np.asarray(x, dtype=float)
    return np.abs(x) if x.ndim == 1 else np.linalg.norm(x.reshape(len(x), -1), axis=1)


def window_mask(t: Array, window: tuple[float, float]) -> Array:
    """Boolean mask of the samples with window[0] <= t <= window[1] [s]."""
    t = np.asarray(t, dtype=float)
    return (t >= window[0]) & (t <= window[1])


def position_error_rms_m(t: Array, error: Array, window: tuple[float, float]) -> float:
    """RMS of ||error|| [m] over the steady-state ``window`` (start, end) [s]; nan if empty."""
    e = _norms(error)[window_mask(t, window)]
    return float(np.sqrt(np.mean(e**2))) if e.size else float("nan")


def position_error_max_m(t: Array, error: Array, window: tuple[float, float]) -> float:
    """Maximum of ||error|| [m] over ``window`` [s]; nan if empty."""
    e = _norms(error)[window_mask(t, window)]
    return float(np.max(e)) if e.size else float("nan")


def convergence_time_s(t: Array, error: Array, threshold: float) -> float:
    """First time [s] after which ||error|| stays below ``threshold`` to the end; nan if it never settles."""
    t = np.asarray(t, dtype=float)
    above = np.flatnonzero(_norms(error) >= threshold)
    if above.size == 0:
        return float(t[0])
    if above[-1] == len(t) - 1:
        return float("nan")
    return float(t[above[-1] + 1])


def bound_violations(values: Array, bound: float, strict: bool = True) -> int:
    """Number of samples whose norm breaks ``bound``: ||x|| >= bound if ``strict`` (a proven
    strict inequality ||x|| < bound), else ||x|| > bound."""
    n = _norms(values)
    return int(np.count_nonzero(n >= bound if strict else n > bound))


def min_thrust_n(thrust: Array) -> float:
    """Smallest thrust [N] of a run (thrust samples of shape (N,))."""
    return float(np.min(np.asarray(thrust, dtype=float)))


def real_time_factor(sim_time_s: float, wall_time_s: float) -> float:
    """Simulated seconds per wall-clock second."""
    return float(sim_time_s / wall_time_s) if wall_time_s > 0 else float("inf")


def steady_state_window(duration_s: float, start_s: float) -> tuple[float, float]:
    """The window (start_s, duration_s) used for steady-state figures; checks start < duration."""
    if not 0 <= start_s < duration_s:
        raise ValueError(f"steady-state window start {start_s} s must lie in [0, {duration_s}) s")
    return float(start_s), float(duration_s)
