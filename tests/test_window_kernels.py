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


# -- every branch a caller can reach (measured with NUMBA_DISABLE_JIT=1, docs/perception.md) ------
def test_rotation_prediction_without_a_homography_and_behind_the_camera() -> None:
    """NO_H (2-D, (0, 0)): the pixels are predicted and H_next is left alone -- the call the
    pipeline makes before its first lock (a 1-D empty H did not compile: issue 12). A half turn
    about the camera's x axis puts every landmark behind the camera: NaN."""
    K = np.array([[150.0, 0.0, 94.0], [0.0, 151.0, 60.0], [0.0, 0.0, 1.0]])
    Kinv = np.linalg.inv(K)
    uv = np.array([[10.0, 20.0], [100.0, 60.0], [170.0, 110.0], [90.0, 5.0]])
    assert wk.NO_H.ndim == 2 and wk.NO_H.size == 0
    pred, H_next = np.empty((4, 2)), np.full((3, 3), 7.0)
    wk.rotation_prediction(K, np.eye(3), Kinv, uv, wk.NO_H, pred, H_next)
    np.testing.assert_allclose(pred, uv, rtol=0, atol=1e-12)
    assert (H_next == 7.0).all()
    wk.rotation_prediction(K, exp_so3(np.array([np.pi, 0.0, 0.0])), Kinv, uv, wk.NO_H, pred, H_next)
    assert np.isnan(pred).all()


def test_shape_ok_rejects_crowded_blobs_only_when_asked() -> None:
    area, mu = 50.0, 50.0 / (4.0 * math.pi)  # a uniform disk: ratio 1
    for crowded, reject, ok in [(False, 0.0, True), (True, 0.0, True), (True, 1.0, False)]:
        shape = np.array([0.85, 1.12, 1.0, 1.5, 0.04, reject])
        assert wk.shape_ok(area, mu, 0.0, mu, 0.5, crowded, shape) == ok
    assert not wk.shape_ok(area, mu, 0.0, mu, 2.0, False, np.array([0.85, 1.12, 1.0, 1.5, 0.04, 0.0]))  # rough rim


def test_window_stage_refuses_a_badly_shaped_blob() -> None:
    """A ring (a disk with a hole: ellipse ratio 0.6) in one window: NO_BLOB."""
    centres = [(40.0, 30.0), (140.0, 35.0), (135.0, 90.0), (45.0, 85.0)]
    img = _disk_image(centres, radius=6.0)
    yy, xx = np.mgrid[0:120, 0:188]
    img[(xx - 140.0) ** 2 + (yy - 35.0) ** 2 <= 9.0] = 20
    lp = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 150.0, 150.0, 94.0, 60.0, 188.0, 120.0, 30.0])
    pred = np.array(centres)
    area = np.full(4, math.pi * 36.0)
    shape = np.array([0.85, 1.12, 1.0, 1.5, 0.04, 0.0])
    status, rows, *_ = wk.window_stage(img, pred, area, lp, 4.0, 7.5, 120, 20, 0, 2.0, shape)
    assert status == wk.NO_BLOB and rows[1, N_MEASURED] == 1.0  # found, then refused by its shape
