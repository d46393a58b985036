"""The tracking and path-following kinds end to end through the runner (short runs, numpy model)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from vision_hover.errors import VisionHoverError
from vision_hover.runner import prepare_scenario, run_prepared

COMMON = ["plant.engine=numpy"]


def run(name: str, tmp_path: Path, overrides: list[str]):
    prepared = prepare_scenario(name, COMMON + overrides)
    out = tmp_path / name
    return run_prepared(prepared, out, progress=False), out


def test_tracking_torque_writes_the_common_metrics(tmp_path: Path) -> None:
    result, out = run("tracking-torque", tmp_path, ["duration=3", "metrics.steady_state_start_s=2"])
    metrics = json.loads((out / "metrics.json").read_text())
    for key in ("position_error_rms_m", "position_error_max_m", "attitude_error_final_deg", "convergence_time_s",
                "bound_violations", "disturbance_estimate_error", "min_thrust_n", "real_time_factor",
                "steady_state_window_s", "thesis_position_error_rms_m"):
        assert key in metrics
    assert metrics["bound_violations"] == 0
    assert metrics["min_thrust_n"] > 0
    assert metrics["steady_state_window_s"] == [2.0, 3.0]
    for png in ("trajectory.png", "errors.png", "actuation.png", "disturbance_estimate.png", "position.png"):
        assert (out / png).stat().st_size > 0
    assert "ctrl.b2_hat" in result.log.names()


def test_too_aggressive_reference_warns_then_refuses(tmp_path: Path) -> None:
    """At 6 m/s the lemniscate needs downward accelerations beyond g: Assumption 14 fails."""
    overrides = ["duration=2", "metrics.steady_state_start_s=1", "reference.speed_m_s=6"]
    result, _out = run("tracking-rate", tmp_path, overrides)
    assert result.metrics["assumption_14_violated"] is True
    assert result.metrics["bound_violations"] > 0
    assert any(line.startswith("WARNING: Assumption 14") for line in result.summary)
    with pytest.raises(VisionHoverError, match="Assumption 14 fails"):
        run("tracking-rate", tmp_path / "stop", [*overrides, "controller.on_thrust_floor=stop"])


def test_path_following_gust_kind(tmp_path: Path) -> None:
    _result, out = run("path-following-gust", tmp_path,
                      ["duration=3", "thesis_disturbance.start_s=1", "metrics.steady_state_start_s=2"])
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["bound_violations"] == 0 and metrics["min_T_d_n"] > 0
    assert metrics["position_error_peak_after_disturbance_m"] > 0.001
    for png in ("trajectory.png", "errors.png", "actuation.png", "gamma_dot.png", "disturbance_estimate.png",
                "tilt.png"):
        assert (out / png).stat().st_size > 0


def test_same_seed_same_log_with_mocap_noise(tmp_path: Path) -> None:
    """Determinism from the scenario seed: the mocap noise (the only random source) is replayed."""
    overrides = ["duration=1.0", "metrics.steady_state_start_s=0.5", "mocap.position_sigma_m=0.002",
                 "controller.rate_hz=100", "mocap.rate_hz=100", "plant.physics_hz=400"]
    a, _ = run("tracking-rate", tmp_path / "a", overrides)
    b, _ = run("tracking-rate", tmp_path / "b", overrides)
    c, _ = run("tracking-rate", tmp_path / "c", [*overrides, "seed=7"])
    za, zb, zc = (r.log.get("ctrl.z1")[1] for r in (a, b, c))
    assert (za == zb).all()
    assert not (za == zc).all()
