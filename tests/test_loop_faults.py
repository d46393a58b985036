"""Faults injected while flying (scenario section ``faults``, docs/faults.md): each fault class
flown over five seeds and a 1e-9 perturbation of the initial state (docs/testing.md), with the
loop surviving it (the run ends, z > 0, no swapped ids, the observer within a design margin) and
the metrics counting exactly what was injected. The keys are validated with one line, listed by
``vision-hover run --help``, and every draw comes from the seed."""

from __future__ import annotations

from typing import cast

import numpy as np
import pytest

from vision_hover.cli import main
from vision_hover.episode.vision import run_vision_episode
from vision_hover.episode.vision_metrics import reacquisitions, summarize, vision_metrics
from vision_hover.runner import prepare_scenario
from vision_hover.scenarios.vision import VisionScenario
from vision_hover.signal_log import SignalLog

DURATION = 2.5
FRAME = 1.0 / 30.0
RUNS = [(seed, False) for seed in range(5)] + [(0, True)]
"""Seeds 0-4, and seed 0 with the initial position moved by 1e-9 m."""

WINDOW = (0.8, 1.6)
"""The fault window of the windowed classes: 24 frames, 40 altimeter samples."""

ATTITUDE_MARGIN_DEG = 5.0
"""Design margin for the observer under faults: the longest coasting here (< 0.9 s) at the
initial bias error (0.027 rad/s) is 1.4 deg, a spike clipped at 1.5 rad/s per axis for one
10 ms sample 1.5 deg, and the observer corrects between them (k_omega = 1/s)."""


def _fly(seed: int, perturbed: bool, *sets: str):
    position = "initial.p_W=[8.000000001, 6, 8]" if perturbed else "initial.p_W=[8, 6, 8]"
    config = cast(VisionScenario, prepare_scenario("hover", ["camera.profile=ci", f"duration={DURATION}", position,
                                                             *sets], seed=seed).config)
    log, timing = run_vision_episode(config, progress=False)
    return log, vision_metrics(log, config, timing)


def _fly_all(*sets: str):
    return [_fly(seed, perturbed, *sets) for seed, perturbed in RUNS]


def _survived(log: SignalLog, m: dict) -> None:
    """The loop ran to the end with the vehicle above the ground (Lemma 29), never a swapped id,
    and the observer within the design margin."""
    t, _ = log.get("truth.p_W")
    assert t[-1] == pytest.approx(DURATION)
    assert m["height_min_m"] > 0
    assert m["swapped_ids"] == 0
    assert m["attitude_error_max_deg_whole_run"] < ATTITUDE_MARGIN_DEG


def _in(t: np.ndarray, window: tuple[float, float]) -> np.ndarray:
    return (t >= window[0] - 1e-9) & (t < window[1] - 1e-9)


@pytest.fixture(scope="module")
def occlusion_runs():
    return _fly_all("camera.renderer=opencv", f"faults.occlusions=[{{landmarks: [1], windows: [{list(WINDOW)}]}}]")


@pytest.mark.closed_loop
def test_occluded_landmark_is_lost_for_the_window_and_reacquired(occlusion_runs):
    for log, m in occlusion_runs:
        _survived(log, m)
        t, valid = log.get("meas.valid")
        k = int(_in(t, WINDOW).sum())
        assert k == 24
        assert not valid[_in(t, WINDOW), 1].any()  # never reported while hidden (it would be a wrong id)
        assert m["frames_without_full_set"] >= k
        assert m["full_set_losses"] >= 1 and m["full_set_losses_unrecovered"] == 0
        assert m["reacquire_time_max_s"] >= WINDOW[1] - WINDOW[0] - 1e-9
        # the observer coasts once its last measurement is older than max_measurement_age_s (0.5 s)
        assert m["coasting_time_s"] >= WINDOW[1] - WINDOW[0] - 0.5 - FRAME


@pytest.fixture(scope="module")
def blob_runs():
    return _fly_all("camera.renderer=opencv", "faults.spurious_blobs.count=4",
                    "faults.spurious_blobs.radius_px=[1.5, 3]", "faults.spurious_blobs.speed_px_s=40")


@pytest.mark.closed_loop
def test_moving_spurious_blobs_never_swap_ids(blob_runs):
    for log, m in blob_runs:
        _survived(log, m)
        assert m["frames_with_blob_on_landmark"] is not None
    # the blobs do cross the landmarks' images (the fault was really there)
    assert sum(m["frames_with_blob_on_landmark"] for _, m in blob_runs) > 0


@pytest.fixture(scope="module")
def frame_runs():
    return _fly_all("camera.renderer=analytic", "faults.frames.drop_probability=0.2",
                    f"faults.frames.drop_windows=[{list(WINDOW)}]", "faults.frames.latency_s=0.05",
                    "faults.frames.late_probability=0.2", "faults.frames.late_by_s=0.1")


@pytest.mark.closed_loop
def test_dropped_and_late_frames_are_counted_and_fused_late(frame_runs):
    ticks = round(DURATION / FRAME) + 1
    dt = 1.0 / 240.0
    late = 0
    for log, m in frame_runs:
        _survived(log, m)
        t_drop, _ = log.get("fault.frame_dropped")
        assert m["frames_dropped"] == len(t_drop) >= 24 and _in(t_drop, WINDOW).sum() == 24
        # every exposure is delivered or dropped, but for those still on their way at the end
        assert ticks - 5 <= m["frames"] + m["frames_dropped"] <= ticks
        t_f, latency = log.get("fault.frame_latency_s")
        assert np.array_equal(t_f, log.get("meas.valid")[0])
        assert latency.min() >= 0.05 - 1e-9 and latency.max() <= 0.15 + dt + 1e-9  # the physics step quantizes
        late += int(np.sum(latency > 0.1))
        assert m["reacquire_time_max_s"] >= WINDOW[1] - WINDOW[0] - 1e-9
        assert m["coasting_time_s"] >= WINDOW[1] - WINDOW[0] - 0.5 - FRAME
    assert late > 0


@pytest.fixture(scope="module")
def inertial_runs():
    """Gyro spikes and saturation with altimeter dropouts (two sensors, one set of runs)."""
    return _fly_all("camera.renderer=analytic", "faults.gyro.spike_rate_hz=4",
                    "faults.gyro.spike_magnitude_rad_s=3", "faults.gyro.saturation_rad_s=1.5",
                    "faults.altimeter.dropout_probability=0.3", f"faults.altimeter.dropout_windows=[{list(WINDOW)}]")


@pytest.mark.closed_loop
def test_gyro_spikes_and_saturation_are_what_the_gyro_measured(inertial_runs):
    spikes = 0
    for log, m in inertial_runs:
        _survived(log, m)
        _, omega = log.get("meas.gyro_B")
        _, true_omega = log.get("truth.omega_B")
        _, bias = log.get("truth.bias_B")
        assert np.abs(omega).max() <= 1.5
        off = np.linalg.norm(omega - true_omega - bias, axis=1) > 0.1  # noise sigma: 0.002 rad/s
        assert m["gyro_spikes"] == int(off.sum()) == len(log.get("fault.gyro_spike")[0])
        assert m["gyro_saturated_samples"] == int(np.sum(np.any(np.abs(omega) >= 1.5, axis=1)))
        spikes += m["gyro_spikes"]
    # 4 spikes per second over 6 x 2.5 s: 60 expected (Poisson: 3 sigma is 23)
    assert 60 - 23 <= spikes <= 60 + 23


@pytest.mark.closed_loop
def test_altimeter_dropouts_leave_the_height_estimate_holding(inertial_runs):
    ticks = round(DURATION * 50) + 1
    for log, m in inertial_runs:
        _survived(log, m)
        t_alt, _ = log.get("meas.altitude")
        t_drop, _ = log.get("fault.altimeter_dropout")
        assert m["altimeter_dropouts"] == len(t_drop) and len(t_alt) + len(t_drop) == ticks
        assert not _in(t_alt, WINDOW).any() and _in(t_drop, WINDOW).sum() == 40
        # the height estimate holds its last value through the window
        t_h, h = log.get("est.height")
        held = h[_in(t_h, (WINDOW[0] + 0.02, WINDOW[1]))]
        assert np.all(held == held[0])


def test_reacquisition_times_from_frame_flags():
    t = np.arange(10) * 0.1
    full = np.array([False, True, True, False, False, True, False, True, False, False])
    times, still_open = reacquisitions(t, full)
    assert times == pytest.approx([0.2, 0.1]) and still_open == 1  # the first acquisition is no loss


def test_baselines_without_a_full_set_in_the_second_half_read_na():
    """Section 7: the image baselines' "(2nd half)" is the episode's second half; with landmark 0
    hidden all through it, PnP and image-only have no figure there (None, printed n/a), though
    they have frames in the first half."""
    config = cast(VisionScenario, prepare_scenario(
        "hover", ["camera.profile=ci", "camera.renderer=analytic", "duration=2",
                  "faults.occlusions=[{landmarks: [0], windows: [[1, 3]]}]"]).config)
    log, timing = run_vision_episode(config, progress=False)
    m = vision_metrics(log, config, timing)
    for name in ("pnp", "image_only"):
        b = m["baselines"][name]
        assert b["samples"] > 20 and b["samples_second_half"] == 0
        assert b["attitude_error_rms_deg"] is None and b["attitude_error_rms_deg_whole_run"] is not None
    assert "per-frame PnP baseline (2nd half): RMS n/a deg; image-only (Lemma 24): RMS n/a deg" in summarize(m)
    assert m["attitude_error_rms_deg"] is not None  # the observer has estimates there: it coasts


def test_faults_are_drawn_from_the_seed():
    sets = ("camera.renderer=opencv", "faults.spurious_blobs.count=3", "faults.spurious_blobs.speed_px_s=50",
            "faults.frames.drop_probability=0.3", "faults.gyro.spike_rate_hz=20",
            "faults.altimeter.dropout_probability=0.3", "duration=0.6")
    (a, m), (b, _), (c, _) = (_fly(seed, False, *sets) for seed in (2, 2, 3))
    assert a.names() == b.names()
    for name in a.names():
        assert np.array_equal(a.get(name)[1], b.get(name)[1], equal_nan=True), name
    for name in ("fault.frame_dropped", "fault.gyro_spike", "fault.altimeter_dropout"):
        assert len(a.get(name)[0]) > 0 and not np.array_equal(a.get(name)[0], c.get(name)[0]), name
    assert m["frames_dropped"] == len(a.get("fault.frame_dropped")[0])


@pytest.mark.parametrize("assignment, words", [
    ("faults.occlusions=[{landmarks: [4], windows: [[1, 2]]}]", "landmark ids"),
    ("faults.occlusions=[{landmarks: [1], windows: [[2, 1]]}]", "0 <= start < end"),
    ("faults.occlusions=[{landmarks: [1]}]", "faults.occlusions[0].windows"),
    ("faults.spurious_blobs.radius_px=[4, 2]", "0 < min <= max"),
    ("faults.frames.drop_probability=1", "less than 1"),
    ("faults.frames.latency_s=.nan", "finite"),
    ("faults.gyro.saturation_rad_s=-1", "greater than 0"),
    ("faults.altimeter.dropout_windows=[[1]]", "faults.altimeter.dropout_windows"),
    ("faults.camera=1", "allowed under faults: altimeter, frames, gyro, occlusions, spurious_blobs"),
])
def test_bad_fault_keys_get_one_line_and_exit_2(assignment, words, tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["run", "hover", "--set", assignment, "--out", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and words in err and "Traceback" not in err
    assert not out.exists() or not any(out.iterdir())


def test_blobs_need_an_image(capsys):
    args = ["run", "hover", "--set", "camera.renderer=analytic", "--set", "faults.spurious_blobs.count=2"]
    assert main(args) == 2
    assert "analytic camera renders none" in capsys.readouterr().err


def test_run_help_lists_every_fault_section(capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["run", "--help"])
    assert exit_info.value.code == 0
    text = capsys.readouterr().out
    assert "docs/faults.md" in text and "faults.occlusions=[{landmarks, windows, level}" in text
    for section in ("spurious_blobs.{count", "frames.{drop_probability", "gyro.{spike_rate_hz",
                    "altimeter.{dropout_probability"):
        assert f"faults.{section}" in text
