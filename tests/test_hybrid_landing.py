"""The landing's TL -> LL reference (5.18) with its rate blend (docs/chapter5.md, "The
landing's TL tube"), checked against independent integrations."""

from typing import cast

import numpy as np
import pytest
from scipy.integrate import cumulative_trapezoid, solve_ivp

from vision_hover.hybrid.build import build, landing_spec
from vision_hover.hybrid.config import SlopeConfig
from vision_hover.hybrid.landing import level_angle, level_down, level_time
from vision_hover.hybrid.model import tl_accel, tl_inertia
from vision_hover.runner import prepare_scenario


@pytest.mark.parametrize("rate_start, decel", [(0.0, 0.0), (0.03, 0.2), (-0.05, 0.5)])
def test_the_blended_ramp_starts_at_the_measured_rate_and_integrates_to_itself(rate_start, decel):
    th0, v, blend = 0.13, 0.7, 1.0
    t = np.linspace(0.0, 2.0, 20001)
    th, thd, thdd = level_angle(th0, rate_start, v, blend, t, decel)
    assert th[0] == th0 and thd[0] == pytest.approx(rate_start) and thdd[0] == pytest.approx(0.0)
    after = t >= blend
    assert np.allclose(thd[after], -v - decel * (t[after] - blend)) and np.allclose(thdd[after], -decel)
    assert np.max(np.abs(th0 + cumulative_trapezoid(thd, t, initial=0.0) - th)) < 1e-8
    # the trapezoid rule over thetadd*'s step at the blend's end errs by up to half a step x decel
    assert np.max(np.abs(rate_start + cumulative_trapezoid(thdd, t, initial=0.0) - thd)) < 1e-8 + decel * t[1]
    t_end = level_time(th0, rate_start, v, blend, -0.4, decel)
    assert level_angle(th0, rate_start, v, blend, np.array([t_end]), decel)[0][0] == pytest.approx(-0.4, abs=1e-9)


def test_without_the_blend_it_is_5_18_as_printed():
    t = np.linspace(0.0, 0.5, 11)
    th, thd, thdd = level_angle(0.13, 0.0, 0.96, 0.0, t)
    assert np.allclose(th, 0.13 - 0.96 * t) and np.all(thd == -0.96) and np.all(thdd == 0.0)


def test_the_levelling_reference_is_flyable_by_the_motors():
    """At every node the reference forces give the reference's thetadd* through the
    corrected (5.8) (model.tl_accel), within [F_min, F_max], and the reference ends
    level_past beyond the touchdown of B."""
    cfg = cast(SlopeConfig, prepare_scenario("landing-slope").config)
    setup = build(cfg)
    spec, v, ter = landing_spec(cfg), setup.vehicle, setup.terrain_nominal
    mv = level_down(v, ter, spec, spec.theta0, 4.0, rate_start=0.0)
    th, thd = mv.x[:, 0], mv.x[:, 1]
    thdd = mv.xdot[:, 1]
    F1, F2 = mv.u[:, 0], mv.u[:, 1]
    assert np.allclose(tl_accel(v, ter, th, F1, F2), thdd, atol=1e-9)
    assert np.all(mv.u >= v.F_min) and np.all(mv.u <= v.F_max)
    assert th[-1] == pytest.approx(-ter.beta - spec.level_past) and thd[0] == 0.0
    # when B lands (theta = -beta) the reference torque about A is below the gravity moment:
    # the landed guard F_tau > 0 (lift of B) is (J + m l^2) touchdown_decel away at the last nodes
    assert np.all(tl_accel(v, ter, -ter.beta, F1[-3:], F2[-3:]) < -0.9 * spec.touchdown_decel)
    # the largest reference deceleration leaves room below what gravity alone gives (motors off)
    gravity_only = -v.weight * v.ell * np.cos(th + v.gamma) / tl_inertia(v)
    assert np.all(thdd - gravity_only > 0.3 * np.abs(gravity_only))


def test_the_thesis_half_second_levelling_is_out_of_reach_at_our_inertia():
    """Motors off from rest at theta0 (the fastest levelling any law can fly: both motors
    at F_min = 0 and the gravity moment about A), integrated here independently: gear B
    touches after 0.75 s at J = 0.5 kg m^2; the thesis's 11.5 s -> 12 s needs J <= 0.2."""
    cfg = cast(SlopeConfig, prepare_scenario("landing-slope").config)
    v, c, beta = cfg.vehicle, cfg.landing, cfg.terrain.beta
    ell = np.hypot(v.l_g, v.l_g * np.tan(v.gamma))

    def touchdown(J):
        def hit(_t, y):
            return y[0] + beta
        hit.terminal = True  # type: ignore[attr-defined]  # solve_ivp reads an event's terminal attribute
        sol = solve_ivp(lambda _t, y: [y[1], -v.m * 9.81 * ell * np.cos(y[0] + v.gamma) / (J + v.m * ell**2)],
                        (0.0, 5.0), [c.theta0, 0.0], events=hit, rtol=1e-10, atol=1e-12)
        return float(sol.t_events[0][0])

    assert 0.74 < touchdown(v.J) < 0.76
    assert touchdown(0.2) < 0.5 < touchdown(0.25)
