"""Fast point distortion / undistortion for one camera profile (OpenCV radial-tangential model).

:meth:`CameraProfile.undistort_pixels` (cv2, converged criterion) costs ~0.1 ms per call,
half the per-frame budget, so perception uses this equivalent inside the image: Newton's
method on the exact model, started from the distorted point (up to 30 steps, until a step
is below 1e-13 in normalized coordinates), compiled
(:func:`~vision_hover.perception.geometry_kernels.undistort_px`, < 1 us a point).
Points outside the image (and NaN) go to the profile's cv2 undistortion.
tests/test_perception.py and tests/test_geometry_kernels.py check it against the profile's
cv2 undistortion to 1e-6 px over the image.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from vision_hover.camera.profile import CameraProfile
from vision_hover.perception import geometry_kernels as gk

Array = np.ndarray


class Lens:
    """The profile's pinhole + distortion model on pixel arrays, vectorized (pixels: OpenCV)."""

    def __init__(self, profile: CameraProfile, newton_grid_iterations: int = 30) -> None:
        self.profile = profile
        k = (list(profile.distortion) + [0.0] * 5)[:5]
        self.k1, self.k2, self.p1, self.p2, self.k3 = (float(c) for c in k)
        self.fx, self.fy, self.cx, self.cy = profile.fx, profile.fy, profile.cx, profile.cy
        self._w, self._h = profile.width, profile.height
        # the kernels' lens array (newton_grid_iterations: Newton steps at most per point)
        self.params = gk.lens_params(
            self.k1,
            self.k2,
            self.p1,
            self.p2,
            self.k3,
            self.fx,
            self.fy,
            self.cx,
            self.cy,
            self._w,
            self._h,
            newton_grid_iterations,
        )

    def distort_xy(self, x: Array, y: Array) -> tuple[Array, Array]:
        """Distorted normalized coordinates of normalized (x, y)."""
        r2 = x * x + y * y
        radial = 1.0 + r2 * (self.k1 + r2 * (self.k2 + r2 * self.k3))
        xy2 = 2.0 * x * y
        return x * radial + self.p1 * xy2 + self.p2 * (r2 + 2 * x * x), y * radial + self.p1 * (
            r2 + 2 * y * y
        ) + self.p2 * xy2

    def distort(self, uv: Array) -> Array:
        """Distorted pixels (M, 2) of ideal pinhole pixels uv (M, 2)."""
        uv = np.asarray(uv, dtype=float).reshape(-1, 2)
        x, y = self.distort_xy((uv[:, 0] - self.cx) / self.fx, (uv[:, 1] - self.cy) / self.fy)
        return np.column_stack([x * self.fx + self.cx, y * self.fy + self.cy])

    def undistort(self, uv_d: Array) -> Array:
        """Ideal pinhole pixels (M, 2) of distorted pixels uv_d (M, 2): compiled Newton's method
        inside the image; the profile's converged cv2 undistortion outside it (and for NaN)."""
        uv_d = np.ascontiguousarray(uv_d, dtype=np.float64).reshape(-1, 2)
        out = np.empty_like(uv_d)
        outside = gk.undistort_px(uv_d, self.params, out)
        if outside.any():
            out[outside] = self.profile.undistort_pixels(uv_d[outside])
        return out

    def undistort_point(self, u: float, v: float) -> tuple[float, float] | None:
        """Undistortion of one pixel inside the image (None outside it, or for NaN)."""
        x, y, ok = gk.undistort_one(float(u), float(v), self.params)
        return (x, y) if ok else None


@lru_cache(maxsize=8)
def lens_for(profile: CameraProfile) -> Lens:
    """The (cached) :class:`Lens` of a profile."""
    return Lens(profile)
