"""Chapter 5 scenarios end to end (no plots): take-off, heuristic, landing, re-simulation."""

import math

import numpy as np
import pytest

from vision_hover.errors import ScenarioError
from vision_hover.hybrid.build import build
from vision_hover.hybrid.metrics import episode_metrics
from vision_hover.hybrid.model import Mode
from vision_hover.runner import prepare_scenario


def _run(name, overrides=(), maneuvers=None, seed=None):
    cfg = prepare_scenario(name, list(overrides), seed).config
    setup = build(cfg, maneuvers)
    res = setup.simulator.run(setup.controller, setup.x0, cfg.duration, np.random.default_rng(cfg.seed))
    m = episode_metrics(setup.simulator, res, setup.vehicle, setup.terrain, cfg.tolerance, setup.expected,
                        1.0, cfg.duration)
    return setup, res, m


@pytest.fixture(scope="module")
def takeoff_plan():
    return build(prepare_scenario("takeoff-slope").config).maneuvers


def test_robust_takeoff_reaches_free_flight_clear_of_the_obstacle(takeoff_plan):
    _, _, m = _run("takeoff-slope", maneuvers=takeoff_plan)
    assert m["mode_sequence"] == ["LL", "TL", "TLs", "FF"]
    assert not m["collided"] and m["min_clearance_m"] > 0.1
    assert m["max_tracking_error_over_eps"] < 1.0
    assert m["final_state"]["z"] > 1.0


def test_heuristic_takeoff_slides_down_and_hits_the_obstacle():
    _, res, m = _run("takeoff-heuristic")
    assert m["collided"] and m["min_clearance_m"] <= 1e-9
    assert "LLs" in m["mode_sequence"]
    assert res.q[-1][0] < res.q[0][0] - 0.1  # moved down-slope (towards -x)


def test_takeoff_maneuvers_are_consistent_when_re_simulated(takeoff_plan):
    """True mu = mu0, no noise: every transition happens within its maneuver's t_f."""
    setup, _, m = _run("takeoff-slope", ["terrain.mu=0.5", "noise.position=0", "noise.velocity=0",
                                          "noise.angle=0", "noise.rate=0"], maneuvers=takeoff_plan)
    assert m["mode_sequence"] == ["LL", "TL", "TLs", "FF"]
    starts = [0.0, *m["transition_times_s"]]
    for mode, t0, t1 in zip(["LL", "TL", "TLs"], starts[:-1], starts[1:], strict=True):
        assert t1 - t0 <= takeoff_plan[Mode(mode)].t_f + 0.01 + 1e-6, mode  # + one sampling period
    # LL maneuver: bounds and the final torque margin, recomputed here
    ll = takeoff_plan[Mode.LL]
    v, b = setup.vehicle, setup.terrain.beta
    F1, F2 = ll.x[-1]
    tau = (F1 + F2) * v.l_g + (F1 - F2) * v.r - v.weight * v.ell * math.cos(v.gamma - b)
    assert tau >= 0.4 - 1e-6
    assert np.all(ll.x >= v.F_min - 1e-9) and np.all(ll.x <= v.F_max + 1e-9)
    assert all(mv.success and len(mv.t) <= 20 for mv in takeoff_plan.values())


def test_landing_follows_FF_TLs_TL_LL_with_forces_in_bounds():
    setup, res, m = _run("landing-slope")
    assert m["mode_sequence"] == ["FF", "TLs", "TL", "LL"]
    assert m["force_bound_violations"] == 0
    F = np.array([c["cmd"] for c in res.info if "cmd" in c])
    assert F.min() >= 0.0 and F.max() <= setup.vehicle.F_max
    t_TLs, t_TL, t_LL = m["transition_times_s"]
    assert 7.5 < t_TLs < 8.5 and t_TL > t_TLs + 1.0 and t_LL > t_TL


def test_same_seed_same_run_and_other_seed_differs(takeoff_plan):
    a = _run("takeoff-slope", maneuvers=takeoff_plan, seed=3)[1]
    b = _run("takeoff-slope", maneuvers=takeoff_plan, seed=3)[1]
    c = _run("takeoff-slope", maneuvers=takeoff_plan, seed=4)[1]
    assert a.transition_times == b.transition_times and np.array_equal(np.array(a.q), np.array(b.q))
    assert not np.array_equal(np.array(a.q)[-1], np.array(c.q)[-1])


@pytest.mark.parametrize("override", ["terrain.friction=1", "terrain.mu=-1", "terrain.mu_lo=0.6",
                                      "c_E=1.5", "maneuver=hover", "vehicle.F_max=0"])
def test_bad_scenario_values_are_refused(override):
    with pytest.raises(ScenarioError):
        prepare_scenario("takeoff-slope", [override])
