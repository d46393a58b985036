"""Compiled geometry kernels (vision_hover.perception.geometry_kernels) against independent paths:
numpy polygon moments, cv2 undistortion, float64 DLT / cv2 homographies, the step-by-step verify."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from vision_hover.camera.profile import load_profile
from vision_hover.perception import geometry_kernels as gk
from vision_hover.perception import synthetic as syn
from vision_hover.perception.board_geometry import DiskImager, apply_h, homography, polygon_moments
from vision_hover.perception.identify import Identifier
from vision_hover.perception.undistort import Lens

BOARD = syn.example_board()


@pytest.fixture(scope="module", params=["ci", "pelican"])
def profile(request):
    return load_profile(request.param)


def _views(profile, n, seed, **kw):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        R, p = syn.random_view(rng, profile, BOARD, **kw)
        yield homography(BOARD.points_W[:, :2], syn.true_centres_px(profile, BOARD, R, p))


def _dlt(src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    """Float64 DLT by SVD on Hartley-normalized points, h33 = 1 (reference)."""

    def norm(p):
        c = p.mean(0)
        s = np.sqrt(2) / np.linalg.norm(p - c, axis=1).mean()
        return np.array([[s, 0, -s * c[0]], [0, s, -s * c[1]], [0, 0, 1.0]])

    Ts, Td = norm(src), norm(dst)
    a = (np.c_[src, np.ones(len(src))] @ Ts.T)[:, :2]
    b = (np.c_[dst, np.ones(len(dst))] @ Td.T)[:, :2]
    rows = []
    for (x, y), (u, v) in zip(a, b, strict=True):
        rows += [[x, y, 1, 0, 0, 0, -u * x, -u * y, -u], [0, 0, 0, x, y, 1, -v * x, -v * y, -v]]
    H = np.linalg.inv(Td) @ np.linalg.svd(np.array(rows))[2][-1].reshape(3, 3) @ Ts
    return H / H[2, 2]


def test_disk_imager_matches_numpy_polygon_moments_of_the_same_polygons(profile):
    """Compiled DiskImager against :func:`polygon_moments` (numpy) of the distorted M-gon and
    M/2-gon, Richardson-combined and divided by the inscribed factor here."""
    for m in (32, 48):
        lens = Lens(profile)
        imager = DiskImager(lens, BOARD.points_W[:, :2], np.array(BOARD.radii), n_vertices=m)
        inscribed = np.sin(2 * np.pi / m) / (2 * np.pi / m)
        for H in _views(profile, 20, 7, range_m=(4.0, 12.0)):
            pred = imager(H)
            poly, centre = imager.distorted_polygons(H)
            area, cen, cov = polygon_moments(poly)
            _, cen_half, _ = polygon_moments(poly[:, ::2])
            np.testing.assert_allclose(pred.area, area / inscribed, rtol=1e-9, atol=0)
            np.testing.assert_allclose(pred.centroid, (4 * cen - cen_half) / 3, rtol=0, atol=1e-9)
            np.testing.assert_allclose(pred.cov, cov / inscribed, rtol=1e-9, atol=1e-9 * np.abs(cov).max())
            np.testing.assert_allclose(pred.centre, centre, rtol=0, atol=1e-9)
            # the centre is the distortion of the disk centre's pinhole pixel
            np.testing.assert_allclose(pred.centre, lens.distort(apply_h(H, BOARD.points_W[:, :2])), rtol=0, atol=1e-9)


def test_compiled_undistortion_matches_cv2_over_the_image_and_defers_outside_and_nan(profile):
    lens = Lens(profile)
    w, h = profile.width, profile.height
    gu, gv = np.meshgrid(np.linspace(0, w - 1, 97), np.linspace(0, h - 1, 61))
    rng = np.random.default_rng(2)
    inside = np.r_[np.c_[gu.ravel(), gv.ravel()], rng.uniform([0, 0], [w - 1, h - 1], (2000, 2))]
    got = lens.undistort(inside)
    np.testing.assert_allclose(got, profile.undistort_pixels(inside), rtol=0, atol=1e-6)
    for (u, v), p in zip(inside[::97].tolist(), got[::97], strict=True):
        assert lens.undistort_point(u, v) == pytest.approx(tuple(p), abs=1e-12)
    # outside the image: the profile's cv2 path itself; NaN rows stay NaN (as cv2 returns)
    odd = np.array([[-0.5, 3.0], [w - 0.5, 10.0], [5.0, h + 2.0], [np.nan, 3.0], [np.nan, np.nan], [10.0, 20.0]])
    got = lens.undistort(odd)
    np.testing.assert_array_equal(got[:3], profile.undistort_pixels(odd[:3]))
    assert np.isnan(got[3:5]).all()
    np.testing.assert_allclose(got[5], profile.undistort_pixels(odd[5:])[0], atol=1e-6)
    assert lens.undistort_point(-0.5, 3.0) is None and lens.undistort_point(np.nan, 3.0) is None
    # round trip through the forward model
    np.testing.assert_allclose(lens.distort(lens.undistort(inside)), inside, rtol=0, atol=1e-9)


def test_four_point_homography_is_exact_in_float64(profile):
    """4-point DLT against a float64 SVD DLT (1e-9 relative), and against cv2.findHomography
    (which works on float32-converted points: ~1e-5 px, so only 1e-5 relative)."""
    src = np.ascontiguousarray(BOARD.points_W[:, :2])
    rng = np.random.default_rng(9)
    for _ in range(50):
        R, p = syn.random_view(rng, profile, BOARD)
        dst = syn.true_centres_px(profile, BOARD, R, p)
        H = homography(src, dst)
        assert H[2, 2] == 1.0
        ref = _dlt(src, dst)
        assert np.abs(H - ref).max() <= 1e-9 * np.abs(ref).max()
        q = np.c_[src, np.ones(4)] @ H.T
        np.testing.assert_allclose(q[:, :2] / q[:, 2:], dst, rtol=0, atol=1e-9)
        Hc, _ = cv2.findHomography(src, dst, 0)
        assert np.abs(H - Hc / Hc[2, 2]).max() <= 1e-5 * np.abs(Hc).max()
    # N > 4 still goes to cv2.findHomography; a degenerate 4-point set gives diag(0, 0, 1) (cv2's failed solve)
    src5 = np.r_[src, [[0.1, 0.2]]]
    np.testing.assert_allclose(homography(src5, src5 * 100 + 3), cv2.findHomography(src5, src5 * 100 + 3, 0)[0])
    line = np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 2.0], [3.0, 3.0]])
    np.testing.assert_array_equal(homography(line, line), np.diag([0.0, 0.0, 1.0]))


def _case(profile, seed):
    """A tracked view: measured blobs = predicted disk images (area, cov perturbed)."""
    rng = np.random.default_rng(seed)
    lens = Lens(profile)
    idf = Identifier(lens, BOARD)
    R, p = syn.random_view(rng, profile, BOARD, range_m=(4.0, 12.0))
    pred = idf.imager(homography(idf.xy, syn.true_centres_px(profile, BOARD, R, p)))
    meas = pred.centroid + rng.normal(0, 0.05, (4, 2))
    area = pred.area * rng.uniform(0.99, 1.01, 4)
    cov = pred.cov * rng.uniform(0.98, 1.02, (4, 1, 1))
    return idf, meas, area, cov, pred.centroid - pred.centre


@pytest.mark.parametrize("iterations", [0, 6])
def test_compiled_verify_equals_the_step_by_step_path(profile, iterations):
    n_ok = 0
    for seed in range(12):
        idf, meas, area, cov, delta = _case(profile, seed)
        cases = [
            (meas, area, cov),
            (meas[[1, 0, 2, 3]], area[[1, 0, 2, 3]], cov[[1, 0, 2, 3]]),
            (meas, area * 1.3, cov),
        ]
        for m, a, c in cases:
            d0 = delta if iterations == 0 else np.zeros_like(meas)
            got = idf.verify(m, a, c, delta if iterations == 0 else None, iterations=iterations)
            ref = idf._verify_numpy(m, a, c, d0, iterations)
            assert got.ok == ref.ok
            assert got.score == pytest.approx(ref.score, rel=1e-9, abs=1e-12)
            if ref.ok:
                n_ok += 1
                np.testing.assert_allclose(got.H, ref.H, rtol=1e-12, atol=1e-12 * np.abs(ref.H).max())
                np.testing.assert_allclose(got.uv, ref.uv, rtol=0, atol=1e-9)
                np.testing.assert_allclose(got.delta, ref.delta, rtol=0, atol=1e-9)
    assert n_ok >= 10


def test_verify_falls_back_to_cv2_for_points_outside_the_image(profile):
    idf, meas, area, cov, delta = _case(profile, 0)
    out = meas.copy()
    out[2] = [-3.0, 5.0]
    status = gk.verify_track(
        out,
        area,
        cov,
        delta,
        0,
        idf.imager._cxy,
        idf.imager._bx,
        idf.imager._by,
        idf._Kinv,
        idf.lens.params,
        idf._tol,
        idf.imager._inscribed,
    )[0]
    assert status == gk.FALLBACK
    got, ref = idf.verify(out, area, cov, delta, iterations=0), idf._verify_numpy(out, area, cov, delta, 0)
    assert got.ok == ref.ok and got.score == ref.score
    nan = meas.copy()
    nan[1] = np.nan
    assert not idf.verify(nan, area, cov, delta, iterations=0).ok


# -- every branch a caller can reach (measured with NUMBA_DISABLE_JIT=1, docs/perception.md) ------
def _verify_args(idf, meas, area, cov, delta, iterations, lp=None):
    im = idf.imager
    return (
        np.ascontiguousarray(meas, dtype=float), np.ascontiguousarray(area, dtype=float),
        np.ascontiguousarray(cov, dtype=float), np.ascontiguousarray(delta, dtype=float), iterations, im._cxy,
        im._bx, im._by, idf._Kinv, idf.lens.params if lp is None else lp, idf._tol, im._inscribed,
    )  # fmt: skip


def test_newton_stops_after_its_step_limit_unconverged():
    prof = load_profile("pelican")
    lens = Lens(prof)
    one = lens.params.copy()
    one[11] = 1.0  # a single Newton step
    u, v = 20.0, 15.0  # a corner: strong distortion
    x30, y30, ok30 = gk.undistort_one(u, v, lens.params)
    x1, y1, ok1 = gk.undistort_one(u, v, one)
    assert ok30 and ok1
    assert np.hypot(x1 - x30, y1 - y30) > 1e-3  # stopped by the limit, not converged
    np.testing.assert_allclose((x30, y30), prof.undistort_pixels(np.array([[u, v]]))[0], atol=1e-6)


def test_a_degenerate_homography_is_no_view_and_never_divides_by_zero(profile):
    """Coincident centroids: homography4's failed solve diag(0, 0, 1) has no camera, nothing in
    front; both verifications reject it (its disk images would divide by zero)."""
    idf, meas, area, cov, _ = _case(profile, 1)
    H = gk.homography4(idf._xy, np.tile(meas[:1], (4, 1)))
    np.testing.assert_array_equal(H, np.diag([0.0, 0.0, 1.0]))
    assert gk.metric_check(H, idf._Kinv, idf._xy) == (np.inf, False, False)
    assert not idf.in_front(H)
    same = np.tile(meas[:1], (4, 1))
    for iterations in (0, 6):
        assert not idf.verify(same, area, cov, iterations=iterations).ok
        assert not idf._verify_numpy(same, area, cov, np.zeros((4, 2)), iterations).ok


def test_a_nan_residual_fails_on_both_paths(profile):
    """A NaN blob area makes a NaN shape residual: it must fail (NaN > 1 is False)."""
    idf, meas, area, cov, delta = _case(profile, 2)
    assert idf.verify(meas, area, cov, delta, iterations=0).ok
    bad = area.copy()
    bad[2] = np.nan
    status, score = gk.verify_track(*_verify_args(idf, meas, bad, cov, delta, 0))[:2]
    assert status == gk.REJECT_SCORED and np.isnan(score)
    assert not idf.verify(meas, bad, cov, delta, iterations=0).ok
    assert not idf._verify_numpy(meas, bad, cov, delta, 0).ok


def test_verify_track_needs_four_points(profile):
    idf, meas, area, cov, delta = _case(profile, 3)
    assert gk.verify_track(*_verify_args(idf, meas[:3], area[:3], cov[:3], delta[:3], 0))[0] == gk.FALLBACK


def test_refined_points_outside_the_image_go_to_the_slow_path(profile):
    """The last refinement (offsets of the final H) takes a corrected point past the lens array's
    width while the first correction stayed inside: FALLBACK, and the numpy / cv2 path decides."""
    idf, meas, area, cov, delta = _case(profile, 4)
    k = int(np.argmax(meas[:, 0] - delta[:, 0]))
    edge = meas[k, 0] - delta[k, 0]
    start = delta.copy()
    start[k, 0] += 0.4  # the first correction lands 0.4 px left of the refined one
    lp = idf.lens.params.copy()
    lp[9] = edge - 0.2 + 1.0  # undistort_one: inside while u <= width - 1
    status = gk.verify_track(*_verify_args(idf, meas, area, cov, start, 0, lp))[0]
    assert status == gk.FALLBACK
    lens = Lens(profile)
    lens.params = lp
    cut = Identifier(lens, BOARD)
    got, ref = cut.verify(meas, area, cov, start, iterations=0), cut._verify_numpy(meas, area, cov, start, 0)
    assert got.ok == ref.ok and got.score == ref.score
