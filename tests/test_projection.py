"""The smooth projection (3.17): properties P1-P4 as the thesis states them, and why the
printed signs had to change (docs/chapter3.md, D2)."""

from __future__ import annotations

import numpy as np
import pytest

from vision_hover.control.projection import SmoothProjection

PROJ = SmoothProjection(B=1.0, eps=0.2, delta=0.1, n=2)


def printed_projection(xi: np.ndarray, b: np.ndarray, B: float, eps: float, delta: float, n: int) -> np.ndarray:
    """(3.17) exactly as printed: (eps^2 - 2 eps B)^(n+1) and eta2 = b^T xi - sqrt(...)."""
    excess = b @ b - B**2
    eta1 = excess ** (n + 1) if excess > 0 else 0.0
    a = b @ xi
    eta2 = a - np.sqrt(a * a + delta**2)
    return xi - eta1 * eta2 / (2.0 * (eps**2 - 2.0 * eps * B) ** (n + 1) * B**2) * b


def test_p1_bound_holds_under_adversarial_drive() -> None:
    """P1: |b_hat(t)| <= B + eps for any xi, here large and pointing outwards."""
    rng = np.random.default_rng(1)
    b = np.zeros(3)
    worst = 0.0
    for _ in range(400):
        direction = b / np.linalg.norm(b) if np.linalg.norm(b) > 0.1 else rng.normal(size=3)
        xi = 50.0 * direction + 20.0 * rng.normal(size=3)
        b = PROJ.step(b, xi, gain=1.0, dt=0.01)
        worst = max(worst, float(np.linalg.norm(b)))
    assert worst <= PROJ.bound + 1e-9
    assert worst > PROJ.B  # it did reach the boundary layer


def test_printed_signs_let_the_estimate_escape() -> None:
    """With the printed (3.17) the same outward drive leaves the ball |b| <= B + eps."""
    b = np.array([1.05, 0.0, 0.0])
    xi = np.array([5.0, 0.0, 0.0])
    for _ in range(2000):
        b = b + 1e-3 * printed_projection(xi, b, 1.0, 0.2, 0.1, 2)
    assert np.linalg.norm(b) > 1.2 + 0.5


def test_p2_inequality_on_random_states() -> None:
    """P2: (b - b_hat)^T Proj(xi, b_hat) >= (b - b_hat)^T xi whenever |b| <= B."""
    rng = np.random.default_rng(2)
    for _ in range(2000):
        b_true = rng.normal(size=3)
        b_true *= rng.uniform(0, PROJ.B) / np.linalg.norm(b_true)
        b_hat = rng.normal(size=3)
        b_hat *= rng.uniform(0, PROJ.bound) / np.linalg.norm(b_hat)
        xi = 3.0 * rng.normal(size=3)
        tilde = b_true - b_hat
        assert tilde @ PROJ(xi, b_hat) >= tilde @ xi - 1e-12


def test_p3_bound_and_identity_inside() -> None:
    """Inside |b| <= B the operator is the identity; in the boundary layer P3's bound holds."""
    rng = np.random.default_rng(3)
    for _ in range(500):
        xi = rng.normal(size=3) * 4
        inside = rng.normal(size=3)
        inside *= 0.99 * PROJ.B / np.linalg.norm(inside)
        np.testing.assert_array_equal(PROJ(xi, inside), xi)
        layer = rng.normal(size=3)
        layer *= rng.uniform(PROJ.B, PROJ.bound) / np.linalg.norm(layer)
        c = PROJ.bound / PROJ.B
        assert np.linalg.norm(PROJ(xi, layer)) <= np.linalg.norm(xi) * (1 + c**2) + c * PROJ.delta / (2 * PROJ.B)


@pytest.mark.parametrize("n", [1, 2, 3])
def test_p4_order_of_contact_at_the_sphere(n: int) -> None:
    """P4: Proj leaves the identity with contact of order n + 1 at |b| = B (so it is C^n there):
    shrinking the distance to the sphere tenfold shrinks the correction 10^(n+1)-fold."""
    proj = SmoothProjection(1.0, 0.2, 0.1, n)
    xi = np.array([2.0, -1.0, 0.5])
    direction = np.array([0.6, 0.0, 0.8])
    dev = [np.linalg.norm(proj(xi, (1.0 + h) * direction) - xi) for h in (1e-2, 1e-3)]
    assert dev[0] / dev[1] == pytest.approx(10.0 ** (n + 1), rel=0.05)


def test_rejects_bad_parameters() -> None:
    with pytest.raises(ValueError):
        SmoothProjection(B=0.0, eps=0.1, delta=0.1)
