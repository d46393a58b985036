"""End to end: the hover scenario at the ci profile, with noise and gyro bias, through the CLI; the
closed-loop figures over five seeds and a 1e-9 perturbation of the initial state (docs/testing.md)."""

from __future__ import annotations

import json
from typing import Any, cast

import numpy as np
import pytest

from vision_hover.cli import main
from vision_hover.episode.vision import run_vision_episode
from vision_hover.episode.vision_metrics import vision_metrics
from vision_hover.runner import prepare_scenario
from vision_hover.scenarios.vision import VisionScenario
from vision_hover.signal_log import SignalLog

REQUIRED_METRICS = {
    "position_error_final_m", "attitude_error_rms_deg", "bias_error_final_rad_s", "centroid_image_error_final_px",
    "landmarks_visible_fraction", "real_time_factor", "converged", "centroid_error_rms_px", "swapped_ids",
    "frames_without_full_set", "render_ms_per_frame", "perception_ms_per_frame", "attitude_error_rms_deg_whole_run",
    "landmarks_hidden_by_vehicle", "coasting_time_s", "full_set_losses", "reacquire_time_max_s", "frames_dropped",
    "warm_up_s",
}


RUNS = [(seed, False) for seed in range(5)] + [(0, True)]
"""Seeds 0-4, and seed 0 with the initial position moved by 1e-9 m (docs/testing.md)."""


def _position(perturbed: bool) -> str:
    return "initial.p_W=[8.000000001, 6, 8]" if perturbed else "initial.p_W=[8, 6, 8]"


@pytest.fixture(scope="module")
def hover_runs(tmp_path_factory):
    """The 40 s hover at ci with images and perception in the loop (the opencv camera: the same
    perception as the PyBullet renders, 5x cheaper), over the runs of :data:`RUNS`; the first
    through the command line into a run folder. Returns (folder or None, metrics) per run."""
    out = []
    for k, (seed, perturbed) in enumerate(RUNS):
        sets = ["camera.profile=ci", "camera.renderer=opencv", _position(perturbed)]
        if k == 0:
            folder = tmp_path_factory.mktemp("hover") / "run"
            args = ["run", "hover", *[a for s in sets for a in ("--set", s)], "--seed", str(seed)]
            assert main([*args, "--out", str(folder), "--no-progress"]) == 0
            out.append((folder, json.loads((folder / "metrics.json").read_text())))
        else:
            config = cast(VisionScenario, prepare_scenario("hover", sets, seed=seed).config)
            log, timing = run_vision_episode(config, progress=False)
            out.append((None, vision_metrics(log, config, timing)))
    return out


@pytest.mark.closed_loop
def test_hover_ends_at_the_hover_point_with_an_accurate_observer(hover_runs):
    """Theorem 34 in the loop, with noise and gyro bias: at the end within metrics.convergence_radius_m
    (0.2 m) of the hover point, z > 0 throughout (Lemma 29), the observer's steady-state RMS below
    1 deg and the bias found (design margins of the scenario's convergence criterion)."""
    assert set(hover_runs[0][1]) >= REQUIRED_METRICS
    for _, m in hover_runs:
        assert m["position_error_final_m"] < 0.2
        assert m["height_min_m"] > 0
        assert m["attitude_error_rms_deg"] < 1.0
        assert m["bias_error_final_rad_s"] < 0.005  # the true bias is 0.027 rad/s in norm
        assert m["swapped_ids"] == 0 and m["landmarks_visible_fraction"] > 0.95
        assert m["centroid_image_error_final_px"] < 2.0  # centroid image at the image centre (Fig. 6.4)
        assert m["converged"] is True


def test_run_folder_holds_log_plots_and_resolved_scenario(hover_runs):
    hover_run = hover_runs[0][0]
    log = SignalLog.load(hover_run / "log.npz")
    for name in ("truth.p_W", "truth.R_WB", "meas.gyro_B", "meas.uv", "meas.altitude", "est.R_WB", "est.bias_B",
                 "cmd.thrust", "cmd.torque_B", "cmd.gimbal_rates"):
        t, v = log.get(name)
        assert len(t) == len(v) > 10 and np.all(np.diff(t) > 0)
    t, p = log.get("truth.p_W")
    assert p[:, 2].min() > 0  # Lemma 29 on the full system
    for png in ("position_error.png", "centroid_image.png", "actuation.png", "observer_error.png"):
        assert (hover_run / png).stat().st_size > 10_000
    assert "profile: ci" in (hover_run / "scenario.yaml").read_text()


def _short_run(tmp_path, seed: int, name: str) -> SignalLog:
    out = tmp_path / name
    args = ["run", "hover", "--set", "camera.profile=ci", "--set", "duration=1.0", "--seed", str(seed)]
    assert main([*args, "--out", str(out), "--no-progress"]) == 0
    return SignalLog.load(out / "log.npz")


def test_same_seed_gives_the_same_log_bit_for_bit(tmp_path):
    a, b, c = _short_run(tmp_path, 3, "a"), _short_run(tmp_path, 3, "b"), _short_run(tmp_path, 4, "c")
    assert a.names() == b.names()
    for name in a.names():
        assert np.array_equal(a.get(name)[1], b.get(name)[1], equal_nan=True), name
    assert not np.array_equal(a.get("meas.gyro_B")[1], c.get("meas.gyro_B")[1])


@pytest.mark.closed_loop
def test_gyro_fusion_beats_the_per_frame_image_baselines(hover_runs):
    """The observer against the per-frame PnP (IPPE + LM, ambiguity resolved by the previous frame)
    and the unfiltered Lemma 24 attitude over the same second half: fusing the gyros filters the
    image noise, in every run."""
    for _, m in hover_runs:
        pnp, image_only = m["baselines"]["pnp"], m["baselines"]["image_only"]
        assert pnp["samples_second_half"] > 500 and image_only["samples_second_half"] > 500
        assert pnp["attitude_error_rms_deg"] < 2.0  # a wrong branch of the planar ambiguity costs tens of degrees
        assert m["attitude_error_rms_deg"] < image_only["attitude_error_rms_deg"]
        assert m["attitude_error_rms_deg"] < pnp["attitude_error_rms_deg"]


def test_roi_rendering_gives_the_full_frame_centroids(tmp_path):
    """camera.renderer = roi renders only windows around the landmarks: the same observations,
    frame after frame of a closed-loop run (noise-free images, so that the sensor noise drawn over
    the ground outside the windows does not move the perception's background estimate)."""
    logs = {}
    for renderer in ("tiny", "roi"):
        out = tmp_path / renderer
        args = ["run", "hover", "--set", "camera.profile=ci", "--set", "duration=1.0",
                "--set", f"camera.renderer={renderer}", "--set", "camera.noise.read_sigma=0",
                "--out", str(out), "--no-progress"]
        assert main(args) == 0
        logs[renderer] = SignalLog.load(out / "log.npz")
    uv_full, uv_roi = logs["tiny"].get("meas.uv")[1], logs["roi"].get("meas.uv")[1]
    assert np.all(np.isfinite(uv_full))
    assert np.max(np.abs(uv_full - uv_roi)) < 0.01


@pytest.mark.closed_loop
@pytest.mark.parametrize("seed, perturbed", RUNS)
def test_analytic_camera_hovers_at_the_pelican_profile(seed, perturbed):
    config = cast(VisionScenario, prepare_scenario("hover", ["camera.renderer=analytic", _position(perturbed)],
                                                   seed=seed).config)
    log, timing = run_vision_episode(config, progress=False)
    m = vision_metrics(log, config, timing)
    assert m["position_error_final_m"] < 0.2 and m["height_min_m"] > 0
    assert m["attitude_error_rms_deg"] < 0.5  # 0.1 px of noise at 752x480: a quarter of the ci error margin


def test_video_needs_images(tmp_path, capsys):
    args = ["run", "hover", "--set", "camera.renderer=analytic", "--video", "--out", str(tmp_path / "v")]
    assert main([*args, "--no-progress"]) == 2
    assert "--video needs images" in capsys.readouterr().err


def test_video_option_writes_the_camera_view(tmp_path):
    out = tmp_path / "video"
    args = ["run", "hover", "--set", "camera.profile=ci", "--set", "duration=1.0", "--video", "--out", str(out)]
    assert main([*args, "--no-progress"]) == 0
    import imageio.v2 as imageio

    reader: Any = imageio.get_reader(str(out / "camera.mp4"))  # a Reader; imageio types it as an array
    frames = sum(1 for _ in reader)
    assert frames == 31  # 30 Hz over [0, 1] s, both ends


_COMPILE_PROBE = """
import sys, numba
from vision_hover.camera.profile import load_profile
from vision_hover.episode import vision
from vision_hover.runner import prepare_scenario
from vision_hover.scenarios import vision_assembly
from vision_hover.scenarios.vision import landmark_board

def compiled():
    return {f"{name}.{attr}": len(obj.signatures) for name, mod in list(sys.modules.items())
            if name.startswith("vision_hover") for attr, obj in vars(mod).items()
            if isinstance(obj, numba.core.registry.CPUDispatcher)}

cfg = prepare_scenario("hover", ["camera.profile=ci", "duration=1.0", *sys.argv[1:]]).config
print("warm-up s", vision_assembly.warm_up_once(cfg, load_profile("ci"), landmark_board(cfg)))
before = compiled()
vision.run_vision_episode(cfg, progress=False)
after = compiled()
print("kernels", len(after), "signatures", sum(after.values()))
print("new", {k: (before.get(k, 0), n) for k, n in after.items() if before.get(k, 0) != n})
vision_assembly._warm = False  # as in a fresh process: the episode warms up by itself, before its timed loop
print("episode-warm-up-s", vision.run_vision_episode(cfg, progress=False)[1]["warm_up_s"])
"""


@pytest.mark.parametrize("sets", [[], ["camera.renderer=analytic", "plant.engine=numpy"]])
def test_no_kernel_is_compiled_inside_the_timed_loop(sets):
    """Numba compiles (or loads from its cache) each kernel signature on its first call: the
    episode's warm-up must have made every call the loop makes, so that no compilation is ever
    counted as per-frame perception time or real-time factor (issue 12, section 7). Run in a
    fresh process, where nothing else has loaded a kernel yet."""
    import subprocess
    import sys

    proc = subprocess.run([sys.executable, "-c", _COMPILE_PROBE, *sets], capture_output=True, text=True,
                          timeout=600)
    assert proc.returncode == 0, proc.stderr
    lines = dict(line.split(" ", 1) for line in proc.stdout.splitlines() if " " in line)
    assert int(lines["kernels"].split()[0]) >= 10  # the probe sees the compiled kernels
    assert lines["new"] == "{}", lines["new"]
    assert float(lines["episode-warm-up-s"]) > 0
