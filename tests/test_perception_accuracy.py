"""Issue 3 accuracy: centroid error after undistortion against the true projection of each
landmark's centre (truth: the profile's K and the camera pose), over >= 500 random views
with every disk whole in view (range 4-13 m, up to 55 deg off the board normal), noise-free.

Limits: 0.10 px RMS at `pelican`, 0.15 px RMS at `ci`. Frames come from the synthetic
renderer in its aliased mode (each pixel sampled at its centre, like TinyRenderer: the
hard case) and anti-aliased mode, and from PyBullet (TinyRenderer + the lens warp).
"""

from __future__ import annotations

import numpy as np
import pybullet as pb
import pytest

from vision_hover.camera.profile import load_profile
from vision_hover.messages import CameraFrame
from vision_hover.perception.pipeline import LandmarkPerception
from vision_hover.testing import synthetic as syn
from vision_hover.world.renderer import PyBulletCamera
from vision_hover.world.scene import add_ground, add_landmarks

BOARD = syn.example_board()
LIMIT_PX = {"pelican": 0.10, "ci": 0.15}


def _rms_over_views(profile, render, n_views: int, seed: int) -> tuple[float, float]:
    """(RMS, max) error [px] over n_views cold-start frames; every frame must give the full set
    with the right ids (an id error would show as a multi-pixel error)."""
    rng = np.random.default_rng(seed)
    per = LandmarkPerception(profile, BOARD)
    errs = []
    for k in range(n_views):
        R, p = syn.random_view(rng, profile, BOARD)
        per.reset()
        obs = per.update(CameraFrame(k / 30, k, render(R, p)))
        assert obs.full_set, f"view {k}: landmarks {np.flatnonzero(~obs.valid)} not identified"
        errs.append(obs.uv - syn.true_centres_px(profile, BOARD, R, p))
    e = np.linalg.norm(np.concatenate(errs), axis=1)
    assert e.max() < 1.0  # no swapped ids
    return float(np.sqrt(np.mean(e**2))), float(e.max())


@pytest.mark.parametrize("name", ["ci", "pelican"])
def test_500_aliased_views_meet_the_issue_limits(name):
    prof = load_profile(name)
    rms, _ = _rms_over_views(prof, lambda R, p: syn.render_board(prof, BOARD, R, p, supersample=1), 500, seed=11)
    assert rms <= LIMIT_PX[name]


@pytest.mark.parametrize("name", ["ci", "pelican"])
def test_anti_aliased_views_are_accurate_to_a_fiftieth_of_a_pixel(name):
    """With area-coverage pixels the residual is the method's own error (bias correction,
    undistortion): < 0.02 px RMS, so the aliased error above is the image's, not ours."""
    prof = load_profile(name)
    rms, _ = _rms_over_views(prof, lambda R, p: syn.render_board(prof, BOARD, R, p, supersample=8), 100, seed=12)
    assert rms < 0.02


@pytest.mark.parametrize(
    "name,views,seed",
    [("ci", 500, 13), ("pelican", 20, 14)],  # full-resolution renders take 0.1-0.4 s; the benchmark runs 500
)
def test_pybullet_renders_meet_the_limit(name, views, seed):
    """TinyRenderer frames through the product's renderer (K-built projection, lens warp)."""
    prof = load_profile(name)
    client = pb.connect(pb.DIRECT)
    try:
        add_ground(client)
        add_landmarks(client, BOARD)
        cam = PyBulletCamera(client, prof)
        rms, _ = _rms_over_views(prof, lambda R, p: cam.render(p, R), views, seed=seed)
    finally:
        pb.disconnect(client)
    assert rms <= LIMIT_PX[name]
