"""Numbers of a slope episode: mode sequence, transitions, clearance, tracking, forces.

The tube figure ``max_tracking_error_over_eps`` is max_t max_i |xi_i - xi*_i| / eps_i over
the samples where a maneuver is tracked within its own horizon (maneuver clock tau in
[0, t_f]), true state, eps from the scenario's ``tolerance`` (docs/chapter5.md, "The ε
of the tube"). The hover held after the last maneuver is scored apart
(``hover_error_over_eps``); time spent in a mode past its maneuver's t_f (a transition
overdue) is ``maneuver_overrun_s``. A maneuver is scored until its designed transition:
the samples of the supervisor's dwell after it (the plant already in the maneuver's
target, the old law still running) lie outside the tracking claim of Props. 20-22, which
holds on [t0, t_s), and across a reset (the touchdown of B sets thetadot = 0) the error
to the old reference is the reset, not tracking; they are reported apart
(``tracking_error_over_eps_after_transition``).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from vision_hover.hybrid.config import ToleranceConfig
from vision_hover.hybrid.controllers import tracked_state
from vision_hover.hybrid.model import Mode, gear_A, gear_B
from vision_hover.hybrid.params import Terrain, Vehicle
from vision_hover.hybrid.simulator import HybridSimulator, SimResult
from vision_hover.hybrid.states import native

Array = np.ndarray
MAX_LISTED = 20  # zero-dwell excursions listed one by one (all are counted)

COMPONENTS = {Mode.LL: ("F1", "F2"), Mode.LLs: ("F1", "F2"), Mode.TL: ("theta", "thetadot"),
              Mode.TLs: ("alpha", "theta", "alphadot", "thetadot"),
              Mode.FF: ("x", "z", "theta", "xdot", "zdot", "thetadot")}


def dwell_filtered(transitions: list[tuple[float, Mode, Mode]], first: Mode, guards: list[str] | None = None
                   ) -> tuple[list[str], list[float], list[dict[str, Any]]]:
    """Mode sequence without zero-duration excursions (A -> B -> A at one instant).

    Such an excursion happens when a held command crosses a guard at a tick and the
    supervisor's reply at the same instant crosses it back: no time is spent in B and
    the state does not move. Returns (modes, transition times, the excursions removed:
    time, modes, the guard into B and the guard back, when ``guards`` are given).
    """
    seq: list[tuple[float, Mode, str | None]] = [(-np.inf, first, None)]
    removed: list[dict[str, Any]] = []
    for k, (t, _, b) in enumerate(transitions):
        guard = guards[k] if guards else None
        if len(seq) >= 2 and seq[-1][0] == t and seq[-2][1] is b:
            _, mid, into = seq.pop()
            removed.append({"t_s": float(t), "modes": f"{b.value}->{mid.value}->{b.value}",
                            "guard": into, "back": guard})
            continue
        seq.append((t, b, guard))
    return [m.value for _, m, _ in seq], [float(t) for t, _, _ in seq[1:]], removed


def _scales(mode: Mode, tol: ToleranceConfig) -> Array:
    p, v, a, r, f = tol.position, tol.velocity, tol.angle, tol.rate, tol.force
    return np.asarray({Mode.LL: [f, f], Mode.LLs: [f, f], Mode.TL: [a, r], Mode.TLs: [p, a, v, r],
                       Mode.FF: [p, p, a, v, v, r]}[mode])


def tracking(res: SimResult, tol: ToleranceConfig, v: Vehicle, ter: Terrain) -> dict[str, Any]:
    """Tube figures of a run (true state against the reference, in units of eps).

    A sample is compared in the coordinates of the mode whose law and maneuver are active
    (``ref_mode``; it differs from the plant's mode during the supervisor's dwell)."""
    by_mode: dict[str, float] = {}
    by_comp: dict[str, dict[str, float]] = {}
    hover: float | None = None
    overrun: dict[str, float] = {}
    u_dev: dict[str, float] = {}
    after: dict[str, float] = {}
    switches: list[tuple[float, str]] = []
    for t, plant, y, q, info in zip(res.t, res.mode, res.y, res.q, res.info, strict=True):
        mode = info.get("ref_mode", plant)
        if not switches or switches[-1][1] != mode.value:
            switches.append((float(t), mode.value))
        if "ref" not in info:
            continue
        y = y if mode is plant else native(v, ter, mode, q, y[6:8])
        e = np.abs(tracked_state(mode, y) - info["ref"]) / _scales(mode, tol)
        phase = info.get("ref_phase", "maneuver")
        key = mode.value
        if plant is not mode and plant is info.get("ref_target"):
            after[key] = max(after.get(key, 0.0), float(e.max()))
            continue
        overrun.setdefault(key, 0.0)
        if phase == "hold":
            hover = max(hover or 0.0, float(e.max()))
            continue
        if phase == "overrun":
            overrun[key] = max(overrun[key], float(info["tau"] - info["ref_tf"]))
            continue
        by_mode[key] = max(by_mode.get(key, 0.0), float(e.max()))
        comp = by_comp.setdefault(key, dict.fromkeys(COMPONENTS[mode], 0.0))
        for name, val in zip(COMPONENTS[mode], e, strict=True):
            comp[name] = max(comp[name], float(val))
        if "cmd" in info and not mode.landed:
            u_dev[key] = max(u_dev.get(key, 0.0), float(np.max(np.abs(info["cmd"] - info["ref_u"]))))
    return {
        "max_tracking_error_over_eps": max(by_mode.values()) if by_mode else None,
        "tracking_error_over_eps_by_mode": by_mode,
        "tracking_error_over_eps_by_component": by_comp,
        "hover_error_over_eps": hover,
        "tracking_error_over_eps_after_transition": after,
        "maneuver_overrun_s": overrun,
        "max_input_deviation_N": u_dev,
        "tracking_eps": tol.model_dump(),
        "supervisor_mode_sequence": [m for _, m in switches],
        "supervisor_switch_times_s": [t for t, _ in switches[1:]],
    }


def episode_metrics(sim: HybridSimulator, res: SimResult, v: Vehicle, ter: Terrain,
                    tol: ToleranceConfig, expected: list[str] | None, wall_s: float,
                    duration: float) -> dict[str, Any]:
    """The metrics.json payload of a slope episode (without maneuver data)."""
    modes, times, removed = dwell_filtered(res.transitions, res.mode[0], res.guards)
    clear = [sim._clearance(q) for q in res.q] if sim.obstacle is not None else []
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
        "transition_guards_raw": list(res.guards),
        "zero_dwell_excursions": len(removed),
        "zero_dwell_excursion_list": removed[:MAX_LISTED],
        "expected_sequence": expected,
        "sequence_as_designed": None if expected is None else modes == expected,
        "end_reason": res.end_reason,
        "collided": res.end_reason == "collision",
        "min_clearance_m": float(min(clear)) if clear else None,
        **tracking(res, tol, v, ter),
        "force_bound_violations": viol,
        "F_applied_min_N": float(F.min()),
        "F_applied_max_N": float(F.max()),
        "F_bounds_N": [v.F_min, v.F_max],
        "min_gear_height_m": {"A": float(zA.min()), "B": float(zB.min())},
        "final_state": {"x": float(res.q[-1][0]), "z": float(res.q[-1][1]), "theta": float(res.q[-1][2])},
        "real_time_factor": float(duration / wall_s) if wall_s > 0 else None,
        "flags": dict(res.flags),
    }
