"""Reference curves of Sections 3.6 and 4.4.1 against independent computations."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from vision_hover.control.references import StraightLine, horizontal_lemniscate, inclined_lemniscate
from vision_hover.geometry.rotations import Rx, Rz


def printed_shape(phi: float) -> np.ndarray:
    s, c = np.sin(phi), np.cos(phi)
    return np.array([s * c / (s * s + 1), c / (s * s + 1), 0.0])


def test_inclined_lemniscate_matches_the_printed_curve_with_the_phi_ode() -> None:
    """p_d(t) = 3/2 Rx(-pi/4) Rz(-pi/6) q(phi(t)) + (0, 0, -1) with phi' = (V / 1.5) sqrt(1 + sin^2 phi),
    phi integrated numerically here (independent of the elliptic closed form)."""
    V = 1.0
    ref = inclined_lemniscate(V)
    sol = solve_ivp(lambda t, y: V / 1.5 * np.sqrt(1 + np.sin(y) ** 2), [0, 12], [0.0], rtol=1e-11, atol=1e-12,
                    dense_output=True)
    for t in (0.0, 0.7, 3.3, 11.9):
        expected = 1.5 * Rx(-np.pi / 4) @ Rz(-np.pi / 6) @ printed_shape(sol.sol(t)[0]) + np.array([0, 0, -1.0])
        np.testing.assert_allclose(ref.derivatives(t, 0)[0], expected, atol=1e-8)


@pytest.mark.parametrize("speed", [0.5, 1.0, 2.0])
def test_constant_speed(speed: float) -> None:
    ref = inclined_lemniscate(speed)
    for t in np.linspace(0, 20, 37):
        assert np.linalg.norm(ref.derivatives(t, 1)[1]) == pytest.approx(speed, rel=1e-12)


def test_derivatives_agree_with_finite_differences() -> None:
    ref = horizontal_lemniscate()
    h = 1e-4
    for s in (0.3, 2.1, 4.4):
        jet = ref.derivatives(s, 6)
        plus, minus = ref.derivatives(s + h, 6), ref.derivatives(s - h, 6)
        for k in range(6):
            tol = 2e-5 * (1 + abs(jet[k + 1]).max())
            np.testing.assert_allclose((plus[k] - minus[k]) / (2 * h), jet[k + 1], atol=tol)


def test_horizontal_path_is_the_printed_one() -> None:
    ref = horizontal_lemniscate(1.0)
    jet = ref.derivatives(0.0, 1)
    R = np.array([[np.cos(np.pi / 4), np.sin(np.pi / 4), 0], [-np.sin(np.pi / 4), np.cos(np.pi / 4), 0], [0, 0, 1]])
    np.testing.assert_allclose(jet[0], R @ np.array([0.0, 1.0, 1.0]), atol=1e-12)
    assert jet[1][2] == 0.0 and np.linalg.norm(jet[1]) == pytest.approx(1.0)


def test_straight_line() -> None:
    line = StraightLine(np.array([1.0, 2.0, -1.0]), np.array([3.0, 4.0, 0.0]))
    jet = line.derivatives(5.0, 3)
    np.testing.assert_allclose(jet[0], [4.0, 6.0, -1.0])
    np.testing.assert_allclose(jet[1], [0.6, 0.8, 0.0])
    np.testing.assert_array_equal(jet[2:], 0.0)
