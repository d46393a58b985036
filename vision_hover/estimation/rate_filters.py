"""Rate estimates by Kalman filtering (filterpy): a constant-velocity model per channel.

Used for the vertical rate from the altimeter, and for the rates of the virtual-camera
points s_i that (6.19) needs. Shapes follow filterpy: state x (2n, 1), measurement z (n, 1)
-- a flat (n,) z would broadcast against the state.
"""

from __future__ import annotations

import numpy as np
from filterpy.common import Q_discrete_white_noise
from filterpy.kalman import KalmanFilter

Array = np.ndarray


class ConstantVelocityKF:
    """n independent [value, rate] channels; white-acceleration process noise (variance
    ``accel_var``), measurement noise sigma ``meas_sigma``. Handles irregular sample times."""

    def __init__(self, n: int, accel_var: float, meas_sigma: float) -> None:
        self.n = n
        self.accel_var = float(accel_var)
        kf = KalmanFilter(dim_x=2 * n, dim_z=n)
        kf.H = np.zeros((n, 2 * n))
        kf.H[np.arange(n), 2 * np.arange(n)] = 1.0
        kf.R = np.eye(n) * meas_sigma**2
        self.kf = kf
        self._t: float | None = None
        self._cache: dict[float, tuple[Array, Array]] = {}

    def update(self, t: float, z: Array) -> tuple[Array, Array]:
        """Fuse measurement z (n,) taken at t; returns (value, rate) estimates, each (n,)."""
        z = np.asarray(z, dtype=float).reshape(self.n, 1)
        kf = self.kf
        if self._t is None:
            kf.x = np.zeros((2 * self.n, 1))
            kf.x[0::2] = z
            kf.P = np.diag(np.column_stack([np.diag(kf.R), np.ones(self.n)]).ravel())
        else:
            kf.F, kf.Q = self._transition(max(float(t - self._t), 1e-9))
            kf.predict()
            kf.update(z)
        self._t = float(t)
        return self.value, self.rate

    def _transition(self, dt: float) -> tuple[Array, Array]:
        """F and Q for a step of dt, cached: sensors repeat the same few intervals."""
        key = round(dt, 12)
        if key not in self._cache:
            eye = np.eye(self.n)
            F = np.kron(eye, np.array([[1.0, dt], [0.0, 1.0]]))
            Q = np.kron(eye, Q_discrete_white_noise(2, dt=dt, var=self.accel_var))
            self._cache = {key: (F, Q)} if len(self._cache) > 64 else {**self._cache, key: (F, Q)}
        return self._cache[key]

    @property
    def value(self) -> Array:
        return self.kf.x[0::2, 0].copy()

    @property
    def rate(self) -> Array:
        return self.kf.x[1::2, 0].copy()
