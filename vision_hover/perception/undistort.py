"""Fast point distortion / undistortion for one camera profile (OpenCV radial-tangential model).

:meth:`CameraProfile.undistort_pixels` (cv2, converged criterion) costs ~0.1 ms per call,
half the per-frame budget, so perception uses this equivalent: a dense table of the
undistorted position of every sensor pixel (Newton's method, each row built on first use),
bilinear lookup, then one Newton step on the exact model. tests/test_perception.py
checks it against the profile's cv2 undistortion to 1e-6 px over the image.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from vision_hover.camera.profile import CameraProfile

Array = np.ndarray


class Lens:
    """The profile's pinhole + distortion model on pixel arrays, vectorized (pixels: OpenCV)."""

    def __init__(self, profile: CameraProfile, newton_grid_iterations: int = 30) -> None:
        self.profile = profile
        k = (list(profile.distortion) + [0.0] * 5)[:5]
        self.k1, self.k2, self.p1, self.p2, self.k3 = (float(c) for c in k)
        self.fx, self.fy, self.cx, self.cy = profile.fx, profile.fy, profile.cx, profile.cy
        self._w, self._h = profile.width, profile.height
        self._iterations = newton_grid_iterations
        self._xd_row = (np.arange(self._w, dtype=float) - self.cx) / self.fx
        self._rows: list[list[list[float]] | None] = [None] * self._h  # table rows, built when first read

    def _row(self, j: int) -> list[list[float]]:
        """Row j of the table: the undistorted pixel of every sensor pixel (u, j), by Newton's
        method to a step below 1e-13 -- built on first use (a run reads only the rows its
        landmarks cross), as Python floats for the per-point lookups."""
        row = self._rows[j]
        if row is None:
            xd = self._xd_row
            yd = np.full_like(xd, (j - self.cy) / self.fy)
            x, y = xd.copy(), yd.copy()
            for _ in range(self._iterations):
                xn, yn = self._newton(x, y, xd, yd)
                step = max(float(np.abs(xn - x).max()), float(np.abs(yn - y).max()))
                x, y = xn, yn
                if step < 1e-13:
                    break
            row = self._rows[j] = np.column_stack([x * self.fx + self.cx, y * self.fy + self.cy]).tolist()
        return row

    def distort_xy(self, x: Array, y: Array) -> tuple[Array, Array]:
        """Distorted normalized coordinates of normalized (x, y)."""
        r2 = x * x + y * y
        radial = 1.0 + r2 * (self.k1 + r2 * (self.k2 + r2 * self.k3))
        xy2 = 2.0 * x * y
        return x * radial + self.p1 * xy2 + self.p2 * (r2 + 2 * x * x), y * radial + self.p1 * (
            r2 + 2 * y * y
        ) + self.p2 * xy2

    def _newton(self, x: Array, y: Array, xd: Array, yd: Array) -> tuple[Array, Array]:
        """One Newton step of distort(x, y) = (xd, yd)."""
        r2 = x * x + y * y
        radial = 1.0 + r2 * (self.k1 + r2 * (self.k2 + r2 * self.k3))
        dr = self.k1 + r2 * (2 * self.k2 + 3 * self.k3 * r2)
        fx_ = x * radial + 2 * self.p1 * x * y + self.p2 * (r2 + 2 * x * x) - xd
        fy_ = y * radial + self.p1 * (r2 + 2 * y * y) + 2 * self.p2 * x * y - yd
        a = radial + 2 * x * x * dr + 2 * self.p1 * y + 6 * self.p2 * x
        b = 2 * x * y * dr + 2 * self.p1 * x + 2 * self.p2 * y
        d = radial + 2 * y * y * dr + 6 * self.p1 * y + 2 * self.p2 * x
        det = a * d - b * b
        return x - (d * fx_ - b * fy_) / det, y - (a * fy_ - b * fx_) / det

    def distort(self, uv: Array) -> Array:
        """Distorted pixels (M, 2) of ideal pinhole pixels uv (M, 2)."""
        uv = np.asarray(uv, dtype=float).reshape(-1, 2)
        x, y = self.distort_xy((uv[:, 0] - self.cx) / self.fx, (uv[:, 1] - self.cy) / self.fy)
        return np.column_stack([x * self.fx + self.cx, y * self.fy + self.cy])

    def distort_point(self, u: float, v: float) -> tuple[float, float]:
        """:meth:`distort` of one pixel, on Python floats (cheaper than numpy for a few points)."""
        x, y = (u - self.cx) / self.fx, (v - self.cy) / self.fy
        x, y = self.distort_xy(x, y)
        return x * self.fx + self.cx, y * self.fy + self.cy

    def undistort(self, uv_d: Array) -> Array:
        """Ideal pinhole pixels (M, 2) of distorted pixels uv_d (M, 2): table lookup + one
        Newton step inside the image; the profile's converged cv2 undistortion outside it.
        Runs on Python floats per point (a few landmarks per frame)."""
        uv_d = np.asarray(uv_d, dtype=float).reshape(-1, 2)
        out = np.empty_like(uv_d)
        outside = []
        for n, (u, v) in enumerate(uv_d.tolist()):
            p = self.undistort_point(u, v)
            if p is None:
                outside.append(n)
            else:
                out[n] = p
        if outside:
            out[outside] = self.profile.undistort_pixels(uv_d[outside])
        return out

    def undistort_point(self, u: float, v: float) -> tuple[float, float] | None:
        """Undistortion of one pixel inside the image (None outside it, or for NaN)."""
        w, h = self._w, self._h
        if not (0.0 <= u <= w - 1 and 0.0 <= v <= h - 1):
            return None
        i0, j0 = min(int(u), w - 2), min(int(v), h - 2)
        fu, fv = u - i0, v - j0
        r0, r1 = self._row(j0), self._row(j0 + 1)
        a, b, c, d = r0[i0], r0[i0 + 1], r1[i0], r1[i0 + 1]
        gu = (a[0] * (1 - fu) + b[0] * fu) * (1 - fv) + (c[0] * (1 - fu) + d[0] * fu) * fv
        gv = (a[1] * (1 - fu) + b[1] * fu) * (1 - fv) + (c[1] * (1 - fu) + d[1] * fu) * fv
        x, y = self._newton(
            (gu - self.cx) / self.fx, (gv - self.cy) / self.fy, (u - self.cx) / self.fx, (v - self.cy) / self.fy
        )
        return x * self.fx + self.cx, y * self.fy + self.cy


@lru_cache(maxsize=8)
def lens_for(profile: CameraProfile) -> Lens:
    """The (cached) :class:`Lens` of a profile: its table is built once per profile."""
    return Lens(profile)
