"""Issue 12 §2: frames without a landmark lock. The pipeline's prediction before its first lock
(no homography yet) once raised a numba TypingError on the second such frame; now the episode
flies on (observer on gyros, frames flagged), reacquires when the board comes into view, and
``process`` does the same over a recording that starts without the board."""

from __future__ import annotations

import filecmp
import json
import shutil
from pathlib import Path
from typing import cast

import numpy as np
import pytest

from vision_hover.camera.profile import load_profile
from vision_hover.cli import main
from vision_hover.datasets import layout
from vision_hover.datasets.estimates import ESTIMATES_CSV, ESTIMATES_TUM, FRAMES_CSV
from vision_hover.episode.vision import run_vision_episode
from vision_hover.episode.vision_metrics import landmark_id_metrics
from vision_hover.messages import CameraFrame
from vision_hover.perception.pipeline import LandmarkPerception
from vision_hover.record import record
from vision_hover.runner import prepare_scenario
from vision_hover.scenarios.vision import VisionScenario, aim_gimbal
from vision_hover.testing import synthetic as syn

BOARD = syn.example_board()


# -- the pipeline alone: no board, part of it, then all of it --------------------------------------
def _whole_in_view(profile, R, p) -> np.ndarray:
    """Per landmark: its disk entirely in front and at least 1 px inside the image."""
    out = []
    for x_W, radius in zip(np.asarray(BOARD.points_W, dtype=float), BOARD.radii, strict=True):
        r_C = syn.to_camera(syn.circle_points_W(x_W, radius, 64), R, p)
        if np.any(r_C[:, 2] <= 0.1):
            out.append(False)
            continue
        uv = profile.project(r_C, distort=True)
        out.append(
            bool(uv.min() >= 1.0 and uv[:, 0].max() <= profile.width - 2 and uv[:, 1].max() <= profile.height - 2)
        )
    return np.array(out)


@pytest.mark.parametrize("name", ["ci", "pelican"])
def test_no_board_then_part_of_it_then_all_of_it(name):
    """The view pans onto the board: frames without it, frames with some landmarks, then the
    whole board. Predictions from predict() every frame (what the onboard pipeline does, also
    before any lock): no landmark is reported before the first full set, which comes in the
    first frame that shows every disk whole, and tracking (the windows) follows."""
    prof = load_profile(name)
    per = LandmarkPerception(prof, BOARD)
    rng = np.random.default_rng(1)
    p = np.array([1.0, -7.0, 8.0])
    R_last, locked_at, seen = None, None, []
    for k in range(40):
        target = np.array([max(0.0, 24.0 - 1.0 * k), 0.5, 0.0])
        R = syn.look_at(p, target, roll=0.1)
        img = syn.render_board(prof, BOARD, R, p, supersample=2)
        img = np.clip(img + rng.normal(0.0, 2.0, img.shape), 0, 255).astype(np.uint8)
        pred = None if R_last is None else per.predict(R.T @ R_last)
        obs = per.update(CameraFrame(k / 30, k, img), pred)
        R_last = R
        whole = _whole_in_view(prof, R, p)
        seen.append(whole.any())
        if locked_at is None and obs.full_set:
            locked_at = k
            assert whole.all() and per.last_path == "cold start"
        elif locked_at is None:
            assert not obs.valid.any(), (k, per.last_path)
            assert not whole.all(), k  # all four whole in view: locked at once
        elif whole.all():
            assert obs.full_set and per.last_path == "windows", (k, per.last_path)
        if obs.valid.any():
            truth = syn.true_centres_px(prof, BOARD, R, p)
            assert np.all(np.linalg.norm(obs.uv[obs.valid] - truth[obs.valid], axis=1) < 1.0)
    assert locked_at is not None and locked_at > 5
    assert not seen[0] and any(seen[:locked_at])  # starts without the board, then part of it


def test_prediction_before_any_frame_and_after_frames_without_the_board():
    prof = load_profile("ci")
    per = LandmarkPerception(prof, BOARD)
    pred = per.predict(np.eye(3))
    assert pred.shape == (4, 2) and np.isnan(pred).all()
    ground = np.full((prof.height, prof.width), 38, np.uint8)
    for k in range(3):
        obs = per.update(CameraFrame(k / 30, k, ground), per.predict(np.eye(3)))
        assert not obs.valid.any() and per.last_path == "no contrast"


# -- the closed loop: starting with the board out of view ------------------------------------------
def _out_of_view(seed: int, perturb: float = 0.0, duration: float = 1.6) -> list[str]:
    """ci, ROI rendering; the vehicle yawed 100 deg with the gimbal at the angles that aim at the
    board once it is level: the board is out of view until the attitude loop levels the vehicle."""
    base = cast(VisionScenario, prepare_scenario("hover", ["camera.profile=ci"], seed=seed).config)
    p0 = [float(x) + perturb for x in base.initial.p_W]
    alpha, beta = aim_gimbal(np.array(p0), np.eye(3))
    return [
        "camera.profile=ci",
        "camera.renderer=roi",
        f"duration={duration}",
        f"initial.p_W=[{p0[0]!r}, {p0[1]!r}, {p0[2]!r}]",
        "initial.aim_camera=false",
        f"initial.gimbal=[{alpha!r}, {beta!r}]",
        "initial.rpy_deg=[0, 0, 100]",
    ]


def _inside(true_uv: np.ndarray, profile, margin: float) -> np.ndarray:
    uv = true_uv.reshape(len(true_uv), -1, 2)
    ok = (uv[..., 0] >= margin) & (uv[..., 0] <= profile.width - 1 - margin)
    return (ok & (uv[..., 1] >= margin) & (uv[..., 1] <= profile.height - 1 - margin)).all(axis=1)


@pytest.mark.closed_loop
@pytest.mark.parametrize("seed", range(5))
@pytest.mark.parametrize("perturb", [0.0, 1e-9])
def test_a_run_starting_with_the_board_out_of_view_coasts_then_reacquires(seed, perturb):
    """Until the first full set no landmark is reported and the observer runs on the gyros alone
    (no correction); the full set comes within 3 frames of the board's landmarks all lying 8 px
    inside the image, and from then on in every frame where they do; no id is ever swapped."""
    cfg = cast(VisionScenario, prepare_scenario("hover", _out_of_view(seed, perturb), seed=seed).config)
    log, timing = run_vision_episode(cfg, progress=False)
    prof = load_profile("ci")
    t, valid = log.get("meas.valid")
    _, true_uv = log.get("truth.uv")
    valid = valid.astype(bool)
    full = np.all(valid, axis=1)
    inside = _inside(true_uv, prof, 8.0)
    assert not inside[0] and not valid[0].any()  # out of view at the start
    first_in, first_full = int(np.argmax(inside)), int(np.argmax(full))
    assert inside.any() and full.any()
    assert first_full <= first_in + 3, (first_in, first_full)
    assert not valid[:first_full].any()  # nothing reported before the first lock
    assert full[first_full:][inside[first_full:]].all()
    t_gyro, corrected = log.get("est.corrected")
    assert not corrected[t_gyro < t[first_full]].any()  # coasting on the gyros
    assert corrected[t_gyro > t[first_full] + 0.1].all()
    ids = landmark_id_metrics(log)
    assert ids["swapped_ids"] == 0
    assert ids["frames_without_full_set"] == int((~full).sum()) >= first_full
    assert timing["frames"] == len(t) and t[-1] == pytest.approx(cfg.duration)


# -- process: a recording whose first frames lack the board ----------------------------------------
@pytest.fixture(scope="module")
def recording(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("nolock") / "ds"
    record(prepare_scenario("hover", _out_of_view(0), seed=0), root, progress=False)
    return root


def _frames_valid(out: Path) -> np.ndarray:
    lines = (out / FRAMES_CSV).read_text().splitlines()
    head = lines[0].split(",")
    cols = [head.index(f"valid_{i}") for i in range(4)]
    return np.array([[int(ln.split(",")[c]) for c in cols] for ln in lines[1:]], dtype=bool)


@pytest.mark.parametrize("skip_bad", [False, True])
def test_process_of_a_recording_that_starts_without_the_board(recording, tmp_path, skip_bad):
    """Exit 0; the first frames are flagged, the board is reacquired, and the offline estimates
    equal the online ones byte for byte."""
    out = tmp_path / "out"
    argv = ["process", str(recording), "--out", str(out), "--no-progress"] + (["--skip-bad"] if skip_bad else [])
    assert main(argv) == 0
    valid = _frames_valid(out)
    full = np.all(valid, axis=1)
    assert not valid[:3].any() and full.any() and full[-10:].all()
    assert not valid[: int(np.argmax(full))].any()
    for name in (ESTIMATES_CSV, FRAMES_CSV, ESTIMATES_TUM):
        assert filecmp.cmp(out / name, recording / layout.ESTIMATES_DIR / name, shallow=False), name
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["baselines"]["pnp"]["frames_with_full_set"] == int(full.sum())


def test_process_skips_a_corrupt_frame_among_those_without_the_board(recording, tmp_path):
    copy = tmp_path / "ds"
    shutil.copytree(recording, copy, ignore=shutil.ignore_patterns("estimates"))
    line = (copy / layout.CAM_CSV).read_text().splitlines()[2]  # the second frame
    img = copy / layout.CAM_IMAGES / line.split(",")[1]
    img.write_bytes(img.read_bytes()[:100])
    assert main(["process", str(copy), "--out", str(tmp_path / "strict"), "--no-progress"]) == 2
    assert main(["process", str(copy), "--out", str(tmp_path / "out"), "--skip-bad", "--no-progress"]) == 0
    summary = json.loads((tmp_path / "out" / "process.json").read_text())
    assert len(summary["skipped"]) == 1 and "corrupt" in summary["skipped"][0]
    valid = _frames_valid(tmp_path / "out")
    assert not valid[:3].any() and np.all(valid, axis=1)[-10:].all()


# -- the reproductions: legal settings that never give a lock -------------------------------
@pytest.mark.parametrize(
    "overrides",
    [
        ["camera.noise.blur_sigma=1.5"],
        ["camera.noise.exposure=0.05"],
        ["initial.aim_camera=false", "initial.gimbal=[1.2,0]"],
    ],
    ids=["blur", "dark", "gimbal-away"],
)
def test_runs_without_any_lock_fly_to_the_end_with_honest_metrics(overrides, tmp_path):
    sets = [a for o in ["camera.profile=ci", "duration=0.5", *overrides] for a in ("--set", o)]
    assert main(["run", "hover", *sets, "--out", str(tmp_path / "run"), "--no-progress"]) == 0
    m = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert m["frames"] == 16 and m["swapped_ids"] == 0
    assert m["frames_without_full_set"] == round(m["frames"] * (1 - m["landmarks_visible_fraction"]))
    if m["landmarks_visible_fraction"] == 0.0:
        assert m["centroid_image_error_final_px"] is None and m["baselines"]["pnp"]["samples"] == 0
