"""Rate estimates by Kalman filtering: a constant-velocity model per channel (filterpy's model:
F = [[1, dt], [0, 1]], ``Q_discrete_white_noise``, H = [1, 0]).

Used for the vertical rate from the altimeter, and for the rates of the virtual-camera
points s_i that (6.19) needs.

The n channels are independent with equal noise, so filterpy's (2n x 2n) KalmanFilter has a
block-diagonal covariance with n equal 2x2 blocks. The filter runs that recursion directly --
filterpy's predict/update equations (Joseph-form covariance update) on one 2x2 block, the gain
applied to every channel, in one compiled call per update (:func:`cv_filter_step`) -- because
filterpy's per-call overhead on 16x16 matrices was most of the per-frame estimator cost.
:attr:`ConstantVelocityKF.kf` gives the equivalent filterpy filter; tests/test_small_linalg.py
checks equality with filterpy's KalmanFilter on the same sequence.
"""

from __future__ import annotations

import numpy as np
from filterpy.common import Q_discrete_white_noise
from filterpy.kalman import KalmanFilter
from numba import njit

Array = np.ndarray


@njit(cache=True, error_model="numpy")
def cv_filter_step(x: Array, P: Array, z: Array, dt: float, q: Array, r: float) -> None:  # pragma: no cover
    """One predict + correct of :class:`ConstantVelocityKF` in place: x (2, n) (values, rates), P (4,) the shared
    block (p00, p01, p10, p11), measurement z (n,), step dt, Q's entries q (4,), measurement variance r.

    filterpy's predict, x = F x, P = F P F^T + Q, then its update, K = P H^T S^-1, x += K (z - H x),
    P = (I - K H) P (I - K H)^T + K R K^T (Joseph form), on the 2x2 block, operation by operation."""
    p00, p01, p10, p11 = P[0], P[1], P[2], P[3]
    f00, f01 = p00 + dt * p10, p01 + dt * p11  # F P
    p00, p01, p10, p11 = f00 + f01 * dt + q[0], f01 + q[1], p10 + p11 * dt + q[2], p11 + q[3]
    n = x.shape[1]
    for i in range(n):
        x[0, i] = x[0, i] + dt * x[1, i]
    si = 1.0 / (p00 + r)
    k0, k1 = p00 * si, p10 * si
    for i in range(n):
        y = z[i] - x[0, i]
        x[0, i] = x[0, i] + k0 * y
        x[1, i] = x[1, i] + k1 * y
    c = 1.0 - k0
    a00, a01, a10, a11 = c * p00, c * p01, p10 - k1 * p00, p11 - k1 * p01  # (I - K H) P
    kr0, kr1 = k0 * r, k1 * r
    P[0] = a00 * c + kr0 * k0
    P[1] = a01 - a00 * k1 + kr0 * k1
    P[2] = a10 * c + kr1 * k0
    P[3] = a11 - a10 * k1 + kr1 * k1


@njit(cache=True, error_model="numpy")
def cv_filter_update(x: Array, P: Array, z: Array, first: bool, dt: float, q: Array,
                     r: float) -> None:  # pragma: no cover - compiled
    """One update of :class:`ConstantVelocityKF` in place: the first measurement starts the filter (values z,
    rates 0, P = diag(r, 1)); any later one is :func:`cv_filter_step`."""
    if first:
        for i in range(x.shape[1]):
            x[0, i], x[1, i] = z[i], 0.0
        P[0], P[1], P[2], P[3] = r, 0.0, 0.0, 1.0
    else:
        cv_filter_step(x, P, z, dt, q, r)


class ConstantVelocityKF:
    """n independent [value, rate] channels; white-acceleration process noise (variance
    ``accel_var``), measurement noise sigma ``meas_sigma``. Handles irregular sample times."""

    def __init__(self, n: int, accel_var: float, meas_sigma: float) -> None:
        self.n = n
        self.accel_var = float(accel_var)
        self.meas_var = float(meas_sigma) ** 2
        self._t: float | None = None
        self._x = np.zeros((2, n))  # values, rates
        self._P = np.zeros(4)  # the shared 2x2 block p00, p01, p10, p11
        self._cache: dict[float, Array] = {}
        self._exact: dict[float, Array] = {}  # dt -> its entry of _cache (round() is slow), cleared with the cache

    def update(self, t: float, z: Array) -> tuple[Array, Array]:
        """Fuse measurement z (n,) taken at t; returns (value, rate) estimates, each (n,)."""
        value, rate = self.update_values(t, z)
        return value.copy(), rate.copy()

    def update_values(self, t: float, z: Array | list[float]) -> tuple[Array, Array]:
        """:meth:`update` without the copies: (values, rates), views of the filter's state (not to be
        modified; they change with the next update). One compiled step (:func:`cv_filter_step`)."""
        z = np.asarray(z, dtype=float).reshape(self.n)
        first, dt, q = self.step_inputs(t)
        cv_filter_update(self._x, self._P, z, first, dt, q, self.meas_var)
        return self._x[0], self._x[1]

    def step_inputs(self, t: float) -> tuple[bool, float, Array]:
        """For an update at t, the arguments of :func:`cv_filter_update` besides the state and the measurement:
        whether it is the first, the step dt and Q's entries; records t. (:meth:`update_values`, or a caller
        running the update inside its own compiled call with :attr:`packed`.)"""
        if self._t is None:
            self._t = float(t)
            return True, 0.0, self._P
        dt = max(float(t - self._t), 1e-9)
        self._t = float(t)
        return False, dt, self._transition(dt)

    @property
    def packed(self) -> tuple[Array, Array]:
        """The state x (2, n) (values, rates) and the shared covariance block P (4,), updated in place."""
        return self._x, self._P

    def _transition(self, dt: float) -> Array:
        """Q for a step of dt (filterpy's ``Q_discrete_white_noise``) as (q00, q01, q10, q11), cached: sensors
        repeat the same few intervals."""
        entry = self._exact.get(dt)  # this very dt seen since the cache last changed: its key's entry
        if entry is not None:
            return entry
        key = round(dt, 12)
        entry = self._cache.get(key)
        if entry is None:
            entry = np.ascontiguousarray(Q_discrete_white_noise(2, dt=dt, var=self.accel_var), dtype=float).reshape(4)
            if len(self._cache) > 64:
                self._cache, self._exact = {key: entry}, {}
            else:
                self._cache = {**self._cache, key: entry}
        if len(self._exact) > 256:  # many distinct steps (random latencies): the memo starts again
            self._exact = {}
        self._exact[dt] = entry
        return entry

    @property
    def value(self) -> Array:
        return self._x[0].copy()

    @property
    def rate(self) -> Array:
        return self._x[1].copy()

    @property
    def kf(self) -> KalmanFilter:
        """The equivalent filterpy KalmanFilter (state x (2n, 1), covariance P), built on demand."""
        n = self.n
        kf = KalmanFilter(dim_x=2 * n, dim_z=n)
        kf.H = np.zeros((n, 2 * n))
        kf.H[np.arange(n), 2 * np.arange(n)] = 1.0
        kf.R = np.eye(n) * self.meas_var
        kf.x = self._x.T.reshape(2 * n, 1).copy()
        kf.P = np.kron(np.eye(n), self._P.reshape(2, 2))
        return kf
