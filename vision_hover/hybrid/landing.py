"""Landing maneuvers FF -> TLs -> TL -> LL of Section 5.5.1 (parametric families).

- FF approach: a horizontal line at constant speed, theta* = 0, F1* = F2* = m g / 2.
- TLs -> TL: alpha*(t) = alpha0 + v_a t - a_a t^2, theta* = theta0, chosen at the switch
  from the measured alpha, alphadot ("a set of maneuvers ... to cover the region of
  possible initial conditions"); a_a = v_a^2 / (4 (alpha_f - alpha0)) puts the halt at
  alpha_f (the printed a_a = v_a^2 / (alpha_f - alpha0) halts at a quarter of that
  distance; docs/chapter5.md). Inputs by dynamic inversion of (5.5) with mu0.
- TL -> LL: theta*(t) = theta0 - v_theta t (5.18), entered from the measured (theta,
  thetadot) at the halt through a smoothstep blend of the rate over ``rate_blend`` s
  (0: the printed step of thetadot* from 0 to -v_theta), down to ``level_past`` rad past
  the touchdown of B (theta = -beta), still accelerating by ``touchdown_decel`` there so
  the commanded torque about A is below the gravity moment when B lands (the LL guard
  F_tau > 0, the lift of B, stays (J + m l^2) touchdown_decel away); F2* falls linearly to a small positive value and
  F1* gives the moment about A that the reference's thetadd* needs (corrected (5.8)), so
  T* = F1* + F2* decreases. T* cannot reach zero before LL while both motors stay >= F_min
  (docs/chapter5.md); the integrators (5.11) bring T to zero in LL. Why the blend: the
  printed ramp asks for a rate step that the TL law's printed gains (natural frequency
  sqrt(K_P) = 1.7 rad/s) turn into a 0.37 rad lag (docs/chapter5.md, "The landing's TL
  tube").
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
    tl_inertia,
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
    rate_blend: float = 0.0  # s, smoothstep of thetadot* into -v_theta (0: (5.18) as printed)
    level_past: float = 0.0  # rad, theta* ends this far past the touchdown of B (-beta)
    touchdown_decel: float = 0.0  # rad/s^2, thetadd* = -this after the blend: F_tau < 0 at touchdown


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


def level_angle(theta_start: float, rate_start: float, v_theta: float, blend: float, t: Array,
                decel: float = 0.0) -> tuple[Array, Array, Array]:
    """(theta*, thetadot*, thetadd*) of the TL -> LL reference at times ``t``: the rate goes
    from ``rate_start`` to -v_theta along a smoothstep over ``blend`` s, then stays (5.18),
    less ``decel`` (t - blend) (a constant angular acceleration -decel after the blend)."""
    t = np.asarray(t, float)
    if blend <= 0.0:
        th, thd, thdd = theta_start - v_theta * t, np.full(t.shape, -v_theta), np.zeros(t.shape)
    else:
        dv = -v_theta - rate_start
        s = np.clip(t / blend, 0.0, 1.0)
        inside = t < blend
        area = np.where(inside, blend * (s**3 - 0.5 * s**4), t - 0.5 * blend)  # int_0^t smoothstep
        th = theta_start + rate_start * t + dv * area
        thd = rate_start + dv * (3 * s**2 - 2 * s**3)
        thdd = np.where(inside, dv * (6 * s - 6 * s**2) / blend, 0.0)
    late = np.maximum(t - max(blend, 0.0), 0.0)
    return (th - 0.5 * decel * late**2, thd - decel * late,
            np.where(t >= max(blend, 0.0), thdd - decel, thdd))


def level_time(theta_start: float, rate_start: float, v_theta: float, blend: float, theta_end: float,
               decel: float = 0.0) -> float:
    """When :func:`level_angle` reaches ``theta_end`` (< theta_start), by bisection."""
    lo, hi = 0.0, blend + (theta_start - theta_end + abs(rate_start) * blend) / v_theta + 1.0
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        if level_angle(theta_start, rate_start, v_theta, blend, np.array([mid]), decel)[0][0] > theta_end:
            lo = mid
        else:
            hi = mid
    return max(hi, 1e-3)


def level_down(v: Vehicle, ter0: Terrain, spec: LandingSpec, theta_start: float, F2_start: float,
               rate_start: float = 0.0, n: int = 41) -> Maneuver:
    """TL -> LL: (5.18) entered through the rate blend; F2* falls linearly and F1* gives the
    torque about A of (J + m l^2) thetadd* + m g l cos(theta* + gamma)."""
    theta_end = -ter0.beta - spec.level_past
    tf = level_time(theta_start, rate_start, spec.v_theta, spec.rate_blend, theta_end, spec.touchdown_decel)
    t = np.union1d(np.linspace(0.0, tf, n), np.linspace(0.0, min(spec.rate_blend, tf), n // 2))
    th, thd, thdd = level_angle(theta_start, rate_start, spec.v_theta, spec.rate_blend, t, spec.touchdown_decel)
    F2 = F2_start + (spec.F2_end - F2_start) * t / tf
    tau_A = tl_inertia(v) * thdd + v.weight * v.ell * np.cos(th + v.gamma)
    F1 = (tau_A + F2 * (v.r - v.l_g)) / (v.r + v.l_g)
    F1, F2 = motors_from_thrust_torque(v, F1 + F2, tau_A)
    x = np.stack([th, thd], axis=1)
    xdot = np.stack([thd, thdd], axis=1)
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
            return level_down(self.v, self.ter0, self.spec, float(meas.y[2]), float(last_F[1]),
                              rate_start=float(meas.y[5]))
        if mode.landed:
            return motors_off(meas.y[6:8].copy())
        return None
