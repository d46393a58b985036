"""Region-of-interest rendering: only windows around the landmark disks, at native scale.

For each landmark whose disk is in front of the camera, the sensor window is the bounding
box of its lens-distorted boundary plus ``margin_px``. The pinhole canvas region that the
lens warp reads for that window is rendered alone through a *cropped* projection matrix
(the canvas K with the principal point shifted by the region's origin: same pixel grid,
same sampling convention), then warped with the very fixed-point maps of the full-frame
:class:`~vision_hover.world.renderer.DistortionWarp`, sliced and offset by whole pixels.
Pixels inside a window therefore equal the full-frame render's; outside them the image is
the ground's grey (no sky, nothing else: only the landmarks are visible there anyway).

The windows come from the true pose the renderer is asked to draw (it is the simulated
world, not perception), so no perception state leaks into rendering.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
import pybullet as pb

from vision_hover.camera.profile import CameraProfile
from vision_hover.world.renderer import (
    RENDERER_PIXEL_OFFSET,
    PyBulletCamera,
    column_major,
    opengl_projection,
    opengl_view,
    render_gray,
)
from vision_hover.world.scene import GROUND_RGBA, LandmarkBoard

Array = np.ndarray


@dataclass(frozen=True)
class Window:
    """A sensor window [x0, x1) x [y0, y1) and the canvas region [cx0, cx1) x [cy0, cy1) it reads [px]."""

    x0: int
    y0: int
    x1: int
    y1: int
    cx0: int
    cy0: int
    cx1: int
    cy1: int


def ground_grey() -> int:
    """The ground's grey level as the flat-lit render gives it (RGB -> gray like the renderer)."""
    rgb = np.array([[[round(255 * c) for c in GROUND_RGBA[:3]]]], dtype=np.uint8)
    return int(cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)[0, 0])


class RoiCamera:
    """Drop-in for :class:`PyBulletCamera` (``render(p_WC, R_WC)``) that renders only windows
    around the landmark disks of ``board``."""

    def __init__(
        self,
        client: int,
        profile: CameraProfile,
        board: LandmarkBoard,
        renderer: str = "tiny",
        margin_px: int = 4,
        near: float = 0.05,
        far: float = 1000.0,
    ) -> None:
        self.full = PyBulletCamera(client, profile, renderer, near, far)
        self.client, self.profile, self.board = client, profile, board
        self.margin_px, self.near, self.far = int(margin_px), near, far
        self._offset = RENDERER_PIXEL_OFFSET[renderer]
        self._pb_renderer = pb.ER_TINY_RENDERER if renderer == "tiny" else pb.ER_BULLET_HARDWARE_OPENGL
        self._ground = ground_grey()
        m1, m2 = self.full.warp._maps
        self._m1, self._m2 = m1, m2
        mx = m1[..., 0].astype(np.float32) + (m2 & 31).astype(np.float32) / 32.0
        my = m1[..., 1].astype(np.float32) + (m2 >> 5).astype(np.float32) / 32.0
        self._mx, self._my = mx, my  # canvas coordinates each sensor pixel reads (1/32 px)
        th = np.linspace(0.0, 2.0 * np.pi, 48, endpoint=False)
        self._ring = np.stack([np.cos(th), np.sin(th), np.zeros_like(th)], axis=1)
        self.last_windows: list[Window] = []
        self.last_rendered_px = 0

    def windows(self, p_WC: Array, R_WC: Array) -> list[Window]:
        """Sensor windows (and the canvas regions they read) around each visible disk."""
        prof, c = self.profile, self.full.canvas
        out = []
        for x_W, radius in zip(np.asarray(self.board.points_W, dtype=float), self.board.radii, strict=True):
            r_C = (x_W + radius * self._ring - np.asarray(p_WC, dtype=float)) @ np.asarray(R_WC, dtype=float)
            if np.any(r_C[:, 2] <= self.near):
                continue
            uv = prof.project(r_C, distort=True)
            m = self.margin_px
            x0, y0 = max(int(np.floor(uv[:, 0].min())) - m, 0), max(int(np.floor(uv[:, 1].min())) - m, 0)
            x1 = min(int(np.ceil(uv[:, 0].max())) + m + 1, prof.width)
            y1 = min(int(np.ceil(uv[:, 1].max())) + m + 1, prof.height)
            if x1 <= x0 or y1 <= y0:
                continue
            mx, my = self._mx[y0:y1, x0:x1], self._my[y0:y1, x0:x1]
            cx0, cy0 = max(int(np.floor(mx.min())) - 1, 0), max(int(np.floor(my.min())) - 1, 0)
            cx1, cy1 = min(int(np.ceil(mx.max())) + 2, c.width), min(int(np.ceil(my.max())) + 2, c.height)
            out.append(Window(x0, y0, x1, y1, cx0, cy0, cx1, cy1))
        return out

    def render_canvas_region(self, p_WC: Array, R_WC: Array, cx0: int, cy0: int, cx1: int, cy1: int) -> Array:
        """Grayscale pinhole pixels [cy0, cy1) x [cx0, cx1) of the canvas, rendered alone."""
        K = self.full.canvas.K.copy()
        K[0, 2] -= cx0
        K[1, 2] -= cy0
        w, h = cx1 - cx0, cy1 - cy0
        proj = column_major(opengl_projection(K, w, h, self.near, self.far, self._offset))
        return render_gray(self.client, w, h, opengl_view(p_WC, R_WC), proj, self._pb_renderer)

    def render(self, p_WC: Array, R_WC: Array, R_BC: Array | None = None) -> Array:
        """The sensor image (H, W) uint8: each window as the full-frame render would give it (the
        vehicle included where it covers a window: PyBullet draws it; ``R_BC`` is not needed),
        ground grey elsewhere."""
        prof = self.profile
        img = np.full((prof.height, prof.width), self._ground, np.uint8)
        self.last_windows = self.windows(p_WC, R_WC)
        self.last_rendered_px = 0
        for win in self.last_windows:
            region = self.render_canvas_region(p_WC, R_WC, win.cx0, win.cy0, win.cx1, win.cy1)
            self.last_rendered_px += region.size
            m1 = self._m1[win.y0 : win.y1, win.x0 : win.x1] - np.array([win.cx0, win.cy0], dtype=np.int16)
            m2 = self._m2[win.y0 : win.y1, win.x0 : win.x1]
            img[win.y0 : win.y1, win.x0 : win.x1] = cv2.remap(
                region, m1, m2, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE
            )
        return img
