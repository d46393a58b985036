"""Compiled blob kernels against OpenCV: components, thresholding, moments, crowding, rim."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from vision_hover.perception.blob_kernels import (
    COLUMNS,
    N_MEASURED,
    RIM_MIN_RADIUS_PX,
    blobs_in_window,
    grey_levels,
    label_components,
    nearest_in_windows,
)
from vision_hover.perception.blobs import extract_blobs

COL = {name: k for k, name in enumerate(COLUMNS)}


def _partition(labels: np.ndarray) -> set[frozenset[int]]:
    """Components as sets of flat pixel indices (label numbering aside)."""
    flat = labels.ravel()
    return {frozenset(np.flatnonzero(flat == k).tolist()) for k in np.unique(flat) if k != 0}


@pytest.mark.parametrize("seed", range(4))
def test_components_equal_opencv_threshold_and_connected_components(seed):
    """Same foreground as cv2.threshold(THRESH_BINARY) with a fractional threshold, same
    8-connected components and stats as cv2.connectedComponentsWithStats, in any window."""
    rng = np.random.default_rng(seed)
    for _ in range(50):
        h, w = rng.integers(1, 60, 2)
        img = rng.integers(0, 256, (h, w)).astype(np.uint8)
        x0, y0 = int(rng.integers(0, w)), int(rng.integers(0, h))
        x1, y1 = int(rng.integers(x0 + 1, w + 1)), int(rng.integers(y0 + 1, h + 1))
        thr = float(rng.uniform(60, 250))
        _, binary = cv2.threshold(img[y0:y1, x0:x1], thr, 1, cv2.THRESH_BINARY)
        n, ref_labels, stats, _ = cv2.connectedComponentsWithStats(binary, connectivity=8, ltype=cv2.CV_32S)
        labels, boxes, counts = label_components(img, x0, y0, x1, y1, int(np.floor(thr)))
        assert _partition(labels) == _partition(ref_labels)
        assert sorted(map(tuple, np.c_[boxes, counts].tolist())) == sorted(map(tuple, stats[1:].tolist()))
        first = [int(np.flatnonzero(labels.ravel() == k + 1)[0]) for k in range(n - 1)]
        assert first == sorted(first)  # numbered in raster order of each component's first pixel


def _disk_image(shape, centres, radius, level=220, ground=40, seed=0):
    """Anti-aliased disks (4x supersampled) on a noisy ground."""
    h, w = shape
    s = 4
    yy, xx = np.mgrid[0 : h * s, 0 : w * s]
    cover = np.zeros((h * s, w * s))
    for cx, cy in centres:
        cover = np.maximum(cover, ((xx + 0.5) / s - 0.5 - cx) ** 2 + ((yy + 0.5) / s - 0.5 - cy) ** 2 <= radius**2)
    cover = cover.reshape(h, s, w, s).mean(axis=(1, 3))
    noise = np.random.default_rng(seed).normal(0, 2, shape)
    return np.clip(ground + (level - ground) * cover + noise, 0, 255).round().astype(np.uint8)


def _reference_moments(img, mask_box, base, lift, mask=None):
    """cv2.moments of the weights over a box (x0, y0, x1, y1), optionally masked."""
    x0, y0, x1, y1 = mask_box
    roi = img[y0:y1, x0:x1].astype(np.int64)
    above = np.clip(roi - base, 0, None)
    if mask is not None:
        above = above * mask[y0:y1, x0:x1]
    wts = np.clip(above - lift, 0, None)
    m = cv2.moments(wts.astype(np.float64))
    area = above.sum() / max(roi.max() - base, 1)
    return (
        m["m10"] / m["m00"] + x0,
        m["m01"] / m["m00"] + y0,
        area,
        m["mu20"] / m["m00"],
        m["mu11"] / m["m00"],
        m["mu02"] / m["m00"],
    )


def test_moments_equal_opencv_moments_over_the_grown_box():
    img = _disk_image((70, 90), [(30.3, 31.7), (66.8, 40.2)], 9.4)
    base, lift, thr = 40, 3, 130
    rows = blobs_in_window(img, 0, 0, 90, 70, thr, base, lift, 3.0, 0.0)
    assert len(rows) == 2
    for r in rows:
        bx, by, bw, bh = (int(r[COL[k]]) for k in ("bx", "by", "bw", "bh"))
        ref = _reference_moments(img, (bx - 1, by - 1, bx + bw + 1, by + bh + 1), base, lift)
        np.testing.assert_allclose(r[:6], ref, rtol=1e-12, atol=1e-9)
        assert r[COL["crowded"]] == 0 and r[COL["border"]] == 0
        assert r[COL["level"]] == img[by - 1 : by + bh + 1, bx - 1 : bx + bw + 1].max()


def test_crowded_blob_is_measured_over_its_own_dilated_pixels():
    """Two disks 1.5 px apart: both crowded, each measured over its component dilated by 3x3
    (cv2.dilate) only, so the neighbour's light stays out of its moments."""
    img = _disk_image((40, 60), [(18.0, 20.0), (38.5, 20.0)], 9.5)
    thr, base = 130, 40
    rows = blobs_in_window(img, 0, 0, 60, 40, thr, base, 0, 3.0, 0.0)
    labels, _, _ = label_components(img, 0, 0, 60, 40, thr)
    assert len(rows) == 2 and all(r[COL["crowded"]] == 1 for r in rows)
    for k, r in enumerate(rows):
        mask = cv2.dilate((labels == k + 1).astype(np.uint8), np.ones((3, 3), np.uint8))
        bx, by, bw, bh = (int(r[COL[c]]) for c in ("bx", "by", "bw", "bh"))
        ref = _reference_moments(img, (bx - 1, by - 1, bx + bw + 1, by + bh + 1), base, 0, mask)
        np.testing.assert_allclose(r[:6], ref, rtol=1e-12, atol=1e-9)


def _reference_rim(labels, k, row):
    """Rim deviation from the numpy/OpenCV definition: rim pixels = the component minus its
    erosion by a 4-neighbour cross (outside = background), m = sqrt(d^T cov^-1 d) / 2."""
    mask = (labels == k).astype(np.uint8)
    cross = cv2.getStructuringElement(cv2.MORPH_CROSS, (3, 3))
    rim = mask & ~cv2.erode(mask, cross, borderType=cv2.BORDER_CONSTANT, borderValue=0).astype(bool)
    y, x = np.nonzero(rim)
    cov = np.array([[row[COL["mu20"]], row[COL["mu11"]]], [row[COL["mu11"]], row[COL["mu02"]]]])
    d = np.stack([x - row[COL["u"]], y - row[COL["v"]]])
    m = 0.5 * np.sqrt(np.einsum("in,ij,jn->n", d, np.linalg.inv(cov), d))
    return max(m.max() - m.mean(), m.mean() - m.min()) * np.sqrt(row[COL["area"]] / np.pi)


def test_rim_deviation_matches_reference_and_flags_a_cut_disk():
    whole = _disk_image((50, 50), [(24.6, 25.2)], 12.0)
    cut = whole.copy()
    cut[:, 31:] = 40  # an occluder's straight edge through the disk
    thr = 130
    devs = []
    for img in (whole, cut):
        (row,) = blobs_in_window(img, 0, 0, 50, 50, thr, 40, 0, 3.0, 0.0)
        labels, _, _ = label_components(img, 0, 0, 50, 50, thr)
        assert row[COL["rim"]] == pytest.approx(_reference_rim(labels, 1, row), rel=1e-9)
        devs.append(row[COL["rim"]])
    assert devs[0] < 0.6 < 1.5 < devs[1]


def test_rim_deviation_is_zero_for_small_blobs():
    img = _disk_image((20, 20), [(9.5, 9.5)], RIM_MIN_RADIUS_PX - 0.6)
    (row,) = blobs_in_window(img, 0, 0, 20, 20, 130, 40, 0, 3.0, 0.0)
    assert row[COL["rim"]] == 0.0


def test_nearest_in_windows_accepts_only_unambiguous_blobs():
    img = _disk_image((80, 200), [(30.0, 40.0), (100.0, 40.0), (108.0, 52.0), (170.0, 40.0)], 5.0)
    windows = np.array([[10, 20, 50, 60], [85, 20, 125, 65], [150, 20, 175, 60]], dtype=np.int64)
    targets = np.array([[31.0, 41.0], [103.5, 45.0], [168.0, 40.0]])
    rows = nearest_in_windows(img, windows, targets, 130, 40, 0, 10.0)
    found, count = rows[:, N_MEASURED], rows[:, N_MEASURED + 1]
    assert found.tolist() == [1.0, 0.0, 0.0]  # alone / a second blob about as near / cut by the window edge
    assert count.tolist() == [1.0, 2.0, 1.0]
    (ref,) = blobs_in_window(img, 10, 20, 50, 60, 130, 40, 0, 3.0, 0.0)
    np.testing.assert_array_equal(rows[0, :N_MEASURED], ref)
    far = nearest_in_windows(img, windows[:1], np.array([[45.0, 55.0]]), 130, 40, 0, 10.0)
    assert far[0, N_MEASURED] == 0.0  # beyond the gate


def test_extract_blobs_reports_window_coordinates_in_the_full_image():
    img = _disk_image((60, 80), [(50.2, 30.7)], 6.0)
    (whole,) = extract_blobs(img, 130, 40)
    (windowed,) = extract_blobs(img, 130, 40, window=(30, 10, 75, 55))
    assert (windowed.u, windowed.v, windowed.area) == pytest.approx((whole.u, whole.v, whole.area), abs=1e-12)
    assert windowed.bbox == whole.bbox
    assert abs(whole.u - 50.2) < 0.05 and abs(whole.v - 30.7) < 0.05


@pytest.mark.parametrize("seed", range(3))
def test_grey_levels_equal_numpy_order_statistics(seed):
    """Lower medians of the strided subsample and of its absolute deviations equal np.partition's
    ceil(n/2)-th smallest values, on images with and without ties."""
    rng = np.random.default_rng(seed)
    for _ in range(40):
        h, w = (int(v) for v in rng.integers(1, 140, 2))
        spread = int(rng.choice([2, 12, 256]))  # few distinct grey levels: many ties
        img = (rng.integers(0, spread, (h, w)) + rng.integers(0, 256 - spread + 1)).astype(np.uint8)
        stride = int(rng.integers(1, 8))
        sub = img[::stride, ::stride].ravel()
        k = (sub.size - 1) // 2
        med = int(np.partition(sub, k)[k])
        mad = int(np.partition(np.abs(sub.astype(np.int16) - med), k)[k])
        assert grey_levels(img, stride) == (med, mad)


# -- every branch a caller can reach (measured with NUMBA_DISABLE_JIT=1, docs/perception.md) ------
def test_a_blob_without_weight_gets_area_zero_and_unit_covariance():
    """The noise floor (lift) above every pixel of a component: no centroid weight, so area 0,
    covariance I, rim 0 (a window's nearest blob like that is not found)."""
    img = _disk_image((30, 30), [(14.5, 14.5)], 4.0, level=100, ground=40, seed=1)
    (row,) = blobs_in_window(img, 0, 0, 30, 30, 80, 40, 200, 0.0, 0.0)
    assert row[:6].tolist() == [0.0, 0.0, 0.0, 1.0, 0.0, 1.0] and row[COL["rim"]] == 0.0
    found = nearest_in_windows(img, np.array([[0, 0, 30, 30]], np.int64), np.array([[14.5, 14.5]]), 80, 40, 200, 5.0)
    assert found[0, N_MEASURED] == 0.0 and found[0, N_MEASURED + 1] == 1.0


def test_rim_deviation_of_a_degenerate_blob_is_infinite():
    """A one-pixel-wide line (area 30: radius above RIM_MIN_RADIUS_PX) has a singular covariance."""
    img = np.full((20, 50), 40, np.uint8)
    img[10, 10:40] = 220
    (row,) = blobs_in_window(img, 0, 0, 50, 20, 130, 40, 0, 2.0, 0.0)
    assert row[COL["area"]] == 30.0 and row[COL["mu02"]] == 0.0
    assert row[COL["rim"]] == np.inf


def test_rim_deviation_needs_eight_rim_pixels():
    """A dim diagonal of 7 pixels in a bright halo just below the threshold: area 69 px^2
    (radius 4.7 px) from the halo's light, but only 7 rim pixels: deviation 0."""
    img = np.full((30, 30), 38, np.uint8)
    img[9:18, 9:18] = 90
    for k in range(7):
        img[10 + k, 10 + k] = 100
    (row,) = blobs_in_window(img, 0, 0, 30, 30, 90, 38, 0, 2.0, 0.0)
    assert row[COL["area"]] == pytest.approx(7 + 74 * 52 / 62) and row[COL["rim"]] == 0.0


def test_blobs_outside_the_area_limits_are_dropped():
    img = np.full((30, 60), 40, np.uint8)
    img[5, 5] = 220  # one pixel: box under min_area
    img[20:22, 10] = 220  # two pixels at full level: area 2
    img[20, 30], img[21, 30] = 220, 60  # two pixels, one barely above the threshold: area 1.09
    img[5:15, 40:52] = 220  # 120 px: above max_area
    rows = blobs_in_window(img, 0, 0, 60, 30, 50, 40, 0, 2.0, 25.0)
    assert rows[:, COL["area"]].tolist() == [2.0]
    big = blobs_in_window(img, 0, 0, 60, 30, 50, 40, 0, 2.0, 100.0)  # box 120 < 4 x 100, area 120 > 100
    assert sorted(big[:, COL["area"]].tolist()) == [2.0]
    assert sorted(blobs_in_window(img, 0, 0, 60, 30, 50, 40, 0, 2.0, 0.0)[:, COL["area"]].tolist()) == [2.0, 120.0]


def test_nearest_in_windows_with_an_empty_window_and_three_blobs():
    """An empty window: nothing found, count 0. Three blobs in raster order at growing
    distance from the target: the nearest is measured, the third is neither first nor second."""
    img = _disk_image((60, 120), [(20.0, 15.0), (30.0, 30.0), (45.0, 50.0)], 3.0)
    windows = np.array([[80, 5, 110, 40], [0, 0, 70, 60]], np.int64)
    rows = nearest_in_windows(img, windows, np.array([[95.0, 20.0], [19.0, 14.0]]), 130, 40, 0, 5.0)
    assert rows[0, N_MEASURED] == 0.0 and rows[0, N_MEASURED + 1] == 0.0
    assert rows[1, N_MEASURED] == 1.0 and rows[1, N_MEASURED + 1] == 3.0
    assert abs(rows[1, COL["u"]] - 20.0) < 0.05 and abs(rows[1, COL["v"]] - 15.0) < 0.05
