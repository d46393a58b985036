"""Chapter 4 path following on the numpy model: the claims of Lemmas 17-19 and Section 4.4.

Closed loops are driven here directly (controller object + NumpyRigidBody), short runs."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from vision_hover.control.path_following import PathGains, RatePathFollower, TorquePathFollower
from vision_hover.control.path_following_timing import Bump, TimingLaw
from vision_hover.control.references import StraightLine, horizontal_lemniscate
from vision_hover.geometry.rotations import Rx, Rz
from vision_hover.messages import MocapSample, RigidBodyState
from vision_hover.world.rigid_body import NumpyRigidBody, RigidBodyParams

M, J = 0.080, np.eye(3) / 100  # Section 4.4.1: J = I3 / 100
B_TRUE_T = np.array([0.3, -0.2, 0.1])  # Section 4.4.1, thesis frame, m/s^2
MIRROR = np.diag([1.0, -1.0, -1.0])
RATE_HZ = 250.0
# The Chapter 4 scenarios have no noise: a seed changes nothing. The closed-loop figures below are checked
# instead from five initial states each (docs/testing.md): the printed start moved by 1e-9 m and by 1 mm to
# 20 cm, tilted by the same order in radians.
PERTURBATIONS = [1e-9, 1e-3, 1e-2, 0.05, 0.2]


def perturbed(start: RigidBodyState, eps: float) -> RigidBodyState:
    """``start`` moved by eps [m] along a fixed direction and tilted by eps [rad]."""
    return RigidBodyState(start.p_W + eps * np.array([0.6, -0.48, 0.64]), start.v_W,
                          start.R_WB @ Rx(eps) @ Rz(-0.5 * eps), start.omega_B)


def fly(ctl, duration: float, start: RigidBodyState, b_T=B_TRUE_T, b_on_s: float = 0.0):
    """Closed loop at the controller's rate, physics twice as fast; disturbance m F b_T in W from b_on_s."""
    body = NumpyRigidBody(RigidBodyParams(M, J), start)
    physics_hz = 2 * ctl.rate_hz
    dt = 1.0 / physics_hz
    keys = ("t", "z1", "z2", "z0", "b1_hat", "b2_hat", "z4", "gamma_dot", "thrust", "T_d", "z3", "sigma_z0")
    out: dict[str, list] = {k: [] for k in keys}
    for i in range(round(duration * physics_hz)):
        s = body.state
        if i % 2 == 0:
            cmd = ctl.update(MocapSample(i * dt, s.p_W, s.R_WB, s.v_W, s.omega_B))
            sig = ctl.log_signals()
            out["t"].append(i * dt)
            for k in list(out)[1:]:
                out[k].append(sig.get(k, np.zeros(3)))
        f_W = M * MIRROR @ b_T if i * dt >= b_on_s else np.zeros(3)
        body.step(dt, cmd.f_B, cmd.n_B, f_W, cmd.omega_cmd_B)
    return {k: np.array(v) for k, v in out.items()}


def test_bump_function_properties() -> None:
    bump = Bump(0.5, 1.0)
    s = np.linspace(-2, 2, 801)
    psi = np.array([bump(x) for x in s])
    assert np.all(psi[np.abs(s) <= 0.5] == 1.0) and np.all(psi[np.abs(s) >= 1.0] == 0.0)
    inner = (s > 0.5) & (s < 1.0)
    assert np.all(np.diff(psi[inner]) <= 0) and np.all((psi[inner] >= 0) & (psi[inner] <= 1))
    assert 0.0 < bump(0.75) < 1.0
    # derivative: analytic vs central differences, and flat at both ends (C^inf joins)
    for a in (0.55, 0.7, 0.9):
        fd = (bump(a + 1e-6) - bump(a - 1e-6)) / 2e-6
        assert bump.dpsi_of_abs(a) == pytest.approx(fd, rel=1e-5)
    assert abs(bump.dpsi_of_abs(0.5 + 1e-3)) < 1e-6 and abs(bump.dpsi_of_abs(1.0 - 1e-3)) < 1e-6


@pytest.fixture(scope="module", params=PERTURBATIONS)
def upside_down_run(request: pytest.FixtureRequest) -> dict[str, np.ndarray]:
    """Section 4.4.3: at rest at p(0) = (10, -5, -3) m, r3(0) = (0, 0, -1), torque actuated."""
    ctl = TorquePathFollower(horizontal_lemniscate(1.0), PathGains(), TimingLaw(), M, J, RATE_HZ)
    start = RigidBodyState.at_rest(MIRROR @ np.array([10.0, -5.0, -3.0]), Rx(np.pi))
    return fly(ctl, 9.0, perturbed(start, request.param))


@pytest.mark.closed_loop
def test_upside_down_start_converges(upside_down_run: dict[str, np.ndarray]) -> None:
    err = np.linalg.norm(upside_down_run["z1"], axis=1)
    assert err[0] > 10.0
    assert err[upside_down_run["t"] >= 8.5].max() < 0.1


@pytest.mark.closed_loop
def test_upside_down_thrust_starts_negative_and_r3_inverts(upside_down_run: dict[str, np.ndarray]) -> None:
    """Figure 4.10: thrust initially negative, positive at the end; Figure 4.9: r3 inverts
    (z3_3 = r3_3 - r3d_3 starts below -1, r3 opposing r3d, and ends at 0)."""
    run = upside_down_run
    assert run["thrust"][0] < 0.0 < run["thrust"][-1]
    assert run["z3"][0][2] < -1.0
    assert abs(run["z3"][-1][2]) < 0.01 and np.linalg.norm(run["z3"][-1]) < 0.1  # upright, within 6 deg
    assert run["T_d"].min() > 0.0  # the timing law keeps F_d != 0: the law is defined all along


@pytest.fixture(scope="module", params=PERTURBATIONS)
def lemniscate_run(request: pytest.FixtureRequest) -> dict[str, Any]:
    """Rate law (Lemma 18) on the lemniscate of Section 4.4.1 from rest at the origin."""
    ctl = RatePathFollower(horizontal_lemniscate(1.0), PathGains(), TimingLaw(), M, J, RATE_HZ)
    return {**fly(ctl, 6.0, perturbed(RigidBodyState.at_rest(np.zeros(3)), request.param)), "eps": request.param}


@pytest.mark.closed_loop
def test_gamma_dot_converges_to_V(lemniscate_run: dict[str, Any]) -> None:
    """Lemma 19: gamma' -> V on the lemniscate; with the printed trigger (v2 alone) it does not (D5)."""
    late = lemniscate_run["t"] >= 5.0
    assert np.abs(lemniscate_run["gamma_dot"][late] - 1.0).max() < 1e-2
    assert np.linalg.norm(lemniscate_run["z1"][late], axis=1).max() < 0.03
    printed = RatePathFollower(horizontal_lemniscate(1.0), PathGains(), TimingLaw(trigger="v2"), M, J, RATE_HZ)
    run = fly(printed, 5.0, perturbed(RigidBodyState.at_rest(np.zeros(3)), lemniscate_run["eps"]))
    assert np.abs(run["gamma_dot"][run["t"] >= 4.5] - 1.0).max() > 0.5


def lemma_17_V(run: dict[str, np.ndarray], b: np.ndarray, ka: float = 20.0, kb1: float = 1.0, kb2: float = 0.05,
               torque: bool = True) -> np.ndarray:
    """Lemma 17's V (Lemma 18's without the z4 and b2 terms); sigma(s) = 2 s / sqrt(1 + s^2) written out."""
    z1, z2, z0 = run["z1"], run["z2"], run["z0"]
    sig = 2 * z1 / np.sqrt(1 + z1**2)
    v_di = (2 * (np.sqrt(1 + z1**2) - 1)).sum(axis=1) + 0.5 * ((z2 + sig) ** 2).sum(axis=1)
    n0 = np.linalg.norm(z0, axis=1)
    v_int = 2 * (np.sqrt(1 + n0**2) - 1) + (2 - np.sqrt(4 - b @ b)) - z0 @ b
    V = v_di + v_int + (run["z3"] ** 2).sum(axis=1) / (2 * ka) + 0.5 * ((b - run["b1_hat"]) ** 2).sum(axis=1) / kb1
    if torque:
        V += 0.5 * (run["z4"] ** 2).sum(axis=1) + 0.5 * ((b - run["b2_hat"]) ** 2).sum(axis=1) / kb2
    return V


@pytest.mark.closed_loop
def test_lemma_17_lyapunov_function_decreases(upside_down_run: dict[str, np.ndarray]) -> None:
    """Torque law (4.12) with both estimators: V decreases along the upside-down run (to the
    discretisation: increments below 1e-4 V(0))."""
    V = lemma_17_V(upside_down_run, B_TRUE_T)
    assert np.all(V > 0)
    assert np.diff(V).max() <= 1e-4 * V[0]
    assert V[-1] < 0.2 * V[0]


@pytest.mark.closed_loop
def test_lemma_18_lyapunov_function_decreases(lemniscate_run: dict[str, Any]) -> None:
    """V = V_DI + int_0^|z0| sigma + int_0^|b| sigma^-1 - b^T z0 + |z3|^2 / (2 k_a) + |b - b1_hat|^2 / (2 k_b1)
    (sigma(s) = 2 s / sqrt(1 + s^2), written out here) decreases along the closed loop: this checks the
    rate law (4.13) and the re-derived b1_hat law (D2) together."""
    V = lemma_17_V(lemniscate_run, B_TRUE_T, torque=False)
    assert np.all(V > 0)
    assert np.all(np.diff(V) < 0)
    assert V[-1] < 0.05 * V[0]


@pytest.mark.closed_loop
@pytest.mark.parametrize("eps", [1e-9, 1e-6, 1e-5, 1e-4, 1e-3])  # starts near the hover point: the gust dominates
def test_constant_disturbance_is_rejected(eps: float) -> None:
    """Section 4.4.2: hovering (V = 0 on a line), a constant lateral force switched on at 1 s.
    The error peaks, then decays towards zero while the integral term sigma(z0) converges to b.
    With the printed gains the attitude error absorbs most of the gust at first (the tilt
    (T_d/m) / k3 per unit of dV/dz2), so the integral is slow: 40 s, hover needs only 100 Hz."""
    line = StraightLine(np.array([0.0, 0.0, -1.0]), np.array([1.0, 0.0, 0.0]))
    ctl = RatePathFollower(line, PathGains(), TimingLaw(V=0.0), M, J, 100.0, gamma_dot0=0.0)
    b_gust = np.array([0.0, 1.2, 0.0])
    start = perturbed(RigidBodyState.at_rest(MIRROR @ np.array([0.0, 0.0, -1.0])), eps)
    run = fly(ctl, 40.0, start, b_T=b_gust, b_on_s=1.0)
    err = np.linalg.norm(run["z1"], axis=1)
    t = run["t"]
    assert err[t < 1.0].max() <= max(err[0], 1e-6) + 1e-9  # holds the point until the gust
    peak = err.max()
    assert peak > 0.01  # the gust does push the vehicle away
    late = err[t >= 20.0]
    assert np.all(np.diff(late) <= 1e-6)  # monotone decay
    assert late[-1] < 0.3 * peak
    dist = np.linalg.norm(run["sigma_z0"] - b_gust, axis=1)
    assert dist[-1] < 0.5 and np.all(np.diff(dist[t >= 20.0]) <= 1e-6)


def _central(f, args: list, dirs: list, h: float) -> np.ndarray:
    """Fourth-order central difference of f along dirs (one direction per argument)."""

    def at(c: float) -> np.ndarray:
        return np.asarray(f(*[a + c * h * d for a, d in zip(args, dirs, strict=True)]), dtype=float).ravel()

    return (-at(2.0) + 8.0 * at(1.0) - 8.0 * at(-1.0) + at(-2.0)) / (12.0 * h)


def test_chapter4_derivatives_match_central_differences() -> None:
    """The derivatives CasADi takes in the Chapter 4 laws agree with central differences: r3d'_hat and r1d'_hat
    along the model (Lemma 18, of r3d and r1d evaluated on plain numbers by the same :class:`Chapter4Law`),
    and, one level up, the torque law's G4 and yaw signals differentiated along the model (h_hat, w3d')
    and in z2 (dz4/dz2, dr3d/dz2), against differences of G evaluated by CasADi."""
    import casadi as ca

    from vision_hover.control import path_following as pf
    from vision_hover.control import symbolic as sym

    law = pf.Chapter4Law(PathGains(), TimingLaw(), M, 9.81)
    s = pf._Symbols.make()
    vals = law.virtual(s.z1, s.z2, s.z0, s.dgamma, s.gdot, s.jet)
    first = [s.z1, s.z2, s.z0, s.dgamma, s.gdot]
    rates = law.state_rates(vals, s.z2, s.gdot, s.R, s.b1)
    d_frame = sym.jvp(ca.vertcat(vals["r3d"], vals["r1d"]), first, rates)
    G = law.g4_and_yaw(s.z1, s.z2, s.z0, s.dgamma, s.gdot, s.R, s.b1, s.jet)
    b1dot = -(1.0 / 20.0) * (sym.jac(vals["r3d"], s.z2).T @ s.R[:, 2])
    dirs_G = [*law.state_rates(vals, s.z2, s.gdot, s.R, s.b2), s.R @ sym.skew(s.w), b1dot]
    second = [*first, s.R, s.b1]
    f = ca.Function("f", s.listed(), [d_frame, sym.jvp(G, second, dirs_G), sym.jac(G, s.z2), *rates, *dirs_G])
    f_G = ca.Function("G", s.listed(), [G])
    path = horizontal_lemniscate(1.0)
    rng = np.random.default_rng(7)
    from scipy.spatial.transform import Rotation

    for _ in range(10):
        jet = list(path.derivatives(rng.uniform(0, 8), 4))
        # z1, z2, z0, dgamma, gamma', R, w, b1_hat, b2_hat, jet
        num = [rng.normal(size=3) * 0.3, rng.normal(size=3) * 0.3, rng.normal(size=3) * 0.3, 0.0, rng.uniform(0.5, 1.5),
               Rotation.from_rotvec(rng.normal(size=3)).as_matrix(), rng.normal(size=3), rng.normal(size=3) * 0.2,
               rng.normal(size=3) * 0.2, *jet]
        out = [np.asarray(v, dtype=float) for v in f(*num)]
        d_frame_num, dG, JG = out[0].ravel(), out[1].ravel(), out[2]
        r = [np.squeeze(v) for v in out[3:8]]
        dG_dirs = [np.squeeze(v) for v in out[8:]]

        def frame(z1, z2, z0, dg, gdot, jet=jet):
            v = law.virtual(z1, z2, z0, dg, gdot, jet)
            return np.concatenate([v["r3d"], v["r1d"]])

        fd = _central(frame, num[:5], [r[0], r[1], r[2], float(r[3]), float(r[4])], 1e-4)
        np.testing.assert_allclose(d_frame_num, fd, rtol=1e-6, atol=1e-7 * np.abs(fd).max())

        def g_of(z1, z2, z0, dg, gdot, R, b1, num=num):  # G does not depend on w and b2_hat
            return f_G(z1, z2, z0, dg, gdot, R, num[6], b1, num[8], *num[9:])

        fd = _central(g_of, [*num[:6], num[7]], [dG_dirs[0], dG_dirs[1], dG_dirs[2], float(dG_dirs[3]),
                                                float(dG_dirs[4]), dG_dirs[5], dG_dirs[6]], 1e-4)
        np.testing.assert_allclose(dG, fd, rtol=1e-5, atol=1e-6 * np.abs(fd).max())
        for k in range(3):
            col = _central(lambda z2, num=num: g_of(num[0], z2, num[2], num[3], num[4], num[5], num[7]), [num[1]],
                           [np.eye(3)[k]], 1e-4)
            np.testing.assert_allclose(JG[:, k], col, rtol=1e-6, atol=1e-7 * np.abs(col).max())


@pytest.mark.closed_loop
@pytest.mark.parametrize("dx", [0.0, 1e-9])
def test_upside_down_errors_settle_by_the_thesis_time(dx: float) -> None:
    """Sec. 4.4.3: from upside down "all errors ... are negligible after the 15 seconds mark" (Fig. 4.9). Read
    as the 5 % settling time of z1..z4 (``errors_settled_s``): within 25 % of 15 s, every error below 5 % of
    its peak from then on and one of them above it at the sample before. Noise-free, so the 1e-9 perturbation
    of the start stands in for other seeds."""
    from vision_hover import api

    scenario = api.load_scenario("path-following-upside-down", [f"initial.p_W=[{10.0 + dx!r}, 5.0, 3.0]"])
    simulation = api.simulate(scenario)
    metrics = api.score(scenario, simulation)
    settled = metrics["errors_settled_s"]
    assert abs(settled - 15.0) <= 0.25 * 15.0
    crossed = []
    for name in ("ctrl.z1", "ctrl.z2", "ctrl.z3", "ctrl.z4"):
        t, z = simulation.log.get(name)
        n = np.linalg.norm(z, axis=1)
        assert np.all(n[t >= settled] < 0.05 * n.max())
        crossed.append(n[np.searchsorted(t, settled) - 1] >= 0.05 * n.max())
    assert any(crossed)
