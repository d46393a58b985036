"""Analytic camera: exact projections (against cv2.projectPoints), visibility like the image
pipeline's border rule, seeded noise; the analytic renderer feeds the same perception."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from vision_hover.camera.profile import load_profile
from vision_hover.messages import CameraFrame, LandmarkObservation
from vision_hover.perception.pipeline import LandmarkPerception
from vision_hover.testing import synthetic as syn
from vision_hover.world.analytic_camera import AnalyticCamera, AnalyticRenderer

BOARD = syn.example_board()


def _cv2_pixels(profile, R_WC, p_WC):
    R_CW = R_WC.T
    rvec = cv2.Rodrigues(R_CW)[0]
    tvec = -R_CW @ p_WC
    uv, _ = cv2.projectPoints(BOARD.points_W.astype(np.float64), rvec, tvec, profile.K, None)
    return uv.reshape(-1, 2)


@pytest.mark.parametrize("name", ["ci", "pelican"])
def test_noise_free_observation_is_the_exact_projection(name):
    prof = load_profile(name)
    cam = AnalyticCamera(prof, BOARD, np.random.default_rng(0), noise_px=0.0)
    rng = np.random.default_rng(1)
    for _ in range(10):
        R, p = syn.random_view(rng, prof, BOARD)
        obs = cam.observe(1.5, p, R)
        assert isinstance(obs, LandmarkObservation) and obs.full_set and obs.t == 1.5
        np.testing.assert_allclose(obs.uv, _cv2_pixels(prof, R, p), atol=1e-9)


def test_noise_is_seeded_and_has_the_requested_sigma():
    prof = load_profile("ci")
    R, p = syn.random_view(np.random.default_rng(2), prof, BOARD)
    truth = AnalyticCamera(prof, BOARD, np.random.default_rng(0), noise_px=0.0).observe(0.0, p, R).uv
    a = AnalyticCamera(prof, BOARD, np.random.default_rng(5), noise_px=0.2)
    b = AnalyticCamera(prof, BOARD, np.random.default_rng(5), noise_px=0.2)
    ea = np.array([a.observe(0.0, p, R).uv - truth for _ in range(500)])
    eb = np.array([b.observe(0.0, p, R).uv - truth for _ in range(500)])
    np.testing.assert_array_equal(ea, eb)
    assert abs(ea.std() - 0.2) < 0.01 and abs(ea.mean()) < 0.01


def test_disks_cut_by_the_border_or_behind_are_not_valid():
    prof = load_profile("ci")
    cam = AnalyticCamera(prof, BOARD, np.random.default_rng(0), noise_px=0.0)
    p = np.array([0.0, 0.0, 8.0])
    seen_partial = False
    for k in range(40):
        R = syn.look_at(p, [0.3 * k, 0.0, 0.0])
        obs = cam.observe(0.0, p, R)
        uv_d = prof.project(syn.to_camera(BOARD.points_W, R, p))
        inside = (uv_d[:, 0] > 0) & (uv_d[:, 0] < prof.width - 1) & (uv_d[:, 1] > 0) & (uv_d[:, 1] < prof.height - 1)
        assert not np.any(obs.valid & ~inside)  # centre outside: never valid
        assert np.all(np.isnan(obs.uv[~obs.valid]))
        seen_partial |= bool(obs.valid.any() and not obs.full_set)
    assert seen_partial


def test_dropout_and_bad_arguments():
    prof = load_profile("ci")
    R, p = syn.random_view(np.random.default_rng(3), prof, BOARD)
    cam = AnalyticCamera(prof, BOARD, np.random.default_rng(0), dropout=0.5)
    frac = np.mean([cam.observe(0.0, p, R).valid.mean() for _ in range(400)])
    assert 0.45 < frac < 0.55
    with pytest.raises(ValueError):
        AnalyticCamera(prof, BOARD, np.random.default_rng(0), noise_px=-1)


def test_analytic_renderer_feeds_the_same_perception():
    prof = load_profile("ci")
    ren = AnalyticRenderer(prof, BOARD)
    per = LandmarkPerception(prof, BOARD)
    R, p = syn.random_view(np.random.default_rng(4), prof, BOARD)
    obs = per.update(CameraFrame(0.0, 0, ren.render(p, R)))
    assert obs.full_set
    assert np.max(np.linalg.norm(obs.uv - _cv2_pixels(prof, R, p), axis=1)) < 0.05
