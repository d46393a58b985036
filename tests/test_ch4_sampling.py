"""Chapter 4's torque law (4.12) from far, upside-down starts: the law against its continuous closed loop,
and what sampling it at the shipped 250 Hz does (docs/chapter4.md, "Sampling").

The starts: the ch4-global run that blew up (seed 3166742020, roll 156 deg, 8 m from the path), the same
moved by 1e-9, and five drawn 5-10 m away with the body z axis more than 110 deg from up. The continuous
closed loop (the law evaluated at every stage of an ODE solver, ideal measurements) is the setting of
Lemma 17; the sampled loop holds each command for one update (the truth-fed loop)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import cast

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.spatial.transform import Rotation

from vision_hover.control.path_following import PathGains, TorquePathFollower
from vision_hover.control.path_following_timing import TimingLaw
from vision_hover.control.references import horizontal_lemniscate
from vision_hover.episode import path_following as path_following_episode
from vision_hover.episode.path_following import PathFollowingEpisode, SampledLoopGuard
from vision_hover.geometry.rotations import rotation_from_rpy_deg
from vision_hover.messages import MocapSample, RigidBodyState
from vision_hover.runner import prepare_scenario
from vision_hover.scenarios import path_following
from vision_hover.testing.chapter4_loop import F, J, M, initial, law, vector_field
from vision_hover.world.rigid_body import NumpyRigidBody, RigidBodyParams

GAINS = PathGains()
SHIPPED_HZ = 250.0

# the ch4-global run 1 (docs/studies.md): p_W [m], rpy [deg], b [m/s^2, thesis frame]
REPRO = (np.array([-5.902614623549626, -2.785332076332175, -4.910187121874864]),
         np.array([156.13263952845648, 28.670633197895746, -105.51328518849657]),
         np.array([0.10069847771816019, 0.1501974717785368, 0.004192844369484618]))


def drawn_starts(n: int, seed: int = 4) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """``n`` starts at rest 5-10 m from the origin, attitude uniform on SO(3) among those with the body z axis
    more than 110 deg from up, |b| uniform below 1.5 m/s^2 (as ch4-global draws them, far and upside down)."""
    rng = np.random.default_rng(seed)
    out: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
    while len(out) < n:
        u = rng.normal(size=3)
        rot = Rotation.random(random_state=rng)
        bdir = rng.normal(size=3)
        if rot.as_matrix()[2, 2] > np.cos(np.radians(110.0)):
            continue
        yaw, pitch, roll = np.degrees(rot.as_euler("ZYX"))
        out.append((rng.uniform(5.0, 10.0) * u / np.linalg.norm(u), np.array([roll, pitch, yaw]),
                    rng.uniform(0.0, 1.5) * bdir / np.linalg.norm(bdir)))
    return out


STARTS = {"repro": REPRO, "repro+1e-9": (REPRO[0] + 1e-9 * np.array([0.6, -0.48, 0.64]), REPRO[1] + 1e-9, REPRO[2]),
          **{f"drawn{k}": s for k, s in enumerate(drawn_starts(5))}}


def controller(rate_hz: float = SHIPPED_HZ) -> TorquePathFollower:
    return TorquePathFollower(horizontal_lemniscate(1.0), GAINS, TimingLaw(), M, J, rate_hz)


def h_hat_and_G4(ctl: TorquePathFollower, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(h_hat, G4), first two components, from the law's outputs: h_hat recovered from the commanded torque
    (4.12) tau = k_a P(-h_hat + S(e3) R^T r3d - k4 z4) with tau = J^-1 (n - w x J w) (3.6), and
    G4 = z4 - P w / k_a (4.10); thesis frames."""
    o = law(ctl, X)
    w_T = F @ X[15:18]
    R_T = F @ X[6:15].reshape(3, 3) @ F
    tau = np.linalg.solve(J, F @ o["n_B"] - np.cross(w_T, J @ w_T))
    r3d_B = R_T.T @ (R_T[:, 2] - o["z3"])
    h = -tau[:2] / GAINS.ka + np.array([-r3d_B[1], r3d_B[0]]) - GAINS.k4 * o["z4"][:2]
    return h, o["z4"][:2] - w_T[:2] / GAINS.ka


def lemma_17_V(ctl: TorquePathFollower, X: np.ndarray, b: np.ndarray) -> float:
    """Lemma 17's V (with the 1/2 of D3); sigma(s) = 2 s / sqrt(1 + s^2) (M = 2, r = 1) written out."""
    o = law(ctl, X)
    z1, z2, z0, b1, b2 = o["z1"], o["z2"], X[18:21], X[22:25], X[25:28]
    sig = 2 * z1 / np.sqrt(1 + z1**2)
    V = (2 * (np.sqrt(1 + z1**2) - 1)).sum() + 0.5 * ((z2 + sig) ** 2).sum()
    n0 = np.linalg.norm(z0)
    V += 2 * (np.sqrt(1 + n0**2) - 1) + (2 - np.sqrt(4 - b @ b)) - z0 @ b
    V += (o["z3"] ** 2).sum() / (2 * GAINS.ka) + 0.5 * ((b - b1) ** 2).sum() / GAINS.kb1
    return float(V + 0.5 * (o["z4"] ** 2).sum() + 0.5 * ((b - b2) ** 2).sum() / GAINS.kb2)


CONTINUOUS_S = 1.5


@pytest.fixture(scope="module", params=list(STARTS))
def continuous(request: pytest.FixtureRequest) -> dict:
    """The continuous closed loop over CONTINUOUS_S from one start (LSODA: the loop is stiff far from the path)."""
    start = STARTS[request.param]
    ctl = controller()
    rhs = vector_field(ctl, start[2])
    t = np.linspace(0.0, CONTINUOUS_S, round(100 * CONTINUOUS_S) + 1)
    X0 = initial(ctl, start[0], rotation_from_rpy_deg(start[1]))
    sol = solve_ivp(rhs, (0.0, CONTINUOUS_S), X0, method="LSODA", rtol=1e-8, atol=1e-8,
                    max_step=1e-3, t_eval=t)
    assert sol.status == 0, sol.message
    return {"name": request.param, "start": start, "ctl": ctl, "rhs": rhs, "t": sol.t, "X": sol.y.T}


def test_h_hat_is_the_derivative_of_G4_along_the_model(continuous: dict) -> None:
    """(4.11): h_hat is d/dt G4 along the model with b2_hat for the disturbance. Against fourth-order central
    differences of G4 along that model's vector field, at states of the closed loop (the start and the
    first 0.5 s, where |z4| is largest and the body turns fastest): 1e-6 relative."""
    ctl = continuous["ctl"]
    for X in continuous["X"][[0, 1, 2, 5, 10, 20, 50]]:
        model = vector_field(ctl, X[25:28])(0.0, X)  # the disturbance: b2_hat (thesis frame)
        h, _ = h_hat_and_G4(ctl, X)
        step = 1e-4

        def g4(c: float, X=X, model=model, step=step) -> np.ndarray:
            return h_hat_and_G4(ctl, X + c * step * model)[1]

        fd = (-g4(2.0) + 8.0 * g4(1.0) - 8.0 * g4(-1.0) + g4(-2.0)) / (12.0 * step)
        np.testing.assert_allclose(h, fd, rtol=0, atol=1e-6 * np.abs(fd).max())


@pytest.mark.closed_loop
def test_continuous_closed_loop_decreases_lemma_17_V(continuous: dict) -> None:
    """Lemma 17 in its own setting: along the continuous closed loop V' = -W_DI - k3 sin^2 z_theta - k4 |z4|^2
    < 0, so V decreases strictly (sampled every 10 ms), and the body rate stays below what 250 Hz samples
    resolve (pi * 250 rad/s). This checks the law as implemented (h_hat, dz4/dz2, both estimators, (3.6))."""
    ctl, X, b = continuous["ctl"], continuous["X"], continuous["start"][2]
    V = np.array([lemma_17_V(ctl, x, b) for x in X])
    assert np.all(np.isfinite(X))
    assert np.all(np.diff(V) < 0.0)
    assert np.linalg.norm(X[:, 15:18], axis=1).max() < np.pi * SHIPPED_HZ


def fastest_attitude_mode(ctl: TorquePathFollower, rhs, X: np.ndarray) -> float:
    """Spectral radius [1/s] of d(omega')/d(omega) of the continuous closed loop at X (central differences)."""
    D = np.zeros((3, 3))
    for k in range(3):
        e = np.zeros(len(X))
        e[15 + k] = 1e-5
        D[:, k] = (rhs(0.0, X + e)[15:18] - rhs(0.0, X - e)[15:18]) / 2e-5
    return float(np.abs(np.linalg.eigvals(D)).max())


def fly_sampled(start, rate_hz: float, duration: float) -> tuple[np.ndarray, np.ndarray]:
    """The sampled loop (command held over 1 / rate_hz, physics twice as fast, ideal measurements):
    (t, X[:, :18]) at the updates, stopped where the episode's guard would stop it (|omega_B| dt above
    SampledLoopGuard.TURNS revolutions)."""
    p_W, rpy, b = start
    ctl = controller(rate_hz)
    body = NumpyRigidBody(RigidBodyParams(M, J), RigidBodyState(p_W, np.zeros(3), rotation_from_rpy_deg(rpy),
                                                               np.zeros(3)))
    dt, f_W = 0.5 / rate_hz, M * F @ b
    t, X = [], []
    for i in range(round(duration / dt)):
        s = body.state
        if i % 2 == 0:
            t.append(i * dt)
            X.append(np.concatenate([s.p_W, s.v_W, s.R_WB.ravel(), s.omega_B]))
            if not np.linalg.norm(s.omega_B) * 2 * dt <= SampledLoopGuard.TURNS * 2 * np.pi:
                break
            cmd = ctl.update(MocapSample(i * dt, s.p_W, s.R_WB, s.v_W, s.omega_B))
        body.step(dt, cmd.f_B, cmd.n_B, f_W, None)
    return np.array(t), np.array(X)


@pytest.mark.closed_loop
def test_the_fast_mode_sets_the_sampling_rate(continuous: dict) -> None:
    """Far from the path the closed loop has a body-rate mode of rate lambda ~ k_a |(T_d/m) dV_DI/dz2 + k3 r3d|
    (the law re-aims r3 at that rate); a zero-order hold of length dt resolves it only while lambda dt < 2.
    From the ch4-global start lambda reaches ~1.4e3 1/s: at the shipped 250 Hz lambda dt > 2 and the sampled
    loop diverges within 0.1 s. Every start here has lambda below 2 / (1 ms): at 1 kHz the sampled loop does
    not diverge over 1 s and follows the continuous one."""
    ctl, rhs, t_c, X_c = continuous["ctl"], continuous["rhs"], continuous["t"], continuous["X"]
    lam = max(fastest_attitude_mode(ctl, rhs, X) for X in X_c[t_c <= 0.6][::2])
    fast = 1000.0
    assert lam / fast < 2.0
    t, X = fly_sampled(continuous["start"], fast, 1.0)
    assert t[-1] >= 1.0 - 1.5 / fast and np.all(np.isfinite(X))  # ran to the end
    # the hold converges to the continuous loop as dt -> 0: at 1 kHz within 1/10 of the distance flown
    common = np.flatnonzero(np.abs(t * 100.0 - np.round(t * 100.0)) < 1e-6)  # the continuous loop's 10 ms grid
    on_c = np.round(t[common] * 100.0).astype(int)
    flown = np.linalg.norm(X_c[on_c[-1], 0:3] - X_c[0, 0:3])
    assert np.abs(X[common, 0:3] - X_c[on_c, 0:3]).max() < 0.1 * flown
    if continuous["name"].startswith("repro"):
        assert lam / SHIPPED_HZ > 2.0
        t, _ = fly_sampled(continuous["start"], SHIPPED_HZ, 1.0)
        assert t[-1] < 0.1


def episode(start, tmp_path: Path, rate_hz: float = SHIPPED_HZ, duration: float = 1.0):
    p_W, rpy, b = start
    fmt = lambda v: "[" + ", ".join(repr(float(x)) for x in v) + "]"  # noqa: E731
    cfg = cast(path_following.Config, prepare_scenario("path-following", [
        "plant.engine=numpy", f"initial.p_W={fmt(p_W)}", f"initial.rpy_deg={fmt(rpy)}",
        f"thesis_disturbance.b={fmt(b)}", f"duration={duration}", "metrics.steady_state_start_s=0.5",
        f"controller.rate_hz={rate_hz}"], 3166742020).config)
    return PathFollowingEpisode.run(cfg, tmp_path, progress=False)


@pytest.mark.closed_loop
@pytest.mark.parametrize("name", list(STARTS))
def test_episode_reports_a_diverging_sampled_loop_as_a_result(name: str, tmp_path: Path,
                                                             monkeypatch: pytest.MonkeyPatch) -> None:
    """At 250 Hz the ch4-global start diverges: the episode returns a result (diverged, when, why; the log up to
    then, finite; the end-of-run metrics n/a, so a study's `present` condition fails) instead of raising in the
    plant. Every start gives a result, diverged or not. (Figures drawn for the ch4-global start only: they
    cost seconds each and read the same log.)"""
    if name != "repro":
        monkeypatch.setattr(path_following_episode, "_plots", lambda *_args: [])
    result = episode(STARTS[name], tmp_path)
    if name == "repro":
        assert all(f.stat().st_size > 0 for f in result.figures) and result.figures
    m = result.metrics
    json.dumps(m)  # a plain result row
    for signal in ("truth.p_W", "truth.omega_B", "ctrl.z1", "cmd.n_B"):
        assert np.all(np.isfinite(result.log.get(signal)[1]))
    if name.startswith("repro"):
        assert m["diverged"] is True and 0.0 < m["diverged_at_s"] < 0.1
        assert "revolutions between two updates" in m["divergence_reason"]
        assert m["convergence_time_s"] is None and m["position_error_final_m"] is None
        assert result.log.get("truth.p_W")[0][-1] < m["diverged_at_s"]
    if m["diverged"]:
        assert result.summary[0].startswith("DIVERGED")
    else:
        assert m["diverged_at_s"] is None and m["divergence_reason"] is None
