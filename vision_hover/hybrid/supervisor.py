"""Supervisor of Section 5.3.4: u(t) = u_{q(t)}(t), q(t) the contact-sensed mode.

On the first entry into a mode the supervisor asks its planner for the maneuver of
that mode (pre-computed for take-off, built from the measured state for landing) and
starts the maneuver's clock; the clock runs only while the vehicle is in that mode, so
a brief excursion (a bounce at lift-off, a chattering contact) resumes the maneuver
where it was left instead of restarting it. A mode without a maneuver (an undesired mode such
as LLs during take-off) gets the fallback: hold the last forces (zero rates in LL/LLs).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol

import numpy as np

from vision_hover.hybrid.controllers import tracked_state
from vision_hover.hybrid.model import Mode
from vision_hover.hybrid.reference import Maneuver
from vision_hover.hybrid.simulator import Command, Measurement

Array = np.ndarray


class LowLevel(Protocol):
    def __call__(self, y: Array, s: float, ref: Maneuver, tau: float) -> Command: ...


Planner = Callable[[Mode, Measurement, Array], "Maneuver | None"]


class Supervisor:
    """Switches the low-level controllers on the measured mode and feeds their maneuvers."""

    def __init__(self, controllers: dict[Mode, LowLevel], planner: Planner) -> None:
        self.controllers, self.planner = controllers, planner
        self.mode: Mode | None = None
        self.t_enter = 0.0
        self.ref: Maneuver | None = None
        self.last_F = np.zeros(2)
        self._refs: dict[Mode, Maneuver | None] = {}
        self._elapsed: dict[Mode, float] = {}

    def __call__(self, meas: Measurement) -> Command:
        if meas.mode is not self.mode:
            if self.mode is not None:
                self._elapsed[self.mode] = self._elapsed.get(self.mode, 0.0) + meas.t - self.t_enter
            self.mode, self.t_enter = meas.mode, meas.t
            if meas.mode not in self._refs:
                self._refs[meas.mode] = self.planner(meas.mode, meas, self.last_F)
            self.ref = self._refs[meas.mode]
        tau = self._elapsed.get(meas.mode, 0.0) + meas.t - self.t_enter
        info: dict[str, Any] = {"tau": tau}
        if self.ref is None or meas.mode not in self.controllers:
            cmd = Command(np.zeros(2), rate=True) if meas.mode.landed else Command(self.last_F.copy())
        else:
            cmd = self.controllers[meas.mode](meas.y, meas.s, self.ref, tau)
            x_ref, u_ref, _ = self.ref(tau)
            info.update(ref=x_ref, ref_u=u_ref, ref_tf=self.ref.t_f,
                        err_meas=float(np.linalg.norm(tracked_state(meas.mode, meas.y) - x_ref)))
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
