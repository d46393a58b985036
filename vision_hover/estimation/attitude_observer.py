"""Nonlinear attitude observer with gyro-bias estimation, (6.3)-(6.9) (after [BCV+11]).

    R_hat' = R_hat S(omega_hat)                          (6.3)
    omega_hat = omega_r - b_hat - k_omega s_omega        (6.7)
    b_hat' = k_b s_omega                                 (6.8)
    s_omega = S^-1(R_m^T R_hat - R_hat^T R_m),  R_m = {}^I_C R {}^B_C R^T   (Section 6.2.1)

where {}^I_C R comes from the image only (:mod:`landmark_attitude`), and {}^B_C R from
the gimbal encoders (6.1). Frames: R_WB (body -> world) and body rates in the simulator
body frame; the observer is frame-agnostic, so no conversion is needed.

Multi-rate implementation (docs/observer.md): the observer integrates (6.3) and (6.8)
at the gyro rate with the exponential map. An image measurement R_m(t_k) arrives at
the camera rate; between frames it is carried forward with the bias-corrected gyro
increments, so s_omega compares like with like. When no full landmark set has been
seen for ``max_measurement_age_s`` the correction is off and the observer coasts on gyros.

Gain schedule (:class:`GainSchedule`, docs/observer.md): constant gains on each of two pieces, the
acquisition gains until ``t_switch`` (large errors, an unknown bias) and lower steady gains after
(less image noise let through). Theorem 25 holds on each piece for its own V_R; the schedule converges
if (6.10) holds at t_0 with the first k_b and at the switch with the second, which
:func:`schedule_condition` guarantees from t_0 alone.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from vision_hover.estimation.small_linalg import observer_step
from vision_hover.geometry.rotations import exp_so3, vee
from vision_hover.messages import AttitudeEstimate

Array = np.ndarray


def s_omega(R_meas: Array, R_hat: Array) -> Array:
    """The feedback term s_omega = S^-1(R_m^T R_hat - R_hat^T R_m), with R_m measuring R."""
    return vee(R_meas.T @ R_hat - R_hat.T @ R_meas)


def observer_step_reference(R_hat: Array, b_hat: Array, R_meas: Array | None, omega_r: Array, dt: float,
                            dt_meas: float, k_omega: float, k_b: float) -> tuple[Array, Array, Array | None]:
    """One gyro step of the observer as the thesis writes it, in plain numpy: the readable reference of
    the compiled :func:`~vision_hover.estimation.small_linalg.observer_step` (tested equal to 1e-12,
    tests/test_small_linalg.py). With a measurement R_m (None: coasting, s_omega = 0):

        s_omega   = S^-1(R_m^T R_hat - R_hat^T R_m)              (Section 6.2.1)
        omega_hat = omega_r - b_hat - k_omega s_omega             (6.7)
        R_hat    <- R_hat exp(S(omega_hat) dt)                    (6.3), exact for omega_hat held over dt
        b_hat    <- b_hat + k_b s_omega dt                        (6.8), Euler
        R_m      <- R_m exp(S(omega_r - b_hat) dt_meas)           the measurement carried with the gyros

    Returns (R_hat, b_hat, R_m) after the step."""
    s = np.zeros(3) if R_meas is None else s_omega(R_meas, R_hat)
    R_next = R_hat @ exp_so3((omega_r - b_hat - k_omega * s) * dt)
    b_next = b_hat + k_b * s * dt
    R_m_next = None if R_meas is None else R_meas @ exp_so3((omega_r - b_next) * max(dt_meas, 0.0))
    return R_next, b_next, R_m_next


def lyapunov_V_R(R_true: Array, R_hat: Array, b_true: Array, b_hat: Array, k_b: float) -> float:
    """V_R = tr(I - R_tilde) + |b_tilde|^2 / (2 k_b), R_tilde = R_hat R^T (Section 6.2.1)."""
    R_tilde = R_hat @ R_true.T
    b_tilde = np.asarray(b_hat) - np.asarray(b_true)
    return float(np.trace(np.eye(3) - R_tilde) + b_tilde @ b_tilde / (2.0 * k_b))


def condition_6_10(R_tilde: Array, b_tilde: Array, k_b: float) -> float:
    """The left side of (6.10) over its bound, |b~|^2 / (8 - |R~ - I|_F^2) / k_b: Theorem 25 holds from
    (R~, b~) where this is below 1 (inf where |R~ - I|_F^2 >= 8)."""
    room = 8.0 - float(np.sum((np.asarray(R_tilde) - np.eye(3)) ** 2))
    b_sq = float(np.dot(b_tilde, b_tilde))
    return np.inf if room <= 0.0 else b_sq / room / float(k_b)


@dataclass(frozen=True)
class GainSchedule:
    """Two pieces of constant gains: the observer's own (k_omega, k_b) before ``t_switch`` [s, on the
    observer's clock], these (k_omega, k_b) from the first gyro update at t >= t_switch on.

    Theorem 25 on each piece: on [t_0, t_switch) V_1 = tr(I - R~) + |b~|^2 / (2 k_b1) is non-increasing
    (V_1' = -k_omega1 |s_omega|^2), so at the switch tr(I - R~) <= V_1(t_0) and |b~|^2 <= 2 k_b1 V_1(t_0);
    the second piece is Theorem 25 started at t_switch, and it converges if (6.10) holds there with k_b2:
    |b~|^2 < k_b2 (8 - 2 tr(I - R~)). Both bounds are linear in tr(I - R~) in [0, V_1(t_0)], so (6.10) at the
    switch holds whatever t_switch and whatever the convergence rate of the first piece if
    V_1(t_0) < 4 min(1, k_b2 / k_b1) (:func:`schedule_condition`); V_2 is non-increasing after the switch."""

    t_switch: float
    k_omega: float
    k_b: float

    def __post_init__(self) -> None:
        if not (np.isfinite(self.t_switch) and self.k_omega > 0 and self.k_b > 0):
            raise ValueError(f"GainSchedule needs a finite t_switch and positive gains, not {self}")


def schedule_condition(R_tilde0: Array, b_tilde0: Array, k_b: float, k_b_after: float) -> float:
    """V_1(t_0) / (4 min(1, k_b_after / k_b)): below 1, (6.10) holds at t_0 with k_b and at any switch time
    with k_b_after (:class:`GainSchedule`), so the scheduled observer converges (Theorem 25 on each piece)."""
    R_tilde0 = np.asarray(R_tilde0, dtype=float)
    b_tilde0 = np.asarray(b_tilde0, dtype=float)
    V1 = float(np.trace(np.eye(3) - R_tilde0) + b_tilde0 @ b_tilde0 / (2.0 * k_b))
    return V1 / (4.0 * min(1.0, float(k_b_after) / float(k_b)))


_R_HAT, _B_HAT, _R_MEAS, _T_PREV, _T_MEAS, _HAS_MEAS, _K_OMEGA, _K_B = (
    slice(0, 9), slice(9, 12), slice(12, 21), 21, 22, 23, 24, 25)
"""The observer's packed state (26,): R_hat (row-major), b_hat, R_m, the previous gyro time (NaN before the
first), the measurement's time, whether there is one (1.0) or not, the gains in force (k_omega, k_b)."""


@njit(cache=True, error_model="numpy")
def observer_gyro_update(state: Array, schedule: Array, t: float, omega_r: Array, R_out: Array, b_out: Array,
                         w_out: Array) -> bool:  # pragma: no cover - compiled
    """:meth:`AttitudeObserver.update_gyro` on the packed state (in place): the schedule's gains where
    t >= its switch (``schedule`` (4,): t_switch (inf: none), k_omega, k_b, and the measurement's maximum
    age), the correction on where a measurement younger than that is held, one :func:`observer_step`
    from the previous gyro time; writes R_hat, b_hat and the bias-corrected rate omega_r - b_hat into the
    outputs and returns whether the step was corrected."""
    if t >= schedule[0]:
        state[_K_OMEGA], state[_K_B] = schedule[1], schedule[2]
    carry = state[_HAS_MEAS] != 0.0
    t_meas = state[_T_MEAS]
    corrected = carry and (t - t_meas) <= schedule[3]
    R_hat = state[0:9].reshape((3, 3))
    if not math.isnan(state[_T_PREV]):
        dt = t - state[_T_PREV]
        R_meas = state[12:21].reshape((3, 3)) if carry else R_hat
        R_meas_new = np.empty((3, 3))
        observer_step(R_hat, state[9:12], R_meas, omega_r, dt, min(dt, t - t_meas), state[_K_OMEGA], state[_K_B],
                      corrected, carry, R_out, b_out, R_meas_new)
        state[0:9] = R_out.reshape(9)
        state[9:12] = b_out
        if carry:  # the measurement carried forward to t with the corrected gyro
            state[12:21] = R_meas_new.reshape(9)
    else:
        R_out[:, :] = R_hat
        b_out[:] = state[9:12]
    state[_T_PREV] = t
    for i in range(3):
        w_out[i] = omega_r[i] - b_out[i]
    return corrected


class AttitudeObserver:
    """The observer (6.3)-(6.8); ``update_gyro`` at the gyro rate, ``update_image`` per frame; with a
    :class:`GainSchedule`, the gains (k_omega, k_b) are the schedule's from its switch time on."""

    def __init__(
        self,
        k_omega: float,
        k_b: float,
        R0_WB: Array | None = None,
        b0_B: Array | None = None,
        max_measurement_age_s: float = 0.5,
        schedule: GainSchedule | None = None,
    ) -> None:
        self.schedule = schedule
        self.max_age = float(max_measurement_age_s)
        self._state = np.zeros(26)
        self._state[_R_HAT] = (np.eye(3) if R0_WB is None else np.asarray(R0_WB, dtype=float)).reshape(9)
        self._state[_B_HAT] = np.zeros(3) if b0_B is None else np.asarray(b0_B, dtype=float)
        self._state[_T_PREV], self._state[_T_MEAS] = np.nan, -np.inf
        self._state[_K_OMEGA], self._state[_K_B] = float(k_omega), float(k_b)
        s = schedule
        self._schedule = np.array([np.inf, 0.0, 0.0, self.max_age] if s is None
                                  else [s.t_switch, s.k_omega, s.k_b, self.max_age], dtype=float)

    @property
    def R_hat(self) -> Array:
        """The attitude estimate R_hat (a copy)."""
        return self._state[_R_HAT].reshape(3, 3).copy()

    @property
    def b_hat(self) -> Array:
        """The bias estimate b_hat (a copy)."""
        return self._state[_B_HAT].copy()

    @property
    def k_omega(self) -> float:
        """The gain k_omega in force (the schedule's after its switch)."""
        return float(self._state[_K_OMEGA])

    @property
    def k_b(self) -> float:
        """The gain k_b in force (the schedule's after its switch)."""
        return float(self._state[_K_B])

    @property
    def packed(self) -> tuple[Array, Array]:
        """(state, schedule) as :func:`observer_gyro_update` takes them, for a caller that runs the step inside
        its own compiled call (the vision loop's gyro event); the step advances ``state`` in place."""
        return self._state, self._schedule

    def update_image(self, t: float, R_meas_WB: Array) -> None:
        """A new attitude measurement R_m from a frame with a full landmark set, taken at t."""
        self._state[_R_MEAS] = np.asarray(R_meas_WB, dtype=float).reshape(9)
        self._state[_T_MEAS], self._state[_HAS_MEAS] = float(t), 1.0

    def drop_image(self) -> None:
        """Forget the last image measurement (e.g. after a frame with ids in doubt)."""
        self._state[_HAS_MEAS] = 0.0

    def update_gyro(self, t: float, omega_r_B: Array) -> AttitudeEstimate:
        """Integrate the observer from the previous gyro sample to ``t`` with rate omega_r
        (one compiled step of (6.3), (6.7), (6.8): :func:`observer_gyro_update` with
        :func:`small_linalg.observer_step`), with the gains of the schedule's second piece where t >= its
        t_switch."""
        t = float(t)
        R, b, w = np.empty((3, 3)), np.empty(3), np.empty(3)
        corrected = observer_gyro_update(self._state, self._schedule, t, np.asarray(omega_r_B, dtype=float), R, b, w)
        return AttitudeEstimate(t, R, b, w, bool(corrected))
