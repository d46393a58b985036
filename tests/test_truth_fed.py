"""The generic truth-fed loop: rates and zero-order hold, actuator lag, disturbance, drag, logging."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from vision_hover.episode import truth_fed_metrics as tm
from vision_hover.episode.truth_fed import Controller, run_truth_fed
from vision_hover.messages import Actuation, MocapSample
from vision_hover.randomness import rng_for
from vision_hover.scenarios.truth_fed import TruthFedScenario
from vision_hover.signal_log import Channel


class ConstantForce:
    """Holds a constant body force; records how it was called."""

    signals = (Channel("ctrl.n_updates", (), "1", "", "controller", "updates so far"),)

    def __init__(self, f_B, rate_hz: float = 50.0) -> None:
        self.rate_hz = rate_hz
        self.f_B = np.asarray(f_B, float)
        self.times: list[float] = []

    def update(self, sample: MocapSample) -> Actuation:
        self.times.append(sample.t)
        return Actuation(self.f_B, np.zeros(3))

    def log_signals(self) -> dict[str, np.ndarray]:
        return {"n_updates": np.array(len(self.times), float)}


def _scenario(**over) -> TruthFedScenario:
    raw = {
        "kind": "test",
        "duration": 1.0,
        "vehicle": {"mass_kg": 2.0, "inertia_diag_kg_m2": (1.0, 2.0, 3.0), "gravity_m_s2": 0.0},
        "plant": {"engine": "numpy"},
    }
    for key, value in over.items():
        node: dict[str, Any] = raw
        *parents, leaf = key.split("__")
        for p in parents:
            node = node.setdefault(p, {})
        node[leaf] = value
    return TruthFedScenario.model_validate(raw)


def test_controller_protocol_is_structural() -> None:
    assert isinstance(ConstantForce([0, 0, 0]), Controller)


def test_rates_and_zero_order_hold() -> None:
    ctrl = ConstantForce([0.0, 0.0, 0.0], rate_hz=40.0)
    res = run_truth_fed(_scenario(mocap__rate_hz=120.0), ctrl)
    t_cmd, _ = res.log.get("cmd.f_B")
    t_meas, _ = res.log.get("meas.p_W")
    t_truth, _ = res.log.get("truth.p_W")
    assert len(t_cmd) == 40 and len(t_meas) == 120 and len(t_truth) == 240
    assert np.allclose(np.diff(t_cmd), 1 / 40, atol=1 / 240)
    # the controller sees the latest mocap sample, never a future one
    assert all(ts <= tc + 1e-12 for ts, tc in zip(ctrl.times, t_cmd, strict=True))
    _, n = res.log.get("ctrl.n_updates")
    assert np.array_equal(n, np.arange(1, 41))


def test_constant_force_gives_uniform_acceleration() -> None:
    f = np.array([2.0, -4.0, 1.0])
    res = run_truth_fed(_scenario(), ConstantForce(f))
    # x(T) = 1/2 (f/m) T^2 with T = 1 s, m = 2 kg
    assert np.allclose(res.final_state.p_W, 0.5 * f / 2.0 * 1.0**2, atol=1e-9)


def test_gravity_and_hover() -> None:
    sc = _scenario(vehicle__gravity_m_s2=9.81)
    res = run_truth_fed(sc, ConstantForce([0.0, 0.0, 2.0 * 9.81]))
    assert np.allclose(res.final_state.p_W, 0.0, atol=1e-9)
    res = run_truth_fed(sc, ConstantForce([0.0, 0.0, 0.0]))
    assert res.final_state.p_W[2] == pytest.approx(-0.5 * 9.81, rel=1e-6)


def test_first_order_lag_of_a_step() -> None:
    pole = 1.5
    res = run_truth_fed(_scenario(actuators__lag_pole_hz=pole), ConstantForce([0.0, 0.0, 10.0]))
    t, f = res.log.get("truth.f_B")
    # applied force over step i (held from t_i) is 10 (1 - exp(-2 pi pole (t_i + dt)))
    expected = 10.0 * (1.0 - np.exp(-2 * np.pi * pole * (t + 1 / 240)))
    assert np.allclose(f[:, 2], expected, atol=1e-9)


def test_lag_on_the_force_channel_only() -> None:
    class ForceAndTorque(ConstantForce):
        def update(self, sample: MocapSample) -> Actuation:
            return Actuation(np.array([0.0, 0.0, 10.0]), np.array([0.0, 0.0, 1.0]))

    res = run_truth_fed(_scenario(actuators__lag_pole_hz=1.5, actuators__channels="force"), ForceAndTorque([0, 0, 0]))
    t, f = res.log.get("truth.f_B")
    _, n = res.log.get("truth.n_B")
    assert np.allclose(f[:, 2], 10.0 * (1.0 - np.exp(-2 * np.pi * 1.5 * (t + 1 / 240))))
    assert np.all(n[:, 2] == 1.0)


def test_body_rate_command_turns_the_body_at_that_rate() -> None:
    class Spin(ConstantForce):
        def update(self, sample: MocapSample) -> Actuation:
            return Actuation(np.zeros(3), np.zeros(3), omega_cmd_B=np.array([0.0, 0.0, 0.5]))

    for engine in ("numpy", "pybullet"):
        res = run_truth_fed(_scenario(plant__engine=engine), Spin([0, 0, 0]))
        _, w = res.log.get("cmd.omega_B")
        assert np.allclose(w, [0.0, 0.0, 0.5])
        yaw = np.arctan2(res.final_state.R_WB[1, 0], res.final_state.R_WB[0, 0])
        assert yaw == pytest.approx(0.5, abs=1e-3)


def test_gyro_model_feeds_the_controller() -> None:
    sc = _scenario(mocap__angular_velocity="gyro", mocap__gyro={"bias_B": (0.1, 0.0, -0.1)})
    ctrl = ConstantForce([0, 0, 0])
    res = run_truth_fed(sc, ctrl)
    _, w = res.log.get("meas.omega_B")
    _, w_true = res.log.get("truth.omega_B")
    assert np.allclose(w, [0.1, 0.0, -0.1]) and np.allclose(w_true, 0.0)


def test_disturbance_switches_on_at_start_time() -> None:
    res = run_truth_fed(
        _scenario(disturbance__force_W=(4.0, 0.0, 0.0), disturbance__start_s=0.5), ConstantForce([0, 0, 0])
    )
    t, f_W = res.log.get("truth.f_W")
    assert np.all(f_W[t < 0.5] == 0.0) and np.all(f_W[t >= 0.5, 0] == 4.0)
    # x(1) = 1/2 (4/2) (0.5)^2 = 0.25 m
    assert res.final_state.p_W[0] == pytest.approx(0.25, abs=1e-9)


def test_quadratic_drag_matches_the_analytic_decay() -> None:
    # m v' = -c |v| v  =>  v(t) = v0 / (1 + c v0 t / m)
    c, v0, m = 0.5, 3.0, 2.0
    sc = _scenario(drag__linear=c, initial={"v_W": (v0, 0.0, 0.0)})
    res = run_truth_fed(sc, ConstantForce([0, 0, 0]))
    t, v = res.log.get("truth.v_W")
    # drag is sampled at the start of each physics step and held (first order in dt)
    assert np.allclose(v[:, 0], v0 / (1 + c * v0 * t / m), rtol=2e-3)


def test_angular_drag_slows_the_spin() -> None:
    # J w' = -c |w| w - w x J w, about a principal axis: w(t) = w0 / (1 + c w0 t / J)
    c, w0, J = 0.2, 2.0, 3.0
    sc = _scenario(drag__angular=c, initial={"omega_B": (0.0, 0.0, w0)})
    res = run_truth_fed(sc, ConstantForce([0, 0, 0]))
    t, w = res.log.get("truth.omega_B")
    assert np.allclose(w[:, 2], w0 / (1 + c * w0 * t / J), rtol=1e-3)


def test_same_seed_same_log_and_other_seed_differs() -> None:
    def run(seed: int) -> np.ndarray:
        sc = _scenario(seed=seed, mocap__position_sigma_m=0.01)
        return run_truth_fed(sc, ConstantForce([0, 0, 0])).log.get("meas.p_W")[1]

    assert np.array_equal(run(3), run(3))
    assert not np.array_equal(run(3), run(4))
    a, b = rng_for(3, "mocap").normal(size=3), rng_for(3, "landmarks").normal(size=3)
    assert not np.array_equal(a, b)


def test_pybullet_engine_runs_the_same_loop() -> None:
    sc = _scenario(plant__engine="pybullet", duration=0.5)
    res = run_truth_fed(sc, ConstantForce([2.0, 0.0, 0.0]))
    assert res.final_state.p_W[0] == pytest.approx(0.5 * 1.0 * 0.5**2, rel=0.02)
    assert res.real_time_factor > 0


def test_metrics_helpers() -> None:
    t = np.linspace(0, 10, 101)
    e = np.column_stack([np.exp(-t), np.zeros_like(t), np.zeros_like(t)])
    assert tm.position_error_max_m(t, e, (5.0, 10.0)) == pytest.approx(np.exp(-5.0))
    assert tm.position_error_rms_m(t, np.ones((101, 3)), (0.0, 10.0)) == pytest.approx(np.sqrt(3))
    assert tm.convergence_time_s(t, e, 0.01) == pytest.approx(4.7)  # exp(-4.6) > 0.01 > exp(-4.7)
    assert np.isnan(tm.convergence_time_s(t, np.ones(101), 0.5))
    assert tm.bound_violations(np.array([1.0, 2.0, 3.0]), 2.0) == 2
    assert tm.bound_violations(np.array([1.0, 2.0, 3.0]), 2.0, strict=False) == 1
    assert tm.min_thrust_n(np.array([3.0, -1.0])) == -1.0
    with pytest.raises(ValueError):
        tm.steady_state_window(10.0, 12.0)


@pytest.mark.parametrize("physics_hz", [240.0, 250.0, 333.0, 1000.0])
def test_event_schedule_is_the_step_by_step_rule(physics_hz: float) -> None:
    """The loop advances from event to event: the schedule it computes up front is the one the per-step rule
    (_due, one event per step at most) gives, also for clocks faster than the physics."""
    from vision_hover.systems.runner import due as _due
    from vision_hover.systems.runner import event_steps

    dt = 1.0 / physics_hz
    n = round(5.3 / dt)
    for rate in (50.0, 100.0, 120.0, 125.0, 200.0, 250.0, 37.3, 1000.0):
        expected, count = [], 0
        for i in range(n):
            if _due(i, count, dt, rate):
                expected.append(i)
                count += 1
        assert event_steps(n, dt, rate) == expected


def test_step_hook_sees_every_step_and_changes_nothing() -> None:
    """With on_step the plant advances one step per call; the log is the same as without it."""
    seen: list[float] = []
    sc = _scenario(drag__linear=0.3, actuators__lag_pole_hz=2.0, initial={"v_W": (1.0, 0.0, 0.0)})
    a = run_truth_fed(sc, ConstantForce([1.0, 0.5, 0.0], rate_hz=40.0), on_step=lambda t, s: seen.append(t))
    b = run_truth_fed(sc, ConstantForce([1.0, 0.5, 0.0], rate_hz=40.0))
    assert len(seen) == 240
    for name in ("truth.p_W", "truth.f_B", "truth.f_W", "meas.v_W", "cmd.f_B"):
        assert np.array_equal(a.log.get(name)[1], b.log.get(name)[1])
