"""Bounded double-integrator laws: Appendix A.1 and Proposition 13 / (3.8).

Each Lyapunov derivative is checked against a finite-difference derivative of V along the
vector field (x2, u) -- not against the closed form under test -- and along integrated trajectories.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from vision_hover.control.double_integrator import NestedDI, QuadraticTail, SaturatedPD
from vision_hover.control.sigmoid import AlgebraicSigmoid

RNG = np.random.default_rng(11)


def _states(n: int = 2000, scale: float = 20.0) -> tuple[np.ndarray, np.ndarray]:
    mag = 10.0 ** RNG.uniform(-2, np.log10(scale), (2, n))
    x = RNG.choice([-1.0, 1.0], (2, n)) * mag
    return x[0], x[1]


def _vdot_numeric(law, x1: np.ndarray, x2: np.ndarray, h: float = 1e-6) -> np.ndarray:
    u = law.u(x1, x2)
    return (law.V(x1 + h * x2, x2 + h * u) - law.V(x1 - h * x2, x2 - h * u)) / (2 * h)


def _simulate(law, x0, T: float = 60.0):
    sol = solve_ivp(lambda t, x: [x[1], float(law.u(x[0], x[1]))], (0, T), x0, rtol=1e-9, atol=1e-11, max_step=0.05)
    return sol.t, sol.y


# ------------------------------------------------------------------ Appendix A.1


@pytest.fixture
def pd() -> SaturatedPD:
    return SaturatedPD(k1=1.0, k2=2.0, sigma=AlgebraicSigmoid(2.0, 1.0))


def test_a1_input_bound(pd: SaturatedPD) -> None:
    x1, x2 = _states(scale=1e4)
    assert np.max(np.abs(pd.u(x1, x2))) < pd.bound == 2.0


def test_a1_lyapunov_function_positive_and_P_positive_definite(pd: SaturatedPD) -> None:
    assert np.all(np.linalg.eigvalsh(pd.P()) > 0)
    x1, x2 = _states()
    assert np.all(pd.V(x1, x2) > 0) and pd.V(np.array(0.0), np.array(0.0)) == 0.0


def test_a1_vdot_is_negative_and_matches_the_vector_field(pd: SaturatedPD) -> None:
    x1, x2 = _states(scale=10.0)
    vdot = pd.V_dot(x1, x2)
    assert np.all(vdot < 0)
    assert np.allclose(_vdot_numeric(pd, x1, x2), vdot, rtol=1e-5, atol=1e-8)
    for a, b in zip(x1[:50], x2[:50], strict=True):  # the printed Q-form
        y = np.array([pd.sigma(pd.s(a, b)), b])
        assert y @ pd.Q(a, b) @ y == pytest.approx(float(pd.V_dot(a, b)), rel=1e-9, abs=1e-12)
        Qm = pd.Q(a, b)
        assert np.all(np.linalg.eigvalsh(Qm) < 0)


def test_a1_trajectories_converge_with_decreasing_V(pd: SaturatedPD) -> None:
    for x0 in ([30.0, 0.0], [-5.0, 8.0], [0.1, -0.1]):
        _t, x = _simulate(pd, x0)
        V = pd.V(x[0], x[1])
        assert np.all(np.diff(V) <= 1e-12 * V[0]) and V[-1] < 1e-6 * V[0]
        assert np.max(np.abs(pd.u(x[0], x[1]))) < 2.0


def test_a1_printed_conditions_are_wrong() -> None:
    # the printed sign u = +sigma(k1 x1 + k2 x2) diverges ...
    law = SaturatedPD(1.0, 2.0)
    sol = solve_ivp(lambda t, x: [x[1], float(-law.u(x[0], x[1]))], (0, 10), [0.1, 0.0], rtol=1e-8)
    assert abs(sol.y[0, -1]) > 10.0
    # ... and the printed a > k2^2/k1 makes P indefinite
    a, k1, k2 = 5.0, 1.0, 2.0
    P = np.array([[a, -a * k1 / k2], [-a * k1 / k2, k1]])
    assert np.min(np.linalg.eigvalsh(P)) < 0
    with pytest.raises(ValueError, match="k2"):
        SaturatedPD(k1, k2, a=a)


# ------------------------------------------------------------------ Proposition 13


@pytest.fixture
def nested() -> NestedDI:
    return NestedDI(sigma=AlgebraicSigmoid(1.5, 3.0), rho=AlgebraicSigmoid(1.0, 2.0))  # Section 3.6 sigma


def test_omega_conditions() -> None:
    om = QuadraticTail(3.0, 0.5)
    s = np.linspace(-40, 40, 80001)
    assert np.allclose(om(s[np.abs(s) <= 3.0]), s[np.abs(s) <= 3.0])
    assert np.allclose(om(-s), -om(s)) and np.all(om.d1(s) >= 1.0)
    assert np.allclose(np.gradient(om(s), s)[1:-1], om.d1(s)[1:-1], atol=1e-3)
    assert om(np.array(1e4)) / 1e8 == pytest.approx(0.5, rel=1e-3)  # asymptotically quadratic


def test_prop13_input_bounds(nested: NestedDI) -> None:
    x1, x2 = _states(20000, scale=1e5)
    u = np.abs(nested.u(x1, x2))
    assert np.all(u <= nested.bound(x2) + 1e-12)
    assert np.max(u) <= nested.global_bound() < np.inf


def test_prop13_vdot_matches_the_vector_field_and_is_negative(nested: NestedDI) -> None:
    x1, x2 = _states(scale=30.0)
    vdot = nested.V_dot(x1, x2)
    assert np.all(vdot < 0)
    assert np.allclose(_vdot_numeric(nested, x1, x2), vdot, rtol=1e-4, atol=1e-7)


def test_prop13_quotient_is_regular_on_the_line_x2_eq_minus_sigma(nested: NestedDI) -> None:
    x1 = np.linspace(-5, 5, 11)
    x2 = -nested.sigma(x1)
    u_on = nested.u(x1, x2)
    u_near = nested.u(x1, x2 + 1e-7)
    assert np.all(np.isfinite(u_on)) and np.allclose(u_on, u_near, atol=1e-5)


def test_prop13_printed_sign_breaks_the_lyapunov_decrease(nested: NestedDI) -> None:
    class Printed(NestedDI):
        def u(self, x1, x2):
            return super().u(x1, x2) + 2 * self.sigma.d1(x1) * np.asarray(x2) / self.omega.d1(x2)

    printed = Printed(nested.sigma, nested.rho)
    x1, x2 = _states(scale=10.0)
    assert np.max(_vdot_numeric(printed, x1, x2)) > 0.1


def test_prop13_trajectories_converge_with_decreasing_V(nested: NestedDI) -> None:
    for x0, T in (([20.0, -3.0], 80.0), ([-2.0, 5.0], 80.0), ([0.5, 0.5], 80.0), ([-2.0, 15.0], 20.0)):
        _t, x = _simulate(nested, x0, T)
        V = nested.V(x[0], x[1])
        assert np.all(np.diff(V) <= 1e-10 * V[0])
        if abs(x0[1]) < 10:  # from large speeds the Omega tail makes u small and convergence slow
            assert V[-1] < 1e-6 * V[0]
        assert np.all(np.abs(nested.u(x[0], x[1])) <= nested.bound(x[1]) + 1e-12)


def test_vectorised_use_three_axes(nested: NestedDI) -> None:
    x1, x2 = np.array([1.0, -2.0, 3.0]), np.array([0.5, 0.0, -1.0])
    u = nested.u(x1, x2)
    assert u.shape == (3,) and np.allclose(u, [float(nested.u(a, b)) for a, b in zip(x1, x2, strict=True)])



@pytest.mark.parametrize("law", [SaturatedPD(1.0, 2.0, AlgebraicSigmoid(2.0, 1.0)),
                                 NestedDI(AlgebraicSigmoid(1.5, 3.0), AlgebraicSigmoid(1.0, 2.0), QuadraticTail(3.0))])
def test_the_compiled_agent_equals_the_numpy_law_on_random_states(law: SaturatedPD | NestedDI) -> None:
    """The agent's compiled function (over all states at once) against the law's numpy methods and the agent's
    numpy update on 10^4 random samples, from 1e-13 to 10^3 away from the target (Omega's quadratic tail, the
    quotient's limit at z = 0), each output to 1e-9 of its range; and agent.update = agent.update_numpy."""
    from scipy.spatial.transform import Rotation

    from vision_hover.control.compiled import BatchCall
    from vision_hover.control.double_integrator import AGENT_OUT, DoubleIntegratorAgent, input_bound
    from vision_hover.geometry.rotations import vee
    from vision_hover.messages import MocapSample
    from vision_hover.scenarios.double_integrator import DIControllerConfig

    c = DIControllerConfig(target_p_W=(0.5, -1.0, 2.0), attitude_kp=1.5, attitude_kd=0.7)
    mass, g, n = 1.3, 9.81, 10_000
    agent = DoubleIntegratorAgent(law, c, mass, g)
    assert agent._call is not None  # compiled
    rng = np.random.default_rng(5)
    target = np.array(c.target_p_W)
    scale = np.array([1e-13, 0.01, 1.0, 10.0, 1e3])[np.arange(n) % 5, None]
    x1 = rng.normal(0, 1, (n, 3)) * scale
    x2 = np.where((np.arange(n) % 7 == 0)[:, None], -law.sigma(x1), rng.normal(0, 1, (n, 3)) * scale)
    R = Rotation.from_rotvec(rng.normal(0, 1.0, (n, 3))).as_matrix()
    w = rng.normal(0, 2.0, (n, 3))
    batch = BatchCall(agent._call.fn, n)
    batch.x[:] = agent._call.x
    batch.x[:, 0:3], batch.x[:, 3:6], batch.x[:, 6:15], batch.x[:, 15:18] = target + x1, x2, R.reshape(n, 9), w
    out = batch()
    u = law.u(x1, x2)
    f_W = mass * (u + np.array([0.0, 0.0, g]))
    ref = {"f_B": np.einsum("nji,nj->ni", R, f_W), "u": u, "u_bound": input_bound(law, x2),
           "V": np.sum(law.V(x1, x2), axis=1)[:, None],
           "n_B": np.array([-c.attitude_kp * vee(Rk - Rk.T) / 2.0 for Rk in R]) - c.attitude_kd * w}
    for key, r in ref.items():
        d = out[:, AGENT_OUT.slices()[key]] - r
        assert np.max(np.abs(d)) <= 1e-9 * np.max(np.abs(r)), key
    for i in range(0, n, 50):  # the agent's own update fills the same inputs
        sample = MocapSample(0.0, target + x1[i], R[i], x2[i], w[i])
        a, b = agent.update(sample), agent.update_numpy(sample)
        assert np.allclose(a.f_B, b.f_B, rtol=1e-12, atol=1e-12) and np.allclose(a.n_B, b.n_B, rtol=1e-12, atol=1e-12)
