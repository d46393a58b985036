"""What the camera sees of its own vehicle: the base's visual shapes of ``rendering/quadrotor.urdf``
as an occluder (docs/rendering.md, "Vehicle").

The URDF is the one description: PyBullet draws its visuals (``tiny``, ``egl``, ``roi``) and
this module reads the same boxes and cylinders, so that the renderers that draw no PyBullet
scene (``opencv``) and the idealized sensor (``analytic``) hide what PyBullet would hide, and
the evaluator can count the landmarks the vehicle hides.

Frames: B the simulator body frame (x forward, y left, z up, origin at the centre of mass);
C the camera frame (z optical axis); ``R_BC`` camera -> body. The camera centre is fixed in B
at :data:`~vision_hover.camera.gimbal.CAMERA_OFFSET_B` (both gimbal joints turn about it), so
whether a camera ray meets the vehicle depends on its direction in B only.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from functools import cache

import numpy as np
from scipy.spatial.transform import Rotation

from vision_hover.camera.gimbal import CAMERA_OFFSET_B
from vision_hover.resources import data_dir

Array = np.ndarray


@dataclass(frozen=True)
class Primitive:
    """A convex visual shape in B: centre [m], rotation R_BL (local -> body), and its extent in
    its local frame: a box's half extents (3,), or a cylinder's (radius, radius, half length)
    with its axis along local z."""

    kind: str  # "box" or "cylinder"
    centre_B: Array
    R_BL: Array
    half: Array


@dataclass(frozen=True)
class VehicleShape:
    """The vehicle's visual primitives and the grey level the flat-lit renderer gives them."""

    primitives: tuple[Primitive, ...]
    grey: int
    camera_B: Array

    def segment_hits(self, origin_B: Array, delta_B: Array) -> Array:
        """(M,) bool: the segment origin_B + s delta_B, s in [0, 1], meets the vehicle
        (origin (3,) or (M, 3), delta (M, 3), both in B)."""
        hit = np.zeros(len(delta_B), bool)
        for prim in self.primitives:
            s_in, s_out = _entry_exit(prim, origin_B, delta_B)
            hit |= (s_out >= np.maximum(s_in, 0.0)) & (s_in <= 1.0)
        return hit

    def ray_hits(self, directions_B: Array) -> Array:
        """(M,) bool: the camera ray along each direction (M, 3) in B meets the vehicle."""
        hit = np.zeros(len(directions_B), bool)
        for prim in self.primitives:
            s_in, s_out = _entry_exit(prim, self.camera_B, directions_B)
            hit |= s_out >= np.maximum(s_in, 0.0)
        return hit

    def hides(self, r_C: Array, R_BC: Array) -> Array:
        """(M,) bool: the vehicle lies between the camera and each point r_C (M, 3) [m, camera frame]."""
        return self.segment_hits(self.camera_B, np.asarray(r_C, dtype=float) @ np.asarray(R_BC, dtype=float).T)

    @property
    def lowest_view_angle(self) -> float:
        """The smallest angle [rad] between straight down (-z of B) and a camera ray that can meet
        the vehicle (a bound from the primitives' corners, for culling pixel rays)."""
        worst = np.pi
        for prim in self.primitives:
            for corner in _bounding_corners(prim):
                d = corner - self.camera_B
                worst = min(worst, float(np.arccos(np.clip(-d[2] / np.linalg.norm(d), -1.0, 1.0))))
        return worst


def _entry_exit(prim: Primitive, origin_B: Array, delta_B: Array) -> tuple[Array, Array]:
    """Parameters s_in <= s_out where the line origin + s delta enters and leaves ``prim``
    (s_in > s_out: it misses)."""
    o = (np.asarray(origin_B, dtype=float) - prim.centre_B) @ prim.R_BL
    d = np.asarray(delta_B, dtype=float) @ prim.R_BL
    o = np.broadcast_to(o, d.shape)
    axes = range(3) if prim.kind == "box" else (2,)
    with np.errstate(divide="ignore", invalid="ignore"):
        s_in = np.full(len(d), -np.inf)
        s_out = np.full(len(d), np.inf)
        for k in axes:  # slabs |o_k + s d_k| <= half_k
            a = (-prim.half[k] - o[:, k]) / d[:, k]
            b = (prim.half[k] - o[:, k]) / d[:, k]
            parallel = d[:, k] == 0
            outside = parallel & (np.abs(o[:, k]) > prim.half[k])
            lo, hi = np.where(parallel, -np.inf, np.minimum(a, b)), np.where(parallel, np.inf, np.maximum(a, b))
            s_in, s_out = np.maximum(s_in, lo), np.minimum(s_out, np.where(outside, -np.inf, hi))
        if prim.kind == "cylinder":  # (o_x + s d_x)^2 + (o_y + s d_y)^2 <= r^2
            r = prim.half[0]
            qa = d[:, 0] ** 2 + d[:, 1] ** 2
            qb = 2.0 * (o[:, 0] * d[:, 0] + o[:, 1] * d[:, 1])
            qc = o[:, 0] ** 2 + o[:, 1] ** 2 - r * r
            disc = qb * qb - 4.0 * qa * qc
            root = np.sqrt(np.maximum(disc, 0.0))
            along = qa == 0  # parallel to the axis: inside the circle or not
            lo = np.where(along, np.where(qc <= 0, -np.inf, np.inf), (-qb - root) / (2.0 * qa))
            hi = np.where(along, np.where(qc <= 0, np.inf, -np.inf), (-qb + root) / (2.0 * qa))
            miss = ~along & (disc < 0)
            s_in = np.maximum(s_in, np.where(miss, np.inf, lo))
            s_out = np.minimum(s_out, np.where(miss, -np.inf, hi))
    return s_in, s_out


def _bounding_corners(prim: Primitive) -> Array:
    signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=float)
    return prim.centre_B + (signs * prim.half) @ prim.R_BL.T


def _floats(text: str | None, n: int, default: float = 0.0) -> Array:
    values = [float(v) for v in text.split()] if text else [default] * n
    if len(values) != n:
        raise ValueError(f"expected {n} numbers, got '{text}'")
    return np.array(values)


def read_vehicle_shape(urdf_text: str, link: str = "base") -> VehicleShape:
    """The visual boxes and cylinders of ``link`` in a URDF document, with their common colour's
    grey level (flat lighting: RGB -> grey like the renderer). Other geometry is refused."""
    import cv2

    root = ET.fromstring(urdf_text)
    node = next((n for n in root.iter("link") if n.get("name") == link), None)
    if node is None:
        raise ValueError(f"URDF has no link '{link}'")
    colours = {m.get("name"): m.find("color") for m in root.iter("material") if m.find("color") is not None}
    prims, greys = [], set()
    for visual in node.findall("visual"):
        origin = visual.find("origin")
        xyz = _floats(origin.get("xyz") if origin is not None else None, 3)
        rpy = _floats(origin.get("rpy") if origin is not None else None, 3)
        R = Rotation.from_euler("xyz", rpy).as_matrix()  # URDF rpy: fixed-axis roll, pitch, yaw
        geometry = visual.find("geometry")
        box, cyl = geometry.find("box"), geometry.find("cylinder")
        if box is not None:
            prims.append(Primitive("box", xyz, R, _floats(box.get("size"), 3) / 2))
        elif cyl is not None:
            r, length = float(cyl.get("radius")), float(cyl.get("length"))
            prims.append(Primitive("cylinder", xyz, R, np.array([r, r, length / 2])))
        else:
            raise ValueError(f"URDF link '{link}': only box and cylinder visuals are modelled")
        material = visual.find("material")
        colour = material.find("color") if material is not None else None
        if colour is None and material is not None:
            colour = colours.get(material.get("name"))
        rgba = _floats(colour.get("rgba") if colour is not None else None, 4, 1.0)
        rgb = np.array([[[round(255 * c) for c in rgba[:3]]]], dtype=np.uint8)
        greys.add(int(cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)[0, 0]))
    if len(greys) != 1:
        raise ValueError(f"URDF link '{link}': the visuals must share one colour (found greys {sorted(greys)})")
    return VehicleShape(tuple(prims), greys.pop(), np.asarray(CAMERA_OFFSET_B, dtype=float))


@cache
def vehicle_shape() -> VehicleShape:
    """The vehicle of ``rendering/quadrotor.urdf``."""
    return read_vehicle_shape((data_dir("rendering") / "quadrotor.urdf").read_text(encoding="utf-8"))
