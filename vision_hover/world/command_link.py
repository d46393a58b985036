"""The radio command link of the Blade mQX setup (Sec. 3.5) between a controller's held command and the vehicle.

A :class:`CommandLink` wraps any :class:`~vision_hover.world.plant.Plant` and serves the same protocol.
What it models, each part optional (the settings' ``None`` switches it off):

1. **Transmission period** ``period_s`` (Sec. 3.5: the RF module sends the command "once every 22.5 ms"):
   at each tick of a clock of rate 1 / ``period_s`` (the runner's scheduling rule,
   :func:`vision_hover.systems.runner.due`) the link latches the command the controller holds at that
   step (a controller update at the same step comes first) and the vehicle receives it until the next
   tick: a second zero-order hold, unsynchronised with the controller's.
2. **Command ranges** (Sec. 3.5, identification, Fig. 3.5): the thrust command is ``T / thrust_max_n``
   clipped to [0, 1] (1 <-> about 1.37 N), each body-rate command ``omega_i / rate_max_i`` clipped to
   [-1, 1] (1 <-> 200, 200, 300 deg/s); the vehicle receives the clipped value times its full scale.
   Only the thrust along z_B is mapped (the rate-actuated command is f_B = (0, 0, T)); n_B passes.
3. **Resolution** ``levels``: each normalised command rounded to one of ``levels`` equally spaced values
   over its range (the thesis gives no resolution; off in the built-in scenarios).
4. **Rate response** ``rate_pole_hz``: the body rate follows the received rate command through a
   first-order lag (Sec. 3.5: "the commands issued to the quadrotor are not instantaneously followed ...
   first order dynamic systems with a pole at 1.5 Hz"), y <- a y + (1 - a) u per physics step,
   a = exp(-2 pi f dt), exact for a held input; y starts at the plant's initial body rate. The thrust's
   lag is the plant's own actuator lag (scenario section ``actuators``), after the link.

:func:`with_command_link` returns the plant unchanged when nothing is switched on, so a scenario
without the section flies exactly as before.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Protocol

import numpy as np

from vision_hover.messages import RigidBodyState
from vision_hover.world.plant import Plant

Array = np.ndarray
EVENT_EPS = 1e-9
"""The runner's slack in units of events (:data:`vision_hover.systems.runner.EVENT_EPS`)."""


class CommandLinkSettings(Protocol):
    """What the link reads of its settings (scenario section ``command_link`` of kind ``tracking``,
    :class:`vision_hover.scenarios.tracking.CommandLinkConfig`)."""

    @property
    def period_s(self) -> float | None: ...
    @property
    def thrust_max_n(self) -> float | None: ...
    @property
    def rate_max_deg_s(self) -> Sequence[float] | None: ...
    @property
    def levels(self) -> int | None: ...
    @property
    def rate_pole_hz(self) -> float | None: ...
    @property
    def active(self) -> bool: ...


def due(step: int, count: int, dt: float, rate_hz: float) -> bool:
    """The runner's scheduling rule (:func:`vision_hover.systems.runner.due`; the world layer does not import
    the runner): whether the ``count``-th event of a ``rate_hz`` clock falls at or before ``step``."""
    return step * dt * rate_hz + EVENT_EPS >= count


def quantise(u: Array, low: float, high: float, levels: int | None) -> Array:
    """``u`` clipped to [low, high] and, with ``levels``, rounded to the nearest of ``levels`` equally
    spaced values from ``low`` to ``high``."""
    u = np.clip(np.asarray(u, dtype=float), low, high)
    if levels is None:
        return u
    step = (high - low) / (levels - 1)
    return low + np.round((u - low) / step) * step


class CommandLink:
    """A plant behind the radio link (module docstring); serves :class:`vision_hover.world.plant.Plant`."""

    def __init__(self, plant: Plant, period_s: float | None = None, thrust_max_n: float | None = None,
                 rate_max_rad_s: Array | None = None, levels: int | None = None,
                 rate_pole_hz: float | None = None) -> None:
        self.plant, self.dt = plant, plant.dt
        self.period_s, self.thrust_max_n, self.levels = period_s, thrust_max_n, levels
        self.rate_max = None if rate_max_rad_s is None else np.asarray(rate_max_rad_s, dtype=float)
        self._a = None if rate_pole_hz is None else math.exp(-2.0 * math.pi * rate_pole_hz * self.dt)
        self._rate_y = np.asarray(plant.state().omega_B, dtype=float).copy()
        self._ticks = 0  # link events so far
        self._held: tuple[Array, Array, Array | None] | None = None
        self.n_sent = 0
        self.n_thrust_clipped = 0
        self.n_rate_clipped = 0

    def state(self) -> RigidBodyState:
        return self.plant.state()

    def close(self) -> None:
        self.plant.close()

    def send(self, f_B: Array, n_B: Array, omega_cmd_B: Array | None) -> tuple[Array, Array, Array | None]:
        """What the vehicle receives for the command (f_B, n_B, omega_cmd_B): ranges and resolution (2, 3)."""
        f = np.array(f_B, dtype=float)
        n = np.array(n_B, dtype=float)
        w = None if omega_cmd_B is None else np.array(omega_cmd_B, dtype=float)
        self.n_sent += 1
        if self.thrust_max_n is not None:
            u = f[2] / self.thrust_max_n
            self.n_thrust_clipped += int(not 0.0 <= u <= 1.0)
            f[2] = self.thrust_max_n * float(quantise(np.array(u), 0.0, 1.0, self.levels))
        if w is not None and self.rate_max is not None:
            u = w / self.rate_max
            self.n_rate_clipped += int(np.any(np.abs(u) > 1.0))
            w = self.rate_max * quantise(u, -1.0, 1.0, self.levels)
        return f, n, w

    def _tick_due(self, i: int) -> bool:
        """Whether a link event falls at step ``i`` (several due at once count as one: the same command)."""
        if self.period_s is None:
            return True
        n_due = math.floor(i * self.dt / self.period_s + EVENT_EPS) + 1  # events 0 .. n_due - 1 are due
        fired = n_due > self._ticks
        self._ticks = max(self._ticks, n_due)
        return fired

    def _next_tick(self, i: int, i1: int) -> int:
        """The first step in (i, i1] at which the next link event is due (i1 if none)."""
        if self.period_s is None:
            return i + 1
        rate = 1.0 / self.period_s
        guess = (self._ticks - EVENT_EPS) * self.period_s / self.dt  # the next event's instant, in steps
        if not guess < i1:  # also inf for a period beyond any run
            return i1
        j = max(i + 1, math.ceil(guess) - 1)
        while j < i1 and not due(j, self._ticks, self.dt, rate):
            j += 1
        return j

    def advance(self, i0: int, i1: int, f_B: Array, n_B: Array, omega_cmd_B: Array | None = None) -> None:
        """Steps i0..i1-1; the command (f_B, n_B, omega_cmd_B) is what the controller holds over them."""
        i = i0
        while i < i1:
            if self._tick_due(i) or self._held is None:
                self._held = self.send(f_B, n_B, omega_cmd_B)
            j = self._next_tick(i, i1)
            f, n, w = self._held
            if w is None or self._a is None:
                self.plant.advance(i, j, f, n, w)
            else:  # the body rate follows the received command step by step
                for s in range(i, j):
                    self._rate_y = self._a * self._rate_y + (1.0 - self._a) * w
                    self.plant.advance(s, s + 1, f, n, self._rate_y.copy())
            i = j


def with_command_link(plant: Plant, settings: CommandLinkSettings | None) -> Plant:
    """``plant`` behind the link ``settings`` describe; ``plant`` itself when there are none or all are off."""
    if settings is None or not settings.active:
        return plant
    rate_max = None if settings.rate_max_deg_s is None else np.radians(np.asarray(settings.rate_max_deg_s, float))
    return CommandLink(plant, settings.period_s, settings.thrust_max_n, rate_max, settings.levels,
                       settings.rate_pole_hz)
