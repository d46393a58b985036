"""Where the vision vehicle is at t = 0, for the scenario check that it starts above the ground.

The landmark plane z = 0 is the ground (the landmark disks' top faces; the ground slab's top is
2 mm below). The vehicle is the collision box of ``rendering/quadrotor.urdf`` centred on the
centre of mass, and the camera hangs :data:`~vision_hover.camera.gimbal.CAMERA_OFFSET_B` below it.
"""

from __future__ import annotations

import numpy as np

from vision_hover.camera.gimbal import CAMERA_OFFSET_B
from vision_hover.geometry.rotations import rotation_from_rpy_deg

BODY_HALF_EXTENTS_M = (0.25, 0.25, 0.03)
"""Half extents of the base's collision box in rendering/quadrotor.urdf (0.5 x 0.5 x 0.06 m)."""


def lowest_point_of_vehicle(p_W: tuple[float, float, float],
                            rpy_deg: tuple[float, float, float]) -> tuple[str, float]:
    """(``'camera'`` or ``'body'``, z [m]) of the lowest of the camera centre and the body's
    collision box at the pose of ``initial`` (attitude as the episode builds it: :func:`rotation_from_rpy_deg`)."""
    R = rotation_from_rpy_deg(rpy_deg)
    p = np.asarray(p_W, dtype=float)
    camera_z = float(p[2] + R[2] @ CAMERA_OFFSET_B)
    body_z = float(p[2] - np.abs(R[2]) @ np.asarray(BODY_HALF_EXTENTS_M))
    return ("camera", camera_z) if camera_z <= body_z else ("body", body_z)
