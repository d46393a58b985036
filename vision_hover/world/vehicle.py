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
from functools import cache, cached_property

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

    def ray_hits(self, directions_B: Array, primitives: tuple[Primitive, ...] | None = None) -> Array:
        """(M,) bool: the camera ray along each direction (M, 3) in B meets the vehicle (or one of
        ``primitives``)."""
        hit = np.zeros(len(directions_B), bool)
        for prim in self.primitives if primitives is None else primitives:
            s_in, s_out = _entry_exit(prim, self.camera_B, directions_B)
            hit |= s_out >= np.maximum(s_in, 0.0)
        return hit

    def hides(self, r_C: Array, R_BC: Array) -> Array:
        """(M,) bool: the vehicle lies between the camera and each point r_C (M, 3) [m, camera frame].
        Each primitive is tested only on the points whose direction lies in its bounding cone."""
        delta = np.asarray(r_C, dtype=float) @ np.asarray(R_BC, dtype=float).T
        hit = np.zeros(len(delta), bool)
        direction, radius = self._primitive_cones
        angle = np.arccos(np.clip((delta / np.linalg.norm(delta, axis=1, keepdims=True)) @ direction.T, -1.0, 1.0))
        for k in np.flatnonzero((angle <= radius).any(axis=0)):
            rows = np.flatnonzero(angle[:, k] <= radius[k])
            s_in, s_out = _entry_exit(self.primitives[k], self.camera_B, delta[rows])
            hit[rows] |= (s_out >= np.maximum(s_in, 0.0)) & (s_in <= 1.0)
        return hit

    @cached_property
    def _primitive_cones(self) -> tuple[Array, Array]:
        return _cones(self.camera_B, self.primitives)

    @cached_property
    def pieces(self) -> tuple[tuple[Primitive, Primitive], ...]:
        """(piece, primitive) pairs: each long primitive cut along its longest axis into boxes
        about twice as long as wide, so that their image extents hug a thin part seen obliquely
        (for windowing only: the pieces' union covers the primitive)."""
        out = []
        for prim in self.primitives:
            k = int(np.argmax(prim.half))
            n = max(1, int(np.ceil(prim.half[k] / (2.0 * np.sort(prim.half)[1]))))
            for i in range(n):
                half = prim.half.copy()
                half[k] = prim.half[k] / n
                offset = np.zeros(3)
                offset[k] = -prim.half[k] + (2 * i + 1) * half[k]
                out.append((Primitive("box", prim.centre_B + prim.R_BL @ offset, prim.R_BL, half), prim))
        return tuple(out)

    @cached_property
    def piece_parent(self) -> tuple[int, ...]:
        """The index into :attr:`primitives` of each piece's primitive."""
        index = {id(prim): k for k, prim in enumerate(self.primitives)}
        return tuple(index[id(prim)] for _, prim in self.pieces)

    @cached_property
    def _piece_corners(self) -> Array:
        return np.stack([_bounding_corners(piece) for piece, _ in self.pieces])

    @cached_property
    def _piece_cones(self) -> tuple[Array, Array]:
        return _cones(self.camera_B, tuple(piece for piece, _ in self.pieces))

    def pieces_in_view(self, R_BC: Array, half_fov: float) -> Array:
        """Indices of the pieces whose bounding cone reaches within ``half_fov`` [rad] of the
        optical axis (the others cannot be in a view of that half-angle)."""
        direction, radius = self._piece_cones
        axis_B = np.asarray(R_BC, dtype=float)[:, 2]
        angle = np.arccos(np.clip(direction @ axis_B, -1.0, 1.0))
        return np.flatnonzero(angle - radius < half_fov)

    def piece_extents(self, R_BC: Array, near: float = 1e-3, pieces: Array | None = None) -> Array:
        """(P, 2, 2): for each of :attr:`pieces` (or of those indexed by ``pieces``), the normalized
        image coordinates (x/z, y/z) bounding what the camera can see of it, [[x0, y0], [x1, y1]]:
        its box clipped to z_C >= ``near`` and projected (NaN: wholly behind). Every ray through
        the part of a piece in front of the camera passes through its rectangle (a convex set in
        front of the camera projects into the hull of its vertices' projections)."""
        corners = self._piece_corners if pieces is None else self._piece_corners[pieces]
        c = (corners - self.camera_B) @ np.asarray(R_BC, dtype=float)  # (P, 8, 3) in C
        a, b = c[:, _EDGES[:, 0]], c[:, _EDGES[:, 1]]  # (P, 12, 3)
        za, zb = a[..., 2] - near, b[..., 2] - near
        cross = za * zb < 0
        with np.errstate(divide="ignore", invalid="ignore"):
            s = np.where(cross, -za / (zb - za), 0.0)
        clipped = a + s[..., None] * (b - a)
        points = np.concatenate([c, clipped], axis=1)  # (P, 20, 3)
        keep = np.concatenate([c[..., 2] >= near, cross], axis=1)
        with np.errstate(divide="ignore", invalid="ignore"):
            xy = points[..., :2] / points[..., 2:3]
        lo = np.where(keep[..., None], xy, np.inf).min(axis=1)
        hi = np.where(keep[..., None], xy, -np.inf).max(axis=1)
        out = np.stack([lo, hi], axis=1)
        out[~keep.any(axis=1)] = np.nan
        return out


def _cones(apex_B: Array, prims: tuple[Primitive, ...]) -> tuple[Array, Array]:
    """Unit directions (P, 3) in B from ``apex_B`` to each primitive's bounding sphere, and the
    sphere's angular radius [rad] (pi when the apex is inside it): every ray from the apex that
    meets a primitive lies in its cone."""
    d = np.array([prim.centre_B for prim in prims]) - apex_B
    dist = np.linalg.norm(d, axis=1)
    rho = np.array([np.linalg.norm(prim.half) for prim in prims])
    return d / dist[:, None], np.where(dist > rho, np.arcsin(np.minimum(rho / dist, 1.0)), np.pi)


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


_SIGNS = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=float)
_EDGES = np.array([(i, j) for i in range(8) for j in range(i + 1, 8) if np.sum(_SIGNS[i] != _SIGNS[j]) == 1])
"""The 12 edges of a box, as pairs of corner indices into _SIGNS."""


def _bounding_corners(prim: Primitive) -> Array:
    """The 8 corners (in B) of the primitive's bounding box (a cylinder's: its square prism)."""
    return prim.centre_B + (_SIGNS * prim.half) @ prim.R_BL.T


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
        if geometry is None:
            raise ValueError(f"URDF link '{link}': a visual without <geometry>")
        box, cyl = geometry.find("box"), geometry.find("cylinder")
        if box is not None:
            prims.append(Primitive("box", xyz, R, _floats(box.get("size"), 3) / 2))
        elif cyl is not None:
            radius, length_text = cyl.get("radius"), cyl.get("length")
            if radius is None or length_text is None:
                raise ValueError(f"URDF link '{link}': a cylinder needs radius and length")
            r, length = float(radius), float(length_text)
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
