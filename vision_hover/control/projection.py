"""The sufficiently smooth projection operator (3.17), after [CdQD06], corrected.

    Proj(xi, b) = xi - eta1 eta2 / (2 (eps^2 + 2 eps B)^(n+1) B^2) * b,
    eta1 = (b^T b - B^2)^(n+1) if b^T b > B^2 else 0,
    eta2 = b^T xi + sqrt((b^T xi)^2 + delta^2).

The thesis prints ``(eps^2 - 2 eps B)`` in the denominator and ``- sqrt`` in eta2.
With those signs the correction either vanishes when the estimate moves outwards
(b^T xi > 0) or pushes it outwards for even n, so P1 fails; with the signs above,
eta1 / (eps^2 + 2 eps B)^(n+1) = 1 exactly on the sphere |b| = B + eps and the
radial rate there is

    b^T Proj = a - (a + sqrt(a^2 + delta^2)) (B + eps)^2 / (2 B^2) < 0,  a = b^T xi,

for every a, which is P1 (|b(t)| <= B + eps); P2 holds because b~^T b < 0 outside
|b| > B >= |b_true|, and P3's delta term (B + eps) delta / (2 B^2) is recovered.
(docs/chapter3.md, deviation D2.)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from vision_hover.control import symbolic as sym
from vision_hover.control.symbolic import Expr as Num

Array = np.ndarray


@dataclass(frozen=True)
class SmoothProjection:
    """Proj(xi, b) of (3.17) for the ball |b| <= B, boundary layer eps, smoothing delta,
    class C^n. Units: those of the estimated parameter (m/s^2 for b)."""

    B: float
    eps: float
    delta: float
    n: int = 2

    def __post_init__(self) -> None:
        if self.B <= 0 or self.eps <= 0 or self.delta <= 0 or self.n < 1:
            raise ValueError("projection needs B > 0, eps > 0, delta > 0 and n >= 1")

    @property
    def bound(self) -> float:
        """B + eps: the bound P1 guarantees on |b_hat|."""
        return self.B + self.eps


    def __call__(self, xi: Num, b: Num) -> Num:
        """Proj(xi, b) for numbers or CasADi expressions (the identity where |b| <= B)."""
        excess = sym.dot(b, b) - self.B**2
        a = sym.dot(b, xi)
        eta2 = a + sym.sqrt(a * a + self.delta**2)
        denom = 2.0 * (self.eps**2 + 2.0 * self.eps * self.B) ** (self.n + 1) * self.B**2
        corrected = xi - excess ** (self.n + 1) * eta2 / denom * b
        return sym.if_else(excess > 0.0, corrected, xi)

    def euler_inside(self, b: Num, xi: Num, gain: Num, dt: Num) -> tuple[Num, Num]:
        """The first branch of :meth:`step`, for numbers or CasADi expressions (a compiled law takes the
        step with its law, and calls :meth:`step` only where this says no): whether the whole step stays
        inside |b| <= B, |b| + gain dt |xi| < B, where Proj is the identity, and the one Euler step
        b + dt gain xi taken there (the operations of :func:`_step`, in its order)."""
        inside = sym.sqrt(sym.dot(b, b)) + gain * dt * sym.sqrt(sym.dot(xi, xi)) < self.B
        return inside, b + dt * gain * xi

    def step(self, b: Array, xi: Array, gain: float, dt: float) -> Array:
        """Integrate b' = gain Proj(xi, b) over ``dt`` with ``xi`` held (explicit Euler
        sub-steps small enough that one sub-step moves b by at most eps / 50, so the
        discrete estimate keeps P1 up to rounding). While the whole step stays inside |b| <= B,
        where Proj is the identity, the sub-steps add up to one Euler step, taken at once.
        Compiled, the choice of branch included (:func:`_step`, :func:`_euler_steps`: :meth:`__call__` written
        out for floats, tested equal). A new array; :meth:`step_rows` steps estimates in place."""
        out = np.array(b, dtype=float).reshape(1, 3)
        self.step_rows(out, np.asarray(xi, dtype=float).reshape(1, 3), np.array([float(gain)]), dt)
        return out.reshape(3)

    def step_rows(self, b: Array, xi: Array, gains: Array, dt: float) -> None:
        """:meth:`step` for the k estimates of the rows of ``b`` (k, 3), in place, with the drives (rows of
        ``xi``, (k, 3)) and the gains ``gains`` (k,): one compiled call for all of them."""
        _step_rows(b, xi, gains, float(dt), float(self.B), float(self.eps), float(self.delta), int(self.n))


@numba.njit(cache=True)
def _step_rows(b: Array, xi: Array, gains: Array, dt: float, B: float, eps: float, delta: float, n: int) -> None:
    """:func:`_step` for each row of ``b``, in place."""
    for k in range(b.shape[0]):
        _step(b[k], xi[k], gains[k], dt, B, eps, delta, n)


@numba.njit(cache=True)
def _step(b: Array, xi: Array, gain: float, dt: float, B: float, eps: float, delta: float, n: int) -> None:
    """:meth:`SmoothProjection.step` in place: one Euler step where the whole step stays inside
    |b| <= B, else the sub-steps of :func:`_euler_steps`."""
    bb = b[0] * b[0] + b[1] * b[1] + b[2] * b[2]
    xx = xi[0] * xi[0] + xi[1] * xi[1] + xi[2] * xi[2]
    if math.sqrt(bb) + gain * dt * math.sqrt(xx) < B:
        h = dt * gain
        for i in range(3):
            b[i] = b[i] + h * xi[i]
        return
    bound = B + eps
    rate_bound = gain * (math.sqrt(xx) * (1.0 + (bound / B) ** 2) + bound * delta / (2.0 * B**2))  # P3 (corrected)
    n_sub = min(10_000, max(1, math.ceil(rate_bound * dt / (eps / 50.0))))
    _euler_steps(b, xi, gain * dt / n_sub, n_sub, B, eps, delta, n)


@numba.njit(cache=True)
def _euler_steps(b: Array, xi: Array, h: float, n_sub: int, B: float, eps: float, delta: float, n: int) -> Array:
    """``n_sub`` steps b <- b + h Proj(xi, b) (in place; ``h`` includes the gain)."""
    denom = 2.0 * (eps**2 + 2.0 * eps * B) ** (n + 1) * B**2
    for _ in range(n_sub):
        excess = b[0] * b[0] + b[1] * b[1] + b[2] * b[2] - B**2
        if excess > 0.0:
            a = b[0] * xi[0] + b[1] * xi[1] + b[2] * xi[2]
            c = excess ** (n + 1) * (a + math.sqrt(a * a + delta**2)) / denom
            for i in range(3):
                b[i] = b[i] + h * (xi[i] - c * b[i])
        else:
            for i in range(3):
                b[i] = b[i] + h * xi[i]
    return b
