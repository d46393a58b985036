"""Flow maps of the five operating modes (Section 5.2.1): (5.1)-(5.11).

Every function accepts floats, numpy arrays (broadcasting) or CasADi SX columns
(``elementwise``), so the same code serves the simulator and the collocation
transcription. Notation: psi = theta + beta (tilt
relative to the slope), phi = theta + gamma + beta; T = F1 + F2.
"""

from __future__ import annotations

from enum import Enum

import numpy as np

from vision_hover.hybrid.elementwise import cos, sin
from vision_hover.hybrid.params import Terrain, Vehicle

Array = np.ndarray


class Mode(str, Enum):
    """Operating modes Q (Section 5.2.2)."""

    LL = "LL"
    LLs = "LLs"
    TL = "TL"
    TLs = "TLs"
    FF = "FF"

    @property
    def sliding(self) -> bool:
        return self in (Mode.LLs, Mode.TLs)

    @property
    def landed(self) -> bool:
        return self in (Mode.LL, Mode.LLs)

    @property
    def contact(self) -> bool:
        return self is not Mode.FF


def thrust_and_torque(v: Vehicle, F1, F2):
    """M (F1, F2) of (5.4): total thrust T and the torque about A, F1(r+l_g) - F2(r-l_g)."""
    return F1 + F2, F1 * (v.r + v.l_g) - F2 * (v.r - v.l_g)


def motors_from_thrust_torque(v: Vehicle, T, tau_A):
    """Inverse of M: (F1, F2) from total thrust and torque about A (det M = -2r)."""
    F1 = (tau_A + T * (v.r - v.l_g)) / (2.0 * v.r)
    return F1, T - F1


def normal_force(v: Vehicle, t: Terrain, theta, T):
    """F_N of (5.1): mg cos(beta) - T cos(theta + beta) (quasi-static normal force)."""
    return v.weight * cos(t.beta) - T * cos(theta + t.beta)


# ----------------------------------------------------------------------------- kinematics


def cm_from_contact(v: Vehicle, t: Terrain, alpha, theta, alpha_dot, theta_dot):
    """Inertial CM state (x, z, xdot, zdot) of a vehicle whose gear A touches the slope
    at alpha (zeta = 0), from Section 5.2: x_L = alpha - l cos(phi), z_L = l sin(phi)."""
    phi = theta + v.gamma + t.beta
    xL = alpha - v.ell * cos(phi)
    zL = v.ell * sin(phi)
    xLd = alpha_dot + v.ell * sin(phi) * theta_dot
    zLd = v.ell * cos(phi) * theta_dot
    cb, sb = cos(t.beta), sin(t.beta)
    return xL * cb - zL * sb, xL * sb + zL * cb, xLd * cb - zLd * sb, xLd * sb + zLd * cb


def to_slope(t: Terrain, x, z):
    """(x_L, z_L) of an inertial point (Section 5.2)."""
    cb, sb = cos(t.beta), sin(t.beta)
    return x * cb + z * sb, -x * sb + z * cb


def gear_A(v: Vehicle, t: Terrain, x, z, theta, xd=0.0, zd=0.0, theta_dot=0.0):
    """Slope coordinates (alpha, zeta) of gear A and their rates (Section 5.2)."""
    phi = theta + v.gamma + t.beta
    xL, zL = to_slope(t, x, z)
    xLd, zLd = to_slope(t, xd, zd)
    alpha = xL + v.ell * cos(phi)
    zeta = zL - v.ell * sin(phi)
    return alpha, zeta, xLd - v.ell * sin(phi) * theta_dot, zLd - v.ell * cos(phi) * theta_dot


def gear_B(v: Vehicle, t: Terrain, x, z, theta, xd=0.0, zd=0.0, theta_dot=0.0):
    """Slope coordinates of gear B, at body (-l_g, -h): zeta_B = z_L + l sin(theta+beta-gamma)."""
    chi = theta + t.beta - v.gamma
    xL, zL = to_slope(t, x, z)
    xLd, zLd = to_slope(t, xd, zd)
    return (xL - v.ell * cos(chi), zL + v.ell * sin(chi),
            xLd + v.ell * sin(chi) * theta_dot, zLd + v.ell * cos(chi) * theta_dot)


def body_point_coords(v: Vehicle, x, z, theta) -> dict[str, tuple]:
    """Inertial (x, z) of gear A, gear B and motors 1 (left, -r j_B) and 2 (+r j_B),
    elementwise (j_B = (cos theta, -sin theta), k_B = (sin theta, cos theta))."""
    c, s = cos(theta), sin(theta)
    return {
        "A": (x + v.l_g * c - v.h * s, z - v.l_g * s - v.h * c),
        "B": (x - v.l_g * c - v.h * s, z + v.l_g * s - v.h * c),
        "M1": (x - v.r * c, z + v.r * s),
        "M2": (x + v.r * c, z - v.r * s),
    }


def body_points(v: Vehicle, x: float, z: float, theta: float) -> dict[str, Array]:
    """Inertial positions of gear A, gear B and motors 1 and 2 (see :func:`body_point_coords`)."""
    jB = np.array([cos(theta), -sin(theta)])
    kB = np.array([sin(theta), cos(theta)])
    c = np.array([x, z])
    return {
        "A": c + v.l_g * jB - v.h * kB,
        "B": c - v.l_g * jB - v.h * kB,
        "M1": c - v.r * jB,
        "M2": c + v.r * jB,
    }


# ----------------------------------------------------------------------------- flows


def ff_accel(v: Vehicle, theta, F1, F2, dx=0.0, dz=0.0):
    """Free flight (5.2): (xdd, zdd, thetadd)."""
    T = F1 + F2
    return (T * sin(theta) + dx) / v.m, (T * cos(theta) - v.weight + dz) / v.m, (F1 - F2) * v.r / v.J


def mass_matrix_det(v: Vehicle, t: Terrain, theta):
    """det L(theta) / m = J + m l^2 cos^2(phi) of (5.4); always positive."""
    return v.J + v.m * v.ell**2 * cos(theta + v.gamma + t.beta) ** 2


def virtual_inputs(v: Vehicle, t: Terrain, theta, F1, F2, mu, s):
    """(F_alpha, F_theta) = L^-1 G M (F1, F2) of (5.3)-(5.4); s = sign(alpha_dot)."""
    phi = theta + v.gamma + t.beta
    psi = theta + t.beta
    T, tau = thrust_and_torque(v, F1, F2)
    g1 = T * (sin(psi) + mu * s * cos(psi))
    D = mass_matrix_det(v, t, theta)
    return ((v.ell**2 + v.J / v.m) * g1 - v.ell * sin(phi) * tau) / D, (
        -v.ell * sin(phi) * g1 + tau
    ) / D


def motors_from_virtual(v: Vehicle, t: Terrain, theta, F_alpha, F_theta, mu, s):
    """Inverse of (5.3): (F1, F2) = M^-1 G^-1 L (F_alpha, F_theta); needs
    sin(psi) + mu s cos(psi) != 0."""
    phi = theta + v.gamma + t.beta
    psi = theta + t.beta
    g1 = v.m * (F_alpha + v.ell * sin(phi) * F_theta)
    tau = v.m * (v.ell * sin(phi) * F_alpha + (v.ell**2 + v.J / v.m) * F_theta)
    return motors_from_thrust_torque(v, g1 / (sin(psi) + mu * s * cos(psi)), tau)


def h_alpha(v: Vehicle, t: Terrain, theta, theta_dot, mu, s):
    """h_alpha of (5.6); s = sign(alpha_dot)."""
    phi = theta + v.gamma + t.beta
    Jl = v.J + v.m * v.ell**2
    num = (-v.g * Jl * (mu * cos(t.beta) * s + sin(t.beta))
           + v.g * v.m * v.ell**2 * cos(theta + v.gamma) * sin(phi)
           - v.ell * Jl * cos(phi) * theta_dot**2)
    return num / mass_matrix_det(v, t, theta)


def h_theta(v: Vehicle, t: Terrain, theta, theta_dot, mu, s):
    """h_theta of (5.7); s = sign(alpha_dot)."""
    phi = theta + v.gamma + t.beta
    num = (cos(phi) * (-v.g * cos(t.beta) + v.ell * sin(phi) * theta_dot**2)
           + v.g * mu * cos(t.beta) * sin(phi) * s)
    return v.m * v.ell * num / mass_matrix_det(v, t, theta)


def tls_accel(v: Vehicle, t: Terrain, theta, theta_dot, F1, F2, mu, s):
    """Sliding on one gear, (5.5): (alphadd, thetadd) with sliding direction s = +-1."""
    Fa, Ft = virtual_inputs(v, t, theta, F1, F2, mu, s)
    return Fa + h_alpha(v, t, theta, theta_dot, mu, s), Ft + h_theta(v, t, theta, theta_dot, mu, s)


def tl_inertia(v: Vehicle) -> float:
    """Inertia about the pivot A, J + m l^2."""
    return v.J + v.m * v.ell**2


def tl_accel(v: Vehicle, t: Terrain, theta, F1, F2):
    """Pivoting on a sticking gear A (corrected (5.8)): thetadd = F_tau / (J + m l^2).

    With alpha pinned, friction at A has no moment about A, so the theta equation of the
    Lagrangian is (J + m l^2) thetadd = F1(r+l_g) - F2(r-l_g) - m g l cos(theta+gamma).
    The printed (5.8) (second row of (5.5) at sign(0) = 0) is the frictionless sliding
    dynamics instead; see :func:`tl_accel_printed` and docs/chapter5.md.
    """
    return torque_about_A(v, theta, F1, F2) / tl_inertia(v)


def tl_accel_printed(v: Vehicle, t: Terrain, theta, theta_dot, F1, F2, mu):
    """(5.8) as printed: F_theta + h_theta(theta, thetadot, 0, mu). Kept for comparison only."""
    return tls_accel(v, t, theta, theta_dot, F1, F2, mu, 0.0)[1]


def lls_accel(v: Vehicle, t: Terrain, F1, F2, mu, s):
    """Landed sliding (5.9): alphadd = -g sin(beta) - mu s F_N / m, F_N from (5.1) at theta=-beta."""
    return -v.g * sin(t.beta) - mu * s * normal_force(v, t, -t.beta, F1 + F2) / v.m


def torque_about_A(v: Vehicle, theta, F1, F2):
    """F_tau of Section 5.2.2: (F1+F2) l_g + (F1-F2) r - m g l cos(theta+gamma)."""
    return (F1 + F2) * v.l_g + (F1 - F2) * v.r - v.weight * v.ell * cos(theta + v.gamma)
