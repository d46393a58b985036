"""Low-level controllers of Section 5.3.3, one per operating mode: (5.12)-(5.17).

Each maps a measurement and the active reference maneuver (at maneuver time tau) to a
held :class:`~vision_hover.hybrid.simulator.Command`. The inverse input maps use the
nominal friction mu0 (the true mu is unknown to the controller).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vision_hover.geometry import sigma
from vision_hover.hybrid.model import (
    Mode,
    motors_from_thrust_torque,
    motors_from_virtual,
    normal_force,
    thrust_and_torque,
    tl_inertia,
    virtual_inputs,
)
from vision_hover.hybrid.params import Terrain, Vehicle
from vision_hover.hybrid.reference import Maneuver
from vision_hover.hybrid.simulator import Command

Array = np.ndarray


def tracked_state(mode: Mode, y: Array) -> Array:
    """The state xi a mode's maneuver tracks, taken from a native 8-vector (see reference.py)."""
    if mode.landed:
        return y[6:8].copy()
    if mode is Mode.TL:
        return y[[2, 5]].copy()
    if mode is Mode.TLs:
        return y[[0, 2, 3, 5]].copy()
    return y[:6].copy()


@dataclass(frozen=True)
class LLController:
    """(5.12): v = -k (F - F*) + v*, on the input integrators (5.11)."""

    k: float

    def __call__(self, y: Array, s: float, ref: Maneuver, tau: float) -> Command:
        x_ref, u_ref, _ = ref(tau)
        if tau > ref.t_f:
            u_ref = np.zeros(2)
        return Command(-self.k * (y[6:8] - x_ref) + u_ref, rate=True)


@dataclass(frozen=True)
class TLController:
    """(5.13) on the corrected TL dynamics thetadd = F_theta + h_theta^TL.

    F_theta := tau_A(F) / (J + m l^2) (the motors' torque about A over the pivot inertia),
    F_theta* from the reference forces; the total thrust is kept at the reference's,
    T = T*, and (F1, F2) = M^-1 (T*, (J + m l^2) F_theta). Where a motor would leave
    [F_min, F_max] the torque is saturated, not the thrust: both motors stay in bounds at
    T = T*. (Clipping one motor in the plant instead raises T, which unloads gear A and
    moves the slip guard towards the noise: docs/chapter5.md, "Guard margins and noise".)
    """

    v: Vehicle
    Kp: float
    Kd: float

    def __call__(self, y: Array, s: float, ref: Maneuver, tau: float) -> Command:
        (th_r, thd_r), u_ref, _ = ref(tau)
        v = self.v
        T_ref, tau_ref = thrust_and_torque(v, *u_ref)
        Jp = tl_inertia(v)
        F_theta = -self.Kp * (y[2] - th_r + self.Kd * (y[5] - thd_r)) + tau_ref / Jp
        F1, F2 = motors_from_thrust_torque(v, T_ref, Jp * F_theta)
        lo, hi = max(v.F_min, T_ref - v.F_max), min(v.F_max, T_ref - v.F_min)
        if lo <= hi:
            F1 = min(max(F1, lo), hi)
            F2 = T_ref - F1
        return Command(np.array([F1, F2]))


@dataclass(frozen=True)
class TLsController:
    """(5.14) with the input transformation (5.3) inverted at the measured theta, mu0.

    Contact floor: while the reference keeps a normal force above ``contact_floor`` (the
    sliding phase, before the planned lift-off) the thrust is capped so that the commanded
    normal force (5.1), at the measured tilt, stays >= ``contact_floor``; the torque about
    A is kept. Without it the Sec. 5.4 noise lifts gear A early in some runs: the law's
    thrust has a std of ~0.3 N against a planned normal force of ~1 N (docs/chapter5.md,
    "Guard margins and noise"). ``contact_floor`` = 0 leaves (5.14) as printed.
    """

    v: Vehicle
    ter_nominal: Terrain
    Kp_alpha: float
    Kd_alpha: float
    Kp_theta: float
    Kd_theta: float
    contact_floor: float = 0.0

    def __call__(self, y: Array, s: float, ref: Maneuver, tau: float) -> Command:
        (a_r, th_r, ad_r, thd_r), u_ref, _ = ref(tau)
        v, ter, mu0 = self.v, self.ter_nominal, self.ter_nominal.mu
        s = s if s != 0 else 1.0
        Fa_ref, Ft_ref = virtual_inputs(v, ter, th_r, u_ref[0], u_ref[1], mu0, s)
        Fa = -self.Kp_alpha * (y[0] - a_r + self.Kd_alpha * (y[3] - ad_r)) + Fa_ref
        Ft = -self.Kp_theta * (y[2] - th_r + self.Kd_theta * (y[5] - thd_r)) + Ft_ref
        F1, F2 = motors_from_virtual(v, ter, y[2], Fa, Ft, mu0, s)
        floor = self.contact_floor
        if floor > 0.0 and normal_force(v, ter, th_r, u_ref[0] + u_ref[1]) > floor:
            thrust, tau_A = thrust_and_torque(v, F1, F2)
            T_max = (v.weight * np.cos(ter.beta) - floor) / np.cos(y[2] + ter.beta)
            if thrust > T_max:
                F1, F2 = motors_from_thrust_torque(v, T_max, tau_A)
        return Command(np.array([F1, F2]))


@dataclass(frozen=True)
class FFController:
    """(5.15)-(5.17): vertical PD + nested saturations on x + attitude loop; sigma = tanh."""

    v: Vehicle
    Kp: float
    Kd: float
    k1: float
    k2: float
    K1: float
    K2: float
    lam1: float
    lam2: float

    def __call__(self, y: Array, s: float, ref: Maneuver, tau: float) -> Command:
        (x_r, z_r, th_r, xd_r, zd_r, thd_r), u_ref, _ = ref(tau)
        x, z, th, xd, zd, thd = y[:6]
        u1 = -self.k1 * (z - z_r) - self.k2 * (zd - zd_r)
        zeta = xd - xd_r + self.lam1 * sigma(self.K1 / self.lam1 * (x - x_r))
        th_out = self.lam2 * sigma(self.K2 / self.lam2 * zeta)
        u2 = -self.Kp * (self.Kd * (thd - thd_r) + np.tan(th) - np.tan(th_r) + th_out)
        T = (u1 + (u_ref[0] + u_ref[1]) * np.cos(th_r)) / np.cos(th)
        dF = u2 + u_ref[0] - u_ref[1]
        return Command(np.array([0.5 * (T + dF), 0.5 * (T - dF)]))
