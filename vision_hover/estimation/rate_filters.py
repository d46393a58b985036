"""Rate estimates by Kalman filtering: a constant-velocity model per channel (filterpy's model:
F = [[1, dt], [0, 1]], ``Q_discrete_white_noise``, H = [1, 0]).

Used for the vertical rate from the altimeter, and for the rates of the virtual-camera
points s_i that (6.19) needs.

The n channels are independent with equal noise, so filterpy's (2n x 2n) KalmanFilter has a
block-diagonal covariance with n equal 2x2 blocks. The filter runs that recursion directly --
filterpy's predict/update equations (Joseph-form covariance update) on one 2x2 block, the gain
applied to every channel -- because filterpy's per-call overhead on 16x16 matrices was most of
the per-frame estimator cost. :attr:`ConstantVelocityKF.kf` gives the equivalent filterpy filter;
tests/test_small_linalg.py checks equality with filterpy's KalmanFilter on the same sequence.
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
        self.meas_var = float(meas_sigma) ** 2
        self._t: float | None = None
        self._x0: list[float] = [0.0] * n  # values
        self._x1: list[float] = [0.0] * n  # rates
        self._P = (0.0, 0.0, 0.0, 0.0)  # the shared 2x2 block p00, p01, p10, p11
        self._cache: dict[float, tuple[float, float, float, float]] = {}

    def update(self, t: float, z: Array) -> tuple[Array, Array]:
        """Fuse measurement z (n,) taken at t; returns (value, rate) estimates, each (n,)."""
        value, rate = self.update_values(t, np.asarray(z, dtype=float).reshape(self.n).tolist())
        return np.array(value), np.array(rate)

    def update_values(self, t: float, z: list[float]) -> tuple[list[float], list[float]]:
        """:meth:`update` on Python floats: z (n values) in, (values, rates) out, as lists (not to
        be modified)."""
        if self._t is None:
            self._x0, self._x1 = list(z), [0.0] * self.n
            self._P = (self.meas_var, 0.0, 0.0, 1.0)
        else:
            dt = max(float(t - self._t), 1e-9)
            self._predict(dt)
            self._correct(z)
        self._t = float(t)
        return self._x0, self._x1

    def _predict(self, dt: float) -> None:
        """filterpy's predict: x = F x, P = F P F^T + Q."""
        q00, q01, q10, q11 = self._transition(dt)
        p00, p01, p10, p11 = self._P
        f00, f01 = p00 + dt * p10, p01 + dt * p11  # F P
        self._P = (f00 + f01 * dt + q00, f01 + q01, p10 + p11 * dt + q10, p11 + q11)
        self._x0 = [v + dt * r for v, r in zip(self._x0, self._x1, strict=True)]

    def _correct(self, z: list[float]) -> None:
        """filterpy's update: K = P H^T S^-1, x += K (z - H x), P = (I - K H) P (I - K H)^T + K R K^T."""
        r = self.meas_var
        p00, p01, p10, p11 = self._P
        si = 1.0 / (p00 + r)
        k0, k1 = p00 * si, p10 * si
        y = [zi - v for zi, v in zip(z, self._x0, strict=True)]
        self._x0 = [v + k0 * yi for v, yi in zip(self._x0, y, strict=True)]
        self._x1 = [v + k1 * yi for v, yi in zip(self._x1, y, strict=True)]
        c = 1.0 - k0
        a00, a01, a10, a11 = c * p00, c * p01, p10 - k1 * p00, p11 - k1 * p01  # (I - K H) P
        kr0, kr1 = k0 * r, k1 * r
        self._P = (a00 * c + kr0 * k0, a01 - a00 * k1 + kr0 * k1, a10 * c + kr1 * k0, a11 - a10 * k1 + kr1 * k1)

    def _transition(self, dt: float) -> tuple[float, float, float, float]:
        """Q for a step of dt (filterpy's ``Q_discrete_white_noise``), cached: sensors repeat the same few intervals."""
        key = round(dt, 12)
        if key not in self._cache:
            Q = Q_discrete_white_noise(2, dt=dt, var=self.accel_var)
            entry = (float(Q[0, 0]), float(Q[0, 1]), float(Q[1, 0]), float(Q[1, 1]))
            self._cache = {key: entry} if len(self._cache) > 64 else {**self._cache, key: entry}
        return self._cache[key]

    @property
    def value(self) -> Array:
        return np.array(self._x0)

    @property
    def rate(self) -> Array:
        return np.array(self._x1)

    @property
    def kf(self) -> KalmanFilter:
        """The equivalent filterpy KalmanFilter (state x (2n, 1), covariance P), built on demand."""
        n = self.n
        kf = KalmanFilter(dim_x=2 * n, dim_z=n)
        kf.H = np.zeros((n, 2 * n))
        kf.H[np.arange(n), 2 * np.arange(n)] = 1.0
        kf.R = np.eye(n) * self.meas_var
        kf.x = np.column_stack([self._x0, self._x1]).reshape(2 * n, 1)
        kf.P = np.kron(np.eye(n), np.array(self._P).reshape(2, 2))
        return kf
