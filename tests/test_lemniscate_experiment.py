"""The Sec. 4.4.1-4.4.2 experiments as scenarios (``path-following-lemniscate-experiment``,
``path-following-fan-experiment``): the command link (:mod:`vision_hover.world.command_link`) and the gust
(:mod:`vision_hover.world.gust`) as they serve them,
the experiments' figures over five seeds and a 1e-9 perturbation, and the runs behind the causes in
docs/chapter4.md ("The experiments")."""

from __future__ import annotations

import math
from typing import cast

import numpy as np
import pytest

from vision_hover import api
from vision_hover.messages import RigidBodyState
from vision_hover.scenarios import path_following
from vision_hover.scenarios.command_link import with_link_and_gust
from vision_hover.world.command_link import CommandLink
from vision_hover.world.gust import GustPlant, GustSettings, gust_factor

RUNS = [(seed, 0.0) for seed in range(5)] + [(0, 1e-9)]


class _Recorder:
    """A plant that records what reaches it, one row per step, and the world force set before each step (its
    ``surroundings`` stand for :class:`vision_hover.world.numpy_plant.Surroundings`)."""

    class _Surroundings:
        def __init__(self) -> None:
            self.force = np.zeros(3)

        def set_constant_force(self, force_W, start_s):
            assert start_s == 0.0
            self.force = np.array(force_W, dtype=float)

    def __init__(self, dt: float) -> None:
        self.dt = dt
        self.surroundings = self._Surroundings()
        self.rows: list[tuple[int, np.ndarray, np.ndarray | None, np.ndarray]] = []

    def state(self) -> RigidBodyState:
        return RigidBodyState.at_rest((0.0, 0.0, 1.0))

    def advance(self, i0, i1, f_B, n_B, omega_cmd_B=None):
        assert i1 == i0 + 1
        self.rows.append((i0, np.array(f_B, dtype=float),
                          None if omega_cmd_B is None else np.array(omega_cmd_B, dtype=float),
                          self.surroundings.force.copy()))

    def close(self):
        pass


def test_gust_profile_rises_holds_and_falls():
    g = GustSettings((1.0, 0.0, 0.0), start_s=10.0, rise_s=2.0, duration_s=3.0, fall_s=1.0)
    assert [gust_factor(t, g) for t in (0.0, 9.999, 10.0, 11.0, 12.0, 14.9, 15.5, 16.0, 20.0)] == pytest.approx(
        [0.0, 0.0, 0.0, 0.5, 1.0, 1.0, 0.5, 0.0, 0.0])
    step = GustSettings((1.0, 0.0, 0.0), start_s=1.0)
    assert (gust_factor(0.99, step), gust_factor(1.0, step), gust_factor(1e6, step)) == (0.0, 1.0, 1.0)


def test_radio_resamples_every_period_saturates_and_lags():
    """The radio takes the controller's command at the first step of each 22.5 ms period (9 steps at 400 Hz) and
    holds it; thrust and rates are clipped; the thrust lag starts at hover and follows a held step exactly."""
    dt, m_g = 1.0 / 400.0, 0.08 * 9.81
    inner = _Recorder(dt)
    plant = CommandLink(inner, period_s=0.0225, thrust_max_n=1.37, rate_max_rad_s=np.array([1.0, 1.0, 2.0]),
                        thrust_pole_hz=1.5, thrust_start_n=m_g)
    a = math.exp(-2 * math.pi * 1.5 * dt)
    plant.advance(0, 5, np.array([0.0, 0.0, 2.0]), np.zeros(3), np.array([3.0, -3.0, 0.5]))  # thrust, roll clipped
    plant.advance(5, 20, np.array([0.0, 0.0, 0.5]), np.zeros(3), np.array([0.1, 0.2, 0.3]))  # reaches the radio at 9
    thrusts = np.array([r[1][2] for r in inner.rows])
    rates = np.array([r[2] for r in inner.rows])
    sent = np.where(np.arange(20) < 9, 1.37, 0.5)  # ticks at steps 0, 9, 18
    y, expect = m_g, []
    for u in sent:
        y = a * y + (1 - a) * u
        expect.append(y)
    np.testing.assert_allclose(thrusts, expect, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(rates[:9], np.tile([1.0, -1.0, 0.5], (9, 1)))  # not lagged: no rate pole
    np.testing.assert_array_equal(rates[9:], np.tile([0.1, 0.2, 0.3], (11, 1)))
    assert plant.counts.saturated_steps == 9 and plant.counts.steps == 20


def test_gust_is_written_into_the_surroundings_each_step():
    dt = 0.01
    inner = _Recorder(dt)
    gust = GustSettings((0.0, 2.0, 0.0), start_s=0.1, rise_s=0.1)
    plant = GustPlant(inner, inner.surroundings, gust, np.array([0.5, 0.0, 0.0]), 0.05,  # type: ignore[arg-type]
                      np.random.default_rng(0))
    plant.advance(0, 30, np.zeros(3), np.zeros(3), None)
    forces = np.array([r[3] for r in inner.rows])
    t = np.arange(30) * dt
    expect = np.stack([np.where(t >= 0.05, 0.5, 0.0), 2.0 * np.clip((t - 0.1) / 0.1, 0.0, 1.0), 0 * t], axis=1)
    np.testing.assert_allclose(forces, expect, atol=1e-12)
    assert all(r[2] is None for r in inner.rows)  # a torque command passes as torque


def test_without_the_sections_nothing_is_wrapped():
    """Existing scenarios keep their plant: no wrapper, the loop is the one they had (snapshots: docs/chapter4.md)."""
    for name in ("path-following", "path-following-gust", "path-following-upside-down"):
        config = cast(path_following.Config, api.load_scenario(name).config)
        assert config.command_link is None and config.gust is None
        inner = _Recorder(1.0 / config.plant.physics_hz)
        assert with_link_and_gust(inner, inner.surroundings, config) is inner  # type: ignore[arg-type]


def test_the_gust_reaches_the_truth_log():
    """On the numpy plant the gust's ramp shows in truth.f_W (mean force, no turbulence)."""
    scenario = api.load_scenario("path-following-fan-experiment",
                                 ["duration=11", "metrics.steady_state_start_s=5", "gust.turbulence_fraction=0"])
    t, f_W = api.simulate(scenario).log.get("truth.f_W")
    m, b0, b = 0.08, -0.2569, 1.4614
    # T -> W flips y: the thesis frame's y is the world's -y
    k = np.clip((t - 10.0) / 0.5, 0.0, 1.0)
    np.testing.assert_allclose(f_W[:, 1], -m * (b0 + k * b), atol=1e-12)


@pytest.mark.closed_loop
@pytest.mark.parametrize("seed, dx", RUNS)
def test_lemniscate_experiment_follows_within_the_thesis_figures(seed, dx):
    """Sec. 4.4.1: the modelled experiment follows the lemniscate with a mean error below the experiment's 4 cm and a
    max below its 8 cm over 20-40 s (ours: about 1.0 / 1.8 cm); the link saturates on under 5 % of the steps."""
    p0 = (0.70710678 + dx, -0.70710678, -1.0)
    scenario = api.load_scenario("path-following-lemniscate-experiment",
                                 [f"initial.p_W=[{p0[0]!r}, {p0[1]!r}, {p0[2]!r}]"], seed=seed)
    metrics = api.score(scenario, api.simulate(scenario))
    x = metrics["experiment"]
    assert not metrics["diverged"]
    assert x["position_error_mean_m"] < 0.04
    assert x["position_error_max_m"] < 0.08
    assert x["link_saturated_fraction"] < 0.05
    assert abs(metrics["gamma_dot_final"] - 1.0) < 0.05


@pytest.mark.closed_loop
@pytest.mark.parametrize("seed, dx", RUNS)
def test_fan_experiment_tilts_as_fig_4_8_and_the_gust_moves_it_centimetres(seed, dx):
    """Sec. 4.4.2: the tilt towards the fan's axis goes from -1.5 deg to 7 deg (Fig. 4.8; within 0.3 and 1 deg: the
    turbulence moves the mean), the gust's peak lies between 3 and 20 cm (ours: about 9-10 cm against the
    experiment's 15), and the last 10 s stay within 5 cm on average."""
    scenario = api.load_scenario("path-following-fan-experiment", [f"initial.p_W=[{dx!r}, 0.0, 1.0]"], seed=seed)
    metrics = api.score(scenario, api.simulate(scenario))
    x = metrics["experiment"]
    assert not metrics["diverged"]
    assert abs(x["tilt_before_gust_deg"] - (-1.5)) < 0.3
    assert abs(x["tilt_with_gust_deg"] - 7.0) < 1.0
    assert 0.03 < x["gust_peak_m"] < 0.20
    assert x["position_error_mean_m"] < 0.05


def test_seeds_change_the_experiment():
    """VICON noise and turbulence are drawn from the seed."""
    runs = []
    for seed in (0, 1):
        scenario = api.load_scenario("path-following-fan-experiment", ["duration=12", "metrics.steady_state_start_s=5"],
                                     seed=seed)
        runs.append(api.simulate(scenario).log.get("meas.p_W")[1])
    assert not np.array_equal(runs[0], runs[1])


@pytest.mark.closed_loop
def test_printed_ka_is_not_sampled_by_the_experiment_link():
    """Why the experiment scenarios run k_a = 0.5: with the printed k_a = 20 the lemniscate experiment's link
    saturates nearly always and the error is tens of centimetres (docs/chapter4.md, "The experiments")."""
    scenario = api.load_scenario("path-following-lemniscate-experiment", ["controller.ka=20"])
    metrics = api.score(scenario, api.simulate(scenario))
    x = metrics["experiment"]
    assert metrics["diverged"] or (x["link_saturated_fraction"] > 0.5 and x["position_error_mean_m"] > 0.1)


@pytest.mark.closed_loop
@pytest.mark.parametrize("in_hover", [False, True])
def test_rate_law_with_thrust_lag_diverges_only_from_a_zero_thrust_start(in_hover):
    """Cause (a): path-following with the rate law and a 1.5 Hz thrust lag diverges when the lag starts at zero
    thrust (``thrust_lag_start: zero``: the vehicle is released in free fall, as with actuators.lag_pole_hz) and
    converges when it starts at hover thrust (250 Hz, ideal measurements)."""
    scenario = api.load_scenario("path-following", [
        "controller.actuation=rate", "duration=15", "metrics.steady_state_start_s=10",
        f"command_link={{thrust_pole_hz: 1.5, thrust_lag_start: {'hover' if in_hover else 'zero'}}}"])
    metrics = api.score(scenario, api.simulate(scenario))
    if in_hover:
        assert not metrics["diverged"] and metrics["position_error_final_m"] < 0.01
    else:
        assert metrics["diverged"]


@pytest.mark.closed_loop
def test_slow_gust_return_is_the_integrator_fed_through_k3():
    """Cause (b): in path-following-gust the attitude error z3 takes the gust (about b/g along the fan's axis) and
    sigma(z0) approaches b with a time constant that falls with k3 (printed k3 = 1: ~39 s; k3 = 5: ~13 s)."""
    taus = []
    for k3 in (1.0, 5.0):
        scenario = api.load_scenario("path-following-gust", [f"controller.k3={k3}"])
        log = api.simulate(scenario).log
        t, sz0 = log.get("ctrl.sigma_z0")
        _, z3 = log.get("ctrl.z3")
        if k3 == 1.0:
            i = np.searchsorted(t, 10.5)
            assert abs(z3[i, 1] - 1.2 / 9.81) < 0.1 * 1.2 / 9.81
        window = (t > 20.0) & (t < 50.0)
        slope = np.polyfit(t[window], np.log(np.abs(1.2 - sz0[window, 1])), 1)[0]
        taus.append(-1.0 / slope)
    assert taus[0] > 25.0 and taus[1] < 0.5 * taus[0]
