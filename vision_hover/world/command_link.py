"""The radio command link of the Blade mQX experiments (Sections 3.5, 4.4) between a controller's held command
and the vehicle.

A :class:`CommandLink` wraps any :class:`~vision_hover.world.plant.Plant` and serves the same protocol.
What it models, each part optional (a setting ``None`` switches it off):

1. **Transmission period** ``period_s`` (Sec. 3.5: the RF module sends the command "once every 22.5 ms"):
   at each tick of a clock of rate 1 / ``period_s`` (the runner's scheduling rule,
   :func:`vision_hover.systems.runner.due`, restated in :func:`due`: the world layer does not import the runner)
   the link latches the command the controller holds at that step (a controller update at the same step comes
   first) and the vehicle receives it until the next tick: a second zero-order hold, unsynchronised with the
   controller's (``controller.rate_hz``). Without a period every command goes through at once.
2. **Command ranges** ``thrust_max_n``, ``rate_max_rad_s`` (Sec. 3.5, identification, Fig. 3.5): the thrust
   command clipped to [0, ``thrust_max_n``] (the normalised command [0, 1] <-> up to about 1.37 N), each body-rate
   command to +-``rate_max_rad_s`` per axis ([-1, 1] <-> 200, 200, 300 deg/s). Only the thrust along z_B is
   mapped (the rate-actuated command is f_B = (0, 0, T)).
3. **Resolution** ``levels``: each normalised command (T / ``thrust_max_n``, omega_i / ``rate_max_i``) rounded to
   one of ``levels`` equally spaced values over its range (the thesis gives no resolution; off in the built-in
   scenarios).
4. **Response lags** ``thrust_pole_hz``, ``rate_pole_hz`` (Sec. 3.5: "the commands issued to the quadrotor are not
   instantaneously followed ... first order dynamic systems with a pole at 1.5 Hz"): the thrust (f_B) and the
   body rate each follow what the vehicle receives through a first-order lag, y <- a y + (1 - a) u per physics
   step, a = exp(-2 pi f dt), exact for a held input. The thrust lag starts at ``thrust_start_n`` (0: a landed
   vehicle whose motors are off; m g: one that hovers when the run starts), the rate lag at the plant's initial
   body rate.

A torque command n_B passes unchanged (the Blade mQX takes thrust and body-rate commands; a torque-actuated
controller, ``omega_cmd_B`` None, still gets the thrust parts). Built from scenario section ``command_link``
(:mod:`vision_hover.scenarios.command_link`); a fan's gust is its own wrapper (:mod:`vision_hover.world.gust`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vision_hover.messages import RigidBodyState
from vision_hover.world.plant import Plant

Array = np.ndarray
EVENT_EPS = 1e-9
"""The runner's slack in units of events (:data:`vision_hover.systems.runner.EVENT_EPS`)."""


def due(step: int, count: int, dt: float, rate_hz: float) -> bool:
    """The runner's scheduling rule (:func:`vision_hover.systems.runner.due`): whether the ``count``-th event of a
    ``rate_hz`` clock falls at or before ``step``."""
    return step * dt * rate_hz + EVENT_EPS >= count


def quantise(u: Array, low: float, high: float, levels: int) -> Array:
    """``u`` clipped to [low, high] and rounded to the nearest of ``levels`` equally spaced values from ``low`` to
    ``high``."""
    u = np.clip(np.asarray(u, dtype=float), low, high)
    step = (high - low) / (levels - 1)
    return low + np.round((u - low) / step) * step


@dataclass
class LinkCounts:
    """What the link counted: transmissions, those whose thrust or rate command it clipped, physics steps, and the
    steps at which the vehicle received a clipped command (thrust or any rate)."""

    sent: int = 0
    thrust_clipped: int = 0
    rate_clipped: int = 0
    steps: int = 0
    saturated_steps: int = 0


class CommandLink:
    """A plant behind the radio link (module docstring); serves :class:`vision_hover.world.plant.Plant`."""

    def __init__(self, plant: Plant, period_s: float | None = None, thrust_max_n: float | None = None,
                 rate_max_rad_s: Array | None = None, levels: int | None = None,
                 thrust_pole_hz: float | None = None, rate_pole_hz: float | None = None,
                 thrust_start_n: float = 0.0) -> None:
        self.plant, self.dt = plant, plant.dt
        self.period_s, self.thrust_max_n, self.levels = period_s, thrust_max_n, levels
        self.rate_max = None if rate_max_rad_s is None else np.asarray(rate_max_rad_s, dtype=float)
        self._rate_hz = None if period_s is None else 1.0 / period_s
        self._a_thrust = None if thrust_pole_hz is None else math.exp(-2.0 * math.pi * thrust_pole_hz * self.dt)
        self._a_rate = None if rate_pole_hz is None else math.exp(-2.0 * math.pi * rate_pole_hz * self.dt)
        self._thrust_y = np.array([0.0, 0.0, float(thrust_start_n)])
        self._rate_y = np.asarray(plant.state().omega_B, dtype=float).copy()
        self._ticks = 0  # link events so far
        self._held: tuple[Array, Array, Array | None] | None = None
        self._held_clipped = False
        self.counts = LinkCounts()

    def state(self) -> RigidBodyState:
        return self.plant.state()

    def close(self) -> None:
        self.plant.close()

    def send(self, f_B: Array, n_B: Array, omega_cmd_B: Array | None) -> tuple[Array, Array, Array | None]:
        """What the vehicle receives for the command (f_B, n_B, omega_cmd_B): ranges and resolution (2, 3)."""
        f = np.array(f_B, dtype=float)
        n = np.array(n_B, dtype=float)
        w = None if omega_cmd_B is None else np.array(omega_cmd_B, dtype=float)
        c = self.counts
        c.sent += 1
        thrust_clipped = rate_clipped = False
        if self.thrust_max_n is not None:
            top = self.thrust_max_n
            thrust_clipped = not 0.0 <= f[2] <= top
            if self.levels is None:
                f[2] = min(max(f[2], 0.0), top)
            else:
                f[2] = top * float(quantise(np.array(f[2] / top), 0.0, 1.0, self.levels))
        if w is not None and self.rate_max is not None:
            top_w = self.rate_max
            rate_clipped = bool(np.any(np.abs(w) > top_w))
            w = np.clip(w, -top_w, top_w) if self.levels is None else top_w * quantise(w / top_w, -1.0, 1.0,
                                                                                        self.levels)
        c.thrust_clipped += int(thrust_clipped)
        c.rate_clipped += int(rate_clipped)
        self._held_clipped = thrust_clipped or rate_clipped
        return f, n, w

    def _tick_due(self, i: int) -> bool:
        """Whether a link event falls at step ``i`` (several due at once count as one: the same command)."""
        if self._rate_hz is None:
            return True
        fired = due(i, self._ticks, self.dt, self._rate_hz)
        if fired:
            self._ticks = math.floor(i * self.dt * self._rate_hz + EVENT_EPS) + 1  # events 0 .. ticks - 1 are due
        return fired

    def _next_tick(self, i: int, i1: int) -> int:
        """The first step in (i, i1] at which the next link event is due (i1 if none)."""
        if self._rate_hz is None:
            return i + 1
        guess = (self._ticks - EVENT_EPS) / self._rate_hz / self.dt  # the next event's instant, in steps
        if not guess < i1:  # also inf for a period beyond any run
            return i1
        j = max(i + 1, math.ceil(guess) - 1)
        while j < i1 and not due(j, self._ticks, self.dt, self._rate_hz):
            j += 1
        return j

    def advance(self, i0: int, i1: int, f_B: Array, n_B: Array, omega_cmd_B: Array | None = None) -> None:
        """Steps i0..i1-1; the command (f_B, n_B, omega_cmd_B) is what the controller holds over them."""
        a_f, a_w = self._a_thrust, self._a_rate
        i = i0
        while i < i1:
            if self._tick_due(i) or self._held is None:
                self._held = self.send(f_B, n_B, omega_cmd_B)
            j = self._next_tick(i, i1)
            f, n, w = self._held
            self.counts.steps += j - i
            self.counts.saturated_steps += (j - i) * int(self._held_clipped)
            if a_f is None and (w is None or a_w is None):
                self.plant.advance(i, j, f, n, w)
            else:  # the responses follow the received command step by step
                for s in range(i, j):
                    f_in, w_in = f, w
                    if a_f is not None:
                        f_in = self._thrust_y = a_f * self._thrust_y + (1.0 - a_f) * f
                    if w is not None and a_w is not None:
                        w_in = self._rate_y = a_w * self._rate_y + (1.0 - a_w) * w
                    self.plant.advance(s, s + 1, f_in, n, w_in)
            i = j
