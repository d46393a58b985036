"""Sensor noise drawn ahead in blocks is the noise of one draw per sample, number for number."""

from __future__ import annotations

import numpy as np

from vision_hover.world.sensors import Altimeter, RateGyro


def test_gyro_noise_drawn_ahead_is_one_draw_per_sample() -> None:
    sigma, bias = 0.003, np.array([0.01, -0.02, 0.005])
    ahead = RateGyro(bias, sigma, np.random.default_rng(7), draw_ahead=100)
    reference = np.random.default_rng(7)
    omega = np.array([0.1, -0.2, 0.3])
    for k in range(250):  # across block boundaries
        expected = omega + bias + reference.normal(0.0, sigma, 3)
        np.testing.assert_array_equal(ahead.sample(0.01 * k, omega).omega_B, expected)


def test_altimeter_noise_drawn_ahead_is_one_draw_per_sample() -> None:
    sigma = 0.02
    ahead = Altimeter(sigma, np.random.default_rng(3), plane_altitude=0.5, draw_ahead=50)
    reference = np.random.default_rng(3)
    for k in range(120):
        expected = 0.5 + 4.0 + reference.normal(0.0, sigma)
        assert ahead.sample(0.02 * k, 4.0).altitude == expected
