"""The study report from a table, and the derived quantity of (6.10); no runs needed."""

from __future__ import annotations

import math
from typing import cast

import numpy as np
import pytest
import yaml
from scipy.spatial.transform import Rotation

from vision_hover.estimation.attitude_observer import schedule_condition
from vision_hover.evaluation.stats import wilson
from vision_hover.runner import prepare_scenario
from vision_hover.scenarios.vision import VisionScenario
from vision_hover.studies.derived import observer_condition_6_10, observer_schedule_condition
from vision_hover.studies.engine import load_study, make_row, prepare_out_dir
from vision_hover.studies.report import write_report
from vision_hover.studies.table import RowStore

STUDY = {
    "description": "report test", "claim": "a claim",
    "scenario": "double-integrator", "set": {"plant.engine": "numpy", "duration": 1.0,
                                             "metrics.steady_state_start_s": 0.5},
    "samples": 24,
    "axes": {"vehicle.mass_kg": {"values": [1.0, 2.0, 3.0]}, "initial.p_W": {"components": [
        {"values": [-1.0, 1.0]}, 0.0, 1.0]}, "controller.prop13.rho_max": {"uniform": [0.5, 1.5]}},
    "metrics": ["position_error_final_m"],
    "success": [{"metric": "position_error_final_m", "lt": 0.5}],
    "report": {"scatter": [["param.controller.prop13.rho_max", "metric.position_error_final_m"]]},
}


def test_report_rates_heatmap_and_worst_runs_from_a_table(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(STUDY, sort_keys=False))
    study = load_study(str(path))
    out = tmp_path / "out"
    prepare_out_dir(study, out, resume=False)
    store = RowStore(out)
    plan = study.plan
    for i in range(24):  # error grows with the mass; run 7 fails, run 8 times out
        spec = plan.spec(i)
        err = 0.2 * spec.params["vehicle.mass_kg"] + 0.01 * i
        status = "failed" if i == 7 else "timed out" if i == 8 else "ok"
        result = {"status": status, "error": None if status == "ok" else "boom", "wall_s": 1.0,
                  "metrics": {"position_error_final_m": err, "real_time_factor": 3.0} if status == "ok" else None}
        store.write(make_row(study, spec, result))
    store.consolidate()
    text = write_report(out, study).read_text()
    rows = RowStore(out).rows()
    k = sum(r["status"] == "ok" and r["success"] for r in rows)
    p, lo, hi = wilson(k, 24)
    assert p is not None and lo is not None and hi is not None  # n = 24 > 0
    assert f"{k}/24 = {100 * p:.1f} % (95 % CI {100 * lo:.1f}–{100 * hi:.1f} %)" in text
    assert (out / "report-heatmap.png").is_file() and (out / "report-hist-position_error_final_m.png").is_file()
    assert any(f.name.startswith("report-scatter-") for f in out.iterdir())
    # one line per grid cell (6 cells): mass 1, x -1 has runs 0, 6, 12, 18, all successes; mass 2, x 1 has
    # runs 3, 9, 15, 21 (errors 0.43, 0.49, 0.55, 0.61): two; mass 2, x -1 has runs 2, 8 (timed out), 14, 20
    assert "| 1 | -1 | 4 | 0 / 0 | 4 | 100.0 % |" in text
    assert "| 2 | 1 | 4 | 0 / 0 | 2 | 50.0 % |" in text
    assert "| 2 | -1 | 4 | 0 / 1 | 1 | 25.0 % |" in text
    assert "- run 7 (failed): boom" in text and "- run 8 (timed out): boom" in text
    worst = text.split("## Worst runs", 1)[1]
    assert worst.index("run 23:") < worst.index("run 17:")  # unsuccessful and largest error first
    assert rows[23]["command"] in worst


@pytest.mark.parametrize("angle_deg, bias", [(0.0, 0.0), (90.0, 0.3), (179.0, 0.01), (120.0, 1.0)])
def test_condition_6_10_from_the_scenario(angle_deg, bias):
    axis = np.array([1.0, 2.0, -0.5]) / np.linalg.norm([1.0, 2.0, -0.5])
    rotvec = (angle_deg * axis).tolist()
    b = (bias * axis[::-1]).tolist()
    config = cast(VisionScenario, prepare_scenario("hover", [f"initial.observer_attitude_error_deg={rotvec}",
                                                             f"sensors.gyro.bias_B={b}"]).config)
    R_tilde = Rotation.from_rotvec(np.radians(rotvec)).as_matrix()
    frobenius = np.linalg.norm(R_tilde - np.eye(3)) ** 2
    expected = bias**2 / (8.0 - frobenius) / config.observer.k_b
    condition = observer_condition_6_10(config)
    assert condition is not None and math.isclose(condition, expected, rel_tol=1e-9, abs_tol=1e-15)
    assert observer_condition_6_10(prepare_scenario("double-integrator").config) is None
    # hover's gain schedule: the derived column is schedule_condition at R~(0), b~(0) = -b (b^(0) = 0)
    o = config.observer
    assert o.t_switch is not None
    expected = schedule_condition(R_tilde, -np.asarray(b), o.k_b, o.k_b_after)
    condition = observer_schedule_condition(config)
    assert condition is not None and math.isclose(condition, expected, rel_tol=1e-9, abs_tol=1e-15)
    assert observer_schedule_condition(prepare_scenario("hover-thesis").config) is None
