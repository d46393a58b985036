"""PyBullet rendering from a calibrated camera, and the lens-distortion warp.

The projection matrix is built from K (off-centre principal point included) rather
than from PyBullet's FOV helper, which assumes a centred one. PyBullet matrices are
column-major; the OpenGL camera looks down -z with y up, so camera frame C (OpenCV)
maps to the OpenGL eye frame by diag(1, -1, -1).

Pipeline of one frame (docs/rendering.md): render a pinhole image on a canvas large
enough to hold every ray the distorted sensor sees, then :class:`DistortionWarp`
resamples it (cv2.remap) onto the sensor grid with the profile's distortion.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import cv2
import numpy as np
import pybullet as pb

from vision_hover.camera.profile import CameraProfile
from vision_hover.errors import ScenarioError

Array = np.ndarray

OPENCV_TO_OPENGL = np.diag([1.0, -1.0, -1.0])

RENDERER_PIXEL_OFFSET: dict[str, tuple[float, float]] = {"tiny": (0.0, 1.0), "egl": (0.5, 0.5)}
"""Sampling convention of each renderer, as (o_x, o_y): OpenCV pixel (u, v) is sampled at
window coordinates x_w = u + o_x and y_w = H - v - o_y (rows flipped to top-down).
TinyRenderer samples at whole-pixel coordinates (o = (0, 1)); EGL at pixel centres, the
OpenGL half-pixel convention (o = (0.5, 0.5)). Verified in tests/test_rendering.py."""


def opengl_projection(
    K: Array, width: int, height: int, near: float, far: float, pixel_offset: tuple[float, float] = (0.0, 1.0)
) -> Array:
    """The 4x4 OpenGL projection (row-major) under which a renderer with sampling convention
    ``pixel_offset`` (see :data:`RENDERER_PIXEL_OFFSET`) draws camera-frame point r_C at the
    OpenCV pixel of K r_C / z, off-centre principal point included."""
    fx, fy, cx, cy = K[0, 0], K[1, 1], K[0, 2], K[1, 2]
    ox, oy = pixel_offset
    P = np.zeros((4, 4))
    P[0, 0] = 2.0 * fx / width
    P[0, 2] = 1.0 - 2.0 * (cx + ox) / width
    P[1, 1] = 2.0 * fy / height
    P[1, 2] = 2.0 * (cy + oy) / height - 1.0
    P[2, 2] = -(far + near) / (far - near)
    P[2, 3] = -2.0 * far * near / (far - near)
    P[3, 2] = -1.0
    return P


def opengl_view(p_WC: Array, R_WC: Array) -> Array:
    """The 4x4 OpenGL view matrix (row-major): world -> OpenGL eye frame of camera C."""
    R_CW = np.asarray(R_WC, dtype=float).T
    V = np.eye(4)
    V[:3, :3] = OPENCV_TO_OPENGL @ R_CW
    V[:3, 3] = -OPENCV_TO_OPENGL @ R_CW @ np.asarray(p_WC, dtype=float)
    return V


def column_major(M: Array) -> list[float]:
    """A 4x4 matrix flattened the way PyBullet reads it."""
    return list(np.asarray(M, dtype=float).flatten(order="F"))


def render_gray(client: int, width: int, height: int, view: Array, projection: list[float], renderer: int) -> Array:
    """One flat-lit, shadowless grayscale (uint8, (height, width)) PyBullet render: ambient 1,
    diffuse 0, specular 0 (docs/rendering.md). ``view`` row-major; ``projection`` column-major."""
    _, _, rgba, _, _ = pb.getCameraImage(
        width,
        height,
        viewMatrix=column_major(view),
        projectionMatrix=projection,
        shadow=0,
        lightAmbientCoeff=1.0,
        lightDiffuseCoeff=0.0,
        lightSpecularCoeff=0.0,
        renderer=renderer,
        flags=pb.ER_NO_SEGMENTATION_MASK,
        physicsClientId=client,
    )
    rgb = np.asarray(rgba, dtype=np.uint8).reshape(height, width, 4)[:, :, :3]
    return cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)


@dataclass(frozen=True)
class Canvas:
    """A pinhole image plane: size [px] and the intrinsics that render onto it."""

    width: int
    height: int
    K: Array


def pinhole_canvas(profile: CameraProfile, margin_px: int = 2) -> Canvas:
    """The smallest pinhole canvas (same focal length) holding the undistorted position of
    every sensor pixel, plus ``margin_px`` for interpolation."""
    w, h = profile.width, profile.height
    border = np.concatenate(
        [
            np.column_stack([np.arange(w), np.zeros(w)]),
            np.column_stack([np.arange(w), np.full(w, h - 1)]),
            np.column_stack([np.zeros(h), np.arange(h)]),
            np.column_stack([np.full(h, w - 1), np.arange(h)]),
        ]
    ).astype(float)
    ideal = profile.undistort_pixels(border)
    u0 = int(np.floor(ideal[:, 0].min())) - margin_px
    v0 = int(np.floor(ideal[:, 1].min())) - margin_px
    u1 = int(np.ceil(ideal[:, 0].max())) + margin_px
    v1 = int(np.ceil(ideal[:, 1].max())) + margin_px
    K = profile.K.copy()
    K[0, 2] -= u0
    K[1, 2] -= v0
    return Canvas(u1 - u0 + 1, v1 - v0 + 1, K)


class DistortionWarp:
    """Resample a pinhole canvas onto the distorted sensor grid (cv2.remap, bilinear)."""

    def __init__(self, profile: CameraProfile, canvas: Canvas) -> None:
        self.profile, self.canvas = profile, canvas

    @cached_property
    def _maps(self) -> tuple[Array, Array]:
        p, c = self.profile, self.canvas
        uu, vv = np.meshgrid(np.arange(p.width, dtype=float), np.arange(p.height, dtype=float))
        ideal = p.undistort_pixels(np.column_stack([uu.ravel(), vv.ravel()]))
        map_x = (ideal[:, 0] + (c.K[0, 2] - p.cx)).reshape(p.height, p.width).astype(np.float32)
        map_y = (ideal[:, 1] + (c.K[1, 2] - p.cy)).reshape(p.height, p.width).astype(np.float32)
        return cv2.convertMaps(map_x, map_y, cv2.CV_16SC2)

    def apply(self, canvas_image: Array) -> Array:
        """The sensor image (H, W) seen through the lens."""
        m1, m2 = self._maps
        return cv2.remap(canvas_image, m1, m2, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)


class PyBulletCamera:
    """Renders what a calibrated, lens-distorted camera at pose (p_WC, R_WC) sees.

    ``renderer``: 'tiny' (TinyRenderer, default) or 'egl' (needs the eglRenderer plugin;
    :func:`load_egl` says clearly when it is unavailable).
    """

    def __init__(
        self, client: int, profile: CameraProfile, renderer: str = "tiny", near: float = 0.05, far: float = 1000.0
    ) -> None:
        if renderer not in RENDERER_PIXEL_OFFSET:
            raise ValueError(f"renderer '{renderer}' unknown; allowed: {', '.join(RENDERER_PIXEL_OFFSET)}")
        self.client, self.profile, self.renderer = client, profile, renderer
        self.canvas = pinhole_canvas(profile)
        self.warp = DistortionWarp(profile, self.canvas)
        self._proj = column_major(
            opengl_projection(
                self.canvas.K, self.canvas.width, self.canvas.height, near, far, RENDERER_PIXEL_OFFSET[renderer]
            )
        )
        self._pb_renderer = pb.ER_TINY_RENDERER if renderer == "tiny" else pb.ER_BULLET_HARDWARE_OPENGL

    def render_pinhole(self, p_WC: Array, R_WC: Array) -> Array:
        """Grayscale (uint8) pinhole image on the canvas."""
        c = self.canvas
        return render_gray(self.client, c.width, c.height, opengl_view(p_WC, R_WC), self._proj, self._pb_renderer)

    def render(self, p_WC: Array, R_WC: Array, R_BC: Array | None = None) -> Array:
        """The noise-free sensor image (H, W) uint8: pinhole render warped by the lens. (``R_BC``
        is not needed: PyBullet draws the vehicle's own URDF visuals.)"""
        return self.warp.apply(self.render_pinhole(p_WC, R_WC))


def load_egl(client: int) -> int:
    """Load PyBullet's EGL renderer plugin into ``client``; one-line ScenarioError if unavailable."""
    import importlib.util

    spec = importlib.util.find_spec("eglRenderer")
    plugin = -1
    if spec is not None and spec.origin:
        plugin = pb.loadPlugin(spec.origin, "_eglRendererPlugin", physicsClientId=client)
    if plugin < 0:
        plugin = pb.loadPlugin("eglRendererPlugin", physicsClientId=client)
    if plugin < 0:
        raise ScenarioError(
            "camera.renderer = 'egl' needs PyBullet's EGL plugin, which did not load on this machine; "
            "allowed here: tiny, roi, opencv, analytic"
        )
    return plugin
