"""The analytic camera: landmark disks projected exactly, no PyBullet (for fast sweeps).

Two forms, both from the true camera pose (R_WC: camera C -> world W, p_WC [m]):
- :class:`AnalyticCamera`: skips images altogether and returns the perception output type,
  :class:`~vision_hover.messages.LandmarkObservation`: each landmark centre's true
  undistorted pixel plus Gaussian noise (sigma [px]), valid only when the whole disk is in
  front of the camera and inside the image (its lens-distorted boundary at least
  ``margin_px`` from the edges), like the image pipeline's border rule; optional random
  dropouts. Ids are always right: this is the idealized sensor.
- :class:`AnalyticRenderer`: ``render(p_WC, R_WC, R_BC)`` draws the lens-distorted frame with
  OpenCV (:func:`render_board`) -- a drop-in for the PyBullet camera inside
  :class:`~vision_hover.world.sensors.CameraSensor` when the perception pipeline should run
  but PyBullet rendering is too slow.

Both see the vehicle as PyBullet draws it (:mod:`vision_hover.world.vehicle`, the URDF's
visuals) when given the camera mounting R_BC (camera -> body): the renderer paints every pixel
whose ray meets the vehicle in the vehicle's grey (pixel-centre sampling), and the analytic
camera drops a landmark whose disk the vehicle hides in part (:func:`hidden_landmarks`).

:func:`render_board`: each landmark disk's boundary circle is projected exactly through the
profile's pinhole and lens-distortion model (a dense polygon in the distorted image), filled
at ``supersample`` x the resolution in a window around it and box-filtered down, so each
pixel holds its area coverage (``supersample=1`` samples each pixel at its centre, like an
aliased rasterizer). Pixel convention: OpenCV, centre of the top-left pixel at (0, 0).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from vision_hover.camera.profile import CameraProfile
from vision_hover.messages import LandmarkBoard, LandmarkObservation
from vision_hover.world.analytic_kernels import VehicleArrays, camera_frame, lens_params, masks
from vision_hover.world.vehicle import VehicleShape

Array = np.ndarray

GROUND_LEVEL = 38
DISK_LEVEL = 255
_SHIFT = 8  # fixed-point fraction bits for cv2.fillPoly


def circle_points_W(center_W: Array, radius: float, n: int = 256) -> Array:
    """(n, 3) points on a horizontal circle of ``radius`` [m] about ``center_W``."""
    th = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    c = np.asarray(center_W, dtype=float)
    return np.column_stack([c[0] + radius * np.cos(th), c[1] + radius * np.sin(th), np.full(n, c[2])])


def to_camera(points_W: Array, R_WC: Array, p_WC: Array) -> Array:
    """Camera-frame coordinates (N, 3) of world points (N, 3)."""
    return (np.asarray(points_W, dtype=float) - np.asarray(p_WC, dtype=float)) @ np.asarray(R_WC, dtype=float)


def fill_polygon(image: Array, poly_uv: Array, level: float, supersample: int = 8) -> None:
    """Blend ``level`` into ``image`` (float32 HxW, in place) over the polygon (M, 2) [px],
    weighted by each pixel's area coverage (estimated on a supersample x grid)."""
    h, w = image.shape
    u0 = max(int(np.floor(poly_uv[:, 0].min())) - 1, 0)
    v0 = max(int(np.floor(poly_uv[:, 1].min())) - 1, 0)
    u1 = min(int(np.ceil(poly_uv[:, 0].max())) + 2, w)
    v1 = min(int(np.ceil(poly_uv[:, 1].max())) + 2, h)
    if u1 <= u0 or v1 <= v0:
        return
    s = supersample
    fine = np.zeros(((v1 - v0) * s, (u1 - u0) * s), np.uint8)
    # coarse pixel u covers [u - 0.5, u + 0.5); fine pixel centres sit at (k + 0.5)/s - 0.5
    f = _shrink_half_pixel(((poly_uv - [u0, v0]) + 0.5) * s - 0.5)
    cv2.fillPoly(fine, [np.round(f * (1 << _SHIFT)).astype(np.int32)], 255, cv2.LINE_8, _SHIFT)
    cover: Array = fine.astype(np.float32) / 255.0
    if s > 1:
        cover = cv2.resize(cover, (u1 - u0, v1 - v0), interpolation=cv2.INTER_AREA)
    win = image[v0:v1, u0:u1]
    win += (level - win) * cover


def _shrink_half_pixel(poly: Array) -> Array:
    """Offset a dense counter- or clockwise polygon inwards so that cv2.fillPoly, which fills
    every pixel whose centre lies within half a pixel (per axis) of the outline, fills about
    the pixels whose centres lie inside the original outline."""
    d = np.roll(poly, -1, axis=0) - np.roll(poly, 1, axis=0)
    n = np.column_stack([d[:, 1], -d[:, 0]]) / np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-12)
    area2 = np.sum(poly[:, 0] * np.roll(poly[:, 1], -1) - np.roll(poly[:, 0], -1) * poly[:, 1])
    n *= -np.sign(area2) if area2 != 0 else 1.0  # n points inwards
    return poly + n * 0.5 * (np.abs(n[:, :1]) + np.abs(n[:, 1:]))


@dataclass(frozen=True)
class ImageDisk:
    """An extra disk drawn in image space (a spurious bright blob, or a dark occluder):
    centre (u, v) [distorted px], radius [px], grey level."""

    u: float
    v: float
    radius: float
    level: float


def render_board(
    profile: CameraProfile,
    board: LandmarkBoard,
    R_WC: Array,
    p_WC: Array,
    *,
    supersample: int = 8,
    ground: float = GROUND_LEVEL,
    disk: float = DISK_LEVEL,
    extras: tuple[ImageDisk, ...] = (),
    polygon_vertices: int = 256,
) -> Array:
    """A lens-distorted uint8 frame (H, W) of the board's disks on a uniform ground, plus
    ``extras`` drawn on top in order. Disks not entirely in front of the camera are skipped."""
    img = np.full((profile.height, profile.width), float(ground), np.float32)
    for x_W, radius in zip(np.asarray(board.points_W, dtype=float), board.radii, strict=True):
        r_C = to_camera(circle_points_W(x_W, radius, polygon_vertices), R_WC, p_WC)
        if np.any(r_C[:, 2] <= 1e-3):
            continue
        poly = profile.project(r_C, distort=True)
        fill_polygon(img, poly, disk, supersample)
    for e in extras:
        th = np.linspace(0.0, 2.0 * np.pi, 64, endpoint=False)
        fill_polygon(
            img, np.column_stack([e.u + e.radius * np.cos(th), e.v + e.radius * np.sin(th)]), e.level, supersample
        )
    return np.clip(np.round(img), 0, 255).astype(np.uint8)


def true_centres_px(profile: CameraProfile, board: LandmarkBoard, R_WC: Array, p_WC: Array) -> Array:
    """Undistorted (pinhole) pixels (N, 2) of the landmark centres: the accuracy truth."""
    return profile.project(to_camera(board.points_W, R_WC, p_WC), distort=False)


def disk_samples_W(board: LandmarkBoard, n: int = 32) -> Array:
    """(N, n + 1, 3): each landmark disk's centre and n points of its rim, in W."""
    X = np.asarray(board.points_W, dtype=float)
    return np.stack([np.vstack([x, circle_points_W(x, r, n)]) for x, r in zip(X, board.radii, strict=True)])


def hidden_landmarks(
    profile: CameraProfile, samples_W: Array, vehicle: VehicleShape, R_WC: Array, p_WC: Array, R_BC: Array
) -> Array:
    """(N,) bool: some sample of disk i (``samples_W`` (N, k, 3), :func:`disk_samples_W`) lies in
    front of the camera, inside the image, and behind the vehicle (truth, for the analytic
    camera and the evaluator)."""
    n, k = samples_W.shape[:2]
    r_C = to_camera(samples_W.reshape(-1, 3), R_WC, p_WC)
    front = r_C[:, 2] > 1e-3
    inside = np.zeros(len(r_C), bool)
    if front.any():
        uv = profile.project(r_C[front], distort=True)
        inside[front] = (uv[:, 0] >= 0) & (uv[:, 1] >= 0) & (uv[:, 0] <= profile.width - 1) & (
            uv[:, 1] <= profile.height - 1)
    hidden = np.zeros(len(r_C), bool)
    if inside.any():
        hidden[inside] = vehicle.hides(r_C[inside], R_BC)
    return np.any(hidden.reshape(n, k), axis=1)


_NO_VEHICLE = VehicleArrays.none()


class AnalyticCamera:
    """Noisy exact projections of the landmark centres as a LandmarkObservation."""

    def __init__(
        self,
        profile: CameraProfile,
        board: LandmarkBoard,
        rng: np.random.Generator,
        noise_px: float = 0.1,
        margin_px: float = 1.0,
        dropout: float = 0.0,
        boundary_points: int = 32,
        vehicle: VehicleShape | None = None,
    ) -> None:
        if noise_px < 0 or not 0.0 <= dropout <= 1.0:
            raise ValueError("AnalyticCamera: noise_px must be >= 0 and dropout in [0, 1]")
        self.profile, self.board, self.rng, self.vehicle = profile, board, rng, vehicle
        self.noise_px, self.margin_px, self.dropout = float(noise_px), float(margin_px), float(dropout)
        self._X = np.asarray(board.points_W, dtype=float)
        self._rings = np.stack(
            [circle_points_W(x, r, boundary_points) for x, r in zip(self._X, board.radii, strict=True)]
        )
        self._samples = disk_samples_W(board, boundary_points)
        self._shared = bool(np.array_equal(self._samples[:, 1:], self._rings))  # analytic_kernels.frame_masks
        self._lens = lens_params(profile)
        self._vehicle_arrays = VehicleArrays.of(vehicle) if vehicle is not None else VehicleArrays.none()
        self.last_hidden: Array | None = None
        self.last_true_uv: Array | None = None
        """(N, 2): the true undistorted pixels of the landmark centres at the last observation (all of them)."""
        self._f, self._c = np.array([profile.fx, profile.fy]), np.array([profile.cx, profile.cy])
        self._p_WC, self._R_WC, self._R_BC = np.empty(3), np.empty((3, 3)), np.empty((3, 3))  # observe_plant's

    def load_kernels(self) -> None:
        """Compile or load the compiled masks and :meth:`observe_plant`'s kernel (numba) on a view from above,
        drawing no noise: before a timed loop."""
        masks(self._rings, self._samples, np.array([0.0, 0.0, 1.0]), np.diag([1.0, -1.0, -1.0]),
              np.diag([1.0, -1.0, -1.0]), self._lens, self.margin_px, self._vehicle_arrays)
        x, v, n = np.zeros(18), self._vehicle_arrays, len(self._X)
        x[2], x[6:15] = 1.0, np.eye(3).reshape(9)
        camera_frame(x, np.zeros(2), np.zeros(3), self._X, self._f, self._c, True, self._rings, self._samples,
                     self._lens, self.margin_px, v.kind, v.centre, v.R_BL, v.half, v.cone_dir, v.cone_rad, v.cone_cos,
                     v.camera_B, v.cone_union, self._shared, self._p_WC, self._R_WC, self._R_BC, np.empty((n, 2)),
                     np.empty(n, np.bool_), np.empty(n, np.bool_))

    def visible(self, p_WC: Array, R_WC: Array) -> Array:
        """(N,) bool: disk i entirely in front of the camera and inside the image."""
        prof, m = self.profile, self.margin_px
        n, k = self._rings.shape[:2]
        r_C = to_camera(self._rings.reshape(-1, 3), R_WC, p_WC).reshape(n, k, 3)
        front = np.flatnonzero((r_C[..., 2] > 1e-3).all(axis=1))
        out = np.zeros(n, bool)
        if len(front):  # all rings in one projection (elementwise: the same numbers as one ring at a time)
            uv = prof.project(r_C[front].reshape(-1, 3), distort=True).reshape(len(front), k, 2)
            lo, hi = uv.min(axis=1), uv.max(axis=1)
            out[front] = (lo >= m).all(axis=1) & (hi[:, 0] <= prof.width - 1 - m) & (hi[:, 1] <= prof.height - 1 - m)
        return out

    def observe(self, t: float, p_WC: Array, R_WC: Array, R_BC: Array | None = None) -> LandmarkObservation:
        """The observation at time t [s] from the true pose; with the mounting R_BC, a landmark the
        vehicle hides in part is not valid (:attr:`last_hidden` keeps that mask, (N,) bool, for the
        evaluation's truth; None without R_BC or a vehicle)."""
        with_vehicle = self.vehicle is not None and R_BC is not None
        # one compiled call for both masks (analytic_kernels.frame_masks; visible() and hidden_landmarks()
        # are its numpy references)
        valid, hidden = masks(self._rings, self._samples, p_WC, R_WC,
                              R_BC if with_vehicle and R_BC is not None else np.eye(3),
                              self._lens, self.margin_px,
                              self._vehicle_arrays if with_vehicle else _NO_VEHICLE, self._shared)
        # the true undistorted pixels of every centre: profile.project(to_camera(X), distort=False), the same
        # operations (a row of X @ R_WC does not depend on the other rows)
        r_C = (self._X - p_WC) @ R_WC
        return self._observation(t, valid, hidden if with_vehicle else None,
                                 r_C[:, :2] / r_C[:, 2:3] * self._f + self._c)

    def observe_plant(self, t: float, x: Array, angles: Array, camera_B: Array, fused: bool) -> LandmarkObservation:
        """:meth:`observe` at the camera pose of the numpy plant's packed state ``x`` (18,) and gimbal ``angles``
        (2,) (camera centre ``camera_B`` in the body, ``vision_plant.camera_pose_of``), its mounting
        R_BC = R_WB^T R_WC: the pose, the masks and the true pixels in one compiled call
        (:func:`analytic_kernels.camera_frame`, numpy's products rounded as numpy does: ``fused``, from
        :func:`~vision_hover.geometry.small_products.blas_rounding`)."""
        v = self._vehicle_arrays if self.vehicle is not None else _NO_VEHICLE
        n = len(self._X)
        truth_all = np.empty((n, 2))
        valid, hidden = np.empty(n, np.bool_), np.empty(n, np.bool_)
        camera_frame(x, angles, camera_B, self._X, self._f, self._c, fused, self._rings, self._samples, self._lens,
                     self.margin_px, v.kind, v.centre, v.R_BL, v.half, v.cone_dir, v.cone_rad, v.cone_cos,
                     v.camera_B, v.cone_union, self._shared, self._p_WC, self._R_WC, self._R_BC, truth_all, valid,
                     hidden)
        return self._observation(t, valid, hidden if self.vehicle is not None else None, truth_all)

    def _observation(self, t: float, valid: Array, hidden: Array | None, truth_all: Array) -> LandmarkObservation:
        """The observation of a frame from its masks (``hidden`` None: no vehicle) and the true pixels (N, 2)."""
        self.last_hidden = hidden
        if hidden is not None:
            valid &= ~hidden
        if self.dropout > 0:
            valid &= self.rng.random(len(valid)) >= self.dropout
        self.last_true_uv = truth_all
        n = int(np.count_nonzero(valid))
        noise = self.rng.normal(0.0, self.noise_px, (n, 2)) if self.noise_px > 0 and n else 0.0
        if n == len(valid):  # all in view: no masked rows
            uv = truth_all + noise
        else:
            uv = np.full((len(valid), 2), np.nan)
            if n:
                uv[valid] = truth_all[valid] + noise
        return LandmarkObservation(t, uv, valid, n_blobs=n, n_rejected=0)


class AnalyticRenderer:
    """``render(p_WC, R_WC, R_BC)``: the lens-distorted uint8 frame (H, W) drawn with OpenCV from
    the exact disk boundaries (``supersample`` x area coverage; 1: pixel-centre sampling), and
    with the mounting R_BC the vehicle over them (pixel-centre sampling)."""

    def __init__(
        self, profile: CameraProfile, board: LandmarkBoard, supersample: int = 4, vehicle: VehicleShape | None = None
    ) -> None:
        self.profile, self.board, self.supersample, self.vehicle = profile, board, int(supersample), vehicle
        self._rays_C: Array | None = None

    def pixel_rays_C(self) -> Array:
        """(H, W, 3) camera-frame rays (x/z, y/z, 1) through the sensor's pixel centres (lens undone)."""
        if self._rays_C is None:
            p = self.profile
            uu, vv = np.meshgrid(np.arange(p.width, dtype=float), np.arange(p.height, dtype=float))
            ideal = p.undistort_pixels(np.column_stack([uu.ravel(), vv.ravel()]))
            rays = np.column_stack([(ideal[:, 0] - p.cx) / p.fx, (ideal[:, 1] - p.cy) / p.fy, np.ones(len(ideal))])
            self._rays_C = rays.reshape(p.height, p.width, 3)
            self._ray_bounds = rays[:, :2].min(axis=0), rays[:, :2].max(axis=0)
            self._half_fov = float(np.arccos(np.min(1.0 / np.linalg.norm(rays, axis=1))))  # widest pixel ray
        return self._rays_C

    def vehicle_mask(self, R_BC: Array) -> Array:
        """(H, W) bool: the pixels whose ray meets the vehicle. Each primitive is tested only over
        the pixel windows holding the images of its pieces (:attr:`VehicleShape.pieces`): the
        rectangle of normalized coordinates bounding a piece (:meth:`VehicleShape.image_extent`),
        clipped to the sensor's, whose lens-distorted boundary bounds its window (the lens model
        is monotonic, docs/camera.md)."""
        p, v = self.profile, self.vehicle
        if v is None:
            raise ValueError("vehicle_mask: this renderer was built without a vehicle")
        rays = self.pixel_rays_C()
        lo, hi = self._ray_bounds
        mask = np.zeros((p.height, p.width), bool)
        near = v.pieces_in_view(R_BC, self._half_fov)
        if len(near) == 0:
            return mask
        ext = v.piece_extents(R_BC, pieces=near)
        ext[:, 0] = np.maximum(ext[:, 0], lo)
        ext[:, 1] = np.minimum(ext[:, 1], hi)
        inside = np.all(ext[:, 0] <= ext[:, 1], axis=1)  # NaN compares False: behind
        seen, ext = near[inside], ext[inside]
        if len(seen) == 0:
            return mask
        s = np.linspace(0.0, 1.0, 16)
        (x0, y0), (x1, y1) = ext[:, 0].T, ext[:, 1].T
        xs, ys = x0[:, None] + s * (x1 - x0)[:, None], y0[:, None] + s * (y1 - y0)[:, None]
        edge = np.concatenate([np.stack([xs, np.broadcast_to(y0[:, None], xs.shape)], -1),
                               np.stack([xs, np.broadcast_to(y1[:, None], xs.shape)], -1),
                               np.stack([np.broadcast_to(x0[:, None], ys.shape), ys], -1),
                               np.stack([np.broadcast_to(x1[:, None], ys.shape), ys], -1)], axis=1)
        uv = p.project(np.concatenate([edge, np.ones((*edge.shape[:2], 1))], -1).reshape(-1, 3), distort=True)
        uv = uv.reshape(len(seen), -1, 2)
        corner0 = np.maximum(np.floor(uv.min(axis=1)).astype(int) - 1, 0)
        corner1 = np.minimum(np.ceil(uv.max(axis=1)).astype(int) + 2, [p.width, p.height])
        R = np.asarray(R_BC, dtype=float)
        candidates: dict[int, Array] = {}  # primitive -> the union of its pieces' windows
        for j, (u0, v0), (u1, v1) in zip(seen, corner0, corner1, strict=True):
            if u1 > u0 and v1 > v0:
                k = v.piece_parent[j]
                if k not in candidates:
                    candidates[k] = np.zeros((p.height, p.width), bool)
                candidates[k][v0:v1, u0:u1] = True
        flat_rays, flat_mask = rays.reshape(-1, 3), mask.reshape(-1)
        for k, window in candidates.items():
            idx = np.flatnonzero(window)
            flat_mask[idx] |= v.ray_hits(flat_rays[idx] @ R.T, (v.primitives[k],))
        return mask

    def render(self, p_WC: Array, R_WC: Array, R_BC: Array | None = None) -> Array:
        img = render_board(self.profile, self.board, R_WC, p_WC, supersample=self.supersample)
        if self.vehicle is not None and R_BC is not None:
            img[self.vehicle_mask(R_BC)] = self.vehicle.grey
        return img
