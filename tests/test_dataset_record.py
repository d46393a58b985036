"""Recording a vision episode as a dataset, reading it back, and replaying it offline:
the EuRoC layout, physical consistency of the recorded IMU, online == offline bit for bit,
and crash safety (a killed recording reads back whole up to its last listed frame)."""

from __future__ import annotations

import filecmp
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import cast

import numpy as np
import pytest
import yaml

from vision_hover.camera.gimbal import CAMERA_OFFSET_B, R_BC
from vision_hover.camera.profile import load_profile
from vision_hover.datasets import layout
from vision_hover.datasets.estimates import ESTIMATES_CSV, ESTIMATES_TUM, FRAMES_CSV, read_estimates
from vision_hover.datasets.reader import decode_image, read_dataset
from vision_hover.datasets.replay import estimator_settings, replay, warm_up
from vision_hover.episode.vision import run_vision_episode
from vision_hover.geometry.rotations import rotation_from_quat
from vision_hover.record import record
from vision_hover.runner import prepare_scenario
from vision_hover.scenarios.vision import VisionScenario

OVERRIDES = ["camera.profile=ci", "duration=1.5", "initial.observer_attitude_error_deg=[3, -2, 4]"]


@pytest.fixture(scope="module")
def recorded(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("rec") / "ds"
    record(prepare_scenario("hover", OVERRIDES, seed=3), root, progress=False)
    return root


def _csv(path: Path) -> tuple[str, np.ndarray]:
    lines = path.read_text().splitlines()
    return lines[0], np.array([[float(x) for x in ln.split(",")] for ln in lines[1:]])


def test_euroc_layout_and_calibration(recorded):
    lines = (recorded / layout.CAM_CSV).read_text().splitlines()
    assert lines[0] == "#timestamp [ns],filename"
    rows = [ln.split(",") for ln in lines[1:]]
    assert len(rows) == 46  # 1.5 s at 30 Hz, frames at t = 0 and t = 1.5
    profile = load_profile("ci")
    for ns, name in rows:
        assert name == f"{ns}.png"
        assert (recorded / layout.CAM_IMAGES / name).is_file()
    img = decode_image(read_dataset(recorded).frames[0])
    assert img.shape == (profile.height, profile.width) and img.dtype == np.uint8
    assert not list((recorded / layout.CAM_IMAGES).glob("*.part"))
    cam = yaml.safe_load((recorded / layout.CAM_YAML).read_text())
    assert cam["intrinsics"] == [profile.fx, profile.fy, profile.cx, profile.cy]
    assert cam["resolution"] == [profile.width, profile.height] and cam["rate_hz"] == 30.0
    assert cam["distortion_coefficients"] == list(profile.distortion[:4])
    T = np.array(cam["T_BS"]["data"]).reshape(4, 4)
    assert np.array_equal(T[:3, :3], R_BC(0.0, 0.0)) and np.array_equal(T[:3, 3], CAMERA_OFFSET_B)
    marks = yaml.safe_load((recorded / layout.LANDMARKS_YAML).read_text())["landmarks"]
    assert [m["id"] for m in marks] == [0, 1, 2, 3]
    assert marks[0]["position_W"] == [2.0, 1.2, 0.0] and marks[0]["radius"] == 0.7
    imu_header = (recorded / layout.IMU_CSV).read_text().splitlines()[0]
    assert imu_header.startswith("#timestamp [ns],w_RS_S_x [rad s^-1]") and imu_header.count(",") == 6
    gt_header = (recorded / layout.TRUTH_CSV).read_text().splitlines()[0]
    assert gt_header.split(",")[4] == "q_RS_w []" and gt_header.count(",") == 16
    scenario = yaml.safe_load((recorded / "scenario.yaml").read_text())
    assert scenario["seed"] == 3 and scenario["camera"]["profile"] == "ci"


def test_recorded_imu_agrees_with_recorded_truth(recorded):
    """Independent physics: gyro - bias matches the rate of the ground-truth attitude; the
    specific force of a quadrotor (thrust along +z_B only, no drag here) has no x, y part."""
    _, imu = _csv(recorded / layout.IMU_CSV)
    _, gt = _csv(recorded / layout.TRUTH_CSV)
    assert np.array_equal(imu[:, 0], gt[:, 0])
    R = np.array([rotation_from_quat(q) for q in gt[:, 4:8]])
    dt = np.diff(gt[:, 0]) * 1e-9
    omega = np.array([np.array([M[2, 1], M[0, 2], M[1, 0]]) for M in
                      (np.transpose(R[:-1], (0, 2, 1)) @ R[1:] - np.transpose(R[1:], (0, 2, 1)) @ R[:-1]) / 2])
    omega /= dt[:, None]
    residual = imu[1:, 1:4] - gt[1:, 11:14] - omega
    assert np.sqrt(np.mean(residual**2)) < 3 * 0.002 + 0.01  # gyro noise sigma 0.002 + interval mismatch
    f_B = imu[:, 4:7]
    assert np.all(np.abs(f_B[:, :2]) < 0.1) and np.all(f_B[:, 2] > 0)
    # bias column is the scenario's constant gyro bias; the quaternion is unit, w first and >= 0
    assert np.allclose(gt[:, 11:14], [0.02, -0.015, 0.01])
    assert np.allclose(np.linalg.norm(gt[:, 4:8], axis=1), 1.0) and np.all(gt[:, 4] >= 0)


def test_offline_estimates_equal_online_bit_for_bit(recorded, tmp_path):
    out = tmp_path / "offline"
    summary = replay(read_dataset(recorded), out, progress=False)
    assert summary.frames == 46 and summary.gyro_samples == 151
    for name in (ESTIMATES_CSV, FRAMES_CSV, ESTIMATES_TUM):
        assert filecmp.cmp(out / name, recorded / layout.ESTIMATES_DIR / name, shallow=False), name
    # and both equal the episode's own log (same seed, no recorder attached): same floats, same times
    config = cast(VisionScenario, prepare_scenario("hover", OVERRIDES, seed=3).config)
    log, _ = run_vision_episode(config, progress=False)
    t_log, R_log = log.get("est.R_WB")
    _, b_log = log.get("est.bias_B")
    est = read_estimates(out)
    assert np.array_equal(est.t, t_log)
    assert np.array_equal(est.R_WB.reshape(-1, 9), R_log)
    assert np.array_equal(est.bias_B, b_log)
    _, uv_log = log.get("meas.uv")
    assert np.array_equal(np.nan_to_num(est.uv.reshape(-1, 8), nan=-1.0), np.nan_to_num(uv_log, nan=-1.0))


@pytest.mark.parametrize("profile", ["ci", "pelican"])
def test_warm_up_runs_detection_then_tracking(recorded, profile):
    """The warm-up's synthetic frames take the paths a replay takes: a cold-start detection of the
    full landmark set, then tracked frames (so every compiled kernel is loaded before timing)."""
    ds = read_dataset(recorded)
    outputs = warm_up(estimator_settings(ds), load_profile(profile), ds.board)
    assert all(o.observation.full_set for o in outputs)
    assert outputs[0].prediction is None and all(o.prediction is not None for o in outputs[1:])


def test_truncated_last_line_is_ignored_and_noted(recorded, tmp_path):
    copy = tmp_path / "ds"
    shutil.copytree(recorded, copy)
    with open(copy / layout.IMU_CSV, "a") as f:
        f.write("1600000000,0.01,0.0")  # a row cut off by a crash: no newline
    ds = read_dataset(copy)
    assert len(ds.imu) == 151
    assert any("truncated last line" in n and layout.IMU_CSV in n for n in ds.issues.notes)


def _cli(*args: str) -> list[str]:
    return [sys.executable, "-c", "import sys; from vision_hover.cli import main; sys.exit(main())", *args]


def _default_sigint() -> None:
    """In the recorder's process before it starts: Ctrl-C as a terminal delivers it. A process started
    with SIGINT ignored (a background job of a non-interactive shell, some CI runners) keeps it ignored,
    and Python then installs no KeyboardInterrupt handler: the recorder would not see the signal."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _wait_for_frames(root: Path, n: int, proc: subprocess.Popen, timeout: float = 60.0) -> None:
    csv = root / layout.CAM_CSV
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if csv.is_file() and csv.read_text().count("\n") > n:
            return
        assert proc.poll() is None, "recorder ended early"
        time.sleep(0.05)
    raise AssertionError("recorder wrote no frames")


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGINT, signal.SIGTERM])
def test_interrupted_recording_reads_back_whole(tmp_path, sig):
    root = tmp_path / "ds"
    proc = subprocess.Popen(_cli("record", "hover", "--set", "camera.profile=ci", "--set", "duration=60",
                                 "--out", str(root), "--no-progress"),
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env={**os.environ},
                            preexec_fn=_default_sigint)
    try:
        _wait_for_frames(root, 12, proc)
    finally:
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=30)
    assert proc.returncode == (-9 if sig == signal.SIGKILL else 130), err
    ds = read_dataset(root)
    assert len(ds.frames) >= 12 and not ds.issues.skipped
    for f in ds.frames:
        decode_image(f, (120, 188))
    out = tmp_path / "offline"
    replay(ds, out, progress=False)
    online, offline = read_estimates(root / layout.ESTIMATES_DIR), read_estimates(out)
    # offline is the online run up to the last whole sample (the last gyro row may still have been pending)
    n = len(offline.t)
    assert n >= len(online.t) - 1 and n > 30
    assert np.array_equal(offline.R_WB, online.R_WB[:n]) and np.array_equal(offline.bias_B, online.bias_B[:n])
    m = len(offline.frame_t)
    assert m == len(ds.frames) and np.array_equal(offline.frame_t, online.frame_t[:m])


def _tree(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


def test_same_seed_same_dataset_bit_for_bit(tmp_path):
    overrides = ["camera.profile=ci", "duration=0.4"]
    for name, seed in (("a", 5), ("b", 5), ("c", 6)):
        record(prepare_scenario("hover", overrides, seed=seed), tmp_path / name, progress=False)
    a, b, c = (_tree(tmp_path / n) for n in "abc")
    assert a.keys() == b.keys() and all(a[k] == b[k] for k in a)
    assert a[layout.IMU_CSV] != c[layout.IMU_CSV]  # another seed, other noise (gyro and accelerometer)
