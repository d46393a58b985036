"""The Python API: the same numbers as the CLI's run folder, and the example script runs."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from vision_hover import api
from vision_hover.cli import main
from vision_hover.errors import ScenarioError

ROOT = Path(__file__).resolve().parents[1]
OVERRIDES = ["camera.renderer=analytic", "duration=2"]


def test_simulate_score_equal_the_cli_metrics(tmp_path):
    scenario = api.load_scenario("hover", OVERRIDES, seed=2)
    simulation = api.simulate(scenario)
    metrics = api.score(scenario, simulation)
    assert main(["run", "hover", *[a for o in OVERRIDES for a in ("--set", o)], "--seed", "2",
                 "--out", str(tmp_path / "run"), "--no-progress"]) == 0
    written = json.loads((tmp_path / "run" / "metrics.json").read_text())
    timing = {"wall_s", "real_time_factor", "render_ms_per_frame", "perception_ms_per_frame",
              "render_share_of_wall", "warm_up_s"}
    for key, value in metrics.items():
        if key in timing or isinstance(value, dict | list):
            continue
        assert written[key] == (None if isinstance(value, float) and value != value else value), key
    report = api.report(scenario, simulation, metrics, tmp_path / "plots")
    assert report.summary and all(f.is_file() for f in report.figures)


def test_a_bad_value_is_the_cli_line():
    with pytest.raises(ScenarioError, match="duration"):
        api.load_scenario("hover", ["duration=-1"])


def test_the_example_runs():
    proc = subprocess.run([sys.executable, str(ROOT / "examples" / "hover_over_seeds.py"), "--seeds", "2",
                           "--duration", "2"], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    rows = [line.split() for line in proc.stdout.splitlines()[1:]]
    assert [r[0] for r in rows] == ["0", "1"] and all(len(r) == 4 for r in rows)
