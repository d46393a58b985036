"""The radio command link of Sec. 3.5 (:mod:`vision_hover.world.command_link`): the 22.5 ms hold, the
command ranges, the resolution and the thrust and rate responses, each on a recording plant; and that a scenario
without the section gets its plant unwrapped. The Chapter 4 uses of the same link and the gust:
tests/test_lemniscate_experiment.py."""

from __future__ import annotations

import math
from typing import cast

import numpy as np
import pytest

from vision_hover import api
from vision_hover.messages import RigidBodyState
from vision_hover.scenarios import tracking
from vision_hover.scenarios.command_link import CommandLinkConfig, with_link_and_gust
from vision_hover.world.command_link import CommandLink, quantise
from vision_hover.world.numpy_plant import Surroundings

DT = 1.0 / 2000.0


class Recorder:
    """A plant that records the command it receives at every physics step."""

    def __init__(self, omega0: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> None:
        self.dt = DT
        self.steps: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray | None]] = {}
        self._state = RigidBodyState(np.zeros(3), np.zeros(3), np.eye(3), np.array(omega0, float))

    def state(self) -> RigidBodyState:
        return self._state

    def advance(self, i0, i1, f_B, n_B, omega_cmd_B=None) -> None:
        for i in range(i0, i1):
            assert i not in self.steps
            self.steps[i] = (np.array(f_B), np.array(n_B), None if omega_cmd_B is None else np.array(omega_cmd_B))

    def close(self) -> None:
        pass


def _fly(link: CommandLink, n_steps: int, controller_every: int, command) -> None:
    """Hold command(k) from step k * controller_every, as the runner does between controller updates."""
    for i0 in range(0, n_steps, controller_every):
        f, n, w = command(i0 // controller_every)
        link.advance(i0, min(i0 + controller_every, n_steps), f, n, w)


def test_the_vehicle_receives_the_command_held_at_the_last_22_5_ms_tick() -> None:
    rec = Recorder()
    link = CommandLink(rec, period_s=0.0225)
    def command(k: int):  # controller at 50 Hz (every 40 steps of 0.5 ms); thrust k + 1 names the update
        return np.array([0.0, 0.0, k + 1.0]), np.zeros(3), np.array([k, 0.0, 0.0])
    _fly(link, 400, 40, command)
    assert sorted(rec.steps) == list(range(400))
    for i, (f, _n, w) in rec.steps.items():
        tick = (i // 45) * 45  # 22.5 ms = 45 steps; the link latches what the controller holds at the tick
        k = tick // 40
        assert f[2] == k + 1.0 and w is not None and w[0] == k, i


def test_the_hold_does_not_depend_on_how_the_runner_splits_intervals() -> None:
    a, b = Recorder(), Recorder()
    la, lb = CommandLink(a, period_s=0.0225), CommandLink(b, period_s=0.0225)
    cmd = (np.array([0.0, 0.0, 1.0]), np.zeros(3), np.zeros(3))
    la.advance(0, 300, *cmd)
    for i in range(300):
        lb.advance(i, i + 1, *cmd)
    assert la._ticks == lb._ticks == math.ceil(300 * DT / 0.0225)


def test_thrust_and_rate_commands_are_clipped_to_the_identified_ranges() -> None:
    rate_max = np.radians([200.0, 200.0, 300.0])
    link = CommandLink(Recorder(), thrust_max_n=1.37, rate_max_rad_s=rate_max)
    f, n, w = link.send(np.array([0.0, 0.0, 2.0]), np.array([0.1, 0.0, 0.0]), np.array([5.0, -5.0, 1.0]))
    assert f[2] == pytest.approx(1.37) and n[0] == 0.1
    assert w is not None
    np.testing.assert_allclose(w, [rate_max[0], -rate_max[1], 1.0])
    f, _, w = link.send(np.array([0.0, 0.0, -0.1]), np.zeros(3), np.array([0.1, 0.2, -0.3]))
    assert f[2] == 0.0
    assert w is not None
    np.testing.assert_allclose(w, [0.1, 0.2, -0.3])
    assert (link.counts.sent, link.counts.thrust_clipped, link.counts.rate_clipped) == (2, 2, 1)


def test_resolution_rounds_each_command_to_its_levels() -> None:
    np.testing.assert_allclose(quantise(np.array([0.2, 0.3, 0.8, 1.4]), 0.0, 1.0, 3), [0.0, 0.5, 1.0, 1.0])
    np.testing.assert_allclose(quantise(np.array([-0.6, 0.4, 0.6]), -1.0, 1.0, 3), [-1.0, 0.0, 1.0])
    link = CommandLink(Recorder(), thrust_max_n=1.37, levels=1024)
    f, _, _ = link.send(np.array([0.0, 0.0, 0.785]), np.zeros(3), None)
    assert abs(f[2] - 0.785) <= 1.37 / 1023 / 2 + 1e-15 and f[2] != 0.785


def test_rate_response_is_the_exact_first_order_lag_from_the_initial_rate() -> None:
    rec = Recorder(omega0=(0.5, 0.0, 0.0))
    link = CommandLink(rec, rate_pole_hz=1.5)
    u = np.array([1.0, -2.0, 0.0])
    link.advance(0, 100, np.array([0.0, 0.0, 0.8]), np.zeros(3), u)
    a = math.exp(-2.0 * math.pi * 1.5 * DT)
    for i in (0, 1, 57, 99):
        w = rec.steps[i][2]
        assert w is not None
        expected = u + (np.array([0.5, 0.0, 0.0]) - u) * a ** (i + 1)
        np.testing.assert_allclose(w, expected, rtol=1e-12, atol=1e-15)
    # a torque-actuated command (no rate) passes untouched
    link.advance(100, 101, np.array([0.0, 0.0, 0.8]), np.ones(3), None)
    assert rec.steps[100][2] is None


@pytest.mark.parametrize("start", [0.0, 0.08 * 9.81])
def test_thrust_response_is_its_own_lag_from_its_start_and_leaves_rate_and_torque(start: float) -> None:
    """The thrust lag has its own pole and starts at ``thrust_start_n`` (0: landed; m g: hovering); without a rate
    pole the body rate is the received command; the torque passes unchanged."""
    rec = Recorder()
    link = CommandLink(rec, thrust_pole_hz=3.0, thrust_start_n=start)
    u, w, n = 0.5, np.array([0.1, -0.2, 0.3]), np.array([1e-3, 0.0, -2e-3])
    link.advance(0, 50, np.array([0.0, 0.0, u]), n, w)
    a = math.exp(-2.0 * math.pi * 3.0 * DT)
    for i in (0, 1, 49):
        f, n_i, w_i = rec.steps[i]
        assert f[2] == pytest.approx(u + (start - u) * a ** (i + 1), rel=1e-12)
        assert f[0] == f[1] == 0.0
        assert w_i is not None
        np.testing.assert_array_equal(w_i, w)
        np.testing.assert_array_equal(n_i, n)


def test_no_section_no_link() -> None:
    plant = Recorder()
    surroundings = Surroundings.make(DT, None, np.zeros(6), 0.0, 0.0, np.zeros(3), 0.0)
    config = cast(tracking.Config, api.load_scenario("tracking-rate").config)
    assert config.command_link is None
    assert with_link_and_gust(plant, surroundings, config) is plant
    linked = config.model_copy(update={"command_link": CommandLinkConfig(period_s=0.0225)})
    assert isinstance(with_link_and_gust(plant, surroundings, linked), CommandLink)


def test_blade_scenario_has_the_link_of_sec_3_5() -> None:
    c = cast(tracking.Config, api.load_scenario("tracking-blade-mqx").config)
    assert c.command_link is not None
    assert c.command_link.period_s == 0.0225 and c.command_link.thrust_max_n == 1.37
    assert c.command_link.rate_max_deg_s == (200.0, 200.0, 300.0)
    assert c.command_link.rate_pole_hz == 1.5 and c.command_link.thrust_pole_hz == 1.5
    assert c.command_link.thrust_lag_start == "zero" and c.actuators.lag_pole_hz is None  # landed, motors off
    assert c.mocap.rate_hz == 50.0 and c.vehicle.mass_kg == 0.080
    with pytest.raises(Exception, match="full-scale"):
        api.load_scenario("tracking-blade-mqx", ["command_link.rate_max_deg_s=[200, 0, 300]"])


@pytest.mark.parametrize("period", [1e-9, 1e12, 1e308])
def test_extreme_periods_neither_hang_nor_skip_steps(period: float) -> None:
    rec = Recorder()
    link = CommandLink(rec, period_s=period)
    link.advance(0, 500, np.array([0.0, 0.0, 1.0]), np.zeros(3), None)
    link.advance(500, 1000, np.array([0.0, 0.0, 2.0]), np.zeros(3), None)
    assert sorted(rec.steps) == list(range(1000))
    assert rec.steps[999][0][2] == (2.0 if period < DT else 1.0)


def test_a_link_faster_than_the_physics_step_is_refused_in_one_line() -> None:
    from vision_hover.errors import VisionHoverError

    with pytest.raises(VisionHoverError, match=r"command_link\.period_s") as info:
        api.load_scenario("tracking-blade-mqx", ["command_link.period_s=1e-5"])
    assert "\n" not in str(info.value)
