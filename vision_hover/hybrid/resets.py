"""Reset maps R of Section 5.2.2 (jumps at contact), in mode-native coordinates."""

from __future__ import annotations

import numpy as np

from vision_hover.hybrid.model import Mode, to_slope
from vision_hover.hybrid.params import Terrain, Vehicle
from vision_hover.hybrid.states import inertial, native

Array = np.ndarray


def kinetic_energy(v: Vehicle, q: Array) -> float:
    """Kinetic energy of an inertial state (x, z, theta, xdot, zdot, thetadot)."""
    return 0.5 * v.m * (q[3] ** 2 + q[4] ** 2) + 0.5 * v.J * q[5] ** 2


def impact_at_A(v: Vehicle, t: Terrain, q: Array, c_E: float) -> tuple[float, float, float]:
    """R(FF, TLs): gear A hits the slope; returns (alpha, alphadot, thetadot) after impact.

    Inelastic along the slope normal (gear A's normal velocity vanishes, so
    zetadot_CM+ = l cos(phi) thetadot+), with the energy of the normal/rotational motion
    and of the tangential CM motion each scaled by c_E: E+ = c_E E-. The direction of
    the post-impact rotation is that of the plastic contact impulse (normal impulse at A).
    This replaces the printed thetadot+ formula, whose terms are not energies
    (docs/chapter5.md).
    """
    x, z, theta, xd, zd, thd = q
    phi = theta + v.gamma + t.beta
    xLd, zLd = to_slope(t, xd, zd)
    zeta_A_dot = zLd - v.ell * np.cos(phi) * thd
    c = v.ell * np.cos(phi)
    impulse = max(-zeta_A_dot, 0.0) / (1.0 / v.m + c**2 / v.J)
    thd_plastic = thd - c * impulse / v.J
    e_perp = 0.5 * v.m * zLd**2 + 0.5 * v.J * thd**2
    thd_plus = np.sign(thd_plastic) * np.sqrt(2.0 * c_E * e_perp / (v.J + v.m * c**2))
    xLd_plus = np.sqrt(c_E) * xLd
    alpha = to_slope(t, x, z)[0] + v.ell * np.cos(phi)
    return float(alpha), float(xLd_plus - v.ell * np.sin(phi) * thd_plus), float(thd_plus)


def reset(v: Vehicle, t: Terrain, source: Mode, target: Mode, y: Array, c_E: float) -> Array:
    """The mode-native state after the jump ``source -> target``.

    FF -> TL/TLs: :func:`impact_at_A`.
    contact -> FF: a change of coordinates to the inertial state.
    TL/TLs -> LL/LLs: gear B touches, inelastic: thetadot = 0, theta = -beta.
    Every other edge is the identity (a change of coordinates only), as in the thesis.
    """
    y = np.array(y, dtype=float)
    if target is Mode.FF:
        return native(v, t, Mode.FF, inertial(v, t, source, y), y[6:8])
    if source is Mode.FF and target.contact:
        alpha, alpha_dot, thd = impact_at_A(v, t, y[:6], c_E)
        return np.array([alpha, 0.0, y[2], alpha_dot, 0.0, thd, y[6], y[7]])
    if target.landed:
        y[2], y[5] = -t.beta, 0.0
    if not target.sliding and target.contact:
        y[3] = 0.0
    return y
