"""The hover settles within about 20 s (Sec. 6.5, Fig. 6.3; issue 16), in both built-in settings.

``hover-thesis`` is the thesis's own setting: the printed gains, unbiased gyros, z* = 8 m (our choice; the
height is not printed). The product's ``hover`` hovers at 5 m and flies k2 = 3.75 instead of the printed 6,
so that (6.22) linearised at z* has the roots the printed gains have at 8 m. Closed-loop figures over five
seeds and a 1e-9 perturbation of the initial state (docs/testing.md); ``hover`` on the analytic camera and
the numpy plant (the height loop does not depend on the image source, and these runs take seconds), at its
pelican profile and at ci, whose observer reads the position-aware measurement (``observer.measurement = auto``);
``hover-thesis`` as shipped."""

from __future__ import annotations

from typing import cast

import numpy as np
import pytest

from vision_hover import api
from vision_hover.scenarios.vision import VisionScenario

RUNS = [(seed, 0.0) for seed in range(5)] + [(0, 1e-9)]
FAST = ["camera.renderer=analytic", "plant.engine=numpy"]
SETTINGS = {  # name: the scenario, its overrides, the initial height (10.4 m from the hover point either way)
    "hover": ("hover", FAST, 8.0),
    "hover-ci": ("hover", [*FAST, "camera.profile=ci"], 8.0),  # the observer on the position-aware measurement
    "hover-thesis": ("hover-thesis", [], 11.0),
}


def _roots(k1: float, k2: float, mass: float, height: float) -> np.ndarray:
    """The roots of (6.22) linearised at z = z*: m s^2 + (k2 / z*) s + k1 = 0, as decay rates (1/s)."""
    return -np.roots([mass, k2 / height, k1])


def test_the_chosen_height_lets_the_printed_vertical_gains_settle_by_20_s():
    """Why hover-thesis hovers at z* = 8 m: at the printed k1 = 0.1, k2 = 6 the slow root of (6.22) leaves
    under 5 % of the 3 m height offset after 20 s; at the product's 5 m it leaves 17 % (0.5 m)."""
    config = cast(VisionScenario, api.load_scenario("hover-thesis").config)
    c = config.control
    assert (c.k1, c.k2, config.observer.k_omega, config.observer.k_b) == (0.1, 6.0, 0.01, 0.001)
    assert np.exp(-20.0 * _roots(c.k1, c.k2, config.vehicle.mass_kg, config.hover.height).real.min()) < 0.05
    assert np.exp(-20.0 * _roots(c.k1, c.k2, 1.0, 5.0).real.min()) > 0.15


def test_hover_gains_give_the_printed_gains_linearised_height_loop_of_8_m_at_5_m():
    """k2 / z* is what (6.22) sees near z*: hover's k2 = 3.75 at 5 m is the printed k2 = 6 at 8 m, with the
    printed k1; its slow root leaves under 5 % of the 3 m height offset after 20 s, the printed k2 at 5 m 17 %."""
    hover = cast(VisionScenario, api.load_scenario("hover").config)
    thesis = cast(VisionScenario, api.load_scenario("hover-thesis").config)
    c, m = hover.control, hover.vehicle.mass_kg
    assert (c.k1, c.k2, hover.hover.height) == (0.1, 3.75, 5.0)
    assert (thesis.control.k1, thesis.control.k2, thesis.hover.height) == (0.1, 6.0, 8.0)
    ours = _roots(c.k1, c.k2, m, hover.hover.height)
    printed_at_8 = _roots(thesis.control.k1, thesis.control.k2, thesis.vehicle.mass_kg, thesis.hover.height)
    np.testing.assert_allclose(np.sort(ours), np.sort(printed_at_8), rtol=1e-12)
    assert np.all(np.isreal(ours)) and np.exp(-20.0 * ours.real.min()) < 0.05
    assert np.exp(-20.0 * _roots(c.k1, 6.0, m, 5.0).real.min()) > 0.15


@pytest.mark.closed_loop
@pytest.mark.parametrize("name", sorted(SETTINGS))
@pytest.mark.parametrize("seed, dx", RUNS)
def test_error_is_within_the_convergence_radius_after_20_s(name, seed, dx):
    """From the 10.4 m initial error, within the scenario's convergence radius (0.2 m, 2 % of it) at every
    instant of [20, 21] s (Fig. 6.3: "negligible after about 20 s"); z > 0 throughout (Lemma 29)."""
    scenario_name, overrides, z0 = SETTINGS[name]
    scenario = api.load_scenario(scenario_name, ["duration=21", f"initial.p_W=[{8.0 + dx!r}, 6.0, {z0!r}]",
                                                 *overrides], seed=seed)
    config = cast(VisionScenario, scenario.config)
    assert config.observer_measurement() == ("position_aware" if name == "hover-ci" else "lemma24")
    t, p = api.simulate(scenario).log.get("truth.p_W")
    error = np.linalg.norm(p - np.array([0.0, 0.0, config.hover.height]), axis=1)
    assert error[0] > 10.0
    assert np.all(p[:, 2] > 0)
    assert np.max(error[t >= 20.0]) < config.metrics.convergence_radius_m


def test_hover_observer_schedule_is_assembled_and_meets_its_condition_at_the_start():
    """hover's observer runs a GainSchedule (docs/observer.md): the assembled observer carries it, and from
    hover's start (R_hat(0) = R(0), b_hat(0) = 0) the schedule's Theorem 25 condition holds with margin."""
    from vision_hover.camera.profile import load_profile
    from vision_hover.estimation.attitude_observer import GainSchedule, schedule_condition
    from vision_hover.scenarios.vision import landmark_board
    from vision_hover.scenarios.vision_assembly import build_onboard_pipeline

    config = cast(VisionScenario, api.load_scenario("hover").config)
    o = config.observer
    assert o.schedule() == GainSchedule(10.0, 0.3, 0.03) and (o.k_omega, o.k_b) == (1.0, 0.3)
    pipeline = build_onboard_pipeline(config, load_profile(config.camera.profile), landmark_board(config))
    assert pipeline.estimator.observer.schedule == o.schedule()
    b = np.asarray(config.sensors.gyro.bias_B)
    assert schedule_condition(np.eye(3), -b, o.k_b, o.k_b_after) < 0.01
    assert cast(VisionScenario, api.load_scenario("hover-thesis").config).observer.schedule() is None
