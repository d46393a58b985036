"""Reference curves of Chapters 3 and 4, in the thesis frame (z down), with exact derivatives.

The lemniscate of Sections 3.6 and 4.4.1 is, in the plane,

    q(phi) = ( sin(phi) cos(phi) / (sin(phi)^2 + 1),  cos(phi) / (sin(phi)^2 + 1) ),

whose arc length is ``ds/dphi = 1 / sqrt(1 + sin(phi)^2)``. A constant speed needs
``phi' = c sqrt(1 + sin(phi)^2)`` (the thesis prints ``sin^2 t`` in Section 3.6 and an
integral in Section 4.4.1; both are typos for this ODE -- docs/chapter3.md). Its
solution is a Jacobi elliptic function: with ``u = sqrt(2) c s`` and parameter
``m = 1/2`` (sn, cn, dn of ``u``; ``dn = sqrt((1 + cn^2)/2)``),

    q = ( sn cn / sqrt(2),  cn dn ),

so every derivative is a polynomial in (sn, cn, dn), differentiated exactly with
``sn' = cn dn``, ``cn' = -sn dn``, ``dn' = -m sn cn``.

A :class:`Curve` maps a scalar ``s`` (time t [s] for a trajectory, path parameter
gamma [m] for a path) to ``derivatives(s, order)``: an array ``(order + 1, 3)`` of
``d^k p / ds^k`` [m / unit^k] in the thesis inertial frame T.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from scipy.special import ellipj

from vision_hover.geometry.rotations import Rx, Rz

Array = np.ndarray
_M = 0.5  # elliptic parameter of the lemniscate
Poly = dict[tuple[int, int, int], float]


class Curve(Protocol):
    """A C^inf curve p(s) in the thesis frame."""

    def derivatives(self, s: float, order: int) -> Array:
        """``(order + 1, 3)``: p(s), p'(s), ..., p^(order)(s)."""
        ...


def _d_du(poly: Poly) -> Poly:
    """Derivative w.r.t. u of a polynomial in (sn, cn, dn) with parameter m."""
    out: Poly = {}

    def add(key: tuple[int, int, int], c: float) -> None:
        out[key] = out.get(key, 0.0) + c

    for (a, b, c), coef in poly.items():
        if a:
            add((a - 1, b + 1, c + 1), a * coef)
        if b:
            add((a + 1, b - 1, c + 1), -b * coef)
        if c:
            add((a + 1, b + 1, c - 1), -_M * c * coef)
    return {k: v for k, v in out.items() if v != 0.0}


def _eval(poly: Poly, sn: float, cn: float, dn: float) -> float:
    return float(sum(coef * sn**a * cn**b * dn**c for (a, b, c), coef in poly.items()))


_Q_POLYS: list[tuple[Poly, Poly]] = [({(1, 1, 0): 1.0 / np.sqrt(2.0)}, {(0, 1, 1): 1.0})]
for _ in range(8):
    _Q_POLYS.append((_d_du(_Q_POLYS[-1][0]), _d_du(_Q_POLYS[-1][1])))


@dataclass(frozen=True)
class Lemniscate:
    """p(s) = scale * rotation @ (q(phi(s)), 0) + offset, travelled at constant speed.

    ``speed``: |dp/ds| [m per unit of s]: V [m/s] for the trajectory of Section 3.6,
    1 for the unit-speed path of Section 4.4.1. ``phi(0) = 0``.
    """

    scale: float = 1.0
    rotation: Array = field(default_factory=lambda: np.eye(3))
    offset: Array = field(default_factory=lambda: np.zeros(3))
    speed: float = 1.0

    def derivatives(self, s: float, order: int) -> Array:
        if order > len(_Q_POLYS) - 1:
            raise ValueError(f"Lemniscate provides derivatives up to order {len(_Q_POLYS) - 1}")
        rate = np.sqrt(2.0) * self.speed / self.scale  # du/ds
        sn, cn, dn, _ = ellipj(rate * float(s), _M)
        out = np.zeros((order + 1, 3))
        for k in range(order + 1):
            px, py = _Q_POLYS[k]
            q = np.array([_eval(px, sn, cn, dn), _eval(py, sn, cn, dn), 0.0])
            out[k] = self.scale * rate**k * (np.asarray(self.rotation) @ q)
        out[0] += np.asarray(self.offset, dtype=float)
        return out


@dataclass(frozen=True)
class StraightLine:
    """p(s) = start + s * direction / |direction|: a unit-speed line (hover at fixed s)."""

    start: Array
    direction: Array

    def derivatives(self, s: float, order: int) -> Array:
        out = np.zeros((order + 1, 3))
        d = np.asarray(self.direction, dtype=float)
        d = d / np.linalg.norm(d)
        out[0] = np.asarray(self.start, dtype=float) + float(s) * d
        if order >= 1:
            out[1] = d
        return out


def inclined_lemniscate(speed: float) -> Lemniscate:
    """The trajectory of Section 3.6: 3/2 R_x(-pi/4) R_z(-pi/6) q + (0, 0, -1), at ``speed`` m/s."""
    return Lemniscate(1.5, Rx(-np.pi / 4) @ Rz(-np.pi / 6), np.array([0.0, 0.0, -1.0]), speed)


def horizontal_lemniscate(altitude_down: float = 1.0) -> Lemniscate:
    """The unit-speed path of Section 4.4.1: Rz(pi/4)^T (q, 0) + (0, 0, altitude_down)."""
    return Lemniscate(1.0, Rz(np.pi / 4).T, np.array([0.0, 0.0, altitude_down]), 1.0)
