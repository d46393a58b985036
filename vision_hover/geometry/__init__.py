"""SO(3) helpers, saturation/bump functions and frame conversions."""

from vision_hover.geometry.frames import (
    F_THESIS_FROM_WORLD,
    world_to_thesis_rotation,
    world_to_thesis_vector,
)
from vision_hover.geometry.rotations import (
    Rx,
    Ry,
    Rz,
    angle_between,
    project_to_so3,
    quat_from_rotation,
    rotation_from_quat,
    skew,
    vee,
)
from vision_hover.geometry.saturation import sat, sat_vector, sigma, sigma_prime

__all__ = [
    "F_THESIS_FROM_WORLD",
    "Rx",
    "Ry",
    "Rz",
    "angle_between",
    "project_to_so3",
    "quat_from_rotation",
    "rotation_from_quat",
    "sat",
    "sat_vector",
    "sigma",
    "sigma_prime",
    "skew",
    "vee",
    "world_to_thesis_rotation",
    "world_to_thesis_vector",
]
