"""Chapter 5 model: flow maps (5.5)-(5.9), guards and resets against independent facts."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from vision_hover.hybrid.guards import F_slide, friction_required
from vision_hover.hybrid.model import (
    cm_from_contact,
    motors_from_virtual,
    normal_force,
    tl_accel,
    tl_accel_printed,
    tls_accel,
    virtual_inputs,
)
from vision_hover.hybrid.params import Terrain, Vehicle
from vision_hover.hybrid.resets import impact_at_A, kinetic_energy

V = Vehicle(m=1.0, J=0.5, l_g=0.3, gamma=math.radians(30), r=0.5)
TER = Terrain(beta=0.2, mu=0.45)


def _energy_contact(v, t, alpha, theta, ad, thd):
    _, z, xd, zd = cm_from_contact(v, t, alpha, theta, ad, thd)
    return 0.5 * v.m * (xd**2 + zd**2) + 0.5 * v.J * thd**2 + v.weight * z


def test_tls_flow_conserves_energy_without_friction_or_thrust():
    """(5.5)-(5.7) with mu = 0 and F = 0: a frictionless slide + pivot conserves energy."""
    ter = Terrain(beta=0.2, mu=0.0)

    def f(_t, s):
        add, tdd = tls_accel(V, ter, s[1], s[3], 0.0, 0.0, 0.0, 1.0)
        return [s[2], s[3], add, tdd]

    s0 = [0.0, 0.4, 0.3, -0.2]
    sol = solve_ivp(f, (0, 0.6), s0, rtol=1e-10, atol=1e-12)
    E = [_energy_contact(V, ter, *sol.y[:, k]) for k in range(sol.y.shape[1])]
    assert max(E) - min(E) < 1e-7


def test_corrected_tl_conserves_energy_and_printed_does_not():
    """Pivot on a sticking gear A with F = 0: E = 1/2 (J + m l^2) thd^2 + m g l sin(theta+gamma)."""
    def E(th, thd):
        return _energy_contact(V, TER, 0.0, th, 0.0, thd)

    def run(acc):
        sol = solve_ivp(lambda _t, s: [s[1], acc(s[0], s[1])], (0, 0.5), [0.6, 0.0], rtol=1e-10, atol=1e-12)
        e = [E(*sol.y[:, k]) for k in range(sol.y.shape[1])]
        return max(e) - min(e)

    assert run(lambda th, thd: tl_accel(V, TER, th, 0.0, 0.0)) < 1e-8
    assert run(lambda th, thd: tl_accel_printed(V, TER, th, thd, 0.0, 0.0, TER.mu)) > 1e-2


def test_tl_and_tls_agree_on_the_slip_boundary():
    """Where F_slide = 0 (up-slope), TLs gives alphadd = 0 and the same thetadd as TL."""
    th, thd, F1 = 0.35, 0.1, 3.0
    F2 = brentq(lambda f2: -friction_required(V, TER, th, thd, F1, f2) - TER.mu * normal_force(V, TER, th, F1 + f2),
                0.0, 20.0)
    assert abs(F_slide(V, TER, th, thd, F1, F2, TER.mu)) < 1e-9
    add, tdd = tls_accel(V, TER, th, thd, F1, F2, TER.mu, 1.0)
    assert abs(add) < 1e-9
    assert tdd == pytest.approx(tl_accel(V, TER, th, F1, F2), abs=1e-9)
    assert abs(tl_accel_printed(V, TER, th, thd, F1, F2, TER.mu) - tdd) > 0.1


def test_landed_slide_guard_is_the_printed_landed_form():
    for T in (0.0, 3.0, 6.0):
        expected = V.weight * math.sin(TER.beta) - TER.mu * (V.weight * math.cos(TER.beta) - T)
        assert F_slide(V, TER, -TER.beta, 0.0, T / 2, T / 2, TER.mu, landed=True) == pytest.approx(
            expected, abs=1e-12)


def test_input_transformation_round_trip():
    rng = np.random.default_rng(1)
    for _ in range(20):
        th, F1, F2 = rng.uniform(-0.1, 0.8), rng.uniform(0, 8), rng.uniform(0, 8)
        Fa, Ft = virtual_inputs(V, TER, th, F1, F2, 0.5, 1.0)
        assert np.allclose(motors_from_virtual(V, TER, th, Fa, Ft, 0.5, 1.0), (F1, F2), atol=1e-9)


@pytest.mark.parametrize("c_E", [1.0, 0.5, 0.2])
def test_impact_reset_scales_kinetic_energy_by_c_E(c_E):
    rng = np.random.default_rng(2)
    for _ in range(10):
        q = np.array([0.0, 0.5, rng.uniform(-0.1, 0.3), rng.uniform(-1, 1), rng.uniform(-1, 0), rng.uniform(-1, 1)])
        alpha, ad, thd = impact_at_A(V, TER, q, c_E)
        x, z, xd, zd = cm_from_contact(V, TER, alpha, q[2], ad, thd)
        # after the impact gear A moves only along the slope
        phi = q[2] + V.gamma + TER.beta
        zLd = -xd * math.sin(TER.beta) + zd * math.cos(TER.beta)
        assert zLd == pytest.approx(V.ell * math.cos(phi) * thd, abs=1e-12)
        after = kinetic_energy(V, np.array([x, z, q[2], xd, zd, thd]))
        assert after == pytest.approx(c_E * kinetic_energy(V, q), rel=1e-9)
