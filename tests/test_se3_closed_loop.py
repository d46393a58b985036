"""Chapter 2 closed loop on the plants: convergence, Proposition 6 bounds at every step,
Lemma 8's energy decrease, Theorem 7 on a sample of random initial attitudes."""

from __future__ import annotations

import json
from typing import cast

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from vision_hover.episode import se3_landmark as se3
from vision_hover.geometry.frames import F_THESIS_FROM_WORLD as F
from vision_hover.geometry.frames import world_to_thesis_rotation
from vision_hover.geometry.rotations import rotation_from_rpy_deg, skew
from vision_hover.messages import RigidBodyState
from vision_hover.runner import prepare_scenario, run_prepared

FAST = ["plant.engine=pybullet", "plant.physics_hz=240", "mocap.rate_hz=60", "controller.rate_hz=60"]


def _config(name: str = "se3-landmark", extra: tuple[str, ...] = ()) -> se3.Config:
    return cast(se3.Config, prepare_scenario(name, [*FAST, *extra]).config)


def test_noise_free_run_converges_within_bounds_and_energy_decreases() -> None:
    config = _config()
    res = se3.run(config, None, progress=False)
    _t, e_p = res.log.get("eval.position_error_m")
    _, e_R = res.log.get("eval.attitude_error_deg")
    assert e_p[0] > 4.0 and e_R[0] > 100.0
    assert e_p[-1] < 1e-3 and e_R[-1] < 0.05
    # Proposition 6 at every controller update, checked on the logged commands, guard idle
    _, u_tau = res.log.get("ctrl.u_tau")
    _, u_f = res.log.get("ctrl.u_f")
    assert np.linalg.norm(u_tau, axis=1).max() < 5.0 and np.linalg.norm(u_f, axis=1).max() < 25.0
    assert res.metrics["bound_violations"] == 0 and res.metrics["noise_guard_active_updates"] == 0
    # Lemma 8: W = e_m + kinetic energy is non-increasing (up to the sampled-data error)
    law, _ = se3.build_law(config)
    R_star = world_to_thesis_rotation(rotation_from_rpy_deg(config.target.rpy_deg))
    p_star = F @ np.array(config.target.p_W)
    _, p_W = res.log.get("truth.p_W")
    _, v_W = res.log.get("truth.v_W")
    _, R_WB = res.log.get("truth.R_WB")
    _, w_B = res.log.get("truth.omega_B")
    J = np.diag(config.vehicle.inertia_diag_kg_m2)
    energies: list[float] = []
    for p, v, R, w in zip(p_W, v_W, R_WB, w_B, strict=True):
        R_T = F @ R @ F
        energies.append(law.energy(R_T.T @ R_star, R_T.T @ (F @ p - p_star), F @ w, R_T.T @ (F @ v), J))
    W = np.array(energies)
    assert W[-1] < 1e-3 * W[0]
    assert np.max(np.diff(W)) < 1e-3 * W[0]


def test_theorem_7_random_initial_attitudes_converge() -> None:
    config = _config(extra=("duration=35", "metrics.steady_state_start_s=30"))
    rng = np.random.default_rng(2024)
    for _ in range(5):
        R0 = Rotation.random(random_state=rng).as_matrix()
        p0 = np.array(config.target.p_W) + rng.uniform(-4, 4, 3)
        res = se3.run(config, None, progress=False, initial=RigidBodyState.at_rest(p0, R0))
        assert res.metrics["position_error_final_m"] < 0.01
        assert res.metrics["attitude_error_final_deg"] < 0.5
        assert res.metrics["bound_violations"] == 0


def test_saddle_equilibrium_is_the_thin_exceptional_set() -> None:
    """At rest on a critical point of Remark 10 (R_e = I + 2 S(v)^2, p_e = 0) the body stays;
    a small perturbation of it converges (Lemma 11)."""
    config = _config(extra=("duration=25", "metrics.steady_state_start_s=20"))
    law, _ = se3.build_law(config)
    _, V = np.linalg.eigh(law.M_star)
    R_star_T = world_to_thesis_rotation(rotation_from_rpy_deg(config.target.rpy_deg))
    R_c = np.eye(3) + 2 * skew(V[:, 1]) @ skew(V[:, 1])  # the saddle with the middle eigenvector
    R0_W = F @ (R_star_T @ R_c.T) @ F  # R_e = R^T R*  =>  R = R* R_e^T
    p_star = np.array(config.target.p_W)
    exact = _config(extra=("plant.engine=numpy", "duration=6", "metrics.steady_state_start_s=5"))
    stuck = se3.run(exact, None, progress=False, initial=RigidBodyState.at_rest(p_star, R0_W))
    assert stuck.metrics["attitude_error_final_deg"] > 179.9 and stuck.metrics["position_error_final_m"] < 1e-6
    nudged = Rotation.from_rotvec([0.05, -0.05, 0.05]).as_matrix() @ R0_W
    moved = se3.run(config, None, progress=False, initial=RigidBodyState.at_rest(p_star, nudged))
    assert moved.metrics["attitude_error_final_deg"] < 1.0


def test_noisy_landmarks_keep_errors_bounded_and_actuation_within_bounds() -> None:
    config = cast(se3.Config, prepare_scenario("se3-landmark-noisy").config)  # PyBullet, sigma = 0.3 m
    res = se3.run(config, None, progress=False)
    m = res.metrics
    assert m["position_error_rms_m"] < 0.15 and m["attitude_error_rms_deg"] < 1.0
    assert m["max_force_norm_n"] < 25.0 and m["max_torque_norm_nm"] < 5.0 and m["bound_violations"] == 0


def test_cli_run_writes_metrics_and_plots(tmp_path) -> None:
    prepared = prepare_scenario("se3-landmark", ["duration=12", "metrics.steady_state_start_s=10"])
    run_prepared(prepared, tmp_path / "out", progress=False)
    metrics = json.loads((tmp_path / "out" / "metrics.json").read_text())
    for key in (
        "position_error_rms_m",
        "attitude_error_final_deg",
        "convergence_time_s",
        "bound_violations",
        "real_time_factor",
    ):
        assert key in metrics
    assert metrics["plant_engine"] == "pybullet"
    for png in ("attitude_error", "position_error", "torque", "force", "trajectory"):
        assert (tmp_path / "out" / f"{png}.png").stat().st_size > 1000


def test_same_seed_same_noisy_log() -> None:
    config = _config("se3-landmark-noisy", ("duration=2", "metrics.steady_state_start_s=1"))
    a = se3.run(config, None, progress=False).log.get("ctrl.u_f")[1]
    b = se3.run(config, None, progress=False).log.get("ctrl.u_f")[1]
    assert np.array_equal(a, b)


@pytest.mark.parametrize(
    ("bad", "message"),
    [("duration=10", "steady_state_start_s"), ("controller.max_force_n=19", "must exceed the weight")],
)
def test_inconsistent_settings_are_refused_up_front(bad: str, message: str) -> None:
    from vision_hover.errors import ScenarioError

    with pytest.raises(ScenarioError, match=message):
        prepare_scenario("se3-landmark", [bad])


@pytest.mark.parametrize(
    "bad", ["controller.k_tau=1.5", "controller.max_force_n=10", "landmarks_W=[[0,0,0],[1,0,0],[0,1,0],[1,1,0]]"]
)
def test_bad_settings_are_refused(bad: str) -> None:
    from vision_hover.errors import ScenarioError

    with pytest.raises((ScenarioError, ValueError)):
        config = cast(se3.Config, prepare_scenario("se3-landmark", [bad]).config)
        se3.build_law(config)
