"""Evaluation against analytic values, and end to end on a run folder, the sample dataset and
datasets without ground truth or without a gimbal file."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy.spatial.transform import Rotation

from vision_hover.camera.gimbal import R_BC
from vision_hover.camera.profile import load_profile
from vision_hover.cli import main
from vision_hover.datasets import layout
from vision_hover.datasets.estimates import read_estimates
from vision_hover.datasets.process import process_dataset
from vision_hover.evaluation.baselines import gyro_only_track, pnp_track
from vision_hover.evaluation.evaluate import evaluation_metrics
from vision_hover.evaluation.inputs import EvaluationInput
from vision_hover.evaluation.metrics import convergence_time
from vision_hover.geometry.rotations import angle_between, exp_so3

SAMPLE = Path(__file__).resolve().parents[1] / "datasets" / "sample"


def _synthetic(n: int = 401, dt: float = 0.01) -> tuple[EvaluationInput, np.ndarray]:
    """Truth spinning at constant rate about a fixed axis; estimate = truth exp(theta(t) a) with
    theta(t) = 10 deg exp(-t / 0.5) about the same axis a; the gyro reads the true rate plus a bias
    along a too, so every rotation commutes and gyro-only integration from R_est(0) is off by
    10 deg + |b| t exactly."""
    t = np.arange(n) * dt
    axis = np.array([1.0, 2.0, 2.0]) / 3.0
    w = 0.4 * axis
    b = 0.05 * axis
    R_true = np.array([exp_so3(w * tk) for tk in t])
    theta = np.deg2rad(10.0) * np.exp(-t / 0.5)
    R_est = np.array([R @ exp_so3(th * axis) for R, th in zip(R_true, theta, strict=True)])
    b_est = np.outer(1 - np.exp(-t), b)
    ev = EvaluationInput("synthetic", np.round(t * 1e9).astype(np.int64), t, R_est, b_est, R_true,
                         np.tile(b, (n, 1)), np.tile(w + b, (n, 1)), np.zeros(0), np.zeros((0, 4, 2)),
                         np.zeros((0, 4), bool), np.zeros((0, 3, 3)), np.zeros((0, 3, 3)),
                         load_profile("ci").K, np.zeros((4, 3)))
    return ev, np.rad2deg(theta)


def test_metrics_against_analytic_errors():
    ev, theta_deg = _synthetic()
    m, _ = evaluation_metrics(ev, threshold_deg=1.0)
    assert m["attitude_error_rms_deg_whole_run"] == pytest.approx(np.sqrt(np.mean(theta_deg**2)), rel=1e-9)
    assert m["attitude_error_max_deg_whole_run"] == pytest.approx(10.0, rel=1e-9)
    assert m["attitude_error_median_deg_whole_run"] == pytest.approx(np.median(theta_deg), rel=1e-9)
    # attitude_error_*_deg: the second half of the span (t >= 2 s), as in a run's metrics.json
    late = theta_deg[ev.t >= 2.0]
    assert m["samples_second_half"] == len(late) == 201
    assert m["attitude_error_rms_deg"] == pytest.approx(np.sqrt(np.mean(late**2)), rel=1e-9)
    assert m["attitude_error_max_deg"] == pytest.approx(10.0 * np.exp(-4.0), rel=1e-9)
    # theta < 1 deg from t = 0.5 ln 10 = 1.1513 s on: the first sample after it
    assert m["convergence_time_s"] == pytest.approx(np.ceil(0.5 * np.log(10.0) / 0.01) * 0.01, abs=1e-12)
    after = theta_deg[ev.t >= m["convergence_time_s"]]
    assert m["attitude_error_after_convergence"]["rms_deg"] == pytest.approx(np.sqrt(np.mean(after**2)))
    assert m["bias_error_final_rad_s"] == pytest.approx(0.05 * np.exp(-4.0), rel=1e-9)
    # gyro-only from R_est(0): the initial 10 deg plus the bias integrated, |b| t
    gyro = m["baselines"]["gyro_only"]
    drift = 10.0 + np.rad2deg(0.05 * ev.t)
    assert gyro["attitude_error_max_deg_whole_run"] == pytest.approx(drift[-1], rel=1e-6)
    assert gyro["attitude_error_rms_deg_whole_run"] == pytest.approx(np.sqrt(np.mean(drift**2)), rel=1e-6)
    assert gyro["attitude_error_rms_deg"] == pytest.approx(np.sqrt(np.mean(drift[ev.t >= 2.0] ** 2)), rel=1e-6)
    # no frames at all: the PnP baseline has no figure, said as n/a (None), never 0
    assert m["baselines"]["pnp"]["attitude_error_rms_deg"] is None and m["frames_without_full_set"] == 0


def test_convergence_time_never_and_immediately():
    t = np.arange(5.0)
    assert convergence_time(t, np.array([3.0, 2, 0.5, 0.2, 1.5]), 1.0) is None
    assert convergence_time(t + 7.0, np.array([0.5, 0.2, 0.1, 0.1, 0.1]), 1.0) == 0.0
    assert convergence_time(t + 7.0, np.array([3.0, 0.2, 1.2, 0.1, 0.1]), 1.0) == 3.0


def test_gyro_only_track_integrates_exactly_for_constant_rate():
    t = np.linspace(0, 2, 201)
    w = np.array([0.3, -0.2, 0.5])
    R = gyro_only_track(t, np.tile(w, (len(t), 1)), np.eye(3)).R_WB
    assert np.allclose(R[-1], Rotation.from_rotvec(w * 2.0).as_matrix(), atol=1e-12)


def test_pnp_track_uses_the_camera_mounting(landmarks_W):
    """Exact projections through a pan-tilt mounting give back the body attitude."""
    K = load_profile("ci").K
    R_WB = Rotation.from_euler("xyz", [5, -4, 30], degrees=True).as_matrix()
    p_WC = np.array([1.0, -0.5, 6.0])
    alpha, beta = 0.1, -0.15
    R_WC = R_WB @ R_BC(alpha, beta)
    r_C = (landmarks_W - p_WC) @ R_WC
    uv = (r_C[:, :2] / r_C[:, 2:3]) * [K[0, 0], K[1, 1]] + K[:2, 2]
    tr = pnp_track(np.array([0.0]), uv[None], np.ones((1, 4), bool), R_BC(alpha, beta)[None], K, landmarks_W)
    assert len(tr.t) == 1 and np.allclose(tr.R_WB[0], R_WB, atol=1e-9)


@pytest.fixture(scope="module")
def sample_processed(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("proc") / "out"
    process_dataset(SAMPLE, out, progress=False)
    return out


def test_process_writes_metrics_plots_and_report(sample_processed):
    out = sample_processed
    m = json.loads((out / "metrics.json").read_text())
    for key in ("attitude_error_rms_deg", "attitude_error_max_deg", "attitude_error_rms_deg_whole_run",
                "convergence_time_s", "bias_error_final_rad_s"):
        assert isinstance(m[key], float), key
    for name in ("pnp", "gyro_only"):
        b = m["baselines"][name]
        assert {"attitude_error_rms_deg", "attitude_error_median_deg", "attitude_error_max_deg",
                "attitude_error_rms_deg_whole_run"} <= set(b) and "rms_deg" in b["attitude_error_after_convergence"]
    # the sample starts with a (4, -3, 6) deg observer error that the observer removes
    assert m["attitude_error_max_deg_whole_run"] > 7.0 and m["attitude_error_after_convergence"]["rms_deg"] < 1.0
    assert m["attitude_error_max_deg"] < m["attitude_error_max_deg_whole_run"]
    assert (m["baselines"]["gyro_only"]["attitude_error_after_convergence"]["rms_deg"]
            > m["attitude_error_after_convergence"]["rms_deg"])
    # independent recomputation from the files: estimates.csv against the ground-truth CSV
    est = read_estimates(out)
    gt = np.loadtxt(SAMPLE / layout.TRUTH_CSV, delimiter=",", comments="#")
    assert np.array_equal(gt[:, 0].astype(np.int64), est.ns)
    R_true = Rotation.from_quat(gt[:, [5, 6, 7, 4]]).as_matrix()  # EuRoC w first -> scipy w last
    err = np.rad2deg(angle_between(est.R_WB, R_true))
    assert m["attitude_error_rms_deg_whole_run"] == pytest.approx(np.sqrt(np.mean(err**2)), abs=1e-6)
    late = est.t >= est.t[0] + (est.t[-1] - est.t[0]) / 2
    assert m["attitude_error_rms_deg"] == pytest.approx(np.sqrt(np.mean(err[late] ** 2)), abs=1e-6)
    report = (out / "report.md").read_text()
    for fig in ("attitude_error.png", "attitude_axes.png", "gyro_bias.png"):
        assert f"]({fig})" in report and (out / fig).stat().st_size > 10_000
    info = json.loads((out / "process.json").read_text())
    assert info["scored"] and info["frames"] == 91 and info["skipped"] == []
    # frames without the full set, counted independently from frames.csv, in process.json and metrics.json
    missing = int((~est.valid.all(axis=1)).sum())
    assert info["frames_without_full_set"] == m["frames_without_full_set"] == missing


def test_evaluate_a_run_folder(tmp_path, capsys):
    run = tmp_path / "run"
    assert main(["run", "hover", "--set", "camera.profile=ci", "--set", "duration=1.5", "--out", str(run),
                 "--no-progress"]) == 0
    assert main(["evaluate", str(run)]) == 0
    m = json.loads((run / "evaluation" / "metrics.json").read_text())
    with np.load(run / "log.npz") as log:
        err = np.rad2deg(angle_between(log["est.R_WB"].reshape(-1, 3, 3),
                                       log["truth.R_WB"].reshape(-1, 3, 3)))
    assert m["attitude_error_rms_deg_whole_run"] == pytest.approx(np.sqrt(np.mean(err**2)), abs=1e-6)
    assert m["attitude_error_max_deg_whole_run"] == pytest.approx(err.max(), abs=1e-6)
    assert m["baselines"]["pnp"]["frames_used"] == 46
    # one name, one meaning: the run's metrics.json and evaluate agree on every shared key
    run_m = json.loads((run / "metrics.json").read_text())
    for key in ("attitude_error_rms_deg", "attitude_error_max_deg", "attitude_error_median_deg",
                "attitude_error_rms_deg_whole_run", "attitude_error_max_deg_whole_run", "attitude_error_final_deg"):
        assert m[key] == pytest.approx(run_m[key], abs=1e-6), key
    assert m["frames"] == run_m["frames"] and m["frames_without_full_set"] == run_m["frames_without_full_set"]
    assert "frames without the full landmark set" in capsys.readouterr().out
    assert main(["evaluate", str(run)]) == 2  # refuses to overwrite its earlier evaluation


def _strip(copy: Path, *rel: str) -> None:
    for r in rel:
        p = copy / r
        shutil.rmtree(p) if p.is_dir() else p.unlink()


def test_dataset_without_truth_gives_estimates_and_a_note(tmp_path, capsys):
    copy = tmp_path / "ds"
    shutil.copytree(SAMPLE, copy)
    _strip(copy, "mav0/state_groundtruth_estimate0", "estimates")
    assert main(["process", str(copy), "--out", str(tmp_path / "out"), "--no-progress"]) == 0
    printed = capsys.readouterr().out
    assert "cannot be scored" in printed
    info = json.loads((tmp_path / "out" / "process.json").read_text())
    assert info["scored"] is False and "cannot be scored" in info["note"]
    assert not (tmp_path / "out" / "metrics.json").exists()
    assert len(read_estimates(tmp_path / "out").t) == 301


def test_fixed_camera_equals_the_gimbal_at_constant_angles(tmp_path):
    """A foreign EuRoC-style dataset (no gimbal file, no clock, no scenario): the camera fixed at
    T_BS = R_BC(a, b) must give what the pan-tilt path gives with the gimbal held at (a, b) --
    the observer's equivariance under a constant change of body frame (replay.py)."""
    lines = (SAMPLE / layout.GIMBAL_CSV).read_text().splitlines()
    a, b = (float(x) for x in lines[1].split(",")[1:])
    held = tmp_path / "held"
    shutil.copytree(SAMPLE, held)
    _strip(held, "scenario.yaml", "mav0/clock0", "estimates")
    (held / layout.GIMBAL_CSV).write_text(
        "\n".join([lines[0]] + [f"{ln.split(',')[0]},{a!r},{b!r}" for ln in lines[1:]]) + "\n")
    fixed = tmp_path / "fixed"
    shutil.copytree(held, fixed)
    _strip(fixed, "mav0/gimbal0")
    cam = yaml.safe_load((fixed / layout.CAM_YAML).read_text())
    T = np.array(cam["T_BS"]["data"]).reshape(4, 4)
    T[:3, :3] = R_BC(a, b)
    cam["T_BS"]["data"] = T.reshape(-1).tolist()
    (fixed / layout.CAM_YAML).write_text("%YAML:1.0\n" + yaml.safe_dump(cam))  # EuRoC's OpenCV header
    r_held = process_dataset(held, tmp_path / "out_held", progress=False)
    r_fixed = process_dataset(fixed, tmp_path / "out_fixed", progress=False)
    assert r_fixed.summary["camera_mount"].startswith("fixed") and r_held.summary["camera_mount"].startswith("pan")
    assert r_fixed.summary["estimator_settings"].startswith("defaults")
    e_h, e_f = read_estimates(tmp_path / "out_held"), read_estimates(tmp_path / "out_fixed")
    assert np.array_equal(e_h.ns, e_f.ns) and np.array_equal(e_h.valid, e_f.valid)
    assert np.max(np.abs(e_h.R_WB - e_f.R_WB)) < 1e-9
    assert np.max(np.abs(e_h.bias_B - e_f.bias_B)) < 1e-9
    assert np.max(np.abs(e_h.t - e_f.t)) == 0.0  # no clock file: t = ns / 1e9 in both
    assert np.isnan(e_f.angles).all()
    # scored with the fixed mounting: the PnP baseline works through T_BS
    m = r_fixed.metrics
    assert m is not None and m["baselines"]["pnp"]["frames_used"] > 0
