"""The fast paths of the truth-fed loop equal what they replaced, bit for bit (issue 15).

The mocap sensor writing into a row (``sample_vector``) against ``sample``; the compiled projection step
against the Python formula it replaced; the path followers' finiteness flag (computed by their law) against
the generic check of the sampled-loop guard; the rigid-body step on scalars against the array step; the
trackers' hold (T, T' and the estimates after the update, stepped by their law) against the Python hold;
the log made from signal rows against the log made from dicts.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from vision_hover.control.projection import SmoothProjection, _euler_steps
from vision_hover.messages import MocapSample, RigidBodyState
from vision_hover.scenarios.truth_fed import MocapConfig
from vision_hover.world.mocap import MocapSensor


@pytest.mark.parametrize("config", [
    MocapConfig(rate_hz=100),
    MocapConfig(rate_hz=240, position_sigma_m=0.01, attitude_sigma_rad=0.02),
    MocapConfig(rate_hz=200, position_sigma_m=0.003, angular_velocity="gyro",
                gyro={"bias_B": [0.01, -0.02, 0.03], "noise_sigma_rad_s": 0.05}),
])
def test_sample_vector_writes_the_sample_of_sample_into_its_row(config: MocapConfig) -> None:
    a, b = MocapSensor(config, np.random.default_rng(3)), MocapSensor(config, np.random.default_rng(3))
    rng = np.random.default_rng(4)
    rows = np.empty((50, 18))
    for k in range(50):
        R = Rotation.from_rotvec(rng.normal(size=3)).as_matrix()
        truth = RigidBodyState(rng.normal(size=3), rng.normal(size=3), R, rng.normal(size=3))
        s, f = a.sample(0.01 * k, truth), b.sample_vector(0.01 * k, truth.vector(), rows[k])
        for name in ("p_W", "v_W", "R_WB", "omega_B"):
            assert np.array_equal(getattr(s, name), getattr(f, name)), name
        assert f.t == s.t
        assert np.array_equal(rows[k], np.concatenate([s.p_W, s.v_W, s.R_WB.ravel(), s.omega_B]))


def _old_step(proj: SmoothProjection, b: np.ndarray, xi: np.ndarray, gain: float, dt: float) -> np.ndarray:
    """SmoothProjection.step as it was written in Python before it was compiled whole."""
    if math.sqrt(float(b @ b)) + gain * dt * math.sqrt(float(xi @ xi)) < proj.B:
        return b + dt * gain * xi
    rate_bound = gain * (float(np.linalg.norm(xi)) * (1.0 + (proj.bound / proj.B) ** 2)
                         + proj.bound * proj.delta / (2.0 * proj.B**2))
    n_sub = min(10_000, max(1, math.ceil(rate_bound * dt / (proj.eps / 50.0))))
    out: np.ndarray = _euler_steps(b.copy(), xi, gain * dt / n_sub, n_sub, proj.B, proj.eps, proj.delta, proj.n)
    return out


def test_the_compiled_projection_step_is_the_python_step_bit_for_bit() -> None:
    rng = np.random.default_rng(5)
    for proj in (SmoothProjection(1.0, 0.2, 0.1, 2), SmoothProjection(0.5, 0.1, 0.05, 3)):
        for i in range(5_000):  # inside the ball, in the layer, outside; slow and fast drives
            b = rng.normal(size=3)
            b *= rng.uniform(0, 1.3) * proj.bound / np.linalg.norm(b)
            xi = rng.normal(size=3) * 10 ** rng.uniform(-3, 2)
            gain, dt = rng.uniform(0.1, 3.0), (0.004, 0.005, 0.01)[i % 3]
            assert np.array_equal(proj.step(b, xi, gain, dt), _old_step(proj, b, xi, gain, dt))


@pytest.mark.parametrize("torque", [False, True])
def test_the_path_followers_finiteness_check_is_the_guards_generic_check(torque: bool) -> None:
    from vision_hover.control.path_following import PathGains, RatePathFollower, TorquePathFollower
    from vision_hover.control.path_following_timing import TimingLaw
    from vision_hover.control.references import horizontal_lemniscate
    from vision_hover.episode.path_following import _all_finite

    cls = TorquePathFollower if torque else RatePathFollower
    ctl = cls(horizontal_lemniscate(1.0), PathGains(), TimingLaw(), 0.08, np.eye(3) / 100, 250.0)
    rng = np.random.default_rng(6)
    F = np.diag([1.0, -1.0, -1.0])
    seen = set()
    for k in range(300):
        jet = ctl.path.derivatives(ctl.gamma, 1)
        p = F @ jet[0] + rng.normal(size=3) * (0.05, 3.0)[k % 2]
        if k % 10 == 9:
            p[k % 3] = (np.nan, np.inf, -np.inf)[k % 3]  # a non-finite sample makes the outputs non-finite
        R = Rotation.from_rotvec(rng.normal(size=3) * (0.3, 3.0)[k % 2]).as_matrix()
        cmd = ctl.update(MocapSample(0.004 * k, p, R, F @ jet[1] + rng.normal(size=3), rng.normal(size=3)))
        values = [v for key, v in ctl.log_signals().items() if key != "yaw_error"]
        generic = _all_finite([cmd.f_B, cmd.n_B, *values, *(() if cmd.omega_cmd_B is None else (cmd.omega_cmd_B,))])
        assert ctl.last_update_finite() == generic
        seen.add(generic)
        if not generic:  # start again from a finite state
            ctl = cls(horizontal_lemniscate(1.0), PathGains(), TimingLaw(), 0.08, np.eye(3) / 100, 250.0)
    assert seen == {True, False}


def _array_step(x: np.ndarray, f_B: np.ndarray, n_B: np.ndarray, f_W: np.ndarray, omega_cmd: np.ndarray,
                rate_actuated: bool, dt: float, body: np.ndarray) -> np.ndarray:
    """One step of the rigid body as the array version of ``step_kernel`` wrote it (numpy, every sum
    written out in its order; no BLAS)."""
    def mv(M, v):
        return np.array([M[i, 0] * v[0] + M[i, 1] * v[1] + M[i, 2] * v[2] for i in range(3)])

    def mm(A, B):
        return np.array([[A[i, 0] * B[0, j] + A[i, 1] * B[1, j] + A[i, 2] * B[2, j] for j in range(3)]
                         for i in range(3)])

    def wdot(w, n, J, J_inv):
        Jw = mv(J, w)
        return mv(J_inv, np.array([n[0] - (w[1] * Jw[2] - w[2] * Jw[1]), n[1] - (w[2] * Jw[0] - w[0] * Jw[2]),
                                   n[2] - (w[0] * Jw[1] - w[1] * Jw[0])]))

    def exp(x, y, z):
        theta = np.sqrt(x * x + y * y + z * z)
        a, b = (1.0, 0.5) if theta < 1e-8 else (np.sin(theta) / theta, (1.0 - np.cos(theta)) / theta**2)
        xx, yy, zz, xy, xz, yz = -(y * y) - z * z, -(x * x) - z * z, -(x * x) - y * y, x * y, x * z, y * z
        return np.array([[1.0 + b * xx, -a * z + b * xy, a * y + b * xz],
                         [a * z + b * xy, 1.0 + b * yy, -a * x + b * yz],
                         [-a * y + b * xz, a * x + b * yz, 1.0 + b * zz]])

    m, g, J, J_inv = body[0], body[1], body[2:11].reshape(3, 3), body[11:20].reshape(3, 3)
    p, v, R = x[0:3].copy(), x[3:6].copy(), x[6:15].reshape(3, 3).copy()
    w = omega_cmd.copy() if rate_actuated else x[15:18].copy()
    if rate_actuated:
        Jw = mv(J, w)
        n = np.array([w[1] * Jw[2] - w[2] * Jw[1], w[2] * Jw[0] - w[0] * Jw[2], w[0] * Jw[1] - w[1] * Jw[0]])
    else:
        n = n_B.copy()
    k1 = wdot(w, n, J, J_inv)
    k2 = wdot(w + 0.5 * dt * k1, n, J, J_inv)
    k3 = wdot(w + 0.5 * dt * k2, n, J, J_inv)
    k4 = wdot(w + dt * k3, n, J, J_inv)
    w_next = w + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    w_mid = w + 0.5 * dt * k2
    w_avg = (w + 4 * w_mid + w_next) / 6.0
    R_mid = mm(R, exp(w_mid[0] * 0.5 * dt, w_mid[1] * 0.5 * dt, w_mid[2] * 0.5 * dt))
    Rn = mm(R, exp(w_avg[0] * dt, w_avg[1] * dt, w_avg[2] * dt))
    c = np.array([[Rn[1, 1] * Rn[2, 2] - Rn[1, 2] * Rn[2, 1], Rn[1, 2] * Rn[2, 0] - Rn[1, 0] * Rn[2, 2],
                   Rn[1, 0] * Rn[2, 1] - Rn[1, 1] * Rn[2, 0]],
                  [Rn[0, 2] * Rn[2, 1] - Rn[0, 1] * Rn[2, 2], Rn[0, 0] * Rn[2, 2] - Rn[0, 2] * Rn[2, 0],
                   Rn[0, 1] * Rn[2, 0] - Rn[0, 0] * Rn[2, 1]],
                  [Rn[0, 1] * Rn[1, 2] - Rn[0, 2] * Rn[1, 1], Rn[0, 2] * Rn[1, 0] - Rn[0, 0] * Rn[1, 2],
                   Rn[0, 0] * Rn[1, 1] - Rn[0, 1] * Rn[1, 0]]])
    det = Rn[0, 0] * c[0, 0] + Rn[0, 1] * c[0, 1] + Rn[0, 2] * c[0, 2]
    R_next = 0.5 * (Rn + c / det)
    gv = np.array([0.0, 0.0, -g])
    a0, am, a1 = ((mv(Q, f_B) + f_W) / m + gv for Q in (R, R_mid, R_next))
    return np.concatenate([p + dt * v + dt**2 / 6.0 * (a0 + 2 * am), v + dt / 6.0 * (a0 + 4 * am + a1),
                           R_next.ravel(), w_next])


def test_the_rigid_body_step_on_scalars_is_the_array_step_bit_for_bit() -> None:
    from vision_hover.world.rigid_body import RigidBodyParams, step_kernel

    rng = np.random.default_rng(7)
    for k in range(2_000):  # slow and fast spins, rate and torque actuation, in place and not
        R = Rotation.from_rotvec(rng.normal(size=3) * 2.0).as_matrix()
        spin = rng.normal(size=3) * (0.1, 3, 30)[k % 3]
        x = np.concatenate([rng.normal(size=3), rng.normal(size=3), R.ravel(), spin])
        J = np.diag(rng.uniform(1e-4, 1e-2, 3))
        J[0, 1] = J[1, 0] = rng.uniform(-1e-5, 1e-5)
        body = RigidBodyParams(rng.uniform(0.05, 2.0), J).vector()
        f, n, f_W, omega = rng.normal(size=3), 1e-2 * rng.normal(size=3), rng.normal(size=3), rng.normal(size=3)
        if k % 7 == 0:
            f[:], f_W[:] = 0.0, -0.0
        rate, dt = bool(k % 2), (1e-3, 2e-3, 1 / 240)[k % 3]
        want = _array_step(x, f, n, f_W, omega, rate, dt, body)
        out = x.copy() if k % 4 else np.empty(18)
        step_kernel(x.copy() if k % 4 == 0 else out, f, n, f_W, omega, rate, dt, body, out)
        assert np.array_equal(out, want) and np.array_equal(np.signbit(out), np.signbit(want))


@pytest.mark.parametrize("torque", [False, True])
def test_the_trackers_compiled_hold_is_the_python_hold(torque: bool) -> None:
    """The tracker's one compiled call steps T (and T') and the estimates over the hold interval as the
    controller did in Python: T + T' dt (rate law), T + T' dt + T'' dt^2 / 2 and T' + T'' dt (torque law), and
    each estimate by :meth:`SmoothProjection.step` with the law's drive xi -- bit for bit, inside the ball
    (the law's own Euler step) and in the projection's layer (the sub-steps)."""
    from vision_hover.control.references import inclined_lemniscate
    from vision_hover.control.tracking import RateTracker, TorqueTracker, TrackingGains, TrackingModel

    proj = SmoothProjection(1.0, 0.2, 0.1, 2)
    model = TrackingModel(0.08, 9.81, np.diag([4.5e-4, 4.5e-4, 9e-4]))
    cls = TorqueTracker if torque else RateTracker
    rng = np.random.default_rng(8)
    F = np.diag([1.0, -1.0, -1.0])
    seen = set()
    for _ in range(400):
        ctl = cls(inclined_lemniscate(1.0), TrackingGains(), model, proj, 200.0, 0.08, rng.uniform(0.3, 1.2))
        ctl.Tdot = 0.1 * rng.normal()
        b = rng.normal(size=(2, 3))
        b *= rng.uniform(0.0, 1.15, size=(2, 1)) / np.linalg.norm(b, axis=1, keepdims=True)
        ctl.b1, ctl.b2 = b[0], b[1]
        t = rng.uniform(0.0, 20.0)
        jet = ctl.reference.derivatives(t, 1)
        R = Rotation.from_rotvec(0.15 * rng.normal(size=3)).as_matrix()
        T, Tdot, dt = ctl.T, ctl.Tdot, ctl.dt
        assert T is not None  # set by the update before
        ctl.update(MocapSample(t, F @ jet[0] + 0.1 * rng.normal(size=3), R, F @ jet[1] + 0.1 * rng.normal(size=3),
                               0.05 * rng.normal(size=3)))
        y, ix = ctl._call.y, ctl._ix
        if torque:
            Tddot = float(y[ix["Tddot"]])
            thrust, thrust_rate = T + Tdot * dt + 0.5 * Tddot * dt * dt, Tdot + Tddot * dt
            assert (ctl.T, ctl.Tdot) == (thrust, thrust_rate)
        else:
            thrust = T + float(y[ix["Tdot"]]) * dt
            assert thrust == ctl.T
        assert np.array_equal(ctl.b1, proj.step(b[0], y[ix["xi1"]], ctl.gains.kb1, dt))
        if torque:
            assert np.array_equal(ctl.b2, proj.step(b[1], y[ix["xi2"]], ctl.gains.kb2, dt))
        seen.add(bool(y[ix["inside"]]))
    assert seen == {True, False}


def test_signal_rows_log_what_the_dicts_of_their_views_log() -> None:
    """A controller's signals as :class:`SignalRow` views of its law's output give the truth-fed log the
    dicts of those views would give, bit for bit, also where runs of rows and dicts alternate."""
    from vision_hover.episode.truth_fed import Commands, assemble, signal_runs
    from vision_hover.signal_log import Channel, RowLayout, SignalRow
    from vision_hover.world.numpy_plant import LOG_COLUMNS

    layout = RowLayout([("a", 0, ()), ("v", slice(1, 4), (3,)), ("M", slice(4, 13), (3, 3)), ("s", 13, ())])
    declared = tuple(Channel(f"ctrl.{k}", shape, "1", "", "controller", k) for k, _, shape in
                     [("a", 0, ()), ("v", 0, (3,)), ("M", 0, (3, 3)), ("s", 0, ())])
    rng = np.random.default_rng(9)
    ys = [rng.normal(size=14) for _ in range(40)]
    ys[5][2] = np.nan
    rows = [SignalRow(y, layout) for y in ys]
    for row, y in zip(rows, ys, strict=True):
        assert list(row) == ["a", "v", "M", "s"] and len(row) == 4
        assert np.array_equal(row["M"], y[4:13].reshape(3, 3)) and row["a"] == y[0]
    as_dicts = [dict(row.items()) for row in rows]
    mixed = [r if k // 7 % 2 else d for k, (r, d) in enumerate(zip(rows, as_dicts, strict=True))]
    empty = np.empty((0, LOG_COLUMNS)), np.empty((0, 19))
    logs = [assemble(*empty, Commands.of([]), signal_runs([(0.01 * k, s) for k, s in enumerate(signals)]), declared)
            for signals in (as_dicts, rows, mixed)]
    for log in logs[1:]:
        for name in ("ctrl.a", "ctrl.v", "ctrl.M", "ctrl.s"):
            (t0, v0), (t1, v1) = logs[0].get(name), log.get(name)
            assert np.array_equal(t0, t1) and np.array_equal(v0, v1, equal_nan=True) and v0.shape == v1.shape
