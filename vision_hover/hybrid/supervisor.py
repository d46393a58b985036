"""Supervisor of Section 5.3.4: u(t) = u_{q(t)}(t), q(t) the contact-sensed mode.

On the first entry into a mode the supervisor asks its planner for the maneuver of
that mode (pre-computed for take-off, built from the measured state for landing) and
starts the maneuver's clock; the clock runs only while the vehicle is in that mode, so
a brief excursion (a bounce at lift-off, a chattering contact) resumes the maneuver
where it was left instead of restarting it. Each sample's ``ref_phase`` says whether the
reference is the maneuver itself (tau <= t_f), its hold point (a hover after the last
maneuver) or an overrun (tau > t_f, transition overdue). A mode without a maneuver (an
undesired mode such as LLs during take-off) gets the fallback: hold the last forces (zero
rates in LL/LLs).

Switching dwell (a debounced contact sensor): a sensed mode change is acted on once the
new mode has been sensed for ``dwell_s`` (the supervisor's own mode ``mode`` then
follows; its clock starts at the sensed transition). Until then the previous mode's law
keeps running on the measurement expressed in its own coordinates. Under the Sec. 5.4
noise a held command can cross a guard for less than one supervisor period (the next
command, with a fresh noise draw, crosses back): with ``dwell_s`` = one period such a
crossing no longer switches the law (docs/chapter5.md, "Guard margins and noise").
``dwell_s`` = 0 is the thesis's u(t) = u_q(t)(t).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol

import numpy as np

from vision_hover.hybrid.controllers import tracked_state
from vision_hover.hybrid.model import Mode
from vision_hover.hybrid.params import Terrain, Vehicle
from vision_hover.hybrid.reference import Maneuver
from vision_hover.hybrid.simulator import Command, Measurement
from vision_hover.hybrid.states import native

Array = np.ndarray


class LowLevel(Protocol):
    def __call__(self, y: Array, s: float, ref: Maneuver, tau: float) -> Command: ...


Planner = Callable[[Mode, Measurement, Array], "Maneuver | None"]


class Supervisor:
    """Switches the low-level controllers on the (debounced) sensed mode and feeds their maneuvers."""

    def __init__(self, controllers: dict[Mode, LowLevel], planner: Planner, vehicle: Vehicle,
                 terrain: Terrain, dwell_s: float = 0.0) -> None:
        self.controllers, self.planner = controllers, planner
        self.v, self.ter, self.dwell_s = vehicle, terrain, dwell_s
        self.mode: Mode | None = None
        self.t_enter = 0.0
        self.ref: Maneuver | None = None
        self.last_F = np.zeros(2)
        self.switches: list[tuple[float, Mode]] = []
        self._sensed: Mode | None = None
        self._sensed_since = 0.0
        self._refs: dict[Mode, Maneuver | None] = {}
        self._elapsed: dict[Mode, float] = {}

    def _switch(self, meas: Measurement) -> None:
        t0 = self._sensed_since
        if self.mode is not None:
            self._elapsed[self.mode] = self._elapsed.get(self.mode, 0.0) + t0 - self.t_enter
        self.mode, self.t_enter = meas.mode, t0
        self.switches.append((meas.t, meas.mode))
        if meas.mode not in self._refs:
            self._refs[meas.mode] = self.planner(meas.mode, meas, self.last_F)
        self.ref = self._refs[meas.mode]

    def __call__(self, meas: Measurement) -> Command:
        if meas.mode is not self._sensed:
            self._sensed, self._sensed_since = meas.mode, meas.t
        if meas.mode is not self.mode and (self.mode is None or meas.t - self._sensed_since >= self.dwell_s - 1e-9):
            self._switch(meas)
        mode = self.mode
        assert mode is not None  # the first call switches (self.mode starts None)
        y = meas.y if meas.mode is mode else native(self.v, self.ter, mode, meas.q, meas.y[6:8])
        s = meas.s if meas.mode is mode else 0.0
        tau = self._elapsed.get(mode, 0.0) + meas.t - self.t_enter
        info: dict[str, Any] = {"tau": tau, "ref_mode": mode}
        if self.ref is None or mode not in self.controllers:
            cmd = Command(np.zeros(2), rate=True) if mode.landed else Command(self.last_F.copy())
        else:
            cmd = self.controllers[mode](y, s, self.ref, tau)
            x_ref, u_ref, _ = self.ref(tau)
            phase = "maneuver" if tau <= self.ref.t_f else ("hold" if self.ref.x_hold is not None else "overrun")
            info.update(ref=x_ref, ref_u=u_ref, ref_tf=self.ref.t_f, ref_phase=phase, ref_target=self.ref.target,
                        err_meas=float(np.linalg.norm(tracked_state(mode, y) - x_ref)))
        if not cmd.rate:
            self.last_F = np.asarray(cmd.value, float).copy()
        else:
            self.last_F = meas.y[6:8].copy()
        return Command(cmd.value, cmd.rate, info)


def fixed_plan(maneuvers: dict[Mode, Maneuver]) -> Planner:
    """Planner of pre-computed maneuvers (take-off): the mode's maneuver, or None."""
    def plan(mode: Mode, meas: Measurement, last_F: Array) -> Maneuver | None:
        return maneuvers.get(mode)
    return plan
