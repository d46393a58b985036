"""Chapter 5 scenarios end to end (no plots): take-off, heuristic, landing, re-simulation.

The take-off is planned once per module (and once more under each other BLAS kernel, in
a subprocess, for the plan-equality test); every closed-loop figure is asserted over five
seeds and with the initial state perturbed by 1e-9 (docs/testing.md).
"""

import json
import math
import os
import subprocess
import sys
from dataclasses import replace
from pathlib import Path
from typing import cast

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from vision_hover.errors import ScenarioError
from vision_hover.hybrid.build import build, low_level
from vision_hover.hybrid.config import SlopeConfig
from vision_hover.hybrid.episode import SlopeEpisode, maneuver_metrics
from vision_hover.hybrid.metrics import episode_metrics
from vision_hover.hybrid.model import Mode
from vision_hover.hybrid.noise_margins import guard_noise
from vision_hover.hybrid.simulator import Noise
from vision_hover.runner import prepare_scenario

SEEDS = range(5)
CASES = [(seed, d) for d in (0.0, 1e-9) for seed in SEEDS]
CASE_IDS = [f"seed{s}{'-perturbed' if d else ''}" for s, d in CASES]
TAKEOFF = ["LL", "TL", "TLs", "FF"]


def _perturbed(x0, d: float):
    """x0 moved by d in every coordinate its mode leaves free (landed: alpha and the motor
    forces; theta = -beta is the mode's constraint, not a coordinate)."""
    free = [0, 6, 7] if x0.mode.landed else list(range(8))
    y = x0.y.copy()
    y[free] += d
    return replace(x0, y=y)


def _run(name, overrides=(), maneuvers=None, seed=None, perturb=0.0):
    cfg = cast(SlopeConfig, prepare_scenario(name, list(overrides), seed).config)
    setup = build(cfg, maneuvers)
    x0 = _perturbed(setup.x0, perturb)
    res = setup.simulator.run(setup.controller, x0, cfg.duration, np.random.default_rng(cfg.seed))
    m = episode_metrics(setup.simulator, res, setup.vehicle, setup.terrain, cfg.tolerance, setup.expected,
                        1.0, cfg.duration)
    m.update(maneuver_metrics(setup))
    return setup, res, m


def _targets_only(m, maneuvers):
    """Every zero-dwell excursion (a guard crossed for no time) goes into the target of
    the maneuver being tracked: a noisy command at the end of a maneuver, never an
    undesired guard."""
    return all(Mode(e["modes"].split("->")[1]) is maneuvers[Mode(e["modes"].split("->")[0])].target
               for e in m["zero_dwell_excursion_list"])


@pytest.fixture(scope="module")
def takeoff_plan():
    return build(cast(SlopeConfig, prepare_scenario("takeoff-slope").config)).maneuvers


def test_takeoff_plan_converged_within_the_thesis_node_budget(takeoff_plan):
    assert set(takeoff_plan) == {Mode.LL, Mode.TL, Mode.TLs, Mode.FF}
    for mode, mv in takeoff_plan.items():
        assert mv.success and mv.status == "Solve_Succeeded" and mv.solver == "ipopt", mode
        assert len(mv.t) <= 20, mode


_PLAN = """
import json, sys
from vision_hover.hybrid.build import build
from vision_hover.runner import prepare_scenario
plan = build(prepare_scenario("takeoff-slope").config).maneuvers
json.dump({k.value: {"t": mv.t.tolist(), "x": mv.x.tolist(), "u": mv.u.tolist(), "ok": mv.success}
           for k, mv in plan.items()}, sys.stdout)
"""


def _kernels() -> list[str]:
    """The two OpenBLAS kernels of ``make test`` that this CPU can run (Haswell needs AVX2)."""
    flags = Path("/proc/cpuinfo").read_text(encoding="utf-8") if Path("/proc/cpuinfo").exists() else ""
    return ["Prescott"] + (["Haswell"] if "avx2" in flags else [])


def test_takeoff_plan_is_the_same_under_every_blas_kernel(takeoff_plan):
    """IPOPT converges to its tolerance whatever BLAS kernel numpy/scipy use: the plan of
    this process and the plans of fresh processes under each kernel agree to 1e-6. A kernel
    this process was started with (``OPENBLAS_CORETYPE``, as ``make test`` sets it) is this
    process's plan already: no fresh process repeats it, unless it is the only kernel."""
    own = os.environ.get("OPENBLAS_CORETYPE")
    kernels = [k for k in _kernels() if k != own] or _kernels()
    for kernel in kernels:
        env = {**os.environ, "OPENBLAS_CORETYPE": kernel}
        out = subprocess.run([sys.executable, "-c", _PLAN], capture_output=True, text=True, env=env, timeout=300,
                             check=True)
        other = json.loads(out.stdout)
        for mode, mv in takeoff_plan.items():
            o = other[mode.value]
            assert o["ok"], (kernel, mode)
            assert abs(o["t"][-1] - mv.t_f) < 1e-6, (kernel, mode, o["t"][-1], mv.t_f)
            assert np.max(np.abs(np.subtract(o["x"], mv.x))) < 1e-6, (kernel, mode)
            assert np.max(np.abs(np.subtract(o["u"], mv.u))) < 1e-6, (kernel, mode)


def test_planner_margins_exceed_the_noise_at_the_commanded_inputs(takeoff_plan):
    """The Sec. 5.4 noise, run through the low-level laws at the planned nodes, stays on the
    safe side of every input-dependent guard: mean >= 5 std from it, and no draw crosses."""
    cfg = cast(SlopeConfig, prepare_scenario("takeoff-slope").config)
    setup = build(cfg, takeoff_plan)
    n, c = cfg.noise, cfg.takeoff
    figures = guard_noise(setup.vehicle, setup.terrain_nominal, cfg.terrain.mu_lo,
                          low_level(cfg, setup.vehicle, setup.terrain_nominal), takeoff_plan,
                          Noise(n.position, n.velocity, n.angle, n.rate), c.margin_force, c.margin_contact,
                          c.margin_liftoff, draws=400)
    assert len(figures) == 4
    for g in figures:
        assert g.worst_N < 0.0, g
        assert g.sigmas >= 5.0 or g.guard.startswith("TLs early"), g  # the contact floor truncates that one


@pytest.mark.closed_loop
@pytest.mark.parametrize("seed, perturb", CASES, ids=CASE_IDS)
def test_robust_takeoff_stays_in_the_tube_and_reaches_free_flight(takeoff_plan, seed, perturb):
    _, _, m = _run("takeoff-slope", maneuvers=takeoff_plan, seed=seed, perturb=perturb)
    assert m["flown"] and m["end_reason"] == "duration"
    assert m["mode_sequence"] == TAKEOFF and m["supervisor_mode_sequence"] == TAKEOFF
    assert _targets_only(m, takeoff_plan), m["zero_dwell_excursion_list"]
    dt = cast(SlopeConfig, prepare_scenario("takeoff-slope").config).dt
    assert all(m["maneuver_overrun_s"][k] <= dt + 1e-9 for k in ("LL", "TL", "TLs")), m["maneuver_overrun_s"]
    assert m["max_tracking_error_over_eps"] < 1.0, m["tracking_error_over_eps_by_component"]
    margin = cast(SlopeConfig, prepare_scenario("takeoff-slope").config).takeoff.margin_distance
    assert not m["collided"] and m["min_clearance_m"] > margin
    assert m["final_state"]["z"] > 1.0


PROP22_GAINS = ["gains.ff_K1=0.0007", "gains.ff_lam2=0.07"]  # meet Prop. 22 (tests/test_hybrid_prop22.py)


@pytest.mark.closed_loop
@pytest.mark.parametrize("seed, perturb", CASES, ids=CASE_IDS)
def test_takeoff_with_gains_that_meet_proposition_22_stays_in_the_tube(takeoff_plan, seed, perturb):
    """The conditions met (lateral time constant ~1400 s): the 1.85 s FF maneuver is still
    tracked inside its tube, on the feedforward and the velocity loop."""
    _, _, m = _run("takeoff-slope", PROP22_GAINS, maneuvers=takeoff_plan, seed=seed, perturb=perturb)
    assert m["mode_sequence"] == TAKEOFF and m["supervisor_mode_sequence"] == TAKEOFF
    assert m["max_tracking_error_over_eps"] < 1.0, m["tracking_error_over_eps_by_component"]
    assert not m["collided"]


@pytest.mark.closed_loop
@pytest.mark.parametrize("seed, perturb", CASES, ids=CASE_IDS)
def test_heuristic_takeoff_slides_down_and_hits_the_obstacle(seed, perturb):
    _, res, m = _run("takeoff-heuristic", seed=seed, perturb=perturb)
    assert m["collided"] and m["min_clearance_m"] <= 1e-9
    assert "LLs" in m["mode_sequence"]
    assert res.q[-1][0] < res.q[0][0] - 0.1  # moved down-slope (towards -x)


@pytest.mark.closed_loop
@pytest.mark.parametrize("perturb", [0.0, 1e-9])
def test_takeoff_maneuvers_are_consistent_when_re_simulated(takeoff_plan, perturb):
    """True mu = mu0, no noise (so no seed draws anything): every transition happens
    within its maneuver's t_f (+ one sampling period) and the tube is almost empty."""
    setup, _, m = _run("takeoff-slope", ["terrain.mu=0.5", "noise.position=0", "noise.velocity=0",
                                          "noise.angle=0", "noise.rate=0"], maneuvers=takeoff_plan, perturb=perturb)
    assert m["mode_sequence_raw"] == TAKEOFF
    starts = [0.0, *m["transition_times_s"]]
    for mode, t0, t1 in zip(["LL", "TL", "TLs"], starts[:-1], starts[1:], strict=True):
        assert t1 - t0 <= takeoff_plan[Mode(mode)].t_f + 0.01 + 1e-6, mode
    assert m["max_tracking_error_over_eps"] < 1.0
    # LL maneuver: bounds and the final torque margin, recomputed here
    ll = takeoff_plan[Mode.LL]
    v, b = setup.vehicle, setup.terrain.beta
    F1, F2 = ll.x[-1]
    tau = (F1 + F2) * v.l_g + (F1 - F2) * v.r - v.weight * v.ell * math.cos(v.gamma - b)
    assert tau >= 0.4 - 1e-6
    assert np.all(ll.x >= v.F_min - 1e-9) and np.all(ll.x <= v.F_max + 1e-9)


def test_hover_after_the_last_maneuver_is_a_real_hover(takeoff_plan):
    ff = takeoff_plan[Mode.FF]
    x, u, xd = ff(ff.t_f + 0.7)
    assert np.array_equal(x[:2], ff.x[-1, :2]) and np.all(x[2:] == 0.0) and np.all(xd == 0.0)
    assert u.sum() == pytest.approx(9.81)


@pytest.mark.closed_loop
@pytest.mark.parametrize("seed, perturb", CASES, ids=CASE_IDS)
def test_landing_follows_FF_TLs_TL_LL_with_forces_in_bounds(seed, perturb):
    """The designed sequence and laws, the motors in bounds, every maneuver inside its
    tube, and gear B touching down before the levelling reference's t_f (+ the dwell)."""
    setup, res, m = _run("landing-slope", ["duration=13.3"], seed=seed, perturb=perturb)
    assert m["mode_sequence"] == ["FF", "TLs", "TL", "LL"]
    assert m["supervisor_mode_sequence"] == ["FF", "TLs", "TL", "LL"]
    assert m["force_bound_violations"] == 0
    F = np.array([c["cmd"] for c in res.info if "cmd" in c])
    assert F.min() >= 0.0 and F.max() <= setup.vehicle.F_max
    t_TLs, t_TL, t_LL = m["transition_times_s"]
    assert 7.5 < t_TLs < 8.5 and t_TL > t_TLs + 1.0 and t_LL > t_TL
    assert m["max_tracking_error_over_eps"] < 1.0, m["tracking_error_over_eps_by_component"]
    tl_tf = max(i["ref_tf"] for i in res.info if i.get("ref_mode") is Mode.TL and "ref_tf" in i)
    assert t_LL - t_TL <= tl_tf + setup.controller.dwell_s + 1e-9
    assert m["maneuver_overrun_s"]["TL"] == 0.0
    assert not any(e["guard"] == "touch_B" for e in m["zero_dwell_excursion_list"])  # B stays down


def _linear_lag(Kp: float, Kd: float, rate_step: float, t_f: float) -> float:
    """Largest |e| on [0, t_f] of e'' = -Kp (e + Kd e'), e(0) = 0, e'(0) = rate_step: the TL
    law's error after a step of the reference rate, gravity's gradient left out."""
    sol = solve_ivp(lambda _t, e: [e[1], -Kp * (e[0] + Kd * e[1])], (0.0, t_f), [0.0, rate_step],
                    dense_output=True, rtol=1e-10, atol=1e-12)
    return float(np.max(np.abs(sol.sol(np.linspace(0.0, t_f, 2001))[0])))


PRINTED_RAMP = ["duration=13.3", "landing.rate_blend=0", "landing.v_theta=0.9599310886", "landing.level_past=0",
                "landing.touchdown_decel=0"]


@pytest.mark.closed_loop
@pytest.mark.parametrize("seed, perturb", CASES, ids=CASE_IDS)
def test_printed_levelling_ramp_lags_by_the_rate_step_through_the_printed_gains(seed, perturb):
    """(5.18) as printed at 55 deg/s (the thesis's 0.5 s TL phase): the vehicle halts
    (thetadot = 0) and the reference's rate is -v_theta at once. The TL law's error is then
    that of e'' = -K_P (e + K_D e') after a rate step v_theta (K_P = 3, K_D = 0.2: natural
    frequency 1.7 rad/s), within 10 %: the lag of the TL tube (docs/chapter5.md)."""
    _, res, m = _run("landing-slope", PRINTED_RAMP, seed=seed, perturb=perturb)
    assert m["mode_sequence"] == ["FF", "TLs", "TL", "LL"]
    cfg = cast(SlopeConfig, prepare_scenario("landing-slope", PRINTED_RAMP).config)
    g, c = cfg.gains, cfg.landing
    tl_tf = max(i["ref_tf"] for i in res.info if i.get("ref_mode") is Mode.TL and "ref_tf" in i)
    lag = m["tracking_error_over_eps_by_component"]["TL"]["theta"] * cfg.tolerance.angle
    predicted = _linear_lag(g.tl_Kp, g.tl_Kd, c.v_theta, tl_tf)
    assert lag == pytest.approx(predicted, rel=0.1)
    assert lag > 3 * cfg.tolerance.angle


def test_same_seed_same_run_and_other_seed_differs(takeoff_plan):
    short = ["duration=4.6"]  # into TL: the first noisy feedback
    a = _run("takeoff-slope", short, maneuvers=takeoff_plan, seed=3)[1]
    b = _run("takeoff-slope", short, maneuvers=takeoff_plan, seed=3)[1]
    c = _run("takeoff-slope", short, maneuvers=takeoff_plan, seed=4)[1]
    assert a.transition_times == b.transition_times and np.array_equal(np.array(a.q), np.array(b.q))
    assert not np.array_equal(np.array(a.q)[-1], np.array(c.q)[-1])


def test_a_failed_plan_is_reported_and_not_flown(tmp_path):
    """beta = 0.3 rad: lifting gear B needs more thrust than friction at mu_L allows
    (docs/chapter5.md), IPOPT reports the LL -> TL problem infeasible; the episode keeps
    the motors off and says so."""
    overrides = ["terrain.beta=0.3", "duration=0.5", "animation=false"]
    cfg = cast(SlopeConfig, prepare_scenario("takeoff-slope", overrides).config)
    result = SlopeEpisode.run(cfg, tmp_path, progress=False)
    m = result.metrics
    assert m["plan_success"] is False and m["flown"] is False
    assert "LL" in m["plan_failures"] and m["maneuvers"]["LL"]["status"] != "Solve_Succeeded"
    assert m["mode_sequence"] == ["LL"] and m["F_applied_max_N"] == 0.0
    assert result.summary[0].startswith("PLAN FAILED")


@pytest.mark.parametrize("override", ["terrain.friction=1", "terrain.mu=-1", "terrain.mu_lo=0.6",
                                      "c_E=1.5", "maneuver=hover", "vehicle.F_max=0", "takeoff.solver=dido",
                                      "switch_dwell=-0.01"])
def test_bad_scenario_values_are_refused(override):
    with pytest.raises(ScenarioError):
        prepare_scenario("takeoff-slope", [override])
