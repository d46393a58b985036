"""The gain conditions of Proposition 22 (free flight, (5.15)-(5.17)), as margins.

Proposition 22 asks for lambda_i = eps^(i-1) lambda_i*, K_i = eps K_i* (i = 1, 2) with

    (a) lambda2* / K2* < lambda1* / 4
    (b) 8 K1* lambda1* < u_L lambda2*
    (c) 24 K1* / K2* < u_L / (6 u_U)

u_L = min over the maneuver of (F1* + F2*) cos theta*, u_U = 2 F_max. In the gains the
law uses, eps cancels from every condition: lambda2*/K2* = lambda2/K2, K1* lambda1* /
lambda2* = K1 lambda1 / lambda2 and K1*/K2* = K1/K2. So whether a set of gains meets them
does not depend on eps; eps (small enough, Prop. 22's eps*(K_P)) is asked for on top.

Units: u enters the x dynamics as the acceleration u/m (m xdd = T sin theta = u tan
theta), so (b) is read with u_L/m (it is then m/s^2 on both sides); (c) compares K1/K2
(m/s^2) with a pure number and is evaluated as printed with u in N. Both slope scenarios
have m = 1 kg, where u and u/m are the same numbers. docs/chapter5.md, "Proposition 22".
"""

from __future__ import annotations

import math

import numpy as np

from vision_hover.hybrid.reference import Maneuver

Array = np.ndarray


def input_bounds(ff: Maneuver, F_max: float) -> tuple[float, float]:
    """(u_L, u_U) of Prop. 22 for a free-flight maneuver: min (F1* + F2*) cos theta* over its
    nodes, 2 F_max."""
    theta = ff.x[:, 2]
    return float(np.min((ff.u[:, 0] + ff.u[:, 1]) * np.cos(theta))), 2.0 * F_max


def margins(K1: float, K2: float, lam1: float, lam2: float, u_L: float, u_U: float, m: float = 1.0
            ) -> dict[str, float]:
    """Right side minus left side of each inequality (> 0: met), in the law's own gains."""
    return {
        "a: lambda2/K2 < lambda1/4": lam1 / 4.0 - lam2 / K2,
        "b: 8 K1 lambda1 < u_L lambda2": u_L / m * lam2 - 8.0 * K1 * lam1,
        "c: 24 K1/K2 < u_L/(6 u_U)": u_L / (6.0 * u_U) - 24.0 * K1 / K2,
    }


def largest_K1(K2: float, lam1: float, lam2: float, u_L: float, u_U: float, m: float = 1.0) -> float:
    """The supremum of the K1 that meet (b) and (c) for the other gains."""
    return min(u_L / m * lam2 / (8.0 * lam1), K2 * u_L / (144.0 * u_U))


def position_poles(K1: float, K2: float, b: float) -> tuple[float, float]:
    """Decay rates (1/s) of the linearised lateral error of (5.17) with an ideal attitude
    loop: xdd = -b theta_out, theta_out = K2 (xd + K1 x), b = u/m, i.e. the roots of
    s^2 + b K2 s + b K2 K1 (slow, fast); the slow one is about K1 when K1 << b K2."""
    p = b * K2
    disc = p * p - 4.0 * p * K1
    if disc < 0.0:
        return p / 2.0, p / 2.0
    root = math.sqrt(disc)
    return (p - root) / 2.0, (p + root) / 2.0


def attitude_slow_rate(Kp: float, Kd: float, r: float, J: float) -> float:
    """Slowest decay rate (1/s) of the attitude loop of (5.16) linearised at theta* = 0:
    J thetadd = r u2 = -r Kp (Kd thetad + theta), roots of s^2 + (r Kp Kd / J) s + r Kp / J."""
    b, c = r * Kp * Kd / J, r * Kp / J
    disc = b * b - 4.0 * c
    return b / 2.0 if disc < 0.0 else (b - math.sqrt(disc)) / 2.0


def figures(ff: Maneuver, F_max: float, m: float, K1: float, K2: float, lam1: float, lam2: float
            ) -> dict[str, object]:
    """metrics.json's ``prop22``: u_L, u_U, each condition's margin, whether all hold, and the
    lateral time constant 1/slow pole at u_L/m (what a K1 that meets them leaves)."""
    u_L, u_U = input_bounds(ff, F_max)
    marg = margins(K1, K2, lam1, lam2, u_L, u_U, m)
    slow, _ = position_poles(K1, K2, u_L / m)
    return {"u_L_N": u_L, "u_U_N": u_U, "margins": marg, "met": all(v > 0 for v in marg.values()),
            "lateral_time_constant_s": 1.0 / slow}
