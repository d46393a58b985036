"""A fan's gust (Sec. 4.4.2) around a truth-fed plant: a world force with onset, rise, hold, fall and turbulence.

:class:`GustPlant` wraps a truth-fed :class:`~vision_hover.world.plant.Plant` (numpy or PyBullet) and the
:class:`~vision_hover.world.numpy_plant.Surroundings` it flies in, and advances it one physics step at a time
(t = i dt). Before each step it writes the world force into the surroundings
(:meth:`~vision_hover.world.numpy_plant.Surroundings.set_constant_force`), so the truth log's world force f_W
carries it: the scenario's own switched constant force (section ``disturbance``: it stays) plus the gust,
``k(t) (force_W + turbulence)``, where k is :func:`gust_factor` (0 before ``start_s``, a linear rise over
``rise_s``, 1 for ``duration_s`` (None: for ever), a linear fall over ``fall_s``) and the turbulence is a
first-order Gauss-Markov process per world axis (standard deviation ``turbulence_fraction`` x |force_W|,
correlation time ``turbulence_time_s``, exact discretisation), drawn every step.

Built from scenario section ``gust`` (:mod:`vision_hover.scenarios.command_link`); a command link
(:mod:`vision_hover.world.command_link`) goes around it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vision_hover.messages import RigidBodyState
from vision_hover.world.numpy_plant import Surroundings
from vision_hover.world.plant import Plant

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


class GustPlant:
    """``plant`` in the gust (module docstring); serves :class:`vision_hover.world.plant.Plant`.
    ``surroundings``: the plant's own; ``base_force_W``/``base_start_s``: the scenario's switched constant force
    (it stays; the gust adds to it); ``rng``: the turbulence's draws."""

    def __init__(self, plant: Plant, surroundings: Surroundings, gust: GustSettings, base_force_W: Array,
                 base_start_s: float, rng: np.random.Generator) -> None:
        self.plant, self.dt = plant, plant.dt
        self.surroundings, self.gust = surroundings, gust
        self._base = np.asarray(base_force_W, dtype=float).copy()
        self._base_start = float(base_start_s)
        self._rng = rng
        self._turb = np.zeros(3)

    def state(self) -> RigidBodyState:
        return self.plant.state()

    def close(self) -> None:
        self.plant.close()

    def world_force(self, t: float) -> Array:
        """The world force at step time t (draws the turbulence's next value: call once per step)."""
        force = self._base if t >= self._base_start else np.zeros(3)
        g = self.gust
        mean = np.asarray(g.force_W, dtype=float)
        if g.turbulence_fraction > 0.0:  # exact discretisation of a first-order Gauss-Markov process
            phi = math.exp(-self.dt / g.turbulence_time_s)
            sigma = g.turbulence_fraction * float(np.linalg.norm(mean))
            self._turb = phi * self._turb + sigma * math.sqrt(1.0 - phi * phi) * self._rng.standard_normal(3)
        return force + gust_factor(t, g) * (mean + self._turb)

    def advance(self, i0: int, i1: int, f_B: Array, n_B: Array, omega_cmd_B: Array | None = None) -> None:
        for i in range(i0, i1):
            self.surroundings.set_constant_force(self.world_force(i * self.dt), 0.0)
            self.plant.advance(i, i + 1, f_B, n_B, omega_cmd_B)
