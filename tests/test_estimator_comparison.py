"""The offline estimator comparison of the ``estimators`` study (docs/estimators.md): the observer
replayed over a run's logged measurements is the online estimate bit for bit (so every other method
is scored on exactly what the observer read); tuning on training rows and scoring on held-out rows;
the study's ``evaluate`` key validated with one line."""

from __future__ import annotations

from typing import cast

import numpy as np
import pytest

from vision_hover.episode.vision import run_vision_episode
from vision_hover.errors import ScenarioError
from vision_hover.evaluation.estimator_comparison import (
    GAINS,
    check_grids,
    compare_log,
    grid_table,
    markdown_table,
    observer_measurements,
    paired_rates,
    run_observer,
    stream_from_log,
    tune_and_score,
)
from vision_hover.runner import prepare_scenario
from vision_hover.scenarios.vision import VisionScenario
from vision_hover.studies.engine import load_study
from vision_hover.studies.schema import builtin_study_names, parse_study

RUNS = [(seed, False) for seed in range(5)] + [(0, True)]
"""Seeds 0-4, and seed 0 with the initial position moved by 1e-9 m (docs/testing.md)."""


def _episode(seed: int, perturbed: bool, *sets: str, duration: float = 1.0):
    position = "initial.p_W=[8.000000001, 6, 8]" if perturbed else "initial.p_W=[8, 6, 8]"
    sets = ("camera.profile=ci", f"duration={duration}", position, *sets)
    config = cast(VisionScenario, prepare_scenario("hover", list(sets), seed=seed).config)
    log, _ = run_vision_episode(config, progress=False)
    return log, config


@pytest.mark.closed_loop
@pytest.mark.parametrize("seed, perturbed", RUNS)
def test_observer_replay_is_the_online_estimate_bit_for_bit(seed, perturbed):
    """Lemma 24's R_m fed, with the run's own (non-default) gains, over the logged gyro samples and frames, and with
    the camera link delaying every frame by 20 ms and some by 50 ms more (frames met at arrival)."""
    gains = ("observer.k_omega=0.6", "observer.k_b=0.2", "observer.measurement=lemma24")
    log, config = _episode(seed, perturbed, "camera.renderer=analytic", *gains)
    s = stream_from_log(log, config)
    assert s.observer_gains == (0.6, 0.2) and s.frame_arrival is None and s.R_online is not None
    assert np.array_equal(run_observer(s, *s.observer_gains), s.R_online)
    log, config = _episode(seed, perturbed, "camera.renderer=analytic", *gains, "faults.frames.latency_s=0.02",
                           "faults.frames.late_probability=0.3", "faults.frames.late_by_s=0.05")
    s = stream_from_log(log, config)
    assert s.frame_arrival is not None and np.all(s.frame_arrival > s.frame_t) and s.R_online is not None
    assert np.array_equal(run_observer(s, *s.observer_gains), s.R_online)


@pytest.mark.closed_loop
@pytest.mark.parametrize("seed, perturbed", RUNS)
def test_replay_of_a_scheduled_observer_is_the_online_estimate_bit_for_bit(seed, perturbed):
    """A run whose observer switches gains mid-run (observer.t_switch, GainSchedule): the stream carries
    the schedule, and the replay with it is the online estimate bit for bit; without it, it is not."""
    sets = ("observer.t_switch=0.5", "observer.k_omega_after=0.3", "observer.k_b_after=0.05",
            "observer.measurement=lemma24")
    log, config = _episode(seed, perturbed, "camera.renderer=analytic", *sets)
    s = stream_from_log(log, config)
    assert s.observer_gains == (1.0, 0.3) and s.observer_schedule == (0.5, 0.3, 0.05) and s.R_online is not None
    assert np.array_equal(run_observer(s, *s.observer_gains, None, s.observer_schedule), s.R_online)
    assert not np.array_equal(run_observer(s, *s.observer_gains), s.R_online)


@pytest.mark.closed_loop
@pytest.mark.parametrize("seed, perturbed", RUNS)
def test_replay_of_a_position_aware_observer_is_the_online_estimate_bit_for_bit(seed, perturbed):
    """A run whose observer read the position-aware measurement (observer.measurement = position_aware, its
    filter told the thrust commanded): the stream carries the filter's settings, and the replay through the
    same code (PositionAwareMeasurement) is the online estimate bit for bit, also when the link delays and
    drops frames; on Lemma 24's R_m instead, it is not."""
    sets = ("camera.renderer=analytic", "observer.measurement=position_aware",
            "observer.position_filter.pixel_sigma=0.5")
    for faults in ((), ("faults.frames.latency_s=0.02", "faults.frames.late_probability=0.3",
                        "faults.frames.late_by_s=0.05", "faults.frames.drop_probability=0.1")):
        log, config = _episode(seed, perturbed, *sets, *faults, duration=3.0)
        s = stream_from_log(log, config)
        assert s.position_filter is not None and s.position_filter.pixel_sigma == 0.5 and s.R_online is not None
        assert s.specific_thrust is not None and np.all(s.specific_thrust > 0)
        assert np.array_equal(run_observer(s, *s.observer_gains, observer_measurements(s), s.observer_schedule),
                              s.R_online)
        assert not np.array_equal(run_observer(s, *s.observer_gains, None, s.observer_schedule), s.R_online)
        point = {"pixel_sigma": [0.5], "gyro_noise": [2e-4], "bias_walk": [1e-5], "accel_noise": [0.01],
                 "disturbance_walk": [3e-4]}
        grids = {**TINY_GRIDS, "mekf_thrust": point, "observer_position_aware": point}
        assert compare_log(log, config, grids)["online"]["replay_max_abs_diff"] == 0.0


TINY_GRIDS = {"observer": {"k_omega": [0.2, 1.0], "k_b": [0.3]}, "mahony": {"k_P": [2.0], "k_I": [0.6]},
              "mahony_vectors": {"k_P": [2.0], "k_I": [0.6]},
              "mekf": {"pixel_sigma": [1.0], "gyro_noise": [2e-4], "bias_walk": [1e-4], "accel_noise": [1.0]},
              "observer_switched": {"t_switch": [1.0], "k_omega": [0.2, 1.0], "k_b": [0.3]}}


def test_comparison_over_a_rendered_run():
    """A rendered (ROI) ci run whose observer read Lemma 24's R_m: every method scored over the second half, the
    replay exact, the observer grid point at the run's gains equal to the default row, and so the switched
    observer that switches to the same gains."""
    log, config = _episode(0, False, "camera.renderer=roi", "observer.measurement=lemma24", duration=3.0)
    out = compare_log(log, config, TINY_GRIDS)
    assert out["window_start_s"] == 1.5
    assert out["online"]["replay_max_abs_diff"] == 0.0
    assert out["online"]["rms_deg"] == out["observer_default"]["rms_deg"]
    assert out["observer"][1] == {"k_omega": 1.0, "k_b": 0.3, "rms_deg": out["observer_default"]["rms_deg"]}
    switched = {(r["k_omega"], r["k_b"]): r["rms_deg"] for r in out["observer_switched"]}
    assert switched[(1.0, 0.3)] == out["observer_default"]["rms_deg"]  # switching to the same gains: no change
    assert switched[(0.2, 0.3)] != out["observer_default"]["rms_deg"]
    assert out["pnp"]["frames"] > 40 and out["image_only"]["frames"] == out["pnp"]["frames"]
    for method in ("pnp", "image_only", "gyro_only"):
        assert out[method]["rms_deg"] > 0
    for method in GAINS:
        assert all(r["rms_deg"] is not None and r["rms_deg"] > 0 for r in out[method])
    assert out["pnp_over_observer_default"] == out["pnp"]["rms_deg"] / out["observer_default"]["rms_deg"]


def test_comparison_over_a_rendered_position_aware_run():
    """The same rendered run with ci's default measurement (observer.measurement = auto: position_aware): the replay
    exact, and the position-aware observer's grid point at the run's filter settings equal to the default row, the
    observer on R_m not."""
    log, config = _episode(0, False, "camera.renderer=roi", duration=3.0)
    assert config.observer_measurement() == "position_aware"
    out = compare_log(log, config)
    assert out["online"]["replay_max_abs_diff"] == 0.0
    aware = {(r["pixel_sigma"], r["disturbance_walk"]): r["rms_deg"] for r in out["observer_position_aware"]}
    assert aware[(0.3, 3e-4)] == out["observer_default"]["rms_deg"]
    assert aware[(0.1, 3e-4)] != out["observer_default"]["rms_deg"]
    assert all(r["rms_deg"] != out["observer_default"]["rms_deg"] for r in out["observer"])


def _rows(n: int) -> list[dict]:
    """Study rows: observer grid point 1 best on runs 0-3, point 0 best on the later runs."""
    p = "metric.estimators."
    rows = []
    for run_i in range(n):
        r = {"run": run_i, "status": "ok"}
        r.update({p + "pnp.rms_deg": 1.0, p + "image_only.rms_deg": 1.1, p + "gyro_only.rms_deg": 9.0,
                  p + "observer_default.rms_deg": 0.5, p + "observer_default.k_omega": 1.0,
                  p + "observer_default.k_b": 0.3})
        for i, (k_omega, rms) in enumerate([(0.2, 0.4 if run_i >= 4 else 0.6), (1.0, 0.5)]):
            r.update({p + f"observer.{i}.k_omega": k_omega, p + f"observer.{i}.k_b": 0.3,
                      p + f"observer.{i}.rms_deg": rms})
        rows.append(r)
    return rows


def test_tuning_uses_only_the_training_runs():
    rows = _rows(10)
    scores = {s.name: s for s in tune_and_score(rows, 4)}
    tuned = scores["observer (tuned)"]
    assert tuned.gains == {"k_omega": 1.0, "k_b": 0.3} and tuned.train_mean == 0.5  # runs 0-3 pick point 1
    assert tuned.n == 6 and tuned.mean == 0.5 and tuned.on_grid_edge == ("k_omega",)
    assert scores["pnp"].ratio_pnp == 1.0 and scores["observer_default"].ratio_pnp == 2.0
    assert {s.name: s for s in tune_and_score(rows[::-1], 4)}["observer (tuned)"] == tuned  # by run index
    lines = markdown_table(list(scores.values()))
    assert len(lines) == 2 + len(scores) and "grid edge: k_omega" in lines[3]
    rates = paired_rates(rows, list(scores.values()))
    assert "| pnp | 6/6 = 100 %" in "\n".join(rates)  # the observer is at least as accurate in all 6
    assert "| observer_default | — | 6/6 = 100 %" in "\n".join(rates)  # PnP / observer = 2
    with pytest.raises(ValueError, match="n_train"):
        tune_and_score(rows, 10)
    grid = grid_table(rows[4:], "observer")
    assert grid[2] == "| 0.2 | 0.3 | 6 | 0.4000 | 0.4000 |" and grid[3] == "| 1 | 0.3 | 6 | 0.5000 | 0.5000 |"


@pytest.mark.parametrize("grids, message", [
    ({"kalman": {}}, "unknown estimator 'kalman'"),
    ({"mahony": {"k_P": [1.0], "k_D": [1.0]}}, "has no gain 'k_D'"),
    ({"mahony": {"k_P": [1.0]}}, "gain 'k_I' needs a non-empty list"),
    ({"mahony": {"k_P": [1.0], "k_I": [-1.0]}}, "finite numbers >= 0"),
])
def test_grids_are_checked(grids, message):
    with pytest.raises(ValueError, match=message):
        check_grids(grids)


def test_the_estimators_study_is_built_in_and_its_evaluate_key_is_checked():
    assert "estimators" in builtin_study_names()
    study = load_study("estimators", samples=4)
    assert study.config.evaluate == {"estimators": {"train_fraction": 0.3}}
    base = {"scenario": "hover", "samples": 2}
    for evaluate, message in [
        ({"kalman": {}}, "unknown evaluation 'kalman'"),
        ({"estimators": {"train": 3}}, "estimators has no option 'train'"),
        ({"estimators": {"train_fraction": 1.0}}, "train_fraction must be in"),
        ({"estimators": {"grids": {"mekf": {"pixel_sigma": [1.0]}}}}, "gain 'gyro_noise' needs"),
    ]:
        with pytest.raises(ScenarioError, match=message) as info:
            parse_study({**base, "evaluate": evaluate}, "x")
        assert "\n" not in str(info.value) and "study 'x'" in str(info.value)
