"""The one frame conversion between the simulator and the thesis.

The simulator world ``W`` is PyBullet's: z up, gravity -z; the vehicle body ``B``
is x forward, y left, z up, and thrust acts along +z_B.

Chapters 2-4 and 6 write the vehicle with z down (gravity along +e3, thrust along
-e3 of the body, Section 3.2). Their inertial frame ``T`` and body frame are the
simulator's rotated by pi about x:  ``p_T = F p_W``, ``R_T = F R_WB F`` with
``F = diag(1, -1, -1)`` (F = F^T = F^-1). Every controller written in the thesis
frame converts at its boundary with these functions -- never by flipping signs
inside a law (docs/conventions.md).
"""

from __future__ import annotations

import numpy as np

Array = np.ndarray

F_THESIS_FROM_WORLD = np.diag([1.0, -1.0, -1.0])


def world_to_thesis_vector(v_W: Array) -> Array:
    """A vector in W (or B) expressed in T (or the thesis body frame); an involution."""
    return F_THESIS_FROM_WORLD @ np.asarray(v_W, dtype=float)


def world_to_thesis_rotation(R_WB: Array) -> Array:
    """Body-to-inertial rotation in thesis frames: F R_WB F; an involution."""
    return np.asarray(R_WB, dtype=float) * _F_SIGNS  # F R F flips the signs of entries (i, j) with f_i f_j = -1


_F_SIGNS = np.outer(np.diag(F_THESIS_FROM_WORLD), np.diag(F_THESIS_FROM_WORLD))
"""f_i f_j of F = diag(f): (F R F)_ij = f_i R_ij f_j."""
