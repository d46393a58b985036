"""Chapter 3 trackers on the numpy model: Theorems 15/16's claims, P1, Assumption 14, frames.

Each closed loop is driven here directly (controller object + NumpyRigidBody), short runs."""

from __future__ import annotations

import numpy as np
import pytest

from vision_hover.control.projection import SmoothProjection
from vision_hover.control.references import Lemniscate, inclined_lemniscate
from vision_hover.control.tracking import RateTracker, TorqueTracker, TrackingGains, TrackingModel
from vision_hover.control.tracking_sigmoid import AlgebraicSigmoid
from vision_hover.geometry.rotations import Rx, skew
from vision_hover.world.mocap_types import MocapSample
from vision_hover.world.rigid_body import NumpyRigidBody, RigidBodyParams, RigidBodyState

M, G = 0.080, 9.81
J = np.diag([4.5e-4, 4.5e-4, 9e-4])
B_TRUE_T = np.array([0.3, 0.2, 0.1])  # Section 3.6.1, thesis frame, m/s^2
MIRROR = np.diag([1.0, -1.0, -1.0])  # written out here, independent of vision_hover.geometry.frames
PROJ = SmoothProjection(B=1.0, eps=0.2, delta=0.1, n=2)


def rate_tracker(reference=None, rate_hz: float = 100.0) -> RateTracker:
    gains = TrackingGains(k3=4.0, kb1=1.0, sigma=AlgebraicSigmoid(1.5, 3.0), rho=AlgebraicSigmoid(1.0, 2.0))
    return RateTracker(reference or inclined_lemniscate(1.0), gains, TrackingModel(M, G, J), PROJ, rate_hz, 0.1 * M * G)


def torque_tracker(rate_hz: float = 100.0) -> TorqueTracker:
    return TorqueTracker(inclined_lemniscate(1.0), TrackingGains(), TrackingModel(M, G, J), PROJ, rate_hz, 0.1 * M * G)


def fly(ctl, duration: float, physics_hz: float = 200.0) -> dict[str, np.ndarray]:
    """Closed loop on the z-up numpy model from rest at the origin, disturbance m F b in W."""
    body = NumpyRigidBody(RigidBodyParams(M, J), RigidBodyState.at_rest(np.zeros(3)))
    dt = 1.0 / physics_hz
    every = round(physics_hz / ctl.rate_hz)
    out: dict[str, list] = {"t": [], "z1": [], "z2": [], "z3": [], "z4": [], "b1": [], "b2": [], "T": [], "p_W": []}
    cmd = None
    for i in range(round(duration * physics_hz)):
        s = body.state
        if i % every == 0:
            cmd = ctl.update(MocapSample(i * dt, s.p_W, s.R_WB, s.v_W, s.omega_B))
            sig = ctl.log_signals()
            for key, name in (("z1", "z1"), ("z2", "z2"), ("z3", "z3"), ("z4", "z4"), ("b1", "b1_hat"),
                              ("b2", "b2_hat"), ("T", "thrust")):
                out[key].append(sig.get(name, np.zeros(3)))
            out["t"].append(i * dt)
            out["p_W"].append(s.p_W)
        body.step(dt, cmd.f_B, cmd.n_B, M * MIRROR @ B_TRUE_T, cmd.omega_cmd_B)
    return {k: np.array(v) for k, v in out.items()}


@pytest.fixture(scope="module")
def rate_run() -> dict[str, np.ndarray]:
    return fly(rate_tracker(), 12.0)


def test_rate_law_converges_and_estimates_b(rate_run: dict[str, np.ndarray]) -> None:
    """Theorem 15: z1 -> 0 and b1_hat -> b from the landed start of Section 3.6."""
    err = np.linalg.norm(rate_run["z1"], axis=1)
    assert err[0] > 1.0
    assert err[rate_run["t"] > 8.0].max() < 0.01
    assert np.linalg.norm(rate_run["b1"][-1] - B_TRUE_T) < 0.05


def test_rate_law_keeps_p1_and_positive_thrust(rate_run: dict[str, np.ndarray]) -> None:
    assert np.linalg.norm(rate_run["b1"], axis=1).max() <= PROJ.B + PROJ.eps
    assert rate_run["T"].min() > 0.0


def test_rate_law_lyapunov_function_decreases(rate_run: dict[str, np.ndarray]) -> None:
    """Theorem 15's V = phi(z1)^T 1 + |z2|^2/2 + |z3|^2/2 + |b - b1_hat|^2/(2 k_b1), phi' = sigma
    (Omega = id), is non-increasing along the closed loop (up to the discretisation)."""
    M_s, r_s = 1.5, 3.0  # sigma of Section 3.6, written out here
    phi = (M_s / r_s) * (np.sqrt(1.0 + (r_s * rate_run["z1"]) ** 2) - 1.0)
    tilde = B_TRUE_T - rate_run["b1"]
    V = phi.sum(axis=1) + 0.5 * (rate_run["z2"] ** 2).sum(axis=1) + 0.5 * (rate_run["z3"] ** 2).sum(axis=1)
    V += 0.5 * (tilde**2).sum(axis=1) / 1.0
    assert np.diff(V).max() <= 1e-4 * V[0]
    assert V[-1] < 1e-3 * V[0]


def test_torque_law_converges_estimates_b_and_decreases_V() -> None:
    """Theorem 16 without motor lag, at 200 Hz: z1 -> 0, b1_hat -> b (and b2_hat -> b), P1 and T > 0
    along the run, and V = phi(z1)^T 1 + |z2|^2/2 + |z3|^2/2 + |z4|^2/2 + |b~1|^2/2 + |b~2|^2/2
    (k_b1 = k_b2 = 1; sigma of Section 3.6.1: M = r = 1, written out here) non-increasing.
    (At 100 Hz the z4 layer does not settle: the law needs the faster update.)"""
    ctl = torque_tracker(rate_hz=200.0)
    run = fly(ctl, 12.0, physics_hz=400.0)
    err = np.linalg.norm(run["z1"], axis=1)
    assert err[run["t"] > 9.0].max() < 0.01
    assert np.linalg.norm(run["b1"][-1] - B_TRUE_T) < 0.05
    assert np.linalg.norm(ctl.b2 - B_TRUE_T) < 0.05
    assert np.linalg.norm(run["b1"], axis=1).max() <= PROJ.bound
    assert ctl.status.max_b2_norm <= PROJ.bound
    assert run["T"].min() > 0.0 and ctl.status.thrust_floor_hits == 0
    phi = np.sqrt(1.0 + run["z1"] ** 2) - 1.0
    V = phi.sum(axis=1) + 0.5 * sum((run[k] ** 2).sum(axis=1) for k in ("z2", "z3", "z4"))
    V += 0.5 * ((B_TRUE_T - run["b1"]) ** 2).sum(axis=1) + 0.5 * ((B_TRUE_T - run["b2"]) ** 2).sum(axis=1)
    assert np.diff(V).max() <= 1e-6 * V[0]
    assert V[-1] < 1e-4 * V[0]


def test_frames_same_law_flies_the_mirrored_trajectory() -> None:
    """The z-up simulator run equals, mirrored by F, a closed loop integrated in the thesis's
    own z-down equations (3.1)-(3.5) (thrust -T e3, gravity +g e3), written out here."""
    duration, dt = 3.0, 1.0 / 200.0
    sim = fly(rate_tracker(), duration)
    ctl = rate_tracker()
    p, v_body, R = np.zeros(3), np.zeros(3), np.eye(3)
    ps = []
    for i in range(round(duration / dt)):
        if i % 2 == 0:
            sample = MocapSample(i * dt, MIRROR @ p, MIRROR @ R @ MIRROR, MIRROR @ (R @ v_body), np.zeros(3))
            cmd = ctl.update(sample)
            T, w = cmd.f_B[2], MIRROR @ cmd.omega_cmd_B
            ps.append(p.copy())
        # (3.1)-(3.3) with (3.5): midpoint sub-steps, exact attitude increments
        def f(v_, R_, T=T, w=w):
            force = -T * np.array([0, 0, 1.0]) + M * G * R_.T @ np.array([0, 0, 1.0]) + M * R_.T @ B_TRUE_T
            return R_ @ v_, -np.cross(w, v_) + force / M

        h = dt / 10
        th = np.linalg.norm(w) * h / 2
        K = skew(w * h / 2 / th) if th > 0 else np.zeros((3, 3))
        half = np.eye(3) + np.sin(th) * K + (1 - np.cos(th)) * K @ K  # exp(S(w) h / 2)
        for _ in range(10):
            _, dv = f(v_body, R)
            dp2, dv2 = f(v_body + 0.5 * h * dv, R @ half)
            p, v_body, R = p + h * dp2, v_body + h * dv2, R @ half @ half
    np.testing.assert_allclose(MIRROR @ np.array(ps).T, sim["p_W"].T, atol=2e-4)
    assert sim["p_W"][-1][2] > 0.5  # climbing towards the thesis altitude -1.9 m (z down): up in W


def test_thrust_floor_is_reported_not_raised() -> None:
    """A vertical lemniscate flown at 6 m/s needs downward accelerations beyond g (Assumption 14 fails):
    the tracker keeps running on the floor T_min and counts the steps."""
    fast = Lemniscate(1.5, Rx(np.pi / 2), np.array([0.0, 0.0, -1.0]), 6.0)
    ctl = rate_tracker(fast)
    run = fly(ctl, 3.0)
    assert ctl.status.thrust_floor_hits > 0
    assert ctl.status.first_floor_hit_t is not None
    assert np.all(np.isfinite(run["z1"]))
