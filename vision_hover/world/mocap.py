"""Motion-capture-like sensor for the truth-fed controllers (Section 3.5).

At its own rate (50-250 Hz, the thesis's OMCS runs up to 250 Hz and the
experiments use 50 Hz) the sensor reports, in simulator frames:

- position p_W [m] = truth + N(0, position_sigma_m^2 I3);
- attitude R_WB = R_true exp(S(eta)), eta ~ N(0, attitude_sigma_rad^2 I3), a small
  random rotation applied on the body side;
- linear velocity v_W [m/s] by the backward Euler difference of the *measured*
  positions, (p_k - p_{k-1}) / (t_k - t_{k-1}), as in Section 3.5. The sensor starts warm, as
  a mocap system that was already tracking: the first sample's predecessor is the measurement
  one period earlier of the body moving at its initial velocity, p(0) - v(0) / rate (+ noise);
- angular velocity omega_B [rad/s] from truth, or from a rate-gyro model
  omega_true + bias_B + N(0, sigma^2 I3) (configurable; the onboard gyro's model,
  :class:`vision_hover.world.sensors.RateGyro`).

Every draw comes from the numpy Generator handed in (derive it from the scenario seed).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol

import numpy as np
from scipy.spatial.transform import Rotation

from vision_hover.messages import MocapSample, RigidBodyState
from vision_hover.world.sensors import RateGyro

Array = np.ndarray


class GyroSettings(Protocol):
    """The rate-gyro model of ``angular_velocity: gyro`` (scenario section ``mocap.gyro``,
    :class:`vision_hover.scenarios.sections.GyroNoiseConfig`)."""

    @property
    def bias_B(self) -> Sequence[float]: ...
    @property
    def noise_sigma_rad_s(self) -> float: ...


class MocapSettings(Protocol):
    """What the sensor reads of its settings (scenario section ``mocap``,
    :class:`vision_hover.scenarios.truth_fed.MocapConfig`)."""

    @property
    def rate_hz(self) -> float: ...
    @property
    def position_sigma_m(self) -> float: ...
    @property
    def attitude_sigma_rad(self) -> float: ...
    @property
    def angular_velocity(self) -> str: ...
    @property
    def gyro(self) -> GyroSettings: ...


class MocapSensor:
    """Samples a :class:`RigidBodyState` into a :class:`MocapSample` (see module docstring).

    ``sample`` is called by the episode loop at the sensor's rate; it keeps the previous
    measured position for the backward difference.
    """

    def __init__(self, config: MocapSettings, rng: np.random.Generator) -> None:
        self.config = config
        self.rng = rng
        self.period_s = 1.0 / config.rate_hz
        self._gyro = RateGyro(config.gyro.bias_B, config.gyro.noise_sigma_rad_s, rng)
        self._prev: tuple[float, Array] | None = None

    def sample(self, t: float, truth: RigidBodyState) -> MocapSample:
        """Measure ``truth`` at time ``t`` [s]."""
        return self.sample_vector(t, truth.vector())

    def sample_vector(self, t: float, x: Array, out: Array | None = None) -> MocapSample:
        """Measure the flat state ``x`` (18,: :meth:`RigidBodyState.vector`) at time ``t`` [s], as :meth:`sample`.

        The sample is written into ``out`` (18,: p_W, v_W, R_WB row-major, omega_B; a new array if None) and
        its arrays are views of it: the truth-fed loop keeps its samples as rows of one array. Give each
        sample its own ``out`` (the next sample's velocity differences this one's position)."""
        c, rng = self.config, self.rng
        row = np.empty(18) if out is None else out
        row[...] = x  # truth, then the noise, the differenced velocity and the gyro in place
        p, v, R, w = row[0:3], row[3:6], row[6:15].reshape(3, 3), row[15:18]
        if c.position_sigma_m > 0:
            p += rng.normal(0.0, c.position_sigma_m, 3)
        if c.attitude_sigma_rad > 0:
            R[...] = x[6:15].reshape(3, 3) @ Rotation.from_rotvec(rng.normal(0.0, c.attitude_sigma_rad, 3)).as_matrix()
        if self._prev is None:  # warm start: the sample one period before, on the initial velocity
            p_prev = warm_start_position(x[0:3], x[3:6], self.period_s)
            if c.position_sigma_m > 0:
                p_prev = p_prev + rng.normal(0.0, c.position_sigma_m, 3)
            self._prev = (float(t) - self.period_s, p_prev)
        v[...] = self._difference(t, p)
        if c.angular_velocity == "gyro":  # drawn from this sensor's generator, after the pose noise
            w[...] = self._gyro.sample(t, x[15:18]).omega_B
        return MocapSample(float(t), p, R, v, w)

    @property
    def noise_free(self) -> bool:
        """Whether the sensor draws nothing: no pose noise and the true angular velocity (then
        :class:`MocapRows` samples N bodies as N of these sensors do)."""
        c = self.config
        return c.position_sigma_m == 0 and c.attitude_sigma_rad == 0 and c.angular_velocity == "truth"

    def _difference(self, t: float, p: Array) -> Array:
        """The backward-difference velocity of the measured position ``p`` at ``t`` (module docstring); ``p``
        becomes the previous position (kept, not copied)."""
        assert self._prev is not None
        t_prev, p_last = self._prev
        if t <= t_prev:
            raise ValueError(f"mocap samples must advance in time: t = {t} s after {t_prev} s")
        v: Array = (p - p_last) / (t - t_prev)
        self._prev = (float(t), p)
        return v


def warm_start_position(p: Array, v: Array, period_s: float) -> Array:
    """The warm start's previous measured position p(0) - v(0) / rate (before its noise), for one body (3,) or
    N bodies (N, 3)."""
    out: Array = p - v * period_s
    return out


class MocapRows(MocapSensor):
    """The noise-free sensor (:attr:`MocapSensor.noise_free`) for N bodies at once: :meth:`sample_rows` writes
    row k of (N, 18) what a :class:`MocapSensor` of body k writes, with the same arithmetic on (N, 3) arrays
    (elementwise IEEE operations: bit for bit the rows of N sensors, tests/test_truth_fed_batch.py)."""

    def __init__(self, config: MocapSettings) -> None:
        super().__init__(config, np.random.default_rng(0))  # draws nothing: noise_free is checked
        if not self.noise_free:
            raise ValueError("MocapRows samples noise-free settings only (zero sigmas, angular_velocity: truth)")

    def sample_rows(self, t: float, X: Array, out: Array) -> None:
        """Measure the N flat states ``X`` (N, 18) at ``t`` into ``out`` (N, 18); give each sample its own ``out``
        (the next sample's velocity differences this one's positions)."""
        out[...] = X
        p = out[:, 0:3]
        if self._prev is None:
            self._prev = (float(t) - self.period_s, warm_start_position(X[:, 0:3], X[:, 3:6], self.period_s))
        out[:, 3:6] = self._difference(t, p)
