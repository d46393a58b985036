"""The command path of the Blade mQX experiments (Sections 3.5, 4.4) and a fan gust, around any truth-fed plant.

:class:`LinkedPlant` wraps a :class:`~vision_hover.world.plant.Plant` (numpy or PyBullet, in its surroundings)
and advances it one physics step at a time (t = i dt). Per step, with the controller's command held:

1. **radio** (``link.period_s``): at the first step of each period the link takes the latest controller command
   and holds it for the period (Sec. 3.5: the RF module sends a command "once every 22.5 ms"; the controller's own
   clock, ``controller.rate_hz``, is separate);
2. **saturation**: the thrust to [0, ``thrust_max_n``], each body rate to +-``rate_max_rad_s`` (Sec. 3.5: commands
   [0, 1] and [-1, 1] <-> up to about 1.37 N and 200/200/300 deg/s);
3. **motors** (``lag_pole_hz``): a first-order lag, exact for the held input (y <- a y + (1 - a) u,
   a = exp(-2 pi f dt)), on the thrust and, with ``lag_rates``, on the body rates (Sec. 3.5: "the motors as first
   order dynamic systems with a pole at 1.5 Hz"); the thrust lag starts at ``start_thrust_n`` (a vehicle that was
   hovering when the run starts), the rate lag at the initial body rate;
4. **gust** (:class:`GustSettings`): the world force of the fan, on at ``start_s``, rising linearly over ``rise_s``,
   held for ``duration_s`` (None: to the end), falling over ``fall_s``, with optional turbulence (a first-order
   Gauss-Markov process per world axis, standard deviation ``turbulence_fraction`` x the mean force, correlation
   time ``turbulence_time_s``), added to the scenario's switched constant force. It is written into the inner
   plant's surroundings before each step (:meth:`vision_hover.world.numpy_plant.Surroundings.set_constant_force`),
   so the truth log's world force f_W carries it.

Without a link the command passes unchanged to the plant (only the gust acts). The plant's own actuator lag
(section ``actuators``) still acts on what reaches it; a scenario with a link leaves that off.

A command of a torque-actuated controller (``omega_cmd_B`` None) keeps its torque unlagged and unsaturated: the
link models the Blade mQX, which takes thrust and body-rate commands.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vision_hover.messages import RigidBodyState
from vision_hover.world.plant import Plant

Array = np.ndarray

EVENT_EPS = 1e-9
"""Slack of a radio tick, in periods (as :func:`vision_hover.systems.runner.due`)."""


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
