"""Guard functions of the hybrid automaton (Section 5.2.2): F_tau, F_perp, F_slide.

Sign conventions: a guard function is positive on the side where its transition fires.
"""

from __future__ import annotations

from vision_hover.hybrid.elementwise import cos, fabs, fmin, sin
from vision_hover.hybrid.model import ff_accel, normal_force, tl_accel, tls_accel, torque_about_A
from vision_hover.hybrid.params import Terrain, Vehicle


def F_tau(v: Vehicle, theta, F1, F2):
    """Torque about gear A; LL/LLs -> TL/TLs when F_tau > 0 (gear B lifts)."""
    return torque_about_A(v, theta, F1, F2)


def F_perp(v: Vehicle, t: Terrain, theta, F1, F2):
    """Force perpendicular to the slope, (F1+F2) cos(theta+beta) - m g cos(beta); TLs -> FF
    when F_perp > 0 (the quasi-static normal force (5.1) would turn negative)."""
    return -normal_force(v, t, theta, F1 + F2)


def friction_required(v: Vehicle, t: Terrain, theta, theta_dot, F1, F2, landed: bool = False):
    """Friction force along +j_L that keeps gear A at rest (alphadd = 0).

    From the alpha row of the Lagrangian of Section 5.2.1 with alpha pinned:
    F_f = m l sin(phi) thetadd + m l cos(phi) thetadot^2 + m g sin(beta) - T sin(theta+beta),
    thetadd from the pinned dynamics (corrected (5.8)), or 0 when ``landed`` (gear B
    holds the attitude); in LL (theta = -beta) this is m g sin(beta).
    """
    phi = theta + v.gamma + t.beta
    thdd = 0.0 if landed else tl_accel(v, t, theta, F1, F2)
    return (v.m * v.ell * (sin(phi) * thdd + cos(phi) * theta_dot**2)
            + v.weight * sin(t.beta) - (F1 + F2) * sin(theta + t.beta))


def F_slide(v: Vehicle, t: Terrain, theta, theta_dot, F1, F2, mu, landed: bool = False):
    """Sliding guard in force units: |F_f| - mu F_N (> 0: static friction cannot hold).

    Reduces to the thesis's landed form m g sin(beta) - mu (m g cos(beta) - T) in LL.
    The general printed form mixes accelerations and forces (docs/chapter5.md).
    """
    ff = friction_required(v, t, theta, theta_dot, F1, F2, landed)
    return fabs(ff) - mu * normal_force(v, t, theta, F1 + F2)


def slide_direction(v: Vehicle, t: Terrain, theta, theta_dot, F1, F2, landed: bool = False) -> float:
    """Direction (+1 up-slope, -1 down-slope) a sticking contact starts to slide."""
    return -1.0 if friction_required(v, t, theta, theta_dot, F1, F2, landed) > 0 else 1.0


def B_lift_sliding(v: Vehicle, t: Terrain, F1, F2, mu, s):
    """LLs -> TLs guard: thetadd of (5.5) at theta = -beta, thetadot = 0 (> 0: gear B lifts).

    While sliding, the deceleration of the CM (height l sin(gamma) above the gear line)
    adds a moment about A, so F_tau > 0 is not the lift condition in LLs; the guard
    consistent with the TLs flow is the sign of its thetadd (docs/chapter5.md).
    """
    return tls_accel(v, t, -t.beta, 0.0, F1, F2, mu, s)[1]


def separation(v: Vehicle, t: Terrain, theta, theta_dot, F1, F2):
    """m x (normal acceleration of gear A under the free-flight flow (5.2)) while zeta_A = 0.

    m zetadd_A = F_perp - m l cos(phi) thetadd_FF + m l sin(phi) thetadot^2. Gear A can
    leave the slope only if this is positive; F_perp alone ignores the rotation terms.
    """
    phi = theta + v.gamma + t.beta
    thdd = ff_accel(v, theta, F1, F2)[2]
    return F_perp(v, t, theta, F1, F2) - v.m * v.ell * (cos(phi) * thdd - sin(phi) * theta_dot**2)


def lift_off(v: Vehicle, t: Terrain, theta, theta_dot, F1, F2):
    """TLs -> FF guard: min(F_perp, separation) > 0 (the thesis's F_perp > 0, made
    consistent with the unilateral contact so that no instant re-impact follows)."""
    return fmin(F_perp(v, t, theta, F1, F2), separation(v, t, theta, theta_dot, F1, F2))
