"""Landing maneuvers FF -> TLs -> TL -> LL of Section 5.5.1 (parametric families).

- FF approach: a horizontal line at constant speed, theta* = 0, F1* = F2* = m g / 2.
- TLs -> TL: alpha*(t) = alpha0 + v_a t - a_a t^2, theta* = theta0, chosen at the switch
  from the measured alpha, alphadot ("a set of maneuvers ... to cover the region of
  possible initial conditions"); a_a = v_a^2 / (4 (alpha_f - alpha0)) puts the halt at
  alpha_f (the printed a_a = v_a^2 / (alpha_f - alpha0) halts at a quarter of that
  distance; docs/chapter5.md). Inputs by dynamic inversion of (5.5) with mu0.
- TL -> LL: theta*(t) = theta0 - v_theta t (5.18) down to -beta; F2* falls linearly to a
  small positive value and F1* balances the gravity moment about A (corrected (5.8)),
  so T* = F1* + F2* decreases. T* cannot reach zero before LL while both motors stay
  >= F_min (docs/chapter5.md); the integrators (5.11) bring T to zero in LL.
- LL: F* ramps from the touchdown forces to 0 (motors off through (5.12)).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vision_hover.hybrid.model import (
    Mode,
    h_alpha,
    h_theta,
    motors_from_thrust_torque,
    motors_from_virtual,
)
from vision_hover.hybrid.params import Terrain, Vehicle
from vision_hover.hybrid.reference import Maneuver, sampled_maneuver
from vision_hover.hybrid.simulator import Measurement

Array = np.ndarray


@dataclass(frozen=True)
class LandingSpec:
    """Parameters of the landing family (Section 5.5)."""

    x0: float             # m, start of the horizontal approach
    z0: float             # m, altitude of the approach line
    speed: float          # m/s, approach speed v_y > 0 (towards the up-slope side)
    alpha_stop: float     # m, where gear A must halt on the slope
    theta0: float         # rad, tilt while sliding (7.5 deg in the thesis)
    v_theta: float        # rad/s, levelling rate (5.18)
    F2_end: float         # N, motor-2 force when gear B touches
    approach_time: float  # s, length of the approach reference
    tilt_time: float = 1.0  # s, blend of theta* from touchdown to theta0


def approach(v: Vehicle, spec: LandingSpec) -> Maneuver:
    """FF -> TLs: the horizontal line x* = x0 + v t, z* = z0, theta* = 0, F* = m g / 2."""
    t = np.array([0.0, spec.approach_time])
    x = np.array([[spec.x0, spec.z0, 0, spec.speed, 0, 0],
                  [spec.x0 + spec.speed * spec.approach_time, spec.z0, 0, spec.speed, 0, 0]])
    xdot = np.array([[spec.speed, 0, 0, 0, 0, 0]] * 2)
    u = np.full((2, 2), v.weight / 2)
    return sampled_maneuver(Mode.FF, Mode.TLs, t, x, u, xdot)


def slide_to_halt(v: Vehicle, ter0: Terrain, spec: LandingSpec, alpha0: float, v_alpha: float,
                  theta_start: float, n: int = 41) -> Maneuver:
    """TLs -> TL from (alpha0, v_alpha, theta_start): constant deceleration to a halt at
    alpha_stop; theta* blends from the touchdown tilt to theta0 over ``spec.tilt_time``
    (smoothstep), so the family also covers the touchdown attitude."""
    dist = max(spec.alpha_stop - alpha0, 1e-3)
    v_alpha = max(v_alpha, 0.02)
    a_alpha = v_alpha**2 / (4.0 * dist)
    tf = v_alpha / (2.0 * a_alpha)
    t = np.linspace(0.0, tf, n)
    alpha = alpha0 + v_alpha * t - a_alpha * t**2
    ad = v_alpha - 2.0 * a_alpha * t
    add = np.full(n, -2.0 * a_alpha)
    Tb = min(spec.tilt_time, tf)
    sb = np.clip(t / Tb, 0.0, 1.0)
    dth = spec.theta0 - theta_start
    th = theta_start + dth * (3 * sb**2 - 2 * sb**3)
    thd = np.where(t < Tb, dth * (6 * sb - 6 * sb**2) / Tb, 0.0)
    thdd = np.where(t < Tb, dth * (6 - 12 * sb) / Tb**2, 0.0)
    Fa = add - h_alpha(v, ter0, th, thd, ter0.mu, 1.0)
    Ft = thdd - h_theta(v, ter0, th, thd, ter0.mu, 1.0)
    F1, F2 = motors_from_virtual(v, ter0, th, Fa, Ft, ter0.mu, 1.0)
    x = np.stack([alpha, th, ad, thd], axis=1)
    xdot = np.stack([ad, thd, add, thdd], axis=1)
    return sampled_maneuver(Mode.TLs, Mode.TL, t, x, np.stack([F1, F2], axis=1), xdot)


def level_down(v: Vehicle, ter0: Terrain, spec: LandingSpec, theta_start: float, F2_start: float,
               n: int = 21) -> Maneuver:
    """TL -> LL: (5.18) with F2* falling linearly and F1* holding the moment about A."""
    tf = max((theta_start + ter0.beta) / spec.v_theta, 1e-3)
    t = np.linspace(0.0, tf, n)
    th = theta_start - spec.v_theta * t
    F2 = F2_start + (spec.F2_end - F2_start) * t / tf
    tau_A = v.weight * v.ell * np.cos(th + v.gamma)          # thetadd* = 0
    F1 = (tau_A + F2 * (v.r - v.l_g)) / (v.r + v.l_g)
    F1, F2 = motors_from_thrust_torque(v, F1 + F2, tau_A)
    x = np.stack([th, np.full(n, -spec.v_theta)], axis=1)
    xdot = np.stack([np.full(n, -spec.v_theta), np.zeros(n)], axis=1)
    return sampled_maneuver(Mode.TL, Mode.LL, t, x, np.stack([F1, F2], axis=1), xdot,
                            hold_after=0.0)


def motors_off(F_start: Array, duration: float = 1.0) -> Maneuver:
    """LL: F* falls linearly from the forces at touchdown to 0 (then 0), v* = -F_start / T."""
    t = np.array([0.0, duration])
    x = np.array([F_start, np.zeros(2)])
    rate = np.array([-np.asarray(F_start) / duration] * 2)
    return sampled_maneuver(Mode.LL, Mode.LL, t, x, rate, rate, hold_after=0.0)


class LandingPlanner:
    """Builds each landing maneuver when its mode is entered (Section 5.5.1)."""

    def __init__(self, v: Vehicle, ter_nominal: Terrain, spec: LandingSpec) -> None:
        self.v, self.ter0, self.spec = v, ter_nominal, spec

    def __call__(self, mode: Mode, meas: Measurement, last_F: Array) -> Maneuver | None:
        if mode is Mode.FF:
            return approach(self.v, self.spec)
        if mode is Mode.TLs:
            return slide_to_halt(self.v, self.ter0, self.spec, float(meas.y[0]), float(meas.y[3]),
                                 float(meas.y[2]))
        if mode is Mode.TL:
            return level_down(self.v, self.ter0, self.spec, self.spec.theta0, float(last_F[1]))
        if mode.landed:
            return motors_off(meas.y[6:8].copy())
        return None
