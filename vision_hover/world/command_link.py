"""(Merge of branches blade and fan: CommandLink (blade) and LinkedPlant (fan), unified in the next commits.)

The radio command link of the Blade mQX setup (Sec. 3.5) between a controller's held command and the vehicle.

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
from dataclasses import dataclass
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
    if settings is None or not getattr(settings, "active", False):  # (merge: kind path-following wraps its own)
        return plant
    rate_max = None if settings.rate_max_deg_s is None else np.radians(np.asarray(settings.rate_max_deg_s, float))
    return CommandLink(plant, settings.period_s, settings.thrust_max_n, rate_max, settings.levels,
                       settings.rate_pole_hz)


# ---- branch fan's model (Sec. 4.4), see the module docstring of that branch

@dataclass(frozen=True)
class LinkSettings:
    """The radio and motors between the controller and the vehicle (module docstring, steps 1-3)."""

    period_s: float | None = None
    thrust_max_n: float | None = None
    rate_max_rad_s: tuple[float, float, float] | None = None
    lag_pole_hz: float | None = None
    lag_rates: bool = True
    start_thrust_n: float = 0.0


@dataclass(frozen=True)
class GustSettings:
    """The fan's world force (module docstring, step 4)."""

    force_W: tuple[float, float, float]
    start_s: float
    rise_s: float = 0.0
    duration_s: float | None = None
    fall_s: float = 0.0
    turbulence_fraction: float = 0.0
    turbulence_time_s: float = 0.1


def gust_factor(t: float, gust: GustSettings) -> float:
    """The gust's mean profile in [0, 1] at time t: 0 before ``start_s``, a linear rise over ``rise_s``, 1 while it
    holds (``duration_s`` after the rise ends; None: for ever), a linear fall over ``fall_s``, 0 after."""
    s = t - gust.start_s
    if s < 0.0:
        return 0.0
    if s < gust.rise_s:
        return s / gust.rise_s
    if gust.duration_s is None:
        return 1.0
    s -= gust.rise_s + gust.duration_s
    if s < 0.0:
        return 1.0
    if s < gust.fall_s:
        return 1.0 - s / gust.fall_s
    return 0.0


class LinkedPlant:
    """``plant`` behind the command link and in the gust (module docstring); serves
    :class:`vision_hover.world.plant.Plant`. ``base_force_W``/``base_start_s``: the scenario's own switched constant
    force (it stays; the gust adds to it); ``rng``: the turbulence's draws."""

    def __init__(self, plant: Plant, link: LinkSettings | None, gust: GustSettings | None,
                 base_force_W: Array, base_start_s: float, rng: np.random.Generator | None = None) -> None:
        self.plant = plant
        self.dt = plant.dt
        self.link = link or LinkSettings()
        self.gust = gust
        self._base = np.asarray(base_force_W, dtype=float).copy()
        self._base_start = float(base_start_s)
        self._rng = rng if rng is not None else np.random.default_rng(0)
        lag = self.link.lag_pole_hz
        self._a = 0.0 if lag is None else math.exp(-2.0 * math.pi * lag * self.dt)
        self._ticks = 0
        self._sent_f = np.zeros(3)
        self._sent_w = np.zeros(3)
        self._y_f = np.array([0.0, 0.0, float(self.link.start_thrust_n)])
        self._y_w = np.asarray(plant.state().omega_B, dtype=float).copy()
        self._turb = np.zeros(3)
        self._force = np.zeros(3)
        self._clipped = False
        self.saturated_steps = 0
        """Steps at which the link clipped the thrust or a rate (a figure for the metrics)."""
        self.steps = 0

    def state(self) -> RigidBodyState:
        return self.plant.state()

    def close(self) -> None:
        self.plant.close()

    def _radio(self, i: int, f_B: Array, omega: Array | None) -> None:
        period = self.link.period_s
        if period is not None and not i * self.dt / period + EVENT_EPS >= self._ticks:
            return
        if period is not None:
            self._ticks += 1
        f = np.asarray(f_B, dtype=float).copy()
        clipped = False
        if self.link.thrust_max_n is not None:
            thrust = min(max(f[2], 0.0), self.link.thrust_max_n)
            clipped = thrust != f[2]
            f[2] = thrust
        self._sent_f = f
        if omega is not None:
            w = np.asarray(omega, dtype=float).copy()
            if self.link.rate_max_rad_s is not None:
                bound = np.asarray(self.link.rate_max_rad_s, dtype=float)
                clipped = clipped or bool(np.any(np.abs(w) > bound))
                w = np.clip(w, -bound, bound)
            self._sent_w = w
        self._clipped = clipped

    def _world_force(self, t: float) -> Array:
        force = self._base if t >= self._base_start else np.zeros(3)
        g = self.gust
        if g is None:
            return force
        mean = np.asarray(g.force_W, dtype=float)
        if g.turbulence_fraction > 0.0:  # exact discretisation of a first-order Gauss-Markov process
            phi = math.exp(-self.dt / g.turbulence_time_s)
            sigma = g.turbulence_fraction * float(np.linalg.norm(mean))
            self._turb = phi * self._turb + sigma * math.sqrt(1.0 - phi * phi) * self._rng.standard_normal(3)
        k = gust_factor(t, g)
        return force + k * (mean + self._turb)

    def advance(self, i0: int, i1: int, f_B: Array, n_B: Array, omega_cmd_B: Array | None = None) -> None:
        a = self._a
        surroundings = getattr(self.plant, "surroundings", None)
        for i in range(i0, i1):
            t = i * self.dt
            self._radio(i, f_B, omega_cmd_B)
            self._y_f = a * self._y_f + (1.0 - a) * self._sent_f
            if omega_cmd_B is not None:
                lag_w = a if self.link.lag_rates else 0.0
                self._y_w = lag_w * self._y_w + (1.0 - lag_w) * self._sent_w
            if self.gust is not None:
                assert surroundings is not None, "the gust needs a plant with surroundings"
                self._force = self._world_force(t)
                surroundings.set_constant_force(self._force, 0.0)
            self.steps += 1
            self.saturated_steps += int(self._clipped)
            self.plant.advance(i, i + 1, self._y_f, n_B, None if omega_cmd_B is None else self._y_w)
