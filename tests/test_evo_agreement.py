"""Agreement with an independent tool: evo's APE on the TUM files we export equals our attitude
RMS within 1e-6 deg (observer on the sample dataset, and a large-error gyro-only track).

evo is a test dependency (pip install evo): a missing evo fails this test, it is not skipped.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from vision_hover.datasets.estimates import tum_line
from vision_hover.datasets.process import process_dataset
from vision_hover.evaluation.baselines import gyro_only_track
from vision_hover.evaluation.inputs import load_evaluation_input
from vision_hover.evaluation.metrics import attitude_error_deg

SAMPLE = Path(__file__).resolve().parents[1] / "datasets" / "sample"


def _evo_ape() -> str:
    exe = Path(sys.executable).with_name("evo_ape")
    found = str(exe) if exe.is_file() else shutil.which("evo_ape")
    if found is None:
        pytest.fail("evo_ape not found: evo is a test dependency (pip install evo)")
    return found


def _evo_rmse(truth: Path, est: Path, tmp: Path) -> float:
    results = tmp / f"{est.stem}_ape.zip"
    env = {**os.environ, "HOME": str(tmp), "MPLBACKEND": "Agg"}
    proc = subprocess.run([_evo_ape(), "tum", str(truth), str(est), "-r", "angle_deg", "--save_results",
                           str(results), "--no_warnings"], capture_output=True, text=True, env=env, timeout=120)
    assert proc.returncode == 0, proc.stderr + proc.stdout
    assert "not aligned" in proc.stdout  # no -a: attitude-only estimates must not be aligned
    with zipfile.ZipFile(results) as z:
        return float(json.loads(z.read("stats.json"))["rmse"])


@pytest.fixture(scope="module")
def processed(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("evo") / "proc"
    process_dataset(SAMPLE, out, progress=False)
    return out


def test_evo_ape_equals_our_observer_rms(processed, tmp_path):
    ours = json.loads((processed / "metrics.json").read_text())["attitude_error_rms_deg_whole_run"]
    evo = _evo_rmse(processed / "tum" / "groundtruth.tum", processed / "tum" / "estimates.tum", tmp_path)
    assert ours > 0.1  # a real error to agree on
    assert abs(evo - ours) < 1e-6


def test_evo_ape_equals_our_gyro_only_rms(processed, tmp_path):
    ev = load_evaluation_input(processed)
    track = gyro_only_track(ev.t, ev.omega_r, ev.R_est[0])
    ours = float(np.sqrt(np.mean(attitude_error_deg(track.R_WB, ev.R_true) ** 2)))
    est = tmp_path / "gyro_only.tum"
    est.write_text("".join(tum_line(int(n), R) + "\n" for n, R in zip(ev.ns, track.R_WB, strict=True)))
    evo = _evo_rmse(processed / "tum" / "groundtruth.tum", est, tmp_path)
    assert ours > 3.0
    assert abs(evo - ours) < 1e-6
