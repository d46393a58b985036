"""Proposition 22's gain conditions: the margins against the printed inequalities in the
starred gains, the shipped gains, and what meeting them costs (docs/chapter5.md)."""

from typing import Any, cast

import numpy as np
import pytest

from vision_hover.hybrid import prop22
from vision_hover.hybrid.build import build
from vision_hover.hybrid.config import SlopeConfig
from vision_hover.hybrid.landing import approach
from vision_hover.hybrid.model import Mode
from vision_hover.runner import prepare_scenario


def _printed(K1s, K2s, l1s, l2s, u_L, u_U):
    """The three inequalities exactly as printed, in the starred gains."""
    return (l2s / K2s < l1s / 4, 8 * K1s * l1s < u_L * l2s, 24 * K1s / K2s < u_L / u_U / 6)


@pytest.mark.parametrize("gains", [(0.5, 0.3, 1.0, 0.3), (7e-4, 0.3, 1.0, 0.07), (0.01, 4.0, 1.0, 0.9),
                                   (1e-3, 0.3, 1.0, 0.07), (2e-3, 1.0, 2.0, 0.3)])
@pytest.mark.parametrize("eps", [1.0, 0.1, 0.01])
def test_margins_agree_with_the_printed_inequalities_for_every_eps(gains, eps):
    """lambda_i = eps^(i-1) lambda_i*, K_i = eps K_i*: the sign of each margin (law's gains)
    is the truth of the printed inequality in the starred gains, whatever eps."""
    K1, K2, l1, l2 = gains
    u_L, u_U = 7.6, 20.0
    starred = _printed(K1 / eps, K2 / eps, l1, l2 / eps, u_L, u_U)
    got = prop22.margins(K1, K2, l1, l2, u_L, u_U)
    assert [v > 0 for v in got.values()] == list(starred)


def test_the_shipped_free_flight_gains_meet_none_of_the_conditions():
    for name in ("takeoff-slope", "landing-slope"):
        cfg = cast(SlopeConfig, prepare_scenario(name).config)
        setup = build(cfg)
        ff = setup.maneuvers[Mode.FF] if name == "takeoff-slope" else approach(
            setup.vehicle, cast(Any, setup.controller).planner.spec)  # landing: a Supervisor with a LandingPlanner
        u_L, u_U = prop22.input_bounds(ff, cfg.vehicle.F_max)
        # independent: the FF reference's vertical force at every node, and two motors at F_max
        Fz = [(u[0] + u[1]) * np.cos(x[2]) for x, u in zip(ff.x, ff.u, strict=True)]
        assert u_L == pytest.approx(min(Fz)) and u_U == 2 * cfg.vehicle.F_max
        g = cfg.gains
        assert all(v < 0 for v in prop22.margins(g.ff_K1, g.ff_K2, g.ff_lam1, g.ff_lam2, u_L, u_U).values()), name
        # the gains of docs/chapter5.md meet all three in both scenarios
        assert all(v > 0 for v in prop22.margins(7e-4, g.ff_K2, g.ff_lam1, 0.07, u_L, u_U).values()), name


def test_largest_K1_is_the_boundary_of_b_and_c():
    K2, l1, l2, u_L, u_U = 0.3, 1.0, 0.07, 7.6, 20.0
    K1 = prop22.largest_K1(K2, l1, l2, u_L, u_U)
    inside = prop22.margins(K1 * 0.999, K2, l1, l2, u_L, u_U)
    outside = prop22.margins(K1 * 1.001, K2, l1, l2, u_L, u_U)
    assert inside["b: 8 K1 lambda1 < u_L lambda2"] > 0 and inside["c: 24 K1/K2 < u_L/(6 u_U)"] > 0
    assert min(outside["b: 8 K1 lambda1 < u_L lambda2"], outside["c: 24 K1/K2 < u_L/(6 u_U)"]) < 0


@pytest.mark.parametrize("K1, K2, b", [(0.5, 0.3, 7.6), (7e-4, 0.3, 9.81), (0.5, 0.3, 20.0)])
def test_position_poles_are_the_roots_of_the_linearised_lateral_loop(K1, K2, b):
    roots = np.sort(-np.roots([1.0, b * K2, b * K2 * K1]).real)
    assert prop22.position_poles(K1, K2, b) == pytest.approx(tuple(roots), rel=1e-9)


def test_meeting_the_conditions_leaves_the_lateral_loop_a_time_constant_far_past_the_plan():
    """With K2 limited by the attitude loop (the velocity pole b K2 at u_U/m below the
    attitude loop's slowest rate, K_P = 70, K_D = 0.3 as printed), the K1 the conditions
    allow gives a lateral time constant of over 1000 s, against the 1.85 s FF plan."""
    cfg = cast(SlopeConfig, prepare_scenario("takeoff-slope").config)
    ff = build(cfg).maneuvers[Mode.FF]
    u_L, u_U = prop22.input_bounds(ff, cfg.vehicle.F_max)
    g, v = cfg.gains, cfg.vehicle
    rate = prop22.attitude_slow_rate(g.ff_Kp, g.ff_Kd, v.r, v.J)
    assert rate == pytest.approx(min(-np.roots([1.0, v.r * g.ff_Kp * g.ff_Kd / v.J, v.r * g.ff_Kp / v.J]).real))
    K2_max = rate / (u_U / v.m)
    K1 = prop22.largest_K1(K2_max, g.ff_lam1, K2_max * g.ff_lam1 / 4, u_L, u_U, v.m)
    slow, _ = prop22.position_poles(K1, K2_max, u_U / v.m)
    assert 1.0 / slow > 1000.0 > 100 * ff.t_f
