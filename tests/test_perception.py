"""Perception pipeline: blobs, bias-corrected centroids, identification, tracking, bad input.

Truth is analytic: each landmark centre projected through the profile's pinhole model
(`synthetic.true_centres_px`); frames are drawn by `vision_hover.testing.synthetic`.
"""

from __future__ import annotations

import numpy as np
import pytest

from vision_hover.camera.profile import load_profile
from vision_hover.errors import DataError
from vision_hover.geometry.rotations import Rx, Ry, Rz
from vision_hover.messages import CameraFrame, LandmarkBoard
from vision_hover.perception.blobs import extract_blobs
from vision_hover.perception.board_geometry import DiskImager, homography, plane_pose, polygon_moments
from vision_hover.perception.identify import board_cycle
from vision_hover.perception.pipeline import LandmarkPerception, PerceptionConfig, predict_uv
from vision_hover.perception.undistort import lens_for
from vision_hover.testing import synthetic as syn

BOARD = syn.example_board()


def _frame(img: np.ndarray, k: int = 0) -> CameraFrame:
    return CameraFrame(t=k / 30.0, index=k, image=img)


@pytest.fixture(scope="module", params=["ci", "pelican"])
def profile(request):
    return load_profile(request.param)


def test_bad_images_are_refused_with_one_clear_message():
    prof = load_profile("ci")
    per = LandmarkPerception(prof, BOARD)
    good = np.zeros((prof.height, prof.width), np.uint8)
    for bad, word in [
        (good.astype(np.float32), "uint8"),
        (np.zeros((prof.height, prof.width, 3), np.uint8), "2-D"),
        (np.zeros((prof.height + 1, prof.width), np.uint8), "188x120"),
        ([[0, 1]], "numpy array"),
    ]:
        with pytest.raises(DataError, match=word):
            per.update(CameraFrame(0.0, 0, bad))  # type: ignore[arg-type]  # a nested list among them: refused


def test_polygon_moments_match_an_analytic_ellipse():
    a, b, th = 7.0, 3.0, 0.4
    t = np.linspace(0, 2 * np.pi, 2000, endpoint=False)
    c, s = np.cos(th), np.sin(th)
    x, y = a * np.cos(t), b * np.sin(t)
    poly = np.column_stack([10 + c * x - s * y, -5 + s * x + c * y])
    area, centroid, cov = polygon_moments(poly)
    Rm = np.array([[c, -s], [s, c]])
    np.testing.assert_allclose(area, np.pi * a * b, rtol=1e-5)
    np.testing.assert_allclose(centroid, [10, -5], atol=1e-9)
    np.testing.assert_allclose(cov, Rm @ np.diag([a * a / 4, b * b / 4]) @ Rm.T, rtol=1e-5, atol=1e-9)


def test_plane_pose_recovers_the_camera_from_the_board_homography(profile):
    rng = np.random.default_rng(3)
    R, p = syn.random_view(rng, profile, BOARD)
    H = homography(BOARD.points_W[:, :2], syn.true_centres_px(profile, BOARD, R, p))
    pose = plane_pose(H, profile.K)
    np.testing.assert_allclose(pose.c_B, p, atol=1e-4)
    np.testing.assert_allclose(pose.R_CB, R.T, atol=1e-5)
    assert pose.metric_residual < 1e-5


def test_predicted_disk_images_match_blobs_drawn_from_the_exact_boundary(profile):
    """DiskImager (48-gon through H and distortion) against moments measured on a frame
    drawn from the exact 256-point boundary: centroid within 0.03 px, area within 2 %."""
    rng = np.random.default_rng(4)
    for _ in range(5):
        R, p = syn.random_view(rng, profile, BOARD, range_m=(4.0, 8.0))
        img = syn.render_board(profile, BOARD, R, p, supersample=8)
        H = homography(BOARD.points_W[:, :2], syn.true_centres_px(profile, BOARD, R, p))
        pred = DiskImager(lens_for(profile), BOARD.points_W[:, :2], np.array(BOARD.radii))(H)
        blobs = extract_blobs(img, 100, syn.GROUND_LEVEL)
        for i in range(4):
            b = blobs[int(np.argmin([np.linalg.norm(blob.uv - pred.centroid[i]) for blob in blobs]))]  # the nearest
            assert np.linalg.norm(b.uv - pred.centroid[i]) < 0.03
            assert abs(b.area / pred.area[i] - 1) < 0.02


@pytest.mark.parametrize("supersample,limit", [(8, 0.03), (1, 0.2)])
def test_cold_start_identifies_every_view_and_centroids_hit_the_true_centres(profile, supersample, limit):
    """Each frame from a cold start: the full set with the right ids, RMS error vs the
    projected centres below ``limit`` px (anti-aliased: 0.03; aliased: 0.2)."""
    rng = np.random.default_rng(5)
    per = LandmarkPerception(profile, BOARD)
    errs = []
    for k in range(25):
        R, p = syn.random_view(rng, profile, BOARD)
        per.reset()
        obs = per.update(_frame(syn.render_board(profile, BOARD, R, p, supersample=supersample), k))
        assert obs.full_set
        e = obs.uv - syn.true_centres_px(profile, BOARD, R, p)
        assert np.all(np.linalg.norm(e, axis=1) < 1.0)  # right ids
        errs.append(e)
    assert np.sqrt(np.mean(np.sum(np.concatenate(errs) ** 2, axis=1))) < limit


def test_the_bias_correction_removes_a_real_perspective_bias():
    """Close, oblique views at pelican: raw centroids are off by > 0.3 px RMS, corrected ones by < 0.03."""
    prof = load_profile("pelican")
    rng = np.random.default_rng(6)
    raw = LandmarkPerception(prof, BOARD, PerceptionConfig(correct_bias=False))
    cor = LandmarkPerception(prof, BOARD)
    e_raw, e_cor = [], []
    for k in range(10):
        R, p = syn.random_view(rng, prof, BOARD, range_m=(4.0, 6.0), max_tilt_deg=50)
        f = _frame(syn.render_board(prof, BOARD, R, p), k)
        truth = syn.true_centres_px(prof, BOARD, R, p)
        raw.reset()
        cor.reset()
        e_raw.append(raw.update(f).uv - truth)
        e_cor.append(cor.update(f).uv - truth)
    rms = [np.sqrt(np.nanmean(np.sum(np.concatenate(e) ** 2, axis=1))) for e in (e_raw, e_cor)]
    assert rms[0] > 0.3
    assert rms[1] < 0.03


def test_predict_uv_is_the_pure_rotation_image_motion(profile):
    rng = np.random.default_rng(7)
    R0, p = syn.random_view(rng, profile, BOARD)
    R_C1_C0 = Rx(0.03) @ Ry(-0.02) @ Rz(0.05)
    R1 = R0 @ R_C1_C0.T  # R_WC1 = R_WC0 R_C0C1
    uv0 = syn.true_centres_px(profile, BOARD, R0, p)
    uv0[2] = np.nan
    pred = predict_uv(profile, uv0, R_C1_C0)
    truth = syn.true_centres_px(profile, BOARD, R1, p)
    np.testing.assert_allclose(pred[[0, 1, 3]], truth[[0, 1, 3]], atol=1e-8)
    assert np.isnan(pred[2]).all()


def _orbit(profile, n, rng):
    """A smooth camera path: 8 m above the board, drifting and rotating."""
    for k in range(n):
        s = k / n
        p = np.array([1.5 * np.sin(2 * s), -1.0 + 2 * s, 8.0 + np.sin(3 * s)])
        R = syn.look_at(p, [0.4 * np.cos(4 * s), 0.3 * np.sin(4 * s), 0.0], roll=0.8 * s)
        yield R, p


def test_tracking_keeps_ids_through_a_sequence_with_rotation_predictions(profile):
    rng = np.random.default_rng(8)
    per = LandmarkPerception(profile, BOARD)
    prev_R, prev_obs = None, None
    for k, (R, p) in enumerate(_orbit(profile, 30, rng)):
        img = syn.render_board(profile, BOARD, R, p, supersample=2)
        pred = None if prev_obs is None else predict_uv(profile, prev_obs.uv, R.T @ prev_R)
        obs = per.update(_frame(img, k), pred)
        assert obs.full_set
        e = obs.uv - syn.true_centres_px(profile, BOARD, R, p)
        assert np.all(np.linalg.norm(e, axis=1) < 0.3)
        prev_R, prev_obs = R, obs


def test_a_landmark_leaving_the_view_is_dropped_and_the_others_keep_their_ids():
    prof = load_profile("ci")
    per = LandmarkPerception(prof, BOARD)
    p = np.array([0.0, 0.0, 8.0])
    R0 = syn.look_at(p, [0.0, 0.0, 0.0])
    assert per.update(_frame(syn.render_board(prof, BOARD, R0, p))).full_set
    seen_partial = False
    for k in range(1, 25):  # pan until landmark(s) leave the image
        R = syn.look_at(p, [0.35 * k, 0.0, 0.0])
        obs = per.update(_frame(syn.render_board(prof, BOARD, R, p), k), per.predict(R.T @ R0))
        truth = syn.true_centres_px(prof, BOARD, R, p)
        if obs.valid.any():
            assert np.all(np.linalg.norm(obs.uv[obs.valid] - truth[obs.valid], axis=1) < 0.3)
        seen_partial |= bool(obs.valid.any() and not obs.full_set)
        R0 = R
    assert seen_partial


def test_blobs_cut_by_the_border_are_flagged_and_never_identified():
    prof = load_profile("ci")
    img = np.full((prof.height, prof.width), 38, np.uint8)
    syn_img = img.astype(np.float32)
    th = np.linspace(0, 2 * np.pi, 64, endpoint=False)
    syn.fill_polygon(syn_img, np.column_stack([2 + 6 * np.cos(th), 60 + 6 * np.sin(th)]), 255)
    blobs = extract_blobs(syn_img.astype(np.uint8), 100, 38)
    assert len(blobs) == 1 and blobs[0].touches_border
    obs = LandmarkPerception(prof, BOARD).update(_frame(syn_img.astype(np.uint8)))
    assert not obs.valid.any() and obs.n_rejected == 1


def test_board_must_be_in_convex_position():
    with pytest.raises(ValueError, match="convex"):
        board_cycle(np.array([[0, 0], [2, 0], [0, 2], [0.4, 0.4]]))


def test_cold_start_never_assigns_a_wrong_id_with_lookalike_spurious_disks():
    """Extra disks the size of the small landmarks, anywhere: ids are right or absent."""
    prof = load_profile("ci")
    rng = np.random.default_rng(9)
    per = LandmarkPerception(prof, BOARD)
    locked = 0
    for k in range(40):
        R, p = syn.random_view(rng, prof, BOARD)
        truth = syn.true_centres_px(prof, BOARD, R, p)
        r_px = 0.45 * prof.fx / np.linalg.norm(p)
        extras = tuple(
            syn.ImageDisk(rng.uniform(5, prof.width - 5), rng.uniform(5, prof.height - 5), r_px, 255)
            for _ in range(rng.integers(1, 4))
        )
        per.reset()
        obs = per.update(_frame(syn.render_board(prof, BOARD, R, p, extras=extras), k))
        if obs.valid.any():
            assert np.all(np.linalg.norm(obs.uv[obs.valid] - truth[obs.valid], axis=1) < 1.0)
        locked += obs.full_set
    assert locked >= 20


def test_landmark_count_mismatch_in_prediction_is_a_shape_error():
    prof = load_profile("ci")
    per = LandmarkPerception(prof, LandmarkBoard(BOARD.points_W, BOARD.radii))
    with pytest.raises(ValueError, match=r"shape \(4, 2\)"):
        per.update(_frame(np.zeros((prof.height, prof.width), np.uint8)), np.zeros((3, 2)))


def test_the_windowed_fast_path_gives_the_full_frame_centroids(profile):
    """Same frames and predictions: windows around the predictions and the whole frame agree
    to 0.01 px (the fast path starts its bias iteration from the previous frame's offsets)."""
    rng = np.random.default_rng(10)
    R0, p = syn.random_view(rng, profile, BOARD, range_m=(6.0, 10.0), max_tilt_deg=30)
    fast = LandmarkPerception(profile, BOARD)
    slow = LandmarkPerception(profile, BOARD, PerceptionConfig(fast_path=False))
    for k in range(6):
        R = R0 @ Rz(0.01 * k) @ Rx(0.004 * k)
        frame = _frame(syn.render_board(profile, BOARD, R, p, supersample=2), k)
        pred = None if k == 0 else syn.true_centres_px(profile, BOARD, R, p) + 0.5
        a, b = fast.update(frame, pred), slow.update(frame, pred)
        assert a.full_set and b.full_set
        if k > 0:
            assert fast.last_path == "windows" and slow.last_path == "full frame"
        np.testing.assert_allclose(a.uv, b.uv, atol=0.01)
