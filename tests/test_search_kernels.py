"""The compiled cold-start search (vision_hover.perception.search_kernels) against the Python
search it replaced (kept here as the reference), on clean frames, lookalike spurious disks and
heavy noise; the offset plausibility check of the verification; every path of the search."""

from __future__ import annotations

from itertools import combinations

import numpy as np
import pytest

from vision_hover.camera.profile import load_profile
from vision_hover.messages import CameraFrame, LandmarkBoard
from vision_hover.perception import geometry_kernels as gk
from vision_hover.perception import search_kernels as sk
from vision_hover.perception.blobs import blob_arrays
from vision_hover.perception.board_geometry import homography
from vision_hover.perception.identify import REJECT, Identifier, image_cycle
from vision_hover.perception.pipeline import LandmarkPerception
from vision_hover.perception.undistort import Lens
from vision_hover.testing import synthetic as syn
from vision_hover.testing.perception_faults import noisy_image

BOARD = syn.example_board()


def _reference_cold_start(idf: Identifier, blobs, max_candidates: int, pre: bool = False):
    """The cold start as it was in Python (every hypothesis verified one by one); with ``pre``
    the pre-checks of the compiled search are applied too."""
    if len(blobs) < idf.n:
        return None, REJECT
    idx = sorted(np.argsort([-b.area for b in blobs])[:max_candidates].tolist())
    meas_all, area_all, cov_all = blob_arrays(blobs)
    raw = idf.lens.undistort(meas_all)
    im = idf.imager
    passing = []
    for subset in combinations(idx, idf.n):
        sub = np.array(subset)
        order = image_cycle(raw[sub])
        if order is None:
            continue
        ring = sub[order][::-1]
        for shift in range(idf.n):
            assign = np.empty(idf.n, dtype=int)
            assign[idf.cycle] = np.roll(ring, shift)
            H = homography(idf.xy, raw[assign])
            _, above = idf.metric_residual(H)
            if not above or not idf.in_front(H):
                continue
            if pre:
                uv = raw[assign]
                extent = np.ptp(uv[:, 0]) * np.ptp(uv[:, 1])
                residual, _ = idf.metric_residual(H)
                if not residual <= sk.PRE_METRIC * (idf.tol.metric + idf.tol.metric_px / np.sqrt(max(extent, 1e-9))):
                    continue
                if not sk._shape_pre_check(
                    H, idf._Kinv, idf._xy, area_all[assign], np.ascontiguousarray(cov_all[assign]), im._bx, im._by,
                    idf.lens.params, idf._tol, im._inscribed,
                ):  # fmt: skip
                    continue
            v = idf.verify(meas_all[assign], area_all[assign], cov_all[assign])
            if v.ok:
                passing.append((assign, v))
                if len(passing) > 1:
                    return None, REJECT
    return passing[0] if len(passing) == 1 else (None, REJECT)


def _hard_frames(profile, seed: int, n: int):
    """Random views with 0-20 lookalike spurious disks (radius 0.5-2x the smallest landmark's
    image) or heavy noise (read 25, shot 2): the candidates (whole, shape-checked blobs) of each."""
    rng = np.random.default_rng(seed)
    per = LandmarkPerception(profile, BOARD)
    for k in range(n):
        R, p = syn.random_view(rng, profile, BOARD, range_m=(5.0, 12.0))
        r_px = 0.45 * profile.fx / np.linalg.norm(p)
        kind = k % 3
        extras: tuple[syn.ImageDisk, ...] = ()
        if kind == 1:
            extras = tuple(
                syn.ImageDisk(
                    rng.uniform(0, profile.width), rng.uniform(0, profile.height), r_px * rng.uniform(0.5, 2.0), 255
                )
                for _ in range(rng.integers(4, 21))
            )
        img = syn.render_board(profile, BOARD, R, p, supersample=2, extras=extras)
        if kind == 2:
            img = noisy_image(img, rng, 25.0, 2.0, 0.0)
        per.reset()
        per.update(CameraFrame(k / 30, k, img))
        yield (
            [b for b in per.last_blobs if not b.touches_border and per._shape_ok(b)],
            syn.true_centres_px(profile, BOARD, R, p),
        )


@pytest.fixture(scope="module", params=["ci", "pelican"])
def profile(request):
    return load_profile(request.param)


def test_compiled_search_equals_the_python_search(profile):
    idf = Identifier(LandmarkPerception(profile, BOARD).lens, BOARD)
    locked = 0
    for cands, truth in _hard_frames(profile, seed=11, n=18 if profile.name == "ci" else 9):
        for m in (4, 10, 16):
            got_a, got_v = idf.cold_start(cands, m)
            ref_a, ref_v = _reference_cold_start(idf, cands, m, pre=True)
            assert (got_a is None) == (ref_a is None)
            assert got_v.ok == ref_v.ok
            if ref_a is not None:
                np.testing.assert_array_equal(got_a, ref_a)
                np.testing.assert_array_equal(got_v.uv, ref_v.uv)  # bit for bit
                np.testing.assert_array_equal(got_v.H, ref_v.H)
                assert got_v.score == ref_v.score
                assert np.all(np.linalg.norm(got_v.uv - truth, axis=1) < 1.0)  # the right ids
                locked += 1
    assert locked >= 8


def test_the_pre_checks_never_drop_an_assignment_that_passes(profile):
    """Without the pair test and the pre-checks the search finds the same (or no) lock on the same
    frames (16 candidates: the Python search is slow)."""
    idf = Identifier(LandmarkPerception(profile, BOARD).lens, BOARD)
    for cands, _ in _hard_frames(profile, seed=12, n=15 if profile.name == "ci" else 6):
        got_a, _ = idf.cold_start(cands, 16)
        ref_a, _ = _reference_cold_start(idf, cands, 16)
        assert (got_a is None) == (ref_a is None)
        if ref_a is not None:
            np.testing.assert_array_equal(got_a, ref_a)


def _true_case(profile, seed: int):
    rng = np.random.default_rng(seed)
    idf = Identifier(LandmarkPerception(profile, BOARD).lens, BOARD)
    R, p = syn.random_view(rng, profile, BOARD)
    pred = idf.imager(homography(idf.xy, syn.true_centres_px(profile, BOARD, R, p)))
    return idf, pred


def test_offsets_of_true_views_are_far_inside_the_plausible_bound(profile):
    for seed in range(20):
        _, pred = _true_case(profile, seed)
        delta = pred.centroid - pred.centre
        for d, c in zip(delta, pred.cov, strict=True):
            assert gk.offset_plausible(d[0], d[1], np.ascontiguousarray(c))
            lam = np.linalg.eigvalsh(c)[-1]
            assert np.linalg.norm(d) < 0.1 * 4.0 * np.sqrt(lam)
    c = np.eye(2)  # major axis 4 px, + 1 px
    assert gk.offset_plausible(3.0, 4.0, c) and not gk.offset_plausible(3.0, 4.1, c)
    assert not gk.offset_plausible(np.nan, 0.0, c)


def test_an_assignment_with_implausible_offsets_is_rejected_on_both_paths(profile):
    """Landmarks 0 and 2 swapped and their blobs shrunk: the homography of that assignment maps the
    disks to images whose centroid offsets exceed the blobs; both verifications reject it
    (the compiled one without handing it to the slow path)."""
    idf, pred = _true_case(profile, 3)
    meas, area = pred.centroid.copy(), pred.area.copy()
    cov = np.ascontiguousarray(pred.cov * 0.05)
    swap = [2, 1, 0, 3]
    meas, area, cov = meas[swap], area[swap] * 0.05, np.ascontiguousarray(cov[swap])
    d0 = np.zeros((4, 2))
    im = idf.imager
    status = gk.verify_track(
        np.ascontiguousarray(meas), area, cov, d0, 6, im._cxy, im._bx, im._by, idf._Kinv, idf.lens.params,
        idf._tol, im._inscribed,
    )[0]  # fmt: skip
    assert status in (gk.REJECT, gk.REJECT_SCORED)
    assert not idf._verify_numpy(meas, area, cov, d0, 6).ok


def _clean_candidates(prof):
    rng = np.random.default_rng(4)
    R, p = syn.random_view(rng, prof, BOARD, range_m=(6.0, 8.0), max_tilt_deg=20)
    per = LandmarkPerception(prof, BOARD)
    per.update(CameraFrame(0.0, 0, syn.render_board(prof, BOARD, R, p, supersample=2)))
    cands = [b for b in per.last_blobs if not b.touches_border]
    assert len(cands) == 4
    return cands, syn.true_centres_px(prof, BOARD, R, p)


def _search(idf, raw, meas, area, cov, idx):
    im = idf.imager
    return sk.cold_start_search(
        np.ascontiguousarray(raw), np.ascontiguousarray(meas), np.ascontiguousarray(area),
        np.ascontiguousarray(cov), np.asarray(idx, dtype=np.int64), idf._cycle, idf._shifts, idf._pairs, im._cxy,
        im._bx, im._by, idf._Kinv, idf.lens.params, idf._tol, im._inscribed,
    )  # fmt: skip


def test_search_paths_one_lock_too_few_candidates_ambiguity_and_non_convex():
    prof = load_profile("ci")
    idf = Identifier(LandmarkPerception(prof, BOARD).lens, BOARD)
    cands, _ = _clean_candidates(prof)
    meas, area, cov = (np.ascontiguousarray(a) for a in blob_arrays(cands))
    raw = idf.lens.undistort(meas)
    count, assign, _, _, _, _, pending = _search(idf, raw, meas, area, cov, [0, 1, 2, 3])
    assert count == 1 and len(pending) == 0 and sorted(assign) == [0, 1, 2, 3]
    count, assign, _, uv, _, score, pending = _search(idf, raw, meas, area, cov, [0, 1, 2])
    assert count == 0 and np.all(assign == -1) and np.isnan(uv).all() and score == np.inf and pending.shape == (0, 4)
    # the board twice (a copy 1e-3 px away): several assignments pass -> no ids
    two = (np.r_[raw, raw + 1e-3], np.r_[meas, meas + 1e-3], np.r_[area, area], np.r_[cov, cov])
    assert _search(idf, *two, list(range(8)))[0] == 2
    assert idf.cold_start(cands + cands) == (None, REJECT)
    # one candidate moved inside the others' hull: no hypothesis
    bad = raw.copy()
    bad[0] = raw.mean(axis=0)
    assert _search(idf, bad, meas, area, cov, [0, 1, 2, 3])[0] == 0


def _cut_lens_identifier(prof, meas):
    """An Identifier whose compiled undistortion stops 0.5 px left of the rightmost centroid (the
    lens array's width), so that the kernels hand that landmark to the cv2 path."""
    lens = Lens(prof)
    lens.params = lens.params.copy()
    lens.params[9] = float(meas[:, 0].max()) + 0.5  # undistort_one: inside while u <= width - 1
    return Identifier(lens, BOARD)


def test_hypotheses_for_the_slow_path_are_verified_by_numpy_with_the_same_result():
    prof = load_profile("ci")
    cands, truth = _clean_candidates(prof)
    meas, area, cov = (np.ascontiguousarray(a) for a in blob_arrays(cands))
    idf = _cut_lens_identifier(prof, meas)
    raw = idf.lens.undistort(meas)
    count, _, _, _, _, _, pending = _search(idf, raw, meas, area, cov, [0, 1, 2, 3])
    assert count == 0 and len(pending) == 1  # the true assignment, handed back
    assign, verdict = idf.cold_start(cands)
    ref_assign, ref = Identifier(LandmarkPerception(prof, BOARD).lens, BOARD).cold_start(cands)
    np.testing.assert_array_equal(assign, ref_assign)
    assert ref.uv is not None
    np.testing.assert_allclose(verdict.uv, ref.uv, atol=1e-6)
    assert np.all(np.linalg.norm(verdict.uv - truth, axis=1) < 1.0)
    # the board twice: 16 hypotheses for the slow path (the list grows past 8); two pass -> no ids
    two = (np.r_[raw, raw + 1e-3], np.r_[meas, meas + 1e-3], np.r_[area, area], np.r_[cov, cov])
    count, _, _, _, _, _, pending = _search(idf, *two, list(range(8)))
    assert count == 0 and len(pending) == 16
    assert idf.cold_start(cands + cands) == (None, REJECT)


def test_closed_form_homographies_of_the_shifts_equal_the_solved_ones(profile):
    """B C[s] (unit square -> ring, times the shift map) is the homography of hypothesis s."""
    idf = Identifier(LandmarkPerception(profile, BOARD).lens, BOARD)
    rng = np.random.default_rng(5)
    for _ in range(20):
        R, p = syn.random_view(rng, profile, BOARD)
        pts = syn.true_centres_px(profile, BOARD, R, p)[rng.permutation(4)]
        ring = np.empty(4, np.int64)
        assert sk.hull_ring(pts, np.arange(4), ring, np.empty(4), np.empty(4, np.int64))
        B = np.empty((3, 3))
        sk.square_to_quad(pts, ring, B)
        for s in range(4):
            assign = np.empty(4, int)
            assign[idf.cycle] = np.roll(ring, s)
            H = B @ idf._shifts[s]
            np.testing.assert_allclose(H / H[2, 2], homography(idf.xy, pts[assign]), rtol=1e-9, atol=1e-9)


def test_identifier_needs_four_landmarks():
    lens = LandmarkPerception(load_profile("ci"), BOARD).lens
    with pytest.raises(ValueError, match="exactly four"):
        Identifier(lens, LandmarkBoard(BOARD.points_W[:3], BOARD.radii[:3]))


def test_landmark_pairs_are_possible_and_blobs_of_the_wrong_scale_are_not(profile):
    """Every pair of a true view's blobs passes the scale test (with the margin to spare); two
    small blobs much farther apart than their size allows, or two big ones too close, do not."""
    idf = Identifier(LandmarkPerception(profile, BOARD).lens, BOARD)
    up, lo = idf._pairs
    assert up == pytest.approx(sk.PAIR_MARGIN * 5.0 / 0.45, rel=0.2) and lo < up
    for seed in range(10):
        _, pred = _true_case(profile, seed)
        raw = idf.lens.undistort(pred.centroid)
        cov = np.ascontiguousarray(pred.cov)
        assert sk.pairs_possible(raw, cov, np.arange(4), idf._pairs, 1.0)[np.triu_indices(4, 1)].all()
        tight = np.array([up / sk.PAIR_MARGIN * 1.1, lo * sk.PAIR_MARGIN / 1.3])  # the bounds without margin
        assert sk.pairs_possible(raw, cov, np.arange(4), tight, 1.0)[np.triu_indices(4, 1)].all()
    small = np.tile(np.eye(2) * 0.25, (2, 1, 1))  # semi-axes 1 px
    far = np.array([[0.0, 0.0], [2.5 * up, 0.0]])
    assert not sk.pairs_possible(far, small, np.arange(2), idf._pairs, 0.0)[0, 1]
    big = np.tile(np.eye(2) * 100.0, (2, 1, 1))  # semi-axes 20 px
    near = np.array([[0.0, 0.0], [0.5 * lo * 20.0, 0.0]])
    assert not sk.pairs_possible(near, big, np.arange(2), idf._pairs, 0.0)[0, 1]
    mid = np.array([[0.0, 0.0], [lo * 20.0 * 1.01, 0.0]])
    assert sk.pairs_possible(mid, big, np.arange(2), idf._pairs, 0.0)[0, 1]
