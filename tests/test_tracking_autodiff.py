"""Nested forward-mode differentiation against finite differences and closed forms."""

from __future__ import annotations

import numpy as np
import pytest

from vision_hover.control import tracking_autodiff as ad


def f(x, R):
    y = ad.matvec(R, x) + ad.cross(x, np.array([0.3, -1.0, 2.0]))
    return ad.tanh(y / ad.sqrt(1.0 + ad.dot(x, x))) * x[0] + 1.0 / (2.0 + x[1] * x[1])


def test_first_derivative_matches_central_differences() -> None:
    rng = np.random.default_rng(0)
    R = rng.normal(size=(3, 3))
    x, v = rng.normal(size=3), rng.normal(size=3)
    val, der = ad.directional(lambda a: f(a, R), [x], [v])
    h = 1e-6
    np.testing.assert_allclose(val, f(x, R))
    np.testing.assert_allclose(der, (f(x + h * v, R) - f(x - h * v, R)) / (2 * h), atol=1e-8)


def test_matrix_argument_and_nested_second_derivative() -> None:
    rng = np.random.default_rng(1)
    R, dR = rng.normal(size=(3, 3)), rng.normal(size=(3, 3))
    x, v, w = rng.normal(size=3), rng.normal(size=3), rng.normal(size=3)

    def g(a, M):
        return ad.directional(lambda b: f(b, M), [a], [w])[1]  # inner: D f [w]

    _, dd = ad.directional(g, [x, R], [v, dR])
    h = 1e-5

    def fd_inner(a, M):
        return (f(a + h * w, M) - f(a - h * w, M)) / (2 * h)

    expected = (fd_inner(x + h * v, R + h * dR) - fd_inner(x - h * v, R - h * dR)) / (2 * h)
    np.testing.assert_allclose(dd, expected, atol=1e-5)


def test_outer_constant_inside_inner_computation_is_not_confused() -> None:
    """d/dx [x * d/dy (x + y)] = 1 (the classic perturbation-confusion example)."""
    def outer(x):
        return x * ad.directional(lambda y: x + y, [1.0], [1.0])[1]

    _, d = ad.directional(outer, [2.0], [1.0])
    assert d == pytest.approx(1.0)


def test_taylor_lift_is_exact_for_nested_duals() -> None:
    """f(x) = sin from its derivatives at x0: first and mixed second derivatives are exact."""
    x0 = 0.7
    derivs = [np.sin(x0), np.cos(x0), -np.sin(x0), -np.cos(x0)]

    def lifted_sin_prime(x):
        return ad.directional(lambda y: ad.taylor(derivs, y), [x], [1.0])[1]

    _, d2 = ad.directional(lifted_sin_prime, [x0], [1.0])
    assert d2 == pytest.approx(-np.sin(x0))
