"""ROI rendering gives the full-frame render's pixels inside its windows, so the same
centroids (issue 3: within 0.01 px; here exactly), while rendering a fraction of the pixels."""

from __future__ import annotations

import numpy as np
import pybullet as pb
import pytest

from vision_hover.camera.profile import load_profile
from vision_hover.messages import CameraFrame
from vision_hover.perception.pipeline import LandmarkPerception
from vision_hover.testing import synthetic as syn
from vision_hover.world import roi_render

BOARD = syn.example_board()


@pytest.fixture(scope="module")
def client():
    from vision_hover.world.scene import add_ground, add_landmarks

    c = pb.connect(pb.DIRECT)
    add_ground(c)
    add_landmarks(c, BOARD)
    yield c
    pb.disconnect(c)


@pytest.mark.parametrize("name,views", [("ci", 12), ("pelican", 3)])
def test_roi_frames_give_the_full_frame_centroids(client, name, views):
    prof = load_profile(name)
    cam = roi_render.RoiCamera(client, prof, BOARD)
    rng = np.random.default_rng(21)
    full_per, roi_per = LandmarkPerception(prof, BOARD), LandmarkPerception(prof, BOARD)
    for k in range(views):
        R, p = syn.random_view(rng, prof, BOARD)
        full, roi = cam.full.render(p, R), cam.render(p, R)
        assert len(cam.last_windows) == 4
        for w in cam.last_windows:
            np.testing.assert_array_equal(roi[w.y0 : w.y1, w.x0 : w.x1], full[w.y0 : w.y1, w.x0 : w.x1])
        assert cam.last_rendered_px < 0.5 * cam.full.canvas.width * cam.full.canvas.height
        full_per.reset()
        roi_per.reset()
        a, b = full_per.update(CameraFrame(0.0, k, full)), roi_per.update(CameraFrame(0.0, k, roi))
        assert a.full_set and b.full_set
        assert np.max(np.abs(a.uv - b.uv)) <= 0.01
        assert np.max(np.linalg.norm(b.uv - syn.true_centres_px(prof, BOARD, R, p), axis=1)) < 0.5


def test_roi_outside_the_windows_is_ground_and_disks_behind_are_skipped(client):
    prof = load_profile("ci")
    cam = roi_render.RoiCamera(client, prof, BOARD)
    p = np.array([6.0, 0.0, 3.0])
    R = syn.look_at(p, [12.0, 0.0, 0.0])  # looking away: the board is behind the camera
    img = cam.render(p, R)
    assert cam.last_windows == []
    assert np.all(img == roi_render.ground_grey())
