"""Mahony-type complementary filter with gyro-bias estimation, a baseline for the observer (6.3)-(6.8).

After Mahony, Hamel and Pflimlin, "Nonlinear complementary filters on the special orthogonal
group", IEEE Trans. Automatic Control 53(5), 2008 (their passive filter, Sec. IV, and explicit
filter, Sec. V):

    Omega_hat = Omega_y - b_hat + k_P omega_mes,   R_hat' = R_hat S(Omega_hat),   b_hat' = -k_I omega_mes

- passive, from an attitude measurement R_y (here R_m of Section 6.2.1):
  omega_mes = vex(P_a(R_hat^T R_y)), P_a(M) = (M - M^T) / 2;
- explicit, from unit vectors v_i measured in B of known inertial directions v0_i (here the Lemma 24
  readings of the landmarks, rotated into B by the gimbal), weights k_i summing to 1:
  omega_mes = sum_i k_i v_i x v_hat_i, v_hat_i = R_hat^T v0_i.

For small errors R = R_hat exp(-S(theta)) both give omega_mes ~ -M theta (passive: M = I; explicit:
M = sum_i k_i (I - v_i v_i^T)), so theta' ~ -k_P M theta - b_tilde, b_tilde' ~ k_I M theta.

The passive filter is the observer's law with k_P = 2 k_omega, k_I = 2 k_b (the observer's
s_omega = S^-1(R_m^T R_hat - R_hat^T R_m) = -2 omega_mes): what tells them apart is the
discretisation below and the gains.

Discretisation (docs/estimators.md): between events the state is propagated with the exponential
map, R_hat <- R_hat exp(S((omega - b_hat) h)), where a gyro sample at t_k supplies the rate of the
interval that ends at t_k (as the observer and the gyro-only baseline integrate). A measurement
taken at t_m is applied at t_m: the state is first propagated to t_m with the latest gyro sample,
then corrected once, R_hat <- R_hat exp(S(k_P d omega_mes)), b_hat <- b_hat - k_I d omega_mes, with
d the time since the previous measurement (at most ``max_measurement_age_s``; 0 for the first
one): the continuous law with the correction held over the measurement interval. Inputs: rates
[rad/s] in B, rotations B -> W, times [s].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vision_hover.geometry.rotations import exp_so3

Array = np.ndarray


@dataclass(frozen=True)
class ComplementaryEstimate:
    """Filter output at time t [s]: R_WB and the gyro bias estimate b_hat [rad/s] in B."""

    t: float
    R_WB: Array
    bias_B: Array


def omega_mes_attitude(R_hat: Array, R_y: Array) -> Array:
    """Passive filter: vex(P_a(R_hat^T R_y))."""
    M = R_hat.T @ R_y
    return 0.5 * np.array([M[2, 1] - M[1, 2], M[0, 2] - M[2, 0], M[1, 0] - M[0, 1]])


def omega_mes_vectors(R_hat: Array, v_B: Array, v0_W: Array, weights: Array) -> Array:
    """Explicit filter: sum_i k_i v_i x (R_hat^T v0_i), for v_B, v0_W (N, 3) and weights (N,)."""
    v_hat = np.asarray(v0_W, dtype=float) @ R_hat  # rows: (R_hat^T v0_i)^T
    return np.asarray(weights, dtype=float) @ np.cross(np.asarray(v_B, dtype=float), v_hat)


class ComplementaryFilter:
    """The passive/explicit complementary filter; ``update_gyro`` per gyro sample, ``update_attitude``
    or ``update_vectors`` per measurement, all in time order."""

    def __init__(
        self,
        k_P: float,
        k_I: float,
        R0_WB: Array | None = None,
        b0_B: Array | None = None,
        max_measurement_age_s: float = 0.5,
    ) -> None:
        if not (k_P >= 0 and k_I >= 0):
            raise ValueError(f"complementary filter gains must be >= 0 (k_P = {k_P}, k_I = {k_I})")
        self.k_P, self.k_I = float(k_P), float(k_I)
        self.R_hat = np.eye(3) if R0_WB is None else np.array(R0_WB, dtype=float)
        self.b_hat = np.zeros(3) if b0_B is None else np.array(b0_B, dtype=float)
        self.max_age = float(max_measurement_age_s)
        self._t: float | None = None
        self._omega: Array | None = None  # the latest gyro sample
        self._t_meas: float | None = None

    def _propagate(self, t: float, omega: Array | None) -> None:
        if self._t is not None and omega is not None and t > self._t:
            self.R_hat = self.R_hat @ exp_so3((omega - self.b_hat) * (t - self._t))
        self._t = t if self._t is None else max(self._t, t)

    def update_gyro(self, t: float, omega_r_B: Array) -> ComplementaryEstimate:
        """Propagate to ``t`` with the sample ``omega_r_B`` (the rate of the interval ending at t)."""
        omega = np.asarray(omega_r_B, dtype=float)
        self._propagate(float(t), omega)
        self._omega = omega
        return ComplementaryEstimate(float(t), self.R_hat.copy(), self.b_hat.copy())

    def _correct(self, t: float, omega_mes: Array) -> None:
        d = 0.0 if self._t_meas is None else min(max(t - self._t_meas, 0.0), self.max_age)
        self._t_meas = t
        if d > 0.0:
            self.R_hat = self.R_hat @ exp_so3(self.k_P * d * omega_mes)
            self.b_hat = self.b_hat - self.k_I * d * omega_mes

    def update_attitude(self, t: float, R_y_WB: Array) -> None:
        """Passive filter: an attitude measurement R_y (B -> W) taken at ``t``."""
        t = float(t)
        self._propagate(t, self._omega)
        self._correct(t, omega_mes_attitude(self.R_hat, np.asarray(R_y_WB, dtype=float)))

    def update_vectors(self, t: float, v_B: Array, v0_W: Array, weights: Array | None = None) -> None:
        """Explicit filter: unit vectors v_B (N, 3) measured in B at ``t`` of the known inertial unit
        vectors v0_W (N, 3); ``weights`` (N,) default equal, normalized to sum 1."""
        t = float(t)
        v_B = np.asarray(v_B, dtype=float)
        w = np.ones(len(v_B)) if weights is None else np.asarray(weights, dtype=float)
        if v_B.shape != np.shape(v0_W) or v_B.ndim != 2 or v_B.shape[1] != 3 or w.shape != (len(v_B),):
            raise ValueError(f"update_vectors needs v_B, v0_W of shape (N, 3) and weights (N,), got "
                             f"{v_B.shape}, {np.shape(v0_W)}, {w.shape}")
        self._propagate(t, self._omega)
        self._correct(t, omega_mes_vectors(self.R_hat, v_B, v0_W, w / w.sum()))
