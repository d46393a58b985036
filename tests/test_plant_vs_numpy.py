"""Integration: the PyBullet plant and the numpy model of the same equations agree for the same
input sequence (open loop, through the truth-fed loop, a few seconds, rotating and accelerating)."""

from __future__ import annotations

import numpy as np

from vision_hover.episode.truth_fed import run_truth_fed
from vision_hover.geometry.rotations import angle_between
from vision_hover.messages import Actuation, MocapSample
from vision_hover.scenarios.truth_fed import TruthFedScenario


class OpenLoop:
    """A fixed, time-varying input sequence: near-hover body force and a tumbling body torque."""

    rate_hz = 120.0

    def update(self, sample: MocapSample) -> Actuation:
        t = sample.t
        f_B = np.array([0.4 * np.sin(1.3 * t), -0.3 * np.cos(0.7 * t), 2.0 * 9.81 + 1.0 * np.sin(2.0 * t)])
        n_B = np.array([0.1 * np.sin(1.1 * t), 0.15 * np.cos(0.9 * t), -0.12 * np.sin(0.5 * t + 0.3)])
        return Actuation(f_B, n_B)


HZ = 480.0


def _run(engine: str):
    sc = TruthFedScenario.model_validate(
        {
            "kind": "plant-check",
            "duration": 4.0,
            "vehicle": {"mass_kg": 2.0, "inertia_diag_kg_m2": (1.0, 2.0, 3.0)},
            "initial": {"p_W": (0.0, 0.0, 1.0), "omega_B": (0.3, -0.2, 0.5), "v_W": (0.2, 0.0, 0.1)},
            "plant": {"engine": engine, "physics_hz": HZ},
            "mocap": {"rate_hz": 120.0},
            "drag": {"linear": 0.01, "angular": 0.01},
        }
    )
    return run_truth_fed(sc, OpenLoop()).log


def test_pybullet_and_numpy_agree_over_four_seconds() -> None:
    a, b = _run("pybullet"), _run("numpy")
    _, p_a = a.get("truth.p_W")
    _, p_b = b.get("truth.p_W")
    _, R_a = a.get("truth.R_WB")
    _, R_b = b.get("truth.R_WB")
    _, w_a = a.get("truth.omega_B")
    _, w_b = b.get("truth.omega_B")
    # the run does move: the tilted thrust carries the body ~28 m while it turns by > 100 deg
    assert np.linalg.norm(p_b[-1] - p_b[0]) > 20.0 and np.degrees(angle_between(R_b[-1], R_b[0])) > 100
    # agreement: the gyroscopic term, body-frame torque and thrust direction are the same model;
    # what remains is the integrators' difference (PyBullet's semi-implicit Euler is O(dt): 2.7 cm
    # at 480 Hz, 1.6 cm at 960 Hz over the 28 m) and the gimbal's 0.2 g
    assert np.max(np.linalg.norm(p_a - p_b, axis=1)) < 0.05
    assert np.degrees(np.max(angle_between(R_a, R_b))) < 0.2
    assert np.max(np.linalg.norm(w_a - w_b, axis=1)) < 0.002
    _, v_a = a.get("truth.v_W")
    _, v_b = b.get("truth.v_W")
    assert np.max(np.linalg.norm(v_a - v_b, axis=1)) < 0.02


def test_numpy_plant_kernels_batch_and_so3() -> None:
    """The batch step is the single step row by row, and the attitude stays a rotation to rounding over a
    long tumbling run (the polar step after the exponential map)."""
    from vision_hover.messages import RigidBodyState
    from vision_hover.world.rigid_body import RigidBodyParams, step_batch, step_kernel

    rng = np.random.default_rng(3)
    body = RigidBodyParams(2.0, np.diag([1.0, 2.0, 3.0])).vector()
    X = np.array([RigidBodyState(rng.normal(size=3), rng.normal(size=3), np.eye(3), rng.normal(size=3)).vector()
                  for _ in range(8)])
    F_B, N_B, F_W, W = (rng.normal(size=(8, 3)) for _ in range(4))
    for rate in (False, True):
        out = np.empty_like(X)
        step_batch(X, F_B, N_B, F_W, W, rate, 1e-3, body, out)
        for k in range(8):
            one = np.empty(18)
            step_kernel(X[k], F_B[k], N_B[k], F_W[k], W[k], rate, 1e-3, body, one)
            assert np.array_equal(one, out[k])
    x = X[0].copy()
    for _ in range(20000):
        step_kernel(x, np.zeros(3), np.array([0.1, -0.2, 0.05]), np.zeros(3), np.zeros(3), False, 1e-3, body, x)
    R = x[6:15].reshape(3, 3)
    assert np.abs(R @ R.T - np.eye(3)).max() < 1e-14 and abs(np.linalg.det(R) - 1.0) < 1e-14
