"""Vertical law (6.21): z(t) > 0 and convergence (Lemma 29), and the invariant xi of its proof."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from vision_hover.control.vertical import VerticalGains, vertical_thrust

M, G = 1.0, 9.81
GAINS = VerticalGains(k1=0.1, k2=6.0, z_star=5.0)


def closed_loop(t, x, tilt):
    """(6.20) with T from (6.21); ``tilt`` is the true thrust-axis component, equal to the one
    the controller uses."""
    z, z_dot, _ = x
    T = vertical_thrust(z, z_dot, tilt, M, G, GAINS)
    z_ddot = (tilt * T - M * G) / M
    return [z_dot, z_ddot, GAINS.k1 * (z - GAINS.z_star)]


@pytest.mark.parametrize("z0,v0", [(8.0, 0.0), (0.5, -3.0), (0.05, -1.0), (2.0, -10.0), (12.0, 4.0)])
def test_height_stays_positive_and_converges(z0, v0):
    hit_ground = lambda t, x, tilt: x[0]  # noqa: E731
    hit_ground.terminal = True  # type: ignore[attr-defined]  # solve_ivp reads an event's terminal attribute
    sol = solve_ivp(closed_loop, (0, 600), [z0, v0, 0.0], args=(0.9,), rtol=1e-10, atol=1e-12,
                    events=hit_ground, dense_output=True)
    assert sol.status == 0, "the vehicle reached z = 0"
    assert sol.y[0].min() > 0
    assert abs(sol.y[0, -1] - GAINS.z_star) < 1e-3 and abs(sol.y[1, -1]) < 1e-3
    # xi = z exp((m z_dot + int k1 (z - z*)) / k2) is constant along the closed loop
    xi = sol.y[0] * np.exp((M * sol.y[1] + sol.y[2]) / GAINS.k2)
    assert np.max(np.abs(xi / xi[0] - 1)) < 1e-6


def test_vertical_law_refuses_non_positive_height():
    with pytest.raises(ValueError, match="z > 0"):
        vertical_thrust(0.0, 0.0, 1.0, M, G, GAINS)
