"""The landmark scene: a dark ground plane with white landmark disks.

Scene choices (docs/rendering.md): the ground's top face is 2 mm below z = 0 and each
disk's top face lies exactly in z = 0, so the landmark coordinates the observer
uses (Assumption 23, centroid at the origin) are those of the rendered disk centres.
Colours are chosen for flat lighting (ambient 1, diffuse 0, specular 0): the ground
renders at grey 38, the disks at 255, with no shading across a disk.
"""

from __future__ import annotations

import numpy as np
import pybullet as pb

from vision_hover.messages import LandmarkBoard

Array = np.ndarray

GROUND_HALF_EXTENT_M = 500.0
GROUND_RGBA = (0.15, 0.15, 0.15, 1.0)
LANDMARK_RGBA = (1.0, 1.0, 1.0, 1.0)
_DISK_HEIGHT = 0.002


def add_ground(client: int) -> int:
    """A large flat ground slab whose top face is at z = -2 mm; returns its body id."""
    half = [GROUND_HALF_EXTENT_M, GROUND_HALF_EXTENT_M, 0.05]
    col = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=half, physicsClientId=client)
    vis = pb.createVisualShape(pb.GEOM_BOX, halfExtents=half, rgbaColor=GROUND_RGBA, physicsClientId=client)
    return pb.createMultiBody(0.0, col, vis, basePosition=[0, 0, -0.05 - _DISK_HEIGHT], physicsClientId=client)


def add_landmarks(client: int, board: LandmarkBoard) -> list[int]:
    """White disks with top faces in z = 0 centred on the board's points; returns body ids."""
    ids = []
    for (x, y, _), radius in zip(np.asarray(board.points_W, dtype=float), board.radii, strict=True):
        vis = pb.createVisualShape(
            pb.GEOM_CYLINDER, radius=radius, length=_DISK_HEIGHT, rgbaColor=LANDMARK_RGBA, physicsClientId=client
        )
        ids.append(pb.createMultiBody(0.0, -1, vis, basePosition=[x, y, -_DISK_HEIGHT / 2], physicsClientId=client))
    return ids
