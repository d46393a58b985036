"""Hybrid simulator: guard crossings located to tolerance against closed-form times."""

import math

import numpy as np
import pytest

from vision_hover.hybrid.model import Mode, gear_A
from vision_hover.hybrid.params import Terrain, Vehicle
from vision_hover.hybrid.resets import kinetic_energy
from vision_hover.hybrid.simulator import Command, HybridSimulator
from vision_hover.hybrid.states import HybridState, inertial

V = Vehicle(m=1.0, J=0.5, l_g=0.3, gamma=math.radians(30), r=0.5, F_max=10.0)
TER = Terrain(beta=0.2, mu=0.45)


def landed_at_rest() -> HybridState:
    return HybridState(Mode.LL, 0.0, np.array([0.0, 0.0, -TER.beta, 0.0, 0.0, 0.0, 0.0, 0.0]))


def constant_rate(v1: float, v2: float):
    def ctrl(meas):
        return Command(np.array([v1, v2]), rate=True) if meas.mode.landed else Command(meas.y[6:8].copy())
    return ctrl


def test_LL_to_TL_located_at_the_analytic_torque_crossing():
    """F1 ramps at 3 N/s, F2 = 0: F_tau = 0 at t* = m g l cos(gamma - beta) / ((r + l_g) 3)."""
    sim = HybridSimulator(V, TER, dt=0.01)
    res = sim.run(constant_rate(3.0, 0.0), landed_at_rest(), 1.6, np.random.default_rng(0))
    t_star = V.weight * V.ell * math.cos(V.gamma - TER.beta) / ((V.r + V.l_g) * 3.0)
    assert res.transitions[0][1:] == (Mode.LL, Mode.TL) and res.guards[0] == "tau"
    assert res.transitions[0][0] == pytest.approx(t_star, abs=1e-7)
    assert abs(t_star / 0.01 - round(t_star / 0.01)) > 1e-3  # not on a tick


def test_LL_to_LLs_located_at_the_analytic_slip_crossing():
    """Equal ramps of 2 N/s: F_slide = 0 at T = m g (cos(beta) - sin(beta)/mu), down-slope."""
    sim = HybridSimulator(V, TER, dt=0.01)
    res = sim.run(constant_rate(2.0, 2.0), landed_at_rest(), 2.0, np.random.default_rng(0))
    T_star = V.weight * (math.cos(TER.beta) - math.sin(TER.beta) / TER.mu)
    t, a, b = res.transitions[0]
    assert (a, b) == (Mode.LL, Mode.LLs) and res.guards[0] == "slide_down"
    assert t == pytest.approx(T_star / 4.0, abs=1e-7)
    k = next(i for i, m in enumerate(res.mode) if m is Mode.LLs and res.t[i] > t + 0.05)
    assert res.y[k][3] < 0  # it slides down the slope


def test_free_fall_touchdown_time_and_energy_loss():
    """Motors off in FF, tilted so that gear A lands first: zeta_A(t) = zeta_0 - g cos(beta) t^2 / 2;
    the impact reset keeps c_E of the kinetic energy."""
    c_E = 0.4
    sim = HybridSimulator(V, TER, c_E=c_E, dt=0.01)
    q0 = np.array([0.0, 0.5, -TER.beta + 0.1, 0.0, 0.0, 0.0])
    zeta0 = gear_A(V, TER, *q0[:3])[1]
    x0 = HybridState(Mode.FF, 0.0, np.concatenate([q0, [0.0, 0.0]]))
    res = sim.run(lambda m: Command(np.zeros(2)), x0, 0.5, np.random.default_rng(0))
    t_star = math.sqrt(2 * zeta0 / (V.g * math.cos(TER.beta)))
    t, a, _ = res.transitions[0]
    assert a is Mode.FF and res.guards[0] == "touch_A"
    assert t == pytest.approx(t_star, abs=1e-7)
    k = res.t.index(t)  # the samples just before and after the jump share its time
    before = np.array([0.0, 0.5 - 0.5 * V.g * t**2, q0[2], 0.0, -V.g * t, 0.0])
    assert res.mode[k] is Mode.TLs
    after = inertial(V, TER, Mode.TLs, res.y[k])
    assert kinetic_energy(V, after) == pytest.approx(c_E * kinetic_energy(V, before), rel=1e-6)


def test_touchdown_of_gear_B_stops_the_rotation():
    """TL with motors off: the vehicle pivots back onto B; the TL -> LL reset zeroes thetadot."""
    sim = HybridSimulator(V, TER, dt=0.01)
    y0 = np.array([0.0, 0.0, 0.1, 0.0, 0.0, 0.0, 0.0, 0.0])
    res = sim.run(lambda m: Command(np.zeros(2), rate=m.mode.landed), HybridState(Mode.TL, 0.0, y0), 2.0,
                  np.random.default_rng(0))
    assert [m.value for m in [res.mode[0]]] + [b.value for _, _, b in res.transitions][:1] == ["TL", "LL"]
    assert res.y[-1][5] == 0.0 and res.y[-1][2] == pytest.approx(-TER.beta)


def test_zero_dwell_excursions_are_dropped_but_real_visits_kept():
    from vision_hover.hybrid.metrics import dwell_filtered

    tr = [(1.0, Mode.LL, Mode.TL), (2.0, Mode.TL, Mode.TLs), (2.0, Mode.TLs, Mode.TL),
          (3.0, Mode.TL, Mode.TLs), (3.5, Mode.TLs, Mode.TL)]
    guards = ["tau", "slide_up", "stop", "slide_up", "stop"]
    modes, times, removed = dwell_filtered(tr, Mode.LL, guards)
    assert modes == ["LL", "TL", "TLs", "TL"] and times == [1.0, 3.0, 3.5]
    assert removed == [{"t_s": 2.0, "modes": "TL->TLs->TL", "guard": "slide_up", "back": "stop"}]
