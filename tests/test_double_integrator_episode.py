"""The double-integrator scenario: both bounded laws fly the vehicle to the target, |u| within
the proven bound at every update, V non-increasing along the true trajectory."""

from __future__ import annotations

from typing import cast

import numpy as np
import pytest

from vision_hover.control.contract import TruthFedController
from vision_hover.control.double_integrator import DoubleIntegratorAgent, NestedDI
from vision_hover.episode import double_integrator as di
from vision_hover.messages import MocapSample
from vision_hover.runner import prepare_scenario, run_prepared


@pytest.mark.parametrize("law", ["prop13", "appendix-a"])
def test_bounded_laws_fly_to_the_target(law: str) -> None:
    config = cast(di.Config, prepare_scenario(
        "double-integrator", [f"controller.law={law}", "duration=25", "metrics.steady_state_start_s=20"]
    ).config)
    res = di.run(config, None, progress=False)
    m = res.metrics
    assert m["position_error_final_m"] < 0.005 and m["convergence_time_s"] < 20.0
    _, u = res.log.get("ctrl.u")
    t_meas, v_meas = res.log.get("meas.v_W")
    t_cmd, _ = res.log.get("ctrl.u")
    law_obj = di.build_law(config.controller)
    if law == "appendix-a":
        assert np.max(np.abs(u)) < config.controller.appendix_a.sigma_max
    else:  # Proposition 13's bound at the velocity the law saw (mocap and controller share 100 Hz here)
        assert np.array_equal(t_meas, t_cmd)
        sig, rho = config.controller.prop13.sigma_max, config.controller.prop13.rho_max
        slope = sig * config.controller.prop13.sigma_slope
        assert isinstance(law_obj, NestedDI)  # law=prop13 builds the nested law
        bound = (rho + sig + slope * np.abs(v_meas)) / law_obj.omega.d1(v_meas)
        assert np.all(np.abs(u) <= bound)
    assert m["bound_violations"] == 0
    _, V = res.log.get("eval.V")
    assert np.all(np.diff(V) <= 1e-9 * V[0]) and V[-1] < 1e-4 * V[0]


def test_cli_run_writes_outputs(tmp_path) -> None:
    prepared = prepare_scenario("double-integrator", ["duration=6", "metrics.steady_state_start_s=5"])
    run_prepared(prepared, tmp_path / "o", progress=False)
    for name in ("metrics.json", "log.npz", "scenario.yaml", "u.png", "lyapunov.png", "trajectory.png"):
        assert (tmp_path / "o" / name).exists()


@pytest.mark.parametrize("law", ["prop13", "appendix-a"])
def test_the_agent_is_a_truth_fed_controller_that_hovers_at_the_target(law: str) -> None:
    """At the target, at rest and level, u = 0: the command is the hover force m g e3 and no torque."""
    c = cast(di.Config, prepare_scenario("double-integrator", [f"controller.law={law}"]).config)
    agent = DoubleIntegratorAgent(di.build_law(c.controller), c.controller, c.vehicle.mass_kg, c.vehicle.gravity_m_s2)
    assert isinstance(agent, TruthFedController) and agent.rate_hz == c.controller.rate_hz
    target = np.array(c.controller.target_p_W)
    cmd = agent.update(MocapSample(0.0, target, np.eye(3), np.zeros(3), np.zeros(3)))
    assert np.array_equal(cmd.f_B, [0.0, 0.0, c.vehicle.mass_kg * c.vehicle.gravity_m_s2])
    assert np.array_equal(cmd.n_B, np.zeros(3))
    assert np.array_equal(agent.log_signals()["u"], np.zeros(3))
