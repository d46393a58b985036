"""Multiplicative extended Kalman filter (MEKF) on SO(3) with gyro-bias states and landmark pixel
measurements: a baseline for the observer (6.3)-(6.8), on filterpy's ExtendedKalmanFilter.

Nominal state: R_WB (B -> W), gyro bias b_B [rad/s], vehicle position p_W [m] and velocity v_W
[m/s]. Error state (12,): x = [dtheta, db, dp, dv] with R = R_hat exp(S(dtheta)) (body-frame
error), b = b_hat + db, p = p_hat + dp, v = v_hat + dv. The filter reads only what the observer
reads: gyro samples, the undistorted pixels of the identified landmarks, their known positions
X_i in W, the calibration K and the gimbal angles (as {}^B_C R), plus the camera offset o_B.

Why pixels, not the per-frame attitude R_m: the pixels are what the camera measures, with
independent noise per landmark; a filter that weights them by their own covariance is what a
reviewer would call the optimal use of the landmarks. The bearings depend on where the vehicle is,
so the position (a constant-velocity model driven by white acceleration) is estimated alongside
the attitude; no accelerometer or altimeter is used.

Process model over a step h with rate omega_bar = omega_r - b_hat (gyro noise n_g, bias walk n_b,
acceleration n_a):

    dtheta' = -S(omega_bar) dtheta - db - n_g,   db' = n_b,   dp' = dv,   dv' = n_a
    Phi = [[exp(S(omega_bar h))^T, -h I, 0, 0], [0, I, 0, 0], [0, 0, I, h I], [0, 0, 0, I]]
    Q = diag(q_g h I, q_b h I, q_a [[h^3/3, h^2/2], [h^2/2, h]] per axis)

Measurement of landmark i: r_C = {}^B_C R^T (R_WB^T (X_i - p_W) - o_B), y_i = pi(K r_C) (pixels);
d r_C / d dtheta = {}^B_C R^T S(a_i), d r_C / d dp = -{}^B_C R^T R_hat^T with a_i = R_hat^T (X_i - p_hat)
(first order in dtheta: R^T = exp(-S(dtheta)) R_hat^T). After each update the error is moved into
the nominal state and reset to zero, with the covariance reset P <- G P G^T, G = diag(I - S(dtheta)/2, I).

filterpy: ``x`` is (12, 1); every z and h(x) is passed as a column (m, 1) and R as (m, m): a (m,)
z would broadcast x into a (12, m) matrix without an error (docs/estimators.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from filterpy.kalman import ExtendedKalmanFilter

from vision_hover.geometry.rotations import exp_so3, skew

Array = np.ndarray

DIM_X = 12


@dataclass(frozen=True)
class MEKFNoise:
    """Noise densities of the MEKF (its gains): gyro white noise [rad/s/sqrt(Hz)], bias random walk
    [rad/s/sqrt(s)], acceleration white noise [m/s^2/sqrt(Hz)], pixel noise per coordinate [px]."""

    gyro_noise: float = 2e-4
    bias_walk: float = 1e-4
    accel_noise: float = 0.5
    pixel_sigma: float = 0.5


@dataclass(frozen=True)
class MEKFPrior:
    """Initial standard deviations: attitude [rad], bias [rad/s] (mean 0), position [m] (mean from
    the first frame's bearings), velocity [m/s] (mean 0)."""

    attitude_rad: float = 0.05
    bias_rad_s: float = 0.05
    position_m: float = 1.0
    velocity_m_s: float = 1.0


@dataclass(frozen=True)
class MEKFEstimate:
    """Filter output at time t [s]: R_WB, b_hat [rad/s] in B, p_W [m], v_W [m/s]."""

    t: float
    R_WB: Array
    bias_B: Array
    p_W: Array
    v_W: Array


def landmark_pixels(R_WB: Array, p_W: Array, R_BC: Array, o_B: Array, K: Array, X_W: Array) -> Array:
    """Pinhole pixels (N, 2) of landmarks X_W (N, 3) seen from pose (R_WB, p_W) through the camera
    at o_B in B with mounting R_BC (camera -> body) and calibration K."""
    r_B = (np.asarray(X_W, dtype=float) - p_W) @ R_WB - o_B
    r_C = r_B @ R_BC
    hom = r_C @ np.asarray(K, dtype=float).T
    return hom[:, :2] / hom[:, 2:3]


def measurement_jacobian(R_WB: Array, p_W: Array, R_BC: Array, o_B: Array, K: Array, X_W: Array) -> Array:
    """d y / d x (2N, 12) of :func:`landmark_pixels` at the nominal state, x = [dtheta, db, dp, dv]."""
    X = np.asarray(X_W, dtype=float)
    K = np.asarray(K, dtype=float)
    a = (X - p_W) @ R_WB  # rows a_i = R^T (X_i - p)
    hom = ((a - o_B) @ R_BC) @ K.T
    n = len(X)
    u, v, w = hom[:, 0], hom[:, 1], hom[:, 2]
    # d (hom_0 / hom_2, hom_1 / hom_2) / d hom, per landmark (n, 2, 3), then d hom / d r_C = K
    d_hom = np.zeros((n, 2, 3))
    d_hom[:, 0, 0] = d_hom[:, 1, 1] = 1.0 / w
    d_hom[:, 0, 2] = -u / w**2
    d_hom[:, 1, 2] = -v / w**2
    d_rB = d_hom @ K @ R_BC.T  # d y / d r_B (n, 2, 3)
    S_a = np.zeros((n, 3, 3))  # S(a_i)
    S_a[:, 0, 1], S_a[:, 0, 2], S_a[:, 1, 2] = -a[:, 2], a[:, 1], -a[:, 0]
    S_a[:, 1, 0], S_a[:, 2, 0], S_a[:, 2, 1] = a[:, 2], -a[:, 1], a[:, 0]
    H = np.zeros((2 * n, DIM_X))
    H[:, 0:3] = (d_rB @ S_a).reshape(2 * n, 3)
    H[:, 6:9] = (d_rB @ -R_WB.T).reshape(2 * n, 3)
    return H


def position_from_bearings(R_WB: Array, uv: Array, R_BC: Array, o_B: Array, K: Array, X_W: Array) -> Array | None:
    """Least-squares vehicle position p_W from the bearings of >= 2 landmarks given the attitude:
    each camera ray d_i (in W) through X_i gives (I - d_i d_i^T)(X_i - p_C) = 0, p_W = p_C - R_WB o_B.
    None when the rays do not fix a point."""
    rays_C = np.column_stack([np.asarray(uv, dtype=float), np.ones(len(uv))]) @ np.linalg.inv(K).T
    d = rays_C @ (R_WB @ R_BC).T
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    A = np.zeros((3, 3))
    rhs = np.zeros(3)
    for di, Xi in zip(d, np.asarray(X_W, dtype=float), strict=True):
        P = np.eye(3) - np.outer(di, di)
        A += P
        rhs += P @ Xi
    if len(d) < 2 or np.linalg.cond(A) > 1e8:
        return None
    return np.linalg.solve(A, rhs) - R_WB @ o_B


class LandmarkMEKF:
    """The MEKF; ``update_gyro`` per gyro sample, ``update_landmarks`` per frame, in time order. A subclass
    may append error states after the twelve (``dim_x``, with its own prior, transition and injection:
    estimation/position_aware.py)."""

    dim_x = DIM_X

    def __init__(
        self,
        K: Array,
        X_W: Array,
        o_B: Array,
        noise: MEKFNoise = MEKFNoise(),
        R0_WB: Array | None = None,
        prior: MEKFPrior = MEKFPrior(),
    ) -> None:
        for name in ("gyro_noise", "bias_walk", "accel_noise", "pixel_sigma"):
            if not getattr(noise, name) > 0:
                raise ValueError(f"MEKF noise {name} must be > 0 (got {getattr(noise, name)})")
        self.K = np.asarray(K, dtype=float)
        self.X_W = np.asarray(X_W, dtype=float)
        self.o_B = np.asarray(o_B, dtype=float)
        self.noise = noise
        self.R_hat = np.eye(3) if R0_WB is None else np.array(R0_WB, dtype=float)
        self.b_hat = np.zeros(3)
        self.p_hat = np.zeros(3)
        self.v_hat = np.zeros(3)
        self.position_known = False
        self.ekf = ExtendedKalmanFilter(dim_x=self.dim_x, dim_z=2 * len(self.X_W))
        sig = np.repeat([prior.attitude_rad, prior.bias_rad_s, prior.position_m, prior.velocity_m_s], 3)
        self.ekf.P = np.diag(np.concatenate([sig, self.extra_prior_sigmas()]) ** 2)
        self.ekf.x = np.zeros((self.dim_x, 1))
        self._t: float | None = None
        self._omega: Array | None = None
        self.updates = 0
        self.last_residual_px = float("nan")
        """RMS over the coordinates of the pixel innovation z - h(x) [px] of the last update, before it (nan
        before the first; a frame that does not update leaves it)."""
        self._parts: dict[int, tuple[Array, Array]] = {}

    def extra_prior_sigmas(self) -> Array:
        """Initial standard deviations of the error states after the twelve (none here)."""
        return np.zeros(self.dim_x - DIM_X)

    # --- propagation ---------------------------------------------------------------------------------
    def _constant_parts(self, h: float) -> tuple[Array, Array]:
        """(Phi with its attitude block unset, Q) for a step h: both depend on h only (cached by h to
        1 ns: gyro intervals differ only by rounding)."""
        key = round(h * 1e9)
        parts = self._parts.get(key)
        if parts is None:
            n = self.noise
            F = np.eye(DIM_X)
            F[0:3, 3:6] = -h * np.eye(3)
            F[6:9, 9:12] = h * np.eye(3)
            Q = np.zeros((DIM_X, DIM_X))
            Q[0:3, 0:3] = n.gyro_noise**2 * h * np.eye(3)
            Q[3:6, 3:6] = n.bias_walk**2 * h * np.eye(3)
            qa = n.accel_noise**2
            Q[6:9, 6:9] = qa * h**3 / 3.0 * np.eye(3)
            Q[6:9, 9:12] = Q[9:12, 6:9] = qa * h**2 / 2.0 * np.eye(3)
            Q[9:12, 9:12] = qa * h * np.eye(3)
            parts = self._parts[key] = (F, Q)
            if len(self._parts) > 64:  # irregular steps: keep the cache small
                self._parts.pop(next(iter(self._parts)))
        return parts

    def transition(self, omega_bar: Array, h: float) -> tuple[Array, Array, Array]:
        """(Phi, Q) of the error state over a step h [s] with bias-corrected rate omega_bar [rad/s],
        and the attitude increment exp(S(omega_bar h))."""
        E = exp_so3(omega_bar * h)
        F0, Q = self._constant_parts(h)
        F = F0.copy()
        F[0:3, 0:3] = E.T
        return F, Q, E

    def _propagate(self, t: float, omega: Array | None) -> None:
        if self._t is not None and omega is not None and t > self._t:
            h = t - self._t
            self.ekf.F, self.ekf.Q, E = self.transition(omega - self.b_hat, h)
            self.ekf.predict()
            self.R_hat = self.R_hat @ E
            self.p_hat = self.p_hat + self.v_hat * h
        self._t = t if self._t is None else max(self._t, t)

    def update_gyro(self, t: float, omega_r_B: Array) -> MEKFEstimate:
        """Propagate to ``t`` with the sample ``omega_r_B`` (the rate of the interval ending at t)."""
        omega = np.asarray(omega_r_B, dtype=float)
        self._propagate(float(t), omega)
        self._omega = omega
        return self.estimate()

    def estimate(self) -> MEKFEstimate:
        return MEKFEstimate(float(self._t if self._t is not None else 0.0), self.R_hat.copy(), self.b_hat.copy(),
                            self.p_hat.copy(), self.v_hat.copy())

    # --- measurement ---------------------------------------------------------------------------------
    def update_landmarks(self, t: float, uv: Array, valid: Array, R_BC: Array) -> bool:
        """A frame taken at ``t``: undistorted pixels uv (N, 2) of landmarks 0..N-1, ``valid`` (N,)
        which to use, camera mounting R_BC (camera -> body) from the encoders. Returns whether the
        state was updated (False: fewer than two landmarks, or the first frame, which sets p_hat)."""
        t = float(t)
        self._propagate(t, self._omega)
        valid = np.asarray(valid, dtype=bool) & np.isfinite(np.asarray(uv, dtype=float)).all(axis=1)
        if valid.sum() < 2:
            return False
        uv_v = np.asarray(uv, dtype=float)[valid]
        X = self.X_W[valid]
        R_BC = np.asarray(R_BC, dtype=float)
        if not self.position_known:
            p = position_from_bearings(self.R_hat, uv_v, R_BC, self.o_B, self.K, X)
            if p is None:
                return False
            self.p_hat, self.position_known = p, True
            return False
        m = 2 * len(X)
        z = uv_v.reshape(m, 1)
        hx = landmark_pixels(self.R_hat, self.p_hat, R_BC, self.o_B, self.K, X).reshape(m, 1)
        H = np.zeros((m, self.dim_x))
        H[:, :DIM_X] = measurement_jacobian(self.R_hat, self.p_hat, R_BC, self.o_B, self.K, X)
        R = self.noise.pixel_sigma**2 * np.eye(m)
        self.last_residual_px = float(np.sqrt(np.mean((z - hx) ** 2)))
        self.ekf.update(z, lambda _x: H, lambda _x: hx, R=R)
        dx = self.ekf.x
        if dx.shape != (self.dim_x, 1):
            raise AssertionError(f"filterpy returned a state of shape {dx.shape}, not ({self.dim_x}, 1)")
        self.inject(dx[:, 0])
        self.updates += 1
        return True

    def inflate_covariance(self, factor: float) -> None:
        """P <- factor P (a fading memory: the next updates trust the pixels more)."""
        self.ekf.P = self.ekf.P * float(factor)

    def add_covariance(self, start: int, variance: float) -> None:
        """P[start:start+3, start:start+3] += variance I (process noise on one 3-vector of the error state)."""
        P = self.ekf.P.copy()
        P[start:start + 3, start:start + 3] += float(variance) * np.eye(3)
        self.ekf.P = P

    def inject(self, dx: Array) -> None:
        """Move the error state dx (dim_x,) into the nominal state and reset it (with P <- G P G^T); a subclass
        moves its own states after the twelve, then calls this."""
        dtheta = dx[0:3]
        self.R_hat = self.R_hat @ exp_so3(dtheta)
        self.b_hat = self.b_hat + dx[3:6]
        self.p_hat = self.p_hat + dx[6:9]
        self.v_hat = self.v_hat + dx[9:12]
        G = np.eye(self.dim_x)
        G[0:3, 0:3] -= 0.5 * skew(dtheta)
        self.ekf.P = G @ self.ekf.P @ G.T
        self.ekf.x = np.zeros((self.dim_x, 1))
