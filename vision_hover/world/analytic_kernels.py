"""Compiled (numba) form of the analytic camera's per-frame tests: which landmark disks are wholly
in view (:meth:`~vision_hover.world.analytic_camera.AnalyticCamera.visible`) and which the vehicle
hides in part (:func:`~vision_hover.world.analytic_camera.hidden_landmarks` with
:meth:`~vision_hover.world.vehicle.VehicleShape.hides`), in one call per frame.

The numpy functions stay the readable references; :func:`frame_masks` does the same arithmetic
point by point (same operation order, no fast-math), so its masks equal theirs except where a
sample lies within rounding of a test's boundary (tests/test_analytic_kernels.py checks equality
over random poses, and the masks of the hover episode are unchanged, docs/rendering.md). The per-point
helpers take and return numbers and index the arrays in place: an array view per sample or primitive (with
its reference counting) made the masks twice as slow.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from vision_hover.camera.profile import CameraProfile
from vision_hover.geometry.small_products import dot3, mm3_into, mv3_into
from vision_hover.world.vehicle import VehicleShape

Array = np.ndarray

BOX, CYLINDER = 0, 1


@dataclass(frozen=True)
class VehicleArrays:
    """A :class:`VehicleShape` as flat arrays for the kernel: kind (P,) (BOX or CYLINDER), centre
    (P, 3), R_BL (P, 3, 3), half extents (P, 3), bounding-cone direction (P, 3), angular radius (P,)
    and its cosine, the camera centre camera_B (3,)."""

    kind: Array
    centre: Array
    R_BL: Array
    half: Array
    cone_dir: Array
    cone_rad: Array
    cone_cos: Array
    camera_B: Array
    cone_union: Array

    @classmethod
    def of(cls, vehicle: VehicleShape) -> VehicleArrays:
        direction, radius = vehicle._primitive_cones
        prims = vehicle.primitives
        return cls(
            np.array([BOX if p.kind == "box" else CYLINDER for p in prims], dtype=np.int64),
            np.ascontiguousarray([p.centre_B for p in prims], dtype=float),
            np.ascontiguousarray([p.R_BL for p in prims], dtype=float),
            np.ascontiguousarray([p.half for p in prims], dtype=float),
            np.ascontiguousarray(direction, dtype=float),
            np.ascontiguousarray(radius, dtype=float),
            np.cos(np.asarray(radius, dtype=float)),
            np.ascontiguousarray(vehicle.camera_B, dtype=float),
            union_cone(np.asarray(direction, dtype=float), np.asarray(radius, dtype=float)),
        )

    @classmethod
    def none(cls) -> VehicleArrays:
        """No vehicle: nothing hides anything."""
        z = np.zeros((0, 3))
        return cls(np.zeros(0, np.int64), z, np.zeros((0, 3, 3)), z, z, np.zeros(0), np.zeros(0), np.zeros(3),
                   np.array([0.0, 0.0, 1.0, -2.0]))


UNION_MIN_RAD, UNION_MAX_RAD = 1e-3, 0.5 * math.pi
"""The primitives whose bounding cones :func:`union_cone` covers: angular radius in [1e-3, pi/2] rad (a wider
cone, the apex inside a bounding sphere, is tested on its own for every ray)."""
UNION_MARGIN_RAD = 1e-4
"""The union cone's radius beyond its members' farthest edge: a ray it leaves out lies more than this outside
each member's cone, so each member's own test (to 1e-9 in cos) would leave it out too."""


def union_cone(direction: Array, radius: Array) -> Array:
    """(4,): the axis a (3,) and the cosine of the radius of one cone holding the bounding cones (unit axes
    ``direction`` (P, 3), radii ``radius`` (P,)) of the primitives of radius in [UNION_MIN_RAD, UNION_MAX_RAD],
    with UNION_MARGIN_RAD to spare: the kernel skips those primitives for a ray outside it (their own cone tests
    would all fail: the angle from the ray to a member's axis exceeds the angle to a minus that axis's angle
    to a, by the triangle inequality on the sphere). Cosine -2 (never skip): no members, or a union wider than
    pi - 0.01 rad."""
    members = (radius >= UNION_MIN_RAD) & (radius <= UNION_MAX_RAD)
    axis = direction[members].sum(axis=0) if members.any() else np.zeros(3)
    norm = float(np.linalg.norm(axis))
    if norm < 1e-9:
        return np.array([0.0, 0.0, 1.0, -2.0])
    axis = axis / norm
    theta = float(np.max(np.arccos(np.clip(direction[members] @ axis, -1.0, 1.0)) + radius[members]))
    theta += UNION_MARGIN_RAD
    return np.array([*axis, math.cos(theta) if theta < math.pi - 0.01 else -2.0])


def lens_params(profile: CameraProfile) -> Array:
    """(11,): fx, fy, cx, cy, k1, k2, p1, p2, k3, width, height (the kernel's lens)."""
    k1, k2, p1, p2, k3 = (list(profile.distortion) + [0.0] * 5)[:5]
    return np.array([profile.fx, profile.fy, profile.cx, profile.cy, k1, k2, p1, p2, k3,
                     profile.width, profile.height], dtype=float)


@njit(cache=True, error_model="numpy")
def _to_camera(P: Array, i: int, j: int, p: Array, R: Array) -> tuple[float, float, float]:  # pragma: no cover
    """(P[i, j] - p) @ R for the point P[i, j] (3,) of a (N, k, 3) array, as three numbers (no view of P: the
    kernels run this per sample)."""
    d0, d1, d2 = P[i, j, 0] - p[0], P[i, j, 1] - p[1], P[i, j, 2] - p[2]
    return (d0 * R[0, 0] + d1 * R[1, 0] + d2 * R[2, 0], d0 * R[0, 1] + d1 * R[1, 1] + d2 * R[2, 1],
            d0 * R[0, 2] + d1 * R[1, 2] + d2 * R[2, 2])


@njit(cache=True, error_model="numpy")
def _distorted_px(r0: float, r1: float, r2: float, lens: Array) -> tuple[float, float]:  # pragma: no cover
    """CameraProfile.project(r, distort=True) of one point, the same operations in the same order."""
    x, y = r0 / r2, r1 / r2
    k1, k2, p1, p2, k3 = lens[4], lens[5], lens[6], lens[7], lens[8]
    rr = x * x + y * y
    radial = 1 + k1 * rr + k2 * (rr * rr) + k3 * math.pow(rr, 3.0)
    xd = x * radial + 2 * p1 * x * y + p2 * (rr + 2 * x * x)
    yd = y * radial + p1 * (rr + 2 * y * y) + 2 * p2 * x * y
    return lens[0] * xd + lens[2], lens[1] * yd + lens[3]


@njit(cache=True, error_model="numpy")
def _hides(r0: float, r1: float, r2: float, R_BC: Array, veh_kind: Array, veh_centre: Array, veh_R: Array,
           veh_half: Array, cone_dir: Array, cone_rad: Array, cone_cos: Array, camera_B: Array,
           cone_union: Array) -> bool:  # pragma: no cover
    """VehicleShape.hides for one camera-frame point r = (r0, r1, r2) (numbers, and the vehicle's arrays indexed
    in place: no array view is made per point or primitive)."""
    d0 = r0 * R_BC[0, 0] + r1 * R_BC[0, 1] + r2 * R_BC[0, 2]
    d1 = r0 * R_BC[1, 0] + r1 * R_BC[1, 1] + r2 * R_BC[1, 2]
    d2 = r0 * R_BC[2, 0] + r1 * R_BC[2, 1] + r2 * R_BC[2, 2]
    norm = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
    u0, u1, u2 = d0 / norm, d1 / norm, d2 / norm
    # outside the union of the narrow cones (union_cone): only the wide ones can be hit
    outside_union = u0 * cone_union[0] + u1 * cone_union[1] + u2 * cone_union[2] < cone_union[3]
    for k in range(len(veh_kind)):
        if outside_union and UNION_MIN_RAD <= cone_rad[k] <= UNION_MAX_RAD:
            continue
        c = u0 * cone_dir[k, 0] + u1 * cone_dir[k, 1] + u2 * cone_dir[k, 2]
        c = min(max(c, -1.0), 1.0)
        # the bounding cone, angle = acos(c) <= radius; acos only near the cone's edge (cos is monotonic there)
        cos_rad = cone_cos[k]
        if c < cos_rad - 1e-9 or (c <= cos_rad + 1e-9 and not math.acos(c) <= cone_rad[k]):
            continue
        e0 = camera_B[0] - veh_centre[k, 0]
        e1 = camera_B[1] - veh_centre[k, 1]
        e2 = camera_B[2] - veh_centre[k, 2]
        s_in, s_out = -np.inf, np.inf
        cylinder = veh_kind[k] == CYLINDER
        o0 = o1 = dl0 = dl1 = 0.0
        for j in range(3):
            oj = e0 * veh_R[k, 0, j] + e1 * veh_R[k, 1, j] + e2 * veh_R[k, 2, j]
            dj = d0 * veh_R[k, 0, j] + d1 * veh_R[k, 1, j] + d2 * veh_R[k, 2, j]
            if j == 0:
                o0, dl0 = oj, dj
            elif j == 1:
                o1, dl1 = oj, dj
            if cylinder and j < 2:
                continue
            if dj == 0:
                lo, hi = -np.inf, np.inf
                if abs(oj) > veh_half[k, j]:
                    hi = -np.inf
            else:
                a = (-veh_half[k, j] - oj) / dj
                b = (veh_half[k, j] - oj) / dj
                lo, hi = min(a, b), max(a, b)
            s_in, s_out = max(s_in, lo), min(s_out, hi)
        if cylinder:
            rad = veh_half[k, 0]
            qa = dl0 ** 2 + dl1 ** 2
            qb = 2.0 * (o0 * dl0 + o1 * dl1)
            qc = o0 ** 2 + o1 ** 2 - rad * rad
            disc = qb * qb - 4.0 * qa * qc
            root = math.sqrt(max(disc, 0.0))
            if qa == 0:
                lo = -np.inf if qc <= 0 else np.inf
                hi = np.inf if qc <= 0 else -np.inf
            elif disc < 0:
                lo, hi = np.inf, -np.inf
            else:
                lo, hi = (-qb - root) / (2.0 * qa), (-qb + root) / (2.0 * qa)
            s_in, s_out = max(s_in, lo), min(s_out, hi)
        if s_out >= max(s_in, 0.0) and s_in <= 1.0:
            return True
    return False


@njit(cache=True, error_model="numpy")
def frame_masks(
    rings_W: Array, samples_W: Array, p_WC: Array, R_WC: Array, R_BC: Array, lens: Array, margin: float,
    veh_kind: Array, veh_centre: Array, veh_R: Array, veh_half: Array, cone_dir: Array, cone_rad: Array,
    cone_cos: Array, camera_B: Array, cone_union: Array, shared: bool, visible: Array, hidden: Array,
) -> None:  # pragma: no cover - compiled
    """One frame's masks, written into ``visible`` and ``hidden`` (N,) bool:

    visible[i]: every point of ring i (``rings_W`` (N, k, 3)) lies in front of the camera
    (z > 1e-3) and its distorted pixel at least ``margin`` px inside the image (AnalyticCamera.visible);
    hidden[i]: some sample of disk i (``samples_W`` (N, m, 3)) lies in front, projects inside the
    image, and behind the vehicle (hidden_landmarks). No vehicle primitives: hidden is all False.
    ``shared``: the samples after each disk's first are its ring's points (``samples_W[:, 1:] == rings_W``, as
    :func:`disk_samples_W` makes them with the rings' count), whose camera coordinates and pixels the hidden test
    then takes from the visible test where it computed them (the same numbers)."""
    width, height = lens[9], lens[10]
    n, k = rings_W.shape[0], rings_W.shape[1]
    seen = np.empty((n, k, 5))  # ring point (x, y, z, u, v), where its ring was wholly in front
    have = np.zeros(n, np.bool_)
    for i in range(n):
        front = True
        for j in range(k):
            _, _, z = _to_camera(rings_W, i, j, p_WC, R_WC)
            if not z > 1e-3:
                front = False
                break
        ok = front
        if front:
            ulo, vlo, uhi, vhi = np.inf, np.inf, -np.inf, -np.inf
            for j in range(k):
                x, y, z = _to_camera(rings_W, i, j, p_WC, R_WC)
                u, v = _distorted_px(x, y, z, lens)
                ulo, vlo, uhi, vhi = min(ulo, u), min(vlo, v), max(uhi, u), max(vhi, v)
                seen[i, j, 0], seen[i, j, 1], seen[i, j, 2], seen[i, j, 3], seen[i, j, 4] = x, y, z, u, v
            have[i] = True
            ok = ulo >= margin and vlo >= margin and uhi <= width - 1 - margin and vhi <= height - 1 - margin
        visible[i] = ok
    m = samples_W.shape[1]
    for i in range(samples_W.shape[0]):
        hit = False
        if len(veh_kind):
            for j in range(m):
                if shared and j >= 1 and have[i]:
                    x, y, z, u, v = seen[i, j - 1, 0], seen[i, j - 1, 1], seen[i, j - 1, 2], seen[i, j - 1, 3], \
                        seen[i, j - 1, 4]
                else:
                    x, y, z = _to_camera(samples_W, i, j, p_WC, R_WC)
                    if not z > 1e-3:
                        continue
                    u, v = _distorted_px(x, y, z, lens)
                if not (u >= 0 and v >= 0 and u <= width - 1 and v <= height - 1):
                    continue
                if _hides(x, y, z, R_BC, veh_kind, veh_centre, veh_R, veh_half, cone_dir, cone_rad, cone_cos, camera_B,
                          cone_union):
                    hit = True
                    break
        hidden[i] = hit


def masks(rings_W: Array, samples_W: Array, p_WC: Array, R_WC: Array, R_BC: Array, lens: Array, margin: float,
          vehicle: VehicleArrays, shared: bool = False) -> tuple[Array, Array]:
    """:func:`frame_masks` with new output arrays: (visible, hidden), (N,) bool each."""
    visible = np.empty(len(rings_W), np.bool_)
    hidden = np.empty(len(samples_W), np.bool_)
    v = vehicle
    frame_masks(rings_W, samples_W, np.ascontiguousarray(p_WC, dtype=float), np.ascontiguousarray(R_WC, dtype=float),
                np.ascontiguousarray(R_BC, dtype=float), lens, float(margin), v.kind, v.centre, v.R_BL, v.half,
                v.cone_dir, v.cone_rad, v.cone_cos, v.camera_B, v.cone_union, bool(shared), visible, hidden)
    return visible, hidden


@njit(cache=True, error_model="numpy")
def camera_frame(
    x: Array, angles: Array, c_B: Array, X: Array, f: Array, c: Array, fused: bool, rings_W: Array, samples_W: Array,
    lens: Array, margin: float, veh_kind: Array, veh_centre: Array, veh_R: Array, veh_half: Array, cone_dir: Array,
    cone_rad: Array, cone_cos: Array, camera_B: Array, cone_union: Array, shared: bool, p_WC: Array, R_WC: Array,
    R_BC: Array, true_uv: Array,
    visible: Array, hidden: Array,
) -> None:  # pragma: no cover - compiled
    """One analytic frame from the numpy plant's packed state ``x`` (18,) and gimbal ``angles`` (2,), in one
    call, numpy's products rounded as numpy rounds them (``fused``: :func:`blas_rounding`): the camera pose
    p_WC = p_W + R_WB c_B, R_WC = R_WB R_BC(alpha, beta) (``vision_plant.camera_pose_of``), the mounting
    R_BC = R_WB^T R_WC, the masks (:func:`frame_masks`) and the true undistorted pixels (N, 2) of the landmark
    centres X (N, 3), ((X - p_WC) R_WC)_xy / z * f + c (``AnalyticCamera.observe``)."""
    ca, sa, cb, sb = math.cos(angles[0]), math.sin(angles[0]), math.cos(angles[1]), math.sin(angles[1])
    M = np.empty((3, 3))  # camera.gimbal.R_BC(alpha, beta)
    M[0, 0], M[0, 1], M[0, 2] = cb, 0.0, sb
    M[1, 0], M[1, 1], M[1, 2] = -sa * sb, -ca, sa * cb
    M[2, 0], M[2, 1], M[2, 2] = ca * sb, -sa, -ca * cb
    R_WB = x[6:15].reshape((3, 3))
    mv3_into(R_WB, c_B, p_WC, fused)
    for i in range(3):
        p_WC[i] = x[i] + p_WC[i]
    mm3_into(R_WB, M, R_WC, fused)
    mm3_into(R_WB.T, R_WC, R_BC, fused)
    frame_masks(rings_W, samples_W, p_WC, R_WC, R_BC, lens, margin, veh_kind, veh_centre, veh_R, veh_half,
                cone_dir, cone_rad, cone_cos, camera_B, cone_union, shared, visible, hidden)
    for i in range(X.shape[0]):
        d0, d1, d2 = X[i, 0] - p_WC[0], X[i, 1] - p_WC[1], X[i, 2] - p_WC[2]
        r0 = dot3(d0, R_WC[0, 0], d1, R_WC[1, 0], d2, R_WC[2, 0], fused)
        r1 = dot3(d0, R_WC[0, 1], d1, R_WC[1, 1], d2, R_WC[2, 1], fused)
        r2 = dot3(d0, R_WC[0, 2], d1, R_WC[1, 2], d2, R_WC[2, 2], fused)
        true_uv[i, 0] = r0 / r2 * f[0] + c[0]
        true_uv[i, 1] = r1 / r2 * f[1] + c[1]


@njit(cache=True, error_model="numpy")
def hides_into(r_C: Array, R_BC: Array, veh_kind: Array, veh_centre: Array, veh_R: Array, veh_half: Array,
               cone_dir: Array, cone_rad: Array, cone_cos: Array, camera_B: Array, cone_union: Array,
               out: Array) -> None:  # pragma: no cover - compiled
    """out (M,) bool: VehicleShape.hides of each camera-frame point r_C (M, 3), point by point."""
    for i in range(r_C.shape[0]):
        out[i] = _hides(r_C[i, 0], r_C[i, 1], r_C[i, 2], R_BC, veh_kind, veh_centre, veh_R, veh_half, cone_dir,
                        cone_rad, cone_cos, camera_B, cone_union)


def hides(r_C: Array, R_BC: Array, vehicle: VehicleArrays) -> Array:
    """:func:`hides_into` with a new output: the compiled :meth:`VehicleShape.hides`."""
    out = np.empty(len(r_C), np.bool_)
    v = vehicle
    hides_into(np.ascontiguousarray(r_C, dtype=float), np.ascontiguousarray(R_BC, dtype=float), v.kind, v.centre,
               v.R_BL, v.half, v.cone_dir, v.cone_rad, v.cone_cos, v.camera_B, v.cone_union, out)
    return out
