"""The observer's position-aware attitude measurement in the loop (``observer.measurement = position_aware``,
docs/estimators.md "A position-aware measurement"): the thrust-driven landmark filter of
:mod:`~vision_hover.estimation.position_aware`, compiled (:class:`~vision_hover.estimation.position_filter.
CompiledThrustMEKF`), fed the gyro samples, the commanded thrust and every frame's landmark pixels; for each
full-set frame, the attitude of its bearings against the filter's position (Wahba), which the observer
(6.3)-(6.8) reads instead of Lemma 24's R_m.

One code path online (the onboard estimator) and offline (the estimators study's replay,
:func:`~vision_hover.evaluation.estimator_comparison.run_position_aware`), so both give the same numbers.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from vision_hover.estimation.mekf import MEKFNoise, MEKFPrior
from vision_hover.estimation.position_filter import CompiledThrustMEKF, attitude_from_position_into
from vision_hover.geometry.rotations import project_to_so3

Array = np.ndarray


@dataclass(frozen=True)
class PositionFilterSettings:
    """The gains of the position filter (:class:`~vision_hover.estimation.position_aware.ThrustLandmarkMEKF`'s
    noise densities), its bias prior and its restart gate. Defaults: the point the estimators study picks at
    the ci profile with the external acceleration estimated (docs/estimators.md: held, d = 0 is more accurate
    in the windless simulator, but a constant wind then tilts the estimate by |b|/g).

    ``bias_prior``: the gyro bias's prior standard deviation [rad/s] per axis when the filter starts (mean 0),
    wide so that a large bias is learnt quickly (the observer-domain study spans biases up to 1.5 rad/s); the
    other priors are :class:`~vision_hover.estimation.mekf.MEKFPrior`'s.

    ``fading_gate``: after an update whose pixel innovation (RMS over coordinates) exceeds this many
    ``pixel_sigma``, the covariance is multiplied by (innovation / pixel_sigma)^2 before the next one (a fading
    memory, as a strong tracking filter's): the filter trusts its gyro model (``gyro_noise``, the gyro's own
    density), so an error the model does not have -- a gyro spike, a burst of saturation -- would otherwise be
    corrected over seconds, and the observer fed its position meanwhile.

    ``consistency_gate_deg``, ``consistency_time_s``, ``disturbance_burst``: the thrust model holds only while no
    unmodelled force acts (a gust faster than the disturbance's random walk), and then the filter's tilt errs by about
    |force| / (m g) while its position keeps the image consistent (the tilt-translation ambiguity), so its
    innovation does not show it. Lemma 24's R_m does: it is the image's own attitude, unbiased by any force. The
    rotation between the measurement and R_m is averaged with time constant ``consistency_time_s``; while the
    average exceeds ``consistency_gate_deg`` (released below half of it), the observer is fed R_m itself and the
    external acceleration walks at ``disturbance_burst`` [m/s^2/sqrt(s)] instead of ``disturbance_walk``, so the
    filter learns the force from the pixels' shape, and the measurement returns once it agrees with the image
    again (``disturbance_walk`` = 0, d held: R_m is fed, d stays held).

    ``restart_px``: a filter whose pixel innovation (RMS over coordinates, before its update) exceeds this on
    ``restart_frames`` updates in a row has lost the vehicle (a misidentified pattern, a long outage): it is
    started again from the next full-set frame's R_m."""

    pixel_sigma: float = 0.3
    gyro_noise: float = 2e-4
    bias_walk: float = 1e-5
    accel_noise: float = 0.01
    disturbance_walk: float = 3e-4
    bias_prior: float = 0.5
    fading_gate: float = 3.0
    consistency_gate_deg: float = 0.5
    consistency_time_s: float = 0.5
    disturbance_burst: float = 0.1
    restart_px: float = 20.0
    restart_frames: int = 3

    def noise(self) -> MEKFNoise:
        return MEKFNoise(self.gyro_noise, self.bias_walk, self.accel_noise, self.pixel_sigma)


class ThrustFilter(Protocol):
    """What :class:`PositionAwareMeasurement` needs of its filter (the compiled one, or the filterpy reference
    :class:`~vision_hover.estimation.position_aware.ThrustLandmarkMEKF` in tests)."""

    @property
    def R_hat(self) -> Array: ...
    @property
    def p_hat(self) -> Array: ...
    @property
    def position_known(self) -> bool: ...
    @property
    def last_residual_px(self) -> float: ...
    def inflate_covariance(self, factor: float) -> None: ...
    def add_covariance(self, start: int, variance: float) -> None: ...
    def set_specific_thrust(self, f: float) -> None: ...
    def update_gyro(self, t: float, omega_r_B: Array) -> object: ...
    def update_landmarks(self, t: float, uv: Array, valid: Array, R_BC: Array) -> bool: ...


class PositionAwareMeasurement:
    """The position-aware measurement (module docstring).

    The filter starts at the first full-set frame, from that frame's R_m (Lemma 24: the image's own attitude,
    not the observer's R_hat(0), so the observer's initial error does not reach the filter) and the position of
    its bearings; before, no measurement is given (the observer coasts). Theorem 25 then holds for the observer
    once the filter's position is right (the measurement is R only at the true position): a cascade.

    Calls, in the episode's event order (estimation/onboard_pipeline.py): :meth:`on_frame` per delivered frame,
    :meth:`on_gyro` per gyro sample once the command it precedes is issued."""

    def __init__(self, K: Array, X_W: Array, o_B: Array, settings: PositionFilterSettings | None = None,
                 gravity: float = 9.81, filter_class: Callable[..., ThrustFilter] | None = None) -> None:
        self.K = np.ascontiguousarray(K, dtype=float)
        self.X_W = np.ascontiguousarray(X_W, dtype=float)
        self.o_B = np.ascontiguousarray(o_B, dtype=float)
        self.settings = PositionFilterSettings() if settings is None else settings
        self.gravity = float(gravity)
        self._filter_class = filter_class
        self.filter: ThrustFilter | None = None
        self.specific_thrust = self.gravity
        self.restarts = 0
        self._bad = 0
        self.disagreement = np.zeros(3)
        """The time-averaged rotation vector from R_m to the measurement [rad] (``consistency_*``)."""
        self.inconsistent = False
        self.inconsistent_frames = 0
        """Full-set frames fed R_m because the measurement disagreed with the image."""
        self._t_consistency: float | None = None

    def _start(self, R_m: Array) -> ThrustFilter:
        s = self.settings
        make = CompiledThrustMEKF if self._filter_class is None else self._filter_class
        f: ThrustFilter = make(self.K, self.X_W, self.o_B, s.noise(), project_to_so3(R_m),
                               prior=MEKFPrior(bias_rad_s=s.bias_prior), gravity=self.gravity,
                               disturbance_walk=s.disturbance_walk)
        f.set_specific_thrust(self.specific_thrust)
        self._bad = 0
        self.disagreement, self.inconsistent, self._t_consistency = np.zeros(3), False, None  # a new filter's own
        return f

    def on_gyro(self, t: float, omega_r_B: Array, specific_thrust: float) -> None:
        """Propagate to ``t`` with the gyro sample of the interval ending at t and the thrust held over it, then
        hold ``specific_thrust`` = T / m [m/s^2] (the command just issued) for what follows."""
        f = self.filter
        if f is not None:
            if isinstance(f, CompiledThrustMEKF):
                f.propagate(t, omega_r_B, self.specific_thrust)
            else:
                f.update_gyro(t, omega_r_B)
            f.set_specific_thrust(float(specific_thrust))
        self.specific_thrust = float(specific_thrust)

    def on_frame(self, t: float, uv: Array, valid: Array, R_BC: Array, R_m: Array | None) -> Array | None:
        """A frame taken at ``t``: undistorted pixels uv (N, 2), ``valid`` (N,), the mounting R_BC from the
        encoders, and the frame's R_m where it has the full set (None: not). Returns the measurement R_WB for a
        full-set frame (None for the others, before the filter has started, and when it restarts)."""
        f = self.filter
        if f is None:
            if R_m is None:
                return None
            f = self.filter = self._start(R_m)
        if f.update_landmarks(t, uv, valid, R_BC):
            ratio = f.last_residual_px / self.settings.pixel_sigma
            if ratio > self.settings.fading_gate:
                f.inflate_covariance(ratio * ratio)
            if f.last_residual_px > self.settings.restart_px:
                self._bad += 1
                if self._bad >= self.settings.restart_frames:
                    self.filter, self.restarts = None, self.restarts + 1
                    return None
            else:
                self._bad = 0
        if R_m is None or not f.position_known:
            return None
        R = np.empty((3, 3))
        attitude_from_position_into(np.ascontiguousarray(uv, dtype=float), self.K,
                                    np.ascontiguousarray(R_BC, dtype=float), self.X_W,
                                    np.ascontiguousarray(f.p_hat, dtype=float), self.o_B,
                                    np.ascontiguousarray(f.R_hat, dtype=float), R)
        return R_m if self._check_consistency(t, R, R_m) else R

    def _check_consistency(self, t: float, R: Array, R_m: Array) -> bool:
        """Average the rotation from R_m to the measurement R; True while it exceeds the gate (module docstring;
        the filter's disturbance then walks fast)."""
        s = self.settings
        D = R_m.T @ R
        delta = 0.5 * np.array([D[2, 1] - D[1, 2], D[0, 2] - D[2, 0], D[1, 0] - D[0, 1]])  # small angle
        dt = 0.0 if self._t_consistency is None else min(max(t - self._t_consistency, 0.0), s.consistency_time_s)
        self._t_consistency = t
        self.disagreement += (dt / s.consistency_time_s) * (delta - self.disagreement)
        size = np.rad2deg(float(np.linalg.norm(self.disagreement)))
        gate = s.consistency_gate_deg
        self.inconsistent = size > (0.5 * gate if self.inconsistent else gate)
        if self.inconsistent:
            self.inconsistent_frames += 1
            f = self.filter
            if f is not None and s.disturbance_walk > 0:
                f.add_covariance(12, s.disturbance_burst**2 * dt)
        return self.inconsistent
