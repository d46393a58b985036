"""Chapter 3 trackers on the numpy model: Theorems 15/16's claims, P1, Assumption 14, frames.

Each closed loop is driven here directly (controller object + NumpyRigidBody), short runs."""

from __future__ import annotations

import numpy as np
import pytest

from vision_hover.control.projection import SmoothProjection
from vision_hover.control.references import Lemniscate, inclined_lemniscate
from vision_hover.control.sigmoid import AlgebraicSigmoid
from vision_hover.control.tracking import RateTracker, TorqueTracker, TrackingGains, TrackingModel
from vision_hover.geometry.rotations import Rx, Rz, skew
from vision_hover.messages import MocapSample, RigidBodyState
from vision_hover.world.rigid_body import NumpyRigidBody, RigidBodyParams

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


# The Chapter 3 scenarios have no noise: a seed changes nothing. The closed-loop figures below are checked
# instead from five initial states (docs/testing.md): the landed start of Section 3.6 moved by 1e-9 m and by
# 1 mm to 20 cm, with a tilt of the same order in radians.
PERTURBATIONS = [1e-9, 1e-3, 1e-2, 0.05, 0.2]


def start_state(eps: float) -> RigidBodyState:
    """At rest near the origin: position moved by eps [m] along a fixed direction, tilted by eps [rad]."""
    direction = np.array([0.6, -0.48, 0.64])
    return RigidBodyState.at_rest(eps * direction, Rx(eps) @ Rz(-0.5 * eps))


def fly(ctl, duration: float, physics_hz: float = 200.0, eps: float = 0.0) -> dict[str, np.ndarray]:
    """Closed loop on the z-up numpy model from rest near the origin (:func:`start_state`), disturbance m F b in W."""
    body = NumpyRigidBody(RigidBodyParams(M, J), start_state(eps))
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
        assert cmd is not None  # step 0 updates first
        body.step(dt, cmd.f_B, cmd.n_B, M * MIRROR @ B_TRUE_T, cmd.omega_cmd_B)
    return {k: np.array(v) for k, v in out.items()}


@pytest.fixture(scope="module", params=PERTURBATIONS)
def rate_run(request: pytest.FixtureRequest) -> dict[str, np.ndarray]:
    return fly(rate_tracker(), 12.0, eps=request.param)


@pytest.mark.closed_loop
def test_rate_law_converges_and_estimates_b(rate_run: dict[str, np.ndarray]) -> None:
    """Theorem 15: z1 -> 0 and b1_hat -> b from the landed start of Section 3.6."""
    err = np.linalg.norm(rate_run["z1"], axis=1)
    assert err[0] > 1.0
    assert err[rate_run["t"] > 8.0].max() < 0.01
    assert np.linalg.norm(rate_run["b1"][-1] - B_TRUE_T) < 0.05


@pytest.mark.closed_loop
def test_rate_law_keeps_p1_and_positive_thrust(rate_run: dict[str, np.ndarray]) -> None:
    assert np.linalg.norm(rate_run["b1"], axis=1).max() <= PROJ.B + PROJ.eps
    assert rate_run["T"].min() > 0.0


@pytest.mark.closed_loop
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


@pytest.mark.closed_loop
@pytest.mark.parametrize("eps", PERTURBATIONS)
def test_torque_law_converges_estimates_b_and_decreases_V(eps: float) -> None:
    """Theorem 16 without motor lag, at 200 Hz: z1 -> 0, b1_hat -> b (and b2_hat -> b), P1 and T > 0
    along the run, and V = phi(z1)^T 1 + |z2|^2/2 + |z3|^2/2 + |z4|^2/2 + |b~1|^2/2 + |b~2|^2/2
    (k_b1 = k_b2 = 1; sigma of Section 3.6.1: M = r = 1, written out here) non-increasing.
    (At 100 Hz the z4 layer does not settle: the law needs the faster update.)"""
    ctl = torque_tracker(rate_hz=200.0)
    run = fly(ctl, 12.0, physics_hz=400.0, eps=eps)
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


@pytest.mark.closed_loop
@pytest.mark.parametrize("eps", PERTURBATIONS)
def test_thrust_floor_is_reported_not_raised(eps: float) -> None:
    """A vertical lemniscate flown at 6 m/s needs downward accelerations beyond g (Assumption 14 fails):
    the tracker keeps running on the floor T_min and counts the steps."""
    fast = Lemniscate(1.5, Rx(np.pi / 2), np.array([0.0, 0.0, -1.0]), 6.0)
    ctl = rate_tracker(fast)
    run = fly(ctl, 3.0, eps=eps)
    assert ctl.status.thrust_floor_hits > 0
    assert ctl.status.first_floor_hit_t is not None
    assert np.all(np.isfinite(run["z1"]))


# --------------------------------------------------------------------------- the compiled law itself
def _central(f, args: list, dirs: list, h: float) -> np.ndarray:
    """Fourth-order central difference of f along dirs (one direction per argument)."""

    def at(c: float) -> np.ndarray:
        return np.asarray(f(*[a + c * h * d for a, d in zip(args, dirs, strict=True)]), dtype=float)

    return (-at(2.0) + 8.0 * at(1.0) - 8.0 * at(-1.0) + at(-2.0)) / (12.0 * h)


@pytest.mark.parametrize("in_layer", [False, True])
def test_chapter3_derivatives_match_central_differences(in_layer: bool) -> None:
    """CasADi's h_hat (3.21) -- Gamma differentiated along the model with b2_hat, T', R S(w), b1_hat' and the
    reference jet -- and dGamma/dz2 (the b2_hat drive) agree with central differences of Gamma evaluated on
    plain numbers by the same :class:`Chapter3Law` (b1_hat inside the ball or in the projection's layer)."""
    import casadi as ca

    from vision_hover.control import symbolic as sym
    from vision_hover.control import tracking as tr

    law = tr.Chapter3Law(TrackingGains(), TrackingModel(M, G, J), PROJ)
    s = tr._Symbols.make()
    args = [s.z1, s.z2, s.T, s.R, s.b1, s.jet[2], s.jet[3]]
    t = law.terms(*args)
    x1dot = s.z2 - law.g.sigma(s.z1)
    dirs = [x1dot, t["uhat"] - s.b1 + s.b2 + law.g.sigma.d1(s.z1) * x1dot, s.Tdot, s.R @ sym.skew(s.w), t["b1dot"],
            s.jet[3], s.jet[4]]
    f = ca.Function("f", s.listed(), [sym.jvp(t["Gamma"], args, dirs), sym.jac(t["Gamma"], s.z2), *dirs])
    rng = np.random.default_rng(4)

    def gamma_of(z1, z2, T, R, b1, a_d, j_d):
        return law.terms(z1, z2, T, R, b1, a_d, j_d)["Gamma"]

    for _ in range(20):
        b1 = rng.normal(size=3)
        b1 *= (rng.uniform(1.02, 1.15) if in_layer else rng.uniform(0.0, 0.9)) / np.linalg.norm(b1)
        # z1, z2, T, T', R, w, b1_hat, b2_hat and the reference jet p_d^(k), k = 0..4
        num = [rng.normal(size=3) * 0.5, rng.normal(size=3) * 0.5, rng.uniform(0.5, 1.2), rng.normal(),
               _rotation(rng), rng.normal(size=3), b1, rng.normal(size=3) * 0.2,
               *[rng.normal(size=3) for _ in range(5)]]
        out = [np.asarray(v) for v in f(*num)]
        h_hat, dG_dz2, d = np.ravel(out[0]), out[1], [np.squeeze(v) for v in out[2:]]
        base = [num[0], num[1], num[2], num[4], num[6], num[10], num[11]]
        fd = _central(gamma_of, base, [d[0], d[1], float(d[2]), d[3], d[4], d[5], d[6]], 1e-4)
        np.testing.assert_allclose(h_hat, fd, rtol=1e-6, atol=1e-6 * np.abs(fd).max())
        for k in range(3):
            e = np.eye(3)[k]
            col = _central(lambda z2, base=base: gamma_of(base[0], z2, *base[2:]), [base[1]], [e], 1e-4)
            np.testing.assert_allclose(np.ravel(dG_dz2[:, k]), col, rtol=1e-6, atol=1e-7)


def _rotation(rng: np.random.Generator) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    return Rotation.from_rotvec(rng.normal(size=3)).as_matrix()


def test_projection_step_kernel_is_the_operator() -> None:
    """The compiled sub-steps of :meth:`SmoothProjection.step` are b <- b + h k Proj(xi, b) with the operator
    (3.17) as :meth:`SmoothProjection.__call__` defines it, inside the ball and in the boundary layer."""
    from vision_hover.control.projection import _euler_steps

    rng = np.random.default_rng(5)
    for _ in range(200):
        b = rng.normal(size=3)
        b *= rng.uniform(0.5, PROJ.bound) / np.linalg.norm(b)
        xi = rng.normal(size=3) * 5
        expected = b + 1e-3 * PROJ(xi, b)
        got = _euler_steps(b.copy(), xi, 1e-3, 1, PROJ.B, PROJ.eps, PROJ.delta, PROJ.n)
        np.testing.assert_allclose(got, expected, rtol=1e-14, atol=1e-15)


def test_compiled_backends_and_batch_agree() -> None:
    """The virtual machine, the generated C (where a compiler exists) and the batch map over many states
    evaluate the same function (to rounding)."""
    from vision_hover.control import compiled
    from vision_hover.control import tracking as tr

    fn = tr.build_law(PROJ, torque=True)
    rng = np.random.default_rng(6)
    X = rng.normal(size=(16, fn.nnz_in(0)))
    single = compiled.FlatCall(fn)
    rows = []
    for x in X:
        single.x[:] = x
        rows.append(single().copy())
    batch = compiled.BatchCall(fn, len(X))
    np.testing.assert_allclose(batch(X), np.array(rows), rtol=1e-13, atol=1e-13)
    if compiled.c_compiler() is not None:
        c = compiled.BatchCall(compiled.compile_c(fn), len(X))
        np.testing.assert_allclose(c(X), np.array(rows), rtol=1e-12, atol=1e-12)


def test_without_a_compiler_the_law_runs_in_the_virtual_machine(monkeypatch: pytest.MonkeyPatch) -> None:
    """No C compiler: ``auto`` quietly uses CasADi's virtual machine, ``c`` says so in a warning, and the
    controller flies the same; a backend name that does not exist is refused in one line."""
    from vision_hover.control import compiled
    from vision_hover.errors import ScenarioError

    monkeypatch.setattr(compiled, "c_compiler", lambda: None)
    monkeypatch.setattr(compiled, "_CACHE", {})
    sample = MocapSample(0.5, np.array([0.1, -0.2, 0.3]), np.eye(3), np.array([0.2, 0.0, -0.1]), np.zeros(3))
    monkeypatch.setenv("VISION_HOVER_CASADI", "auto")
    a = rate_tracker().update(sample)
    monkeypatch.setenv("VISION_HOVER_CASADI", "c")
    with pytest.warns(UserWarning, match="virtual machine"):
        b = rate_tracker().update(sample)
    np.testing.assert_array_equal(a.omega_cmd_B, b.omega_cmd_B)
    monkeypatch.setenv("VISION_HOVER_CASADI", "llvm")
    with pytest.raises(ScenarioError, match="allowed: auto, c, vm"):
        rate_tracker()
