"""The thesis's own hover setting (Sec. 6.5, scenario ``hover-thesis``): with the printed gains and unbiased
gyros the position error is negligible after about 20 s (Fig. 6.3). Closed-loop figures over five seeds and
a 1e-9 perturbation of the initial state (docs/testing.md)."""

from __future__ import annotations

import numpy as np
import pytest

from vision_hover import api

RUNS = [(seed, 0.0) for seed in range(5)] + [(0, 1e-9)]


def _slow_pole(k1: float, k2: float, mass: float, height: float) -> float:
    """The slow root of (6.22) linearised at z = z*: m s^2 + (k2 / z*) s + k1 = 0 (1/s, > 0)."""
    a = k2 / (mass * height)
    disc = a * a - 4.0 * k1 / mass
    return a / 2.0 if disc < 0 else (a - np.sqrt(disc)) / 2.0


def test_the_chosen_height_lets_the_printed_vertical_gains_settle_by_20_s():
    """Why z* = 8 m: at the printed k1 = 0.1, k2 = 6 the slow pole of (6.22) leaves under 5 % of the 3 m
    height offset after 20 s; at the product's 5 m it leaves 17 % (0.5 m)."""
    config = api.load_scenario("hover-thesis").config
    c = config.control
    assert (c.k1, c.k2, config.observer.k_omega, config.observer.k_b) == (0.1, 6.0, 0.01, 0.001)
    assert np.exp(-20.0 * _slow_pole(c.k1, c.k2, config.vehicle.mass_kg, config.hover.height)) < 0.05
    assert np.exp(-20.0 * _slow_pole(c.k1, c.k2, 1.0, 5.0)) > 0.15


@pytest.mark.closed_loop
@pytest.mark.parametrize("seed, dx", RUNS)
def test_printed_gains_make_the_error_negligible_after_20_s(seed, dx):
    """Fig. 6.3's claim at the thesis's setting: from the 10.4 m initial error, within the scenario's
    convergence radius (0.2 m, 2 % of it) at every instant of [20, 21] s; z > 0 throughout (Lemma 29)."""
    scenario = api.load_scenario("hover-thesis", ["duration=21", f"initial.p_W=[{8.0 + dx!r}, 6.0, 11.0]"],
                                 seed=seed)
    config = scenario.config
    t, p = api.simulate(scenario).log.get("truth.p_W")
    error = np.linalg.norm(p - np.array([0.0, 0.0, config.hover.height]), axis=1)
    assert error[0] > 10.0
    assert np.all(p[:, 2] > 0)
    assert np.max(error[t >= 20.0]) < config.metrics.convergence_radius_m
