"""A fan's gust (Sec. 4.4.2), or wind: a world force with onset, rise, hold, fall and turbulence.

:class:`GustForce` is the force itself, one value per physics step (t = i dt): a switched constant force
(``base_force_W`` from ``base_start_s`` on: it stays) plus the gust, ``k(t) (force_W + turbulence)``, where k is
:func:`gust_factor` (0 before ``start_s``, a linear rise over ``rise_s``, 1 for ``duration_s`` (None: for ever), a
linear fall over ``fall_s``) and the turbulence is a first-order Gauss-Markov process per world axis (standard
deviation ``turbulence_fraction`` x |force_W|, correlation time ``turbulence_time_s``, exact discretisation),
drawn every step. Two loops use it:

- the truth-fed loop: :class:`GustPlant` wraps a truth-fed :class:`~vision_hover.world.plant.Plant` (numpy or
  PyBullet) and the :class:`~vision_hover.world.numpy_plant.Surroundings` it flies in, and advances it one
  physics step at a time; before each step it writes the world force into the surroundings
  (:meth:`~vision_hover.world.numpy_plant.Surroundings.set_constant_force`), so the truth log's world force f_W
  carries it. Built from scenario sections ``disturbance`` and ``gust`` (:mod:`vision_hover.scenarios.command_link`);
  a command link (:mod:`vision_hover.world.command_link`) goes around it.
- the vision loop: :meth:`GustForce.sequence` draws the whole run's forces before it starts (the force does not
  depend on the state), which the vision plants apply step by step (:mod:`vision_hover.world.vision_plant`).
  Built from scenario section ``wind`` (:class:`vision_hover.scenarios.sections.WindConfig`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from vision_hover.messages import RigidBodyState
from vision_hover.world.plant import Plant

if TYPE_CHECKING:
    from vision_hover.world.numpy_plant import Surroundings

Array = np.ndarray


@dataclass(frozen=True)
class GustSettings:
    """The fan's mean world force [N] and its time profile and turbulence (module docstring)."""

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


class GustForce:
    """The world force of the module docstring at each physics step of length ``dt``; ``base_force_W`` from
    ``base_start_s`` on, plus ``gust`` (None: none); ``rng``: the turbulence's draws (one (3,) normal per step
    where ``gust.turbulence_fraction`` > 0, none otherwise)."""

    def __init__(self, dt: float, gust: GustSettings | None, base_force_W: Array, base_start_s: float,
                 rng: np.random.Generator) -> None:
        self.dt, self.gust = float(dt), gust
        self._base = np.asarray(base_force_W, dtype=float).copy()
        self._base_start = float(base_start_s)
        self._rng = rng
        self._turb = np.zeros(3)

    def at(self, t: float) -> Array:
        """The world force at step time t (draws the turbulence's next value: call once per step, in order)."""
        force = self._base if t >= self._base_start else np.zeros(3)
        g = self.gust
        if g is None:
            return force.copy()
        mean = np.asarray(g.force_W, dtype=float)
        if g.turbulence_fraction > 0.0:  # exact discretisation of a first-order Gauss-Markov process
            phi = math.exp(-self.dt / g.turbulence_time_s)
            sigma = g.turbulence_fraction * float(np.linalg.norm(mean))
            self._turb = phi * self._turb + sigma * math.sqrt(1.0 - phi * phi) * self._rng.standard_normal(3)
        return force + gust_factor(t, g) * (mean + self._turb)

    def sequence(self, n_steps: int) -> Array:
        """(n_steps, 3): the force at steps 0..n_steps-1 (t = i dt), as :meth:`at` gives them one by one."""
        out = np.empty((int(n_steps), 3))
        for i in range(int(n_steps)):
            out[i] = self.at(i * self.dt)
        return out


class GustPlant:
    """``plant`` in the gust (module docstring); serves :class:`vision_hover.world.plant.Plant`.
    ``surroundings``: the plant's own; ``base_force_W``/``base_start_s``: the scenario's switched constant force
    (it stays; the gust adds to it); ``rng``: the turbulence's draws."""

    def __init__(self, plant: Plant, surroundings: Surroundings, gust: GustSettings, base_force_W: Array,
                 base_start_s: float, rng: np.random.Generator) -> None:
        self.plant, self.dt = plant, plant.dt
        self.surroundings, self.gust = surroundings, gust
        self.force = GustForce(plant.dt, gust, base_force_W, base_start_s, rng)

    def state(self) -> RigidBodyState:
        return self.plant.state()

    def close(self) -> None:
        self.plant.close()

    def world_force(self, t: float) -> Array:
        """The world force at step time t (draws the turbulence's next value: call once per step)."""
        return self.force.at(t)

    def advance(self, i0: int, i1: int, f_B: Array, n_B: Array, omega_cmd_B: Array | None = None) -> None:
        for i in range(i0, i1):
            self.surroundings.set_constant_force(self.world_force(i * self.dt), 0.0)
            self.plant.advance(i, i + 1, f_B, n_B, omega_cmd_B)

