"""The one plant protocol: a vehicle stepped at a fixed physics rate, advanced over hold intervals.

Every closed loop (the vision episode, every truth-fed kind) drives a :class:`Plant` through the
runner (:mod:`vision_hover.systems.runner`): between two events it calls
``advance(i0, i1, f_B, n_B, omega_cmd_B)`` — physics steps i0..i1-1 (t = i dt) with the command
held — and reads ``state()`` at an event. Four classes serve it, two per engine:

- truth-fed: :class:`vision_hover.world.numpy_plant.NumpyPlant` (one compiled call per interval)
  and :class:`vision_hover.world.numpy_plant.SteppedPlant` (PyBullet stepped from Python), both in
  the scenario's surroundings (actuator lag, drag, switched force) and writing truth rows;
- vision: :class:`vision_hover.world.vision_plant.NumpyVisionPlant` and
  :class:`vision_hover.world.pybullet_plant.PyBulletPlant`, which add the pan-tilt gimbal and the
  camera pose (:class:`vision_hover.world.vision_plant.VisionPlant`).

Frames: simulator W (z up) and B (x forward, z up); f_B [N], n_B [N m], omega_cmd_B [rad/s] (None:
torque actuated; given: the body rate is set to it at each step, the angular-velocity-actuated
vehicle of Chapters 3-4).

A vision plant may also be given a world force per physics step (the wind, row i for step i: :func:`force_steps`,
:func:`force_rows`).
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from vision_hover.messages import RigidBodyState

Array = np.ndarray


class Plant(Protocol):
    """A vehicle at a fixed physics step ``dt`` [s] (module docstring)."""

    dt: float

    def state(self) -> RigidBodyState:
        """The rigid-body state now (a copy)."""
        ...

    def advance(self, i0: int, i1: int, f_B: Array, n_B: Array, omega_cmd_B: Array | None = None) -> None:
        """Physics steps i0..i1-1 with the body force f_B, torque n_B [and body-rate command] held."""
        ...

    def close(self) -> None:
        """Release what the plant holds."""
        ...


def force_steps(world_force: Array | None) -> Array | None:
    """A per-step world force (steps, 3) [N] as the float64 C array the vision plants index by step (None: none)."""
    if world_force is None:
        return None
    f = np.ascontiguousarray(world_force, dtype=np.float64)
    if f.ndim != 2 or f.shape[1] != 3:
        raise ValueError(f"world_force must be (steps, 3), one world force per physics step, not {f.shape}")
    return f


def force_rows(world_force: Array, i0: int, i1: int) -> Array:
    """Rows i0..i1-1 of a per-step world force (the steps of one advance), refused where it has no row."""
    if not 0 <= i0 <= i1 <= len(world_force):
        raise ValueError(f"physics steps {i0}..{i1 - 1}: the world force is given for steps 0..{len(world_force) - 1}")
    return world_force[i0:i1]
