"""Chapter 2 law, pure math: Proposition 3, (2.6)/(2.7), (2.16)-(2.18), Propositions 4 and 6."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from vision_hover.control.compiled import BatchCall
from vision_hover.control.contract import TruthFedController
from vision_hover.control.se3_landmark import (
    AGENT_OUT,
    SE3LandmarkAgent,
    SE3LandmarkLaw,
    agent_input_layout,
    critical_attitudes,
    differential,
    error_from_landmarks,
    error_function,
    landmark_outputs,
    landmark_vectors,
)
from vision_hover.geometry.frames import F_THESIS_FROM_WORLD, world_to_thesis_rotation
from vision_hover.geometry.rotations import skew, vee
from vision_hover.messages import MocapSample

X = np.array([[5, 0, 0, -5, 0, 0], [0, 2, 0, 0, -2, 0], [0, 0, 3, 0, 0, -3]], dtype=float)  # Section 2.7
E3 = np.array([0.0, 0.0, 1.0])
RNG = np.random.default_rng(7)


def _target(seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    R_star = Rotation.random(random_state=rng).as_matrix()
    p_star = rng.normal(0, 1, 3)
    return R_star, p_star, R_star.T @ (X - p_star[:, None])


def _law(Q_star: np.ndarray, R_star: np.ndarray, guard: bool = False) -> SE3LandmarkLaw:
    return SE3LandmarkLaw(Q_star, R_star.T @ E3, 2.0, 9.81, 5.0, 25.0, 0.5, 0.5, guard_noisy_outputs=guard)


def _random_config(rng: np.random.Generator, scale: float = 3.0) -> tuple[np.ndarray, np.ndarray]:
    return Rotation.random(random_state=rng).as_matrix(), rng.normal(0, scale, 3)


def test_proposition_3_vectors() -> None:
    R_star, p_star, Q_star = _target()
    a, b = landmark_vectors(Q_star, R_star.T @ E3)
    assert a.sum() == pytest.approx(1.0) and np.allclose(Q_star @ a, 0.0, atol=1e-12)
    assert b.sum() == pytest.approx(1.0) and np.allclose(Q_star @ b, R_star.T @ E3, atol=1e-12)
    # in inertial terms: X a = p*, X b = p* + e3
    assert np.allclose(X @ a, p_star) and np.allclose(X @ b, p_star + E3)


def test_coplanar_landmarks_are_refused() -> None:
    flat = np.array([[1, 0, -1, 0], [0, 1, 0, -1], [0, 0, 0, 0]], dtype=float)
    with pytest.raises(ValueError, match="coplanar"):
        landmark_vectors(flat, E3)


def test_landmark_outputs_equal_the_configuration_error() -> None:
    R_star, _, Q_star = _target(1)
    a, b = landmark_vectors(Q_star, R_star.T @ E3)
    M = Q_star @ Q_star.T
    for _ in range(20):
        R, p = _random_config(RNG)
        R_star_, p_star_ = R_star, X @ a  # p* from Proposition 3
        Q = R.T @ (X - p[:, None])
        R_e, p_e = R.T @ R_star_, R.T @ (p - p_star_)
        assert np.allclose(Q, R_e @ Q_star - np.outer(p_e, np.ones(6)))
        pe, s_rot, down = landmark_outputs(Q, Q_star, a, b)
        assert np.allclose(pe, p_e)  # (2.16)
        assert np.allclose(s_rot, vee(R_e @ M - M @ R_e.T))  # (2.17)
        assert np.allclose(down, R_e @ R_star.T @ E3) and np.allclose(down, R.T @ E3)  # (2.18)
        assert error_from_landmarks(Q, Q_star, a) == pytest.approx(error_function(R_e, p_e, M, 6))


def test_differential_2_7_matches_finite_differences() -> None:
    """d/dt e(q_e) = <de, (omega, v)> along the error kinematics R_e' = -S(w) R_e, p_e' = v - S(w) p_e."""
    _, _, Q_star = _target(2)
    M = Q_star @ Q_star.T
    h = 1e-6
    for _ in range(10):
        R_e, p_e = _random_config(RNG, 2.0)
        w, v = RNG.normal(size=3), RNG.normal(size=3)
        R_e2 = Rotation.from_rotvec(-w * h).as_matrix() @ R_e
        p_e2 = p_e + h * (v - skew(w) @ p_e)
        fd = (error_function(R_e2, p_e2, M, 6) - error_function(R_e, p_e, M, 6)) / h
        d_tau, d_f = differential(R_e, p_e, M, 6)
        assert fd == pytest.approx(d_tau @ w + d_f @ v, rel=1e-4, abs=1e-5)


def test_proposition_4_bounds_and_their_tightness() -> None:
    _, _, Q_star = _target(3)
    M = Q_star @ Q_star.T
    lam = np.sort(np.linalg.eigvalsh(M))[::-1]
    taus, forces = [], []
    for _ in range(3000):
        R_e, _ = _random_config(RNG)
        p_e = RNG.normal(size=3) * 10.0 ** RNG.uniform(-2, 4)
        d_tau, d_f = differential(R_e, p_e, M, 6)
        taus.append(np.linalg.norm(d_tau))
        forces.append(np.linalg.norm(d_f))
    assert max(taus) <= lam[0] + lam[1] + 1e-9
    assert max(forces) < 6 / 2  # the exact supremum n/2 (Proposition 4 prints n)
    assert max(forces) > 0.99 * 6 / 2 and max(taus) > 0.9 * (lam[0] + lam[1])  # both bounds are tight


def test_target_at_rest_is_pure_gravity_compensation() -> None:
    R_star, _p_star, Q_star = _target(4)
    law = _law(Q_star, R_star)
    u_tau, u_f = law.control(Q_star, np.zeros(3), np.zeros(3))
    assert np.allclose(u_tau, 0.0, atol=1e-12)
    assert np.allclose(u_f, -2.0 * 9.81 * R_star.T @ E3)  # cancels the weight m g R^T e3 (z down)


def test_law_is_minus_the_scaled_gradient_plus_damping() -> None:
    R_star, p_star, Q_star = _target(5)
    law = _law(Q_star, R_star)
    M = law.M_star
    R, p = _random_config(RNG)
    R_e, p_e = R.T @ R_star, R.T @ (p - p_star)
    Q = R.T @ (X - p[:, None])
    u_tau, u_f = law.control(Q, np.zeros(3), np.zeros(3))
    d_tau, d_f = differential(R_e, p_e, M, 6)
    assert np.allclose(u_tau, -law.k_tau * law.delta_tau / law.m_tau * d_tau)
    assert np.allclose(u_f, -law.k_f * law.delta_f / law.m_f * d_f - 2.0 * 9.81 * R.T @ E3)


@pytest.mark.parametrize("speed", [0.0, 1.0, 100.0, 1e6])
def test_proposition_6_bounds_hold_without_the_guard(speed: float) -> None:
    R_star, _, Q_star = _target(6)
    law = _law(Q_star, R_star, guard=False)
    for _ in range(300):
        R, p = _random_config(RNG, 50.0)
        Q = R.T @ (X - p[:, None])
        u_tau, u_f = law.control(Q, RNG.normal(size=3) * speed, RNG.normal(size=3) * speed)
        assert np.linalg.norm(u_tau) < law.M_tau and np.linalg.norm(u_f) < law.M_f


def test_noise_guard_keeps_the_bounds_and_is_idle_for_exact_landmarks() -> None:
    R_star, _, Q_star = _target(7)
    law = _law(Q_star, R_star, guard=True)
    raw = _law(Q_star, R_star, guard=False)
    unguarded_over = 0
    for _ in range(500):
        R, p = _random_config(RNG, 5.0)
        w, v = RNG.normal(size=3) * 5, RNG.normal(size=3) * 5
        Q = R.T @ (X - p[:, None])
        assert not law.control_with_guard(Q, w, v)[2]
        assert np.allclose(law.control(Q, w, v), raw.control(Q, w, v))
        Qn = Q + RNG.normal(0, 1.0, Q.shape)
        u_tau, u_f = law.control(Qn, w, v)
        assert np.linalg.norm(u_tau) < law.M_tau and np.linalg.norm(u_f) < law.M_f
        unguarded_over += int(np.linalg.norm(raw.control(Qn, w, v)[1]) >= raw.M_f)
    assert unguarded_over > 0  # noisy landmarks do break the printed law's bound: the guard is needed


def test_remark_10_critical_points() -> None:
    _, _, Q_star = _target(8)
    M = Q_star @ Q_star.T
    Rc = critical_attitudes(M)
    for R in Rc:
        assert np.allclose(R @ R.T, np.eye(3)) and np.linalg.det(R) == pytest.approx(1.0)
        d_tau, d_f = differential(R, np.zeros(3), M, 6)
        assert np.allclose(d_tau, 0.0, atol=1e-9) and np.allclose(d_f, 0.0)
    values = sorted(error_function(R, np.zeros(3), M, 6) for R in Rc)
    assert values[0] == pytest.approx(0.0, abs=1e-9) and len(set(np.round(values, 6))) == 4


def test_the_agent_is_a_truth_fed_controller_that_converts_at_its_boundary() -> None:
    """At the target pose (given in the simulator world) and at rest, the noise-free agent sees
    Q = Q*, so its command is (2.15) at zero error: no torque, the hover force R*^T m g e3 (thesis
    frames), sent as F u_f in simulator frames."""
    R_star_T, p_star_T, Q_star = _target(3)
    law = _law(Q_star, R_star_T)
    agent = SE3LandmarkAgent(law, X, 200.0, 0.0, np.random.default_rng(0))
    assert isinstance(agent, TruthFedController) and agent.rate_hz == 200.0
    F = F_THESIS_FROM_WORLD
    R_WB = F @ R_star_T @ F  # world_to_thesis_rotation is an involution
    assert np.allclose(world_to_thesis_rotation(R_WB), R_star_T, atol=1e-15)
    sample = MocapSample(0.0, F @ p_star_T, R_WB, np.zeros(3), np.zeros(3))
    assert np.allclose(agent.measure_landmarks(sample), Q_star, atol=1e-12)
    cmd = agent.update(sample)
    assert np.allclose(cmd.n_B, 0.0, atol=1e-9)
    assert np.allclose(cmd.f_B, F @ (-law.mass * law.gravity * R_star_T.T @ E3), atol=1e-9)
    assert agent.log_signals()["guard_active"] == 0.0



def test_the_compiled_agent_equals_the_numpy_law_on_random_states() -> None:
    """The agent's compiled function (:func:`build_agent_law`, evaluated over all states at once) against the
    numpy sensor and law (Q = R^T (X - p 1^T) + noise, :meth:`SE3LandmarkLaw.control_with_guard`) on 10^4
    random samples -- near and far from the target, slow and fast, exact and noisy landmarks (sigma 0.3 m
    and 1 m: the guard acts on some) -- each output to 1e-9 of its range, the guard flag exactly."""
    R_star_T, _, Q_star = _target(9)
    law = SE3LandmarkLaw(Q_star, R_star_T.T @ E3, 2.0, 9.81, 5.0, 25.0, 0.5, 0.5)
    agent = SE3LandmarkAgent(law, X, 240.0, 0.3, np.random.default_rng(3))
    n_states, rng, F = 10_000, np.random.default_rng(4), F_THESIS_FROM_WORLD
    batch = BatchCall(agent._call.fn, n_states)
    batch.x[:] = agent._call.x  # the parameters
    views = agent_input_layout(6).slices()
    ref: dict[str, list] = {k: [] for k in AGENT_OUT.index}
    i = np.arange(n_states)
    pvw = rng.normal(0, 1, (n_states, 3, 3)) * np.array([0.01, 1.0, 10.0])[i % 3, None, None]
    rotations = Rotation.from_rotvec(rng.normal(0, 1, (n_states, 3)) * np.array([0.1, 3.0])[i % 2, None]).as_matrix()
    noises = rng.normal(0, 1, (n_states, 3, 6)) * np.array([0.0, 0.3, 1.0])[i % 3, None, None]
    for key, values in (("p_W", pvw[:, 0]), ("R_WB", rotations), ("v_W", pvw[:, 1]), ("omega_B", pvw[:, 2]),
                        ("noise", noises)):
        batch.x[:, views[key]] = values.reshape(n_states, -1)
    for (p, v, w), R, noise in zip(pvw, rotations, noises, strict=True):
        Q = world_to_thesis_rotation(R).T @ (X - (F @ p)[:, None]) + noise
        u_tau, u_f, guarded = law.control_with_guard(Q, F @ w, F @ (R.T @ v))
        for key, value in (("f_B", F @ u_f), ("n_B", F @ u_tau), ("u_tau", u_tau), ("u_f", u_f),
                           ("u_tau_norm", np.linalg.norm(u_tau)), ("u_f_norm", np.linalg.norm(u_f)),
                           ("p_e_landmarks", -Q @ law.a),  # (2.16)
                           ("guard_active", float(guarded))):
            ref[key].append(value)
    out = batch()
    got = {k: out[:, s] for k, s in AGENT_OUT.slices().items()}
    assert np.array_equal(got["guard_active"][:, 0], ref["guard_active"])
    assert 0 < sum(ref["guard_active"]) < n_states / 3  # the noisy states exercise the guard, the exact ones not
    assert np.all(got["u_tau_norm"] < law.M_tau) and np.all(got["u_f_norm"] < law.M_f)  # Proposition 6 (+ guard)
    for key, values in ref.items():
        r = np.asarray(values, dtype=float).reshape(n_states, -1)
        assert np.max(np.abs(got[key] - r)) <= 1e-9 * np.max(np.abs(r)), key


def test_the_agent_update_is_its_compiled_function_with_the_sensor_noise_drawn_as_before() -> None:
    """agent.update = the numpy sensor (same draws from the agent's generator) and law, to rounding."""
    R_star_T, _, Q_star = _target(10)
    law = SE3LandmarkLaw(Q_star, R_star_T.T @ E3, 2.0, 9.81, 5.0, 25.0, 0.5, 0.5)
    agent = SE3LandmarkAgent(law, X, 240.0, 0.3, np.random.default_rng(3))
    rng, F = np.random.default_rng(5), F_THESIS_FROM_WORLD
    for _ in range(200):
        R = Rotation.from_rotvec(rng.normal(0, 1.0, 3)).as_matrix()
        sample = MocapSample(0.0, rng.normal(0, 2, 3), R, rng.normal(0, 2, 3), rng.normal(0, 2, 3))
        state = agent.rng.bit_generator.state
        cmd = agent.update(sample)
        agent.rng.bit_generator.state = state
        u_tau, u_f, guarded = law.control_with_guard(agent.measure_landmarks(sample), F @ sample.omega_B,
                                                     F @ (R.T @ sample.v_W))
        assert np.allclose(cmd.f_B, F @ u_f, rtol=1e-12, atol=1e-12)
        assert np.allclose(cmd.n_B, F @ u_tau, rtol=1e-12, atol=1e-12)
        assert agent.log_signals()["guard_active"] == float(guarded)
