"""The fast path's compiled window stage and prediction against their numpy formulations."""

from __future__ import annotations

import math

import numpy as np

from vision_hover.estimation.image_geometry import normalized
from vision_hover.estimation.small_linalg import virtual_images_into
from vision_hover.geometry.rotations import exp_so3
from vision_hover.perception import window_kernels as wk
from vision_hover.perception.blob_kernels import N_MEASURED, nearest_in_windows


def _elliptic_reference(area: float, mu20: float, mu11: float, mu02: float, lo: float, hi: float, blur: float) -> bool:
    lo, hi = lo - 1.5 / area, hi + 2.0 / area
    det = mu20 * mu02 - mu11 * mu11
    r = area / (4.0 * math.pi * math.sqrt(det)) if det > 0 else 0.0
    if r > hi:
        return False
    if r >= lo:
        return True
    d = (mu20 - blur**2) * (mu02 - blur**2) - mu11 * mu11
    if mu20 <= blur**2 or mu02 <= blur**2 or d <= 0:
        return True
    return area / (4.0 * math.pi * math.sqrt(d)) >= lo


def test_elliptic_matches_reference() -> None:
    rng = np.random.default_rng(0)
    for _ in range(2000):
        area = rng.uniform(2.0, 200.0)
        r2 = area / math.pi / 4.0 * rng.uniform(0.5, 1.5)
        mu20, mu02, mu11 = r2 * rng.uniform(0.5, 2.0), r2 * rng.uniform(0.5, 2.0), r2 * rng.uniform(-0.5, 0.5)
        assert wk.elliptic(area, mu20, mu11, mu02, 0.85, 1.12, 1.0) == _elliptic_reference(
            area, mu20, mu11, mu02, 0.85, 1.12, 1.0
        )


def _disk_image(centres: list[tuple[float, float]], radius: float = 4.0) -> np.ndarray:
    yy, xx = np.mgrid[0:120, 0:188]
    img = np.full((120, 188), 20, np.uint8)
    for cx, cy in centres:
        img[(xx - cx) ** 2 + (yy - cy) ** 2 <= radius**2] = 220
    return img


def test_window_stage_takes_the_blobs_of_nearest_in_windows() -> None:
    centres = [(40.0, 30.0), (140.0, 35.0), (135.0, 90.0), (45.0, 85.0)]
    img = _disk_image(centres)
    lp = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 150.0, 150.0, 94.0, 60.0, 188.0, 120.0, 30.0])  # no distortion
    pred = np.array(centres) + 0.7
    area = np.full(4, math.pi * 16.0)
    shape = np.array([0.85, 1.12, 1.0, 1.5, 0.04, 0.0])
    status, rows, meas, ar, cov = wk.window_stage(img, pred, area, lp, 4.0, 7.5, 120, 20, 0, 2.0, shape)
    assert status == wk.OK
    half = 4.0 + 1.2 * np.sqrt(area / np.pi)
    win = np.array(
        [[max(int(u - h), 0), max(int(v - h), 0), min(int(u + h) + 2, 188), min(int(v + h) + 2, 120)]
         for (u, v), h in zip(pred, half, strict=True)]
    )  # fmt: skip
    ref = nearest_in_windows(img, win, pred, 120, 20, 0, 7.5)
    np.testing.assert_array_equal(rows, ref)
    np.testing.assert_array_equal(meas, ref[:, :2])
    np.testing.assert_array_equal(ar, ref[:, 2])
    np.testing.assert_array_equal(cov[:, 0, 1], ref[:, 4])
    assert (ref[:, N_MEASURED] == 1).all()
    np.testing.assert_allclose(meas, centres, atol=1e-9)
    # one landmark's prediction on another's blob: taken twice
    pred[1] = pred[0]
    assert wk.window_stage(img, pred, area, lp, 4.0, 7.5, 120, 20, 0, 2.0, shape)[0] == wk.DUPLICATE


def test_rotation_prediction_matches_numpy() -> None:
    rng = np.random.default_rng(1)
    K = np.array([[150.0, 0.0, 94.0], [0.0, 151.0, 60.0], [0.0, 0.0, 1.0]])
    Kinv = np.linalg.inv(K)
    a = rng.normal(size=3) * 0.1
    R = exp_so3(a)
    uv = rng.uniform(0, 180, size=(4, 2))
    H = rng.normal(size=(3, 3))
    pred, H_next = np.empty((4, 2)), np.empty((3, 3))
    wk.rotation_prediction(K, R, Kinv, uv, H, pred, H_next)
    Hr = K @ R @ Kinv
    p = np.column_stack([uv, np.ones(4)]) @ Hr.T
    np.testing.assert_allclose(pred, p[:, :2] / p[:, 2:3], rtol=1e-13)
    np.testing.assert_allclose(H_next, Hr @ H, rtol=1e-12, atol=1e-12)


def test_virtual_images_match_numpy() -> None:
    rng = np.random.default_rng(2)
    K = np.array([[150.0, 0.0, 94.0], [0.0, 151.0, 60.0], [0.0, 0.0, 1.0]])
    R = exp_so3(rng.normal(size=3) * 0.2)
    uv, y_bar = rng.uniform(0, 180, size=(4, 2)), rng.uniform(0, 120, size=2)
    s = np.empty((5, 3))
    virtual_images_into(uv, y_bar, K, R, s)
    rays = normalized(np.vstack([uv, y_bar]), K) @ R.T
    np.testing.assert_allclose(s, rays / rays[:, 2:3], rtol=1e-13)
