"""Numbers of a slope episode: mode sequence, transitions, clearance, tracking, forces."""

from __future__ import annotations

from typing import Any

import numpy as np

from vision_hover.hybrid.config import ToleranceConfig
from vision_hover.hybrid.controllers import tracked_state
from vision_hover.hybrid.model import Mode, gear_A, gear_B
from vision_hover.hybrid.params import Terrain, Vehicle
from vision_hover.hybrid.simulator import HybridSimulator, SimResult

Array = np.ndarray


def dwell_filtered(transitions: list[tuple[float, Mode, Mode]], first: Mode
                   ) -> tuple[list[str], list[float], int]:
    """Mode sequence without zero-duration excursions (A -> B -> A at one instant).

    Such an excursion happens when a held command crosses a guard at a tick and the
    supervisor's reply at the same instant crosses it back: no time is spent in B and
    the state does not move. Returns (modes, transition times, number removed).
    """
    seq: list[tuple[float, Mode]] = [(-np.inf, first)]
    removed = 0
    for t, _, b in transitions:
        if len(seq) >= 2 and seq[-1][0] == t and seq[-2][1] is b:
            seq.pop()
            removed += 1
            continue
        seq.append((t, b))
    return [m.value for _, m in seq], [float(t) for t, _ in seq[1:]], removed


def _scales(mode: Mode, tol: ToleranceConfig) -> Array:
    p, v, a, r, f = tol.position, tol.velocity, tol.angle, tol.rate, tol.force
    return {Mode.LL: [f, f], Mode.LLs: [f, f], Mode.TL: [a, r], Mode.TLs: [p, a, v, r],
            Mode.FF: [p, p, a, v, v, r]}[mode]


def tracking_over_eps(res: SimResult, tol: ToleranceConfig) -> tuple[float, dict[str, float]]:
    """max_t max_i |xi_i - xi*_i| / eps_i over the samples with an active reference (true state)."""
    per_mode: dict[str, float] = {}
    for mode, y, info in zip(res.mode, res.y, res.info, strict=True):
        if "ref" not in info:
            continue
        e = np.abs(tracked_state(mode, y) - info["ref"]) / np.asarray(_scales(mode, tol))
        per_mode[mode.value] = max(per_mode.get(mode.value, 0.0), float(e.max()))
    return (max(per_mode.values()) if per_mode else float("nan")), per_mode


def episode_metrics(sim: HybridSimulator, res: SimResult, v: Vehicle, ter: Terrain,
                    tol: ToleranceConfig, expected: list[str] | None, wall_s: float,
                    duration: float) -> dict[str, Any]:
    """The metrics.json payload of a slope episode (without maneuver data)."""
    modes, times, removed = dwell_filtered(res.transitions, res.mode[0])
    clear = [sim._clearance(q) for q in res.q] if sim.obstacle is not None else []
    err, per_mode = tracking_over_eps(res, tol)
    F = np.array([y[6:8] for y in res.y])
    cmd = [i for i in res.info]
    commanded = np.array([c["cmd"] for c in cmd if "cmd" in c]) if any("cmd" in c for c in cmd) else None
    viol = int(np.sum((v.F_min - 1e-9 > F) | (v.F_max + 1e-9 < F)))
    if commanded is not None and commanded.size:
        viol += int(np.sum((commanded < v.F_min - 1e-9) | (commanded > v.F_max + 1e-9)))
    zA = np.array([gear_A(v, ter, *q[:3])[1] for q in res.q])
    zB = np.array([gear_B(v, ter, *q[:3])[1] for q in res.q])
    return {
        "mode_sequence": modes,
        "transition_times_s": times,
        "mode_sequence_raw": res.mode_sequence,
        "transition_times_raw_s": res.transition_times,
        "zero_dwell_excursions": removed,
        "expected_sequence": expected,
        "sequence_as_designed": None if expected is None else modes == expected,
        "end_reason": res.end_reason,
        "collided": res.end_reason == "collision",
        "min_clearance_m": float(min(clear)) if clear else None,
        "max_tracking_error_over_eps": err,
        "tracking_error_over_eps_by_mode": per_mode,
        "force_bound_violations": viol,
        "F_applied_min_N": float(F.min()),
        "F_applied_max_N": float(F.max()),
        "F_bounds_N": [v.F_min, v.F_max],
        "min_gear_height_m": {"A": float(zA.min()), "B": float(zB.min())},
        "final_state": {"x": float(res.q[-1][0]), "z": float(res.q[-1][1]), "theta": float(res.q[-1][2])},
        "real_time_factor": float(duration / wall_s) if wall_s > 0 else None,
        "flags": dict(res.flags),
    }
