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
``sn' = cn dn``, ``cn' = -sn dn``, ``dn' = -m sn cn``. The polynomials are expanded once, at import,
into a flat monomial table that a compiled kernel (numba) evaluates: a jet costs a few microseconds,
which matters at the controllers' 200-250 Hz.

A :class:`Curve` maps a scalar ``s`` (time t [s] for a trajectory, path parameter
gamma [m] for a path) to ``derivatives(s, order)``: an array ``(order + 1, 3)`` of
``d^k p / ds^k`` [m / unit^k] in the thesis inertial frame T.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Protocol

import numba
import numpy as np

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


_Q_POLYS: list[tuple[Poly, Poly]] = [({(1, 1, 0): 1.0 / np.sqrt(2.0)}, {(0, 1, 1): 1.0})]
for _ in range(8):
    _Q_POLYS.append((_d_du(_Q_POLYS[-1][0]), _d_du(_Q_POLYS[-1][1])))


def _monomial_table() -> tuple[Array, Array, Array, Array]:
    """(exponents (n, 3), coefficients (n,), derivative order (n,), component 0/1 (n,)) of every monomial
    of the polynomials d^k q / du^k, k = 0..8."""
    rows = [(a, b, c, coef, k, comp) for k, polys in enumerate(_Q_POLYS) for comp, poly in enumerate(polys)
            for (a, b, c), coef in sorted(poly.items())]
    table = np.array(rows, dtype=float)
    return (table[:, :3].astype(np.int64), table[:, 3].copy(), table[:, 4].astype(np.int64),
            table[:, 5].astype(np.int64))


_EXPONENTS, _COEFFICIENTS, _ORDERS, _COMPONENTS = _monomial_table()


_MACHEP = 1.11022302462515654042e-16


@numba.njit(cache=True)
def ellipj_sn_cn_dn(u: float, m: float) -> tuple[float, float, float]:
    """Jacobi sn, cn, dn of ``u`` with parameter 0 < m < 1 by the arithmetic-geometric mean and its
    backward recurrence (DLMF 22.20(ii)), step for step as Cephes' ``ellpj`` that
    ``scipy.special.ellipj`` calls (tested against it), compiled."""
    a = np.empty(9)
    c = np.empty(9)
    a[0] = 1.0
    b = np.sqrt(1.0 - m)
    c[0] = np.sqrt(m)
    twon = 1.0
    i = 0
    while abs(c[i] / a[i]) > _MACHEP and i <= 7:
        ai = a[i]
        i += 1
        c[i] = (ai - b) / 2.0
        t = np.sqrt(ai * b)
        a[i] = (ai + b) / 2.0
        b = t
        twon *= 2.0
    phi = twon * a[i] * u
    while True:
        t = c[i] * np.sin(phi) / a[i]
        b = phi
        phi = (np.arcsin(t) + phi) / 2.0
        i -= 1
        if i == 0:
            break
    sn = np.sin(phi)
    cn = np.cos(phi)
    dnfac = np.cos(phi - b)
    dn = np.sqrt(1.0 - m * sn * sn) if abs(dnfac) < 0.1 else cn / dnfac
    return sn, cn, dn


@numba.njit(cache=True)
def _lemniscate_jet(s: float, order: int, scale: float, rate: float, rotation: Array, offset: Array) -> Array:
    """(order + 1, 3): scale rate^k rotation (d^k q / du^k, 0) (+ offset for k = 0) at u = rate s."""
    sn, cn, dn = ellipj_sn_cn_dn(rate * s, _M)
    q = np.zeros((order + 1, 2))
    for i in range(_COEFFICIENTS.shape[0]):
        k = _ORDERS[i]
        if k <= order:
            e = _EXPONENTS[i]
            q[k, _COMPONENTS[i]] += _COEFFICIENTS[i] * sn ** e[0] * cn ** e[1] * dn ** e[2]
    out = np.empty((order + 1, 3))
    gain = scale
    for k in range(order + 1):
        for r in range(3):
            out[k, r] = gain * (rotation[r, 0] * q[k, 0] + rotation[r, 1] * q[k, 1])
        gain *= rate
    for r in range(3):
        out[0, r] += offset[r]
    return out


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

    def __post_init__(self) -> None:
        object.__setattr__(self, "rotation", np.ascontiguousarray(self.rotation, dtype=float))
        object.__setattr__(self, "offset", np.ascontiguousarray(self.offset, dtype=float))

    def derivatives(self, s: float, order: int) -> Array:
        if order > len(_Q_POLYS) - 1:
            raise ValueError(f"Lemniscate provides derivatives up to order {len(_Q_POLYS) - 1}")
        rate = math.sqrt(2.0) * self.speed / self.scale  # du/ds
        return _lemniscate_jet(float(s), int(order), float(self.scale), float(rate), self.rotation, self.offset)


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
