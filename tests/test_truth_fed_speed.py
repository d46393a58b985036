"""The fast paths of the truth-fed loop equal what they replaced, bit for bit (issue 15).

The mocap sensor writing into a row (``sample_vector``) against ``sample``; the compiled projection step
against the Python formula it replaced; the path followers' one-call finiteness check against the generic
check of the sampled-loop guard.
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
