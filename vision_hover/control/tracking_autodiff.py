"""Forward-mode automatic differentiation with nestable dual numbers.

The backstepping laws of Chapters 3 and 4 need time derivatives of long
expressions of the state: the estimated derivative of the virtual control
(``u*`` hat-dot in (3.16)), the function ``h`` of (3.21) / (4.11) (a second
derivative), the Jacobians ``d(.)/dz2`` that drive the disturbance estimators
(3.17), Lemma 17, and the yaw references of (4.27). Writing them by hand is
where typos live, so the laws are written once, as plain expressions, and
differentiated exactly (to rounding) here.

A :class:`Dual` ``x = v + d eps`` (``eps^2 = 0``) carries a value ``v`` and a
directional derivative ``d`` of the same shape. Components may themselves be
duals, which gives second derivatives; each seed gets a fresh ``tag`` so that
an outer dual met inside an inner computation is treated as a constant (no
perturbation confusion). Leaves are float numpy arrays or Python floats.

Only the operations the laws use are provided: arithmetic with broadcasting,
integer powers, indexing, ``sqrt``, ``tanh``, sums over the last axis, dot,
cross and matrix-vector products, ``stack``.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

Num = Any  # float | np.ndarray | Dual
_TAGS = itertools.count(1)


class Dual:
    """``v + d eps`` with ``eps^2 = 0``; ``tag`` names the perturbation."""

    __slots__ = ("d", "tag", "v")
    __array_ufunc__ = None  # make numpy defer to our reflected operators

    def __init__(self, v: Num, d: Num, tag: int) -> None:
        self.v, self.d, self.tag = v, d, tag

    # -- helpers -----------------------------------------------------------
    def _split(self, other: Num) -> tuple[Num, Num] | None:
        """(value, derivative) of ``other`` w.r.t. this tag, or None if other is the outer one."""
        if isinstance(other, Dual):
            if other.tag == self.tag:
                return other.v, other.d
            if other.tag > self.tag:
                return None
        return other, 0.0

    # -- arithmetic --------------------------------------------------------
    def __add__(self, other: Num) -> Num:
        s = self._split(other)
        if s is None:
            return other.__radd__(self)
        return Dual(self.v + s[0], self.d + s[1], self.tag)

    __radd__ = __add__

    def __sub__(self, other: Num) -> Num:
        s = self._split(other)
        if s is None:
            return other.__rsub__(self)
        return Dual(self.v - s[0], self.d - s[1], self.tag)

    def __rsub__(self, other: Num) -> Num:
        return Dual(other - self.v, -self.d, self.tag)

    def __neg__(self) -> Dual:
        return Dual(-self.v, -self.d, self.tag)

    def __mul__(self, other: Num) -> Num:
        s = self._split(other)
        if s is None:
            return other.__rmul__(self)
        return Dual(self.v * s[0], self.d * s[0] + self.v * s[1], self.tag)

    def __rmul__(self, other: Num) -> Num:
        return Dual(other * self.v, other * self.d, self.tag)

    def __truediv__(self, other: Num) -> Num:
        s = self._split(other)
        if s is None:
            return other.__rtruediv__(self)
        inv = 1.0 / s[0]
        return Dual(self.v * inv, (self.d - self.v * inv * s[1]) * inv, self.tag)

    def __rtruediv__(self, other: Num) -> Dual:
        inv = 1.0 / self.v
        return Dual(other * inv, -other * inv * inv * self.d, self.tag)

    def __pow__(self, n: int) -> Dual:
        if not isinstance(n, int) or n < 1:
            raise ValueError("Dual supports positive integer powers only")
        vn1 = self.v ** (n - 1)
        return Dual(vn1 * self.v, n * vn1 * self.d, self.tag)

    def __getitem__(self, idx: Any) -> Dual:
        return Dual(self.v[idx], self.d[idx], self.tag)

    @property
    def shape(self) -> tuple[int, ...]:
        return np.shape(real(self))

    def __repr__(self) -> str:
        return f"Dual({self.v!r}, {self.d!r}, tag={self.tag})"


# -- seeding and reading -------------------------------------------------------
def seed(values: Sequence[Num], directions: Sequence[Num]) -> list[Dual]:
    """Duals ``values[i] + directions[i] eps`` sharing one fresh tag."""
    tag = next(_TAGS)
    return [Dual(v, d, tag) for v, d in zip(values, directions, strict=True)]


def derivative(x: Num, tag: int) -> Num:
    """The ``eps`` part of ``x`` for ``tag`` (zero when ``x`` does not depend on it)."""
    if isinstance(x, Dual):
        if x.tag == tag:
            return x.d
        if x.tag > tag:  # inner perturbation on top: differentiate the components
            return Dual(derivative(x.v, tag), derivative(x.d, tag), x.tag)
    return 0.0 * real(x)


def value(x: Num, tag: int) -> Num:
    """``x`` with the ``tag`` perturbation dropped."""
    if isinstance(x, Dual):
        if x.tag == tag:
            return x.v
        if x.tag > tag:
            return Dual(value(x.v, tag), value(x.d, tag), x.tag)
    return x


def real(x: Num) -> Any:
    """The plain numeric value at the bottom of (nested) duals."""
    while isinstance(x, Dual):
        x = x.v
    return x


def directional(f: Callable[..., Num], args: Sequence[Num], dirs: Sequence[Num]) -> tuple[Num, Num]:
    """``(f(args), D f(args)[dirs])`` for any ``f`` written with this module's operations."""
    duals = seed(args, dirs)
    out = f(*duals)
    tag = duals[0].tag
    return value(out, tag), derivative(out, tag)


# -- elementary functions ------------------------------------------------------
def sqrt(x: Num) -> Num:
    if isinstance(x, Dual):
        s = sqrt(x.v)
        return Dual(s, x.d / (2.0 * s), x.tag)
    return np.sqrt(x)


def tanh(x: Num) -> Num:
    if isinstance(x, Dual):
        th = tanh(x.v)
        return Dual(th, x.d * (1.0 - th * th), x.tag)
    return np.tanh(x)


def sum_last(x: Num) -> Num:
    """Sum over the last axis."""
    if isinstance(x, Dual):
        return Dual(sum_last(x.v), sum_last(x.d), x.tag)
    return np.sum(x, axis=-1)


def dot(a: Num, b: Num) -> Num:
    """Inner product over the last axis."""
    return sum_last(a * b)


def norm(a: Num) -> Num:
    """Euclidean norm over the last axis (not differentiable at 0)."""
    return sqrt(dot(a, a))


def matvec(M: Num, x: Num) -> Num:
    """``M @ x`` for a (3, 3) matrix and a 3-vector, either possibly dual."""
    return sum_last(M * _expand_row(x))


def _expand_row(x: Num) -> Num:
    if isinstance(x, Dual):
        return Dual(_expand_row(x.v), _expand_row(x.d), x.tag)
    return np.asarray(x)[..., None, :]


def transpose(M: Num) -> Num:
    if isinstance(M, Dual):
        return Dual(transpose(M.v), transpose(M.d), M.tag)
    return np.swapaxes(M, -1, -2)


def stack(items: Sequence[Num]) -> Num:
    """``np.stack`` along a new last axis for scalars or a new first axis for vectors."""
    tags = [x.tag for x in items if isinstance(x, Dual)]
    if not tags:
        return np.stack([np.asarray(x, dtype=float) for x in items])
    tag = max(tags)
    vals, ders = [], []
    for x in items:
        if isinstance(x, Dual) and x.tag == tag:
            vals.append(x.v)
            ders.append(x.d)
        else:
            vals.append(x)
            ders.append(0.0 * real(x) if not isinstance(x, Dual) else 0.0 * x)
    return Dual(stack(vals), stack(ders), tag)


def cross(a: Num, b: Num) -> Num:
    """``a x b`` of two 3-vectors."""
    return stack([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def skew_apply_e3(x: Num) -> Num:
    """``S(e3) x = e3 x x = (-x2, x1, 0)``."""
    return stack([-x[1], x[0], 0.0 * x[2]])


def horizontal(x: Num) -> Num:
    """``-S(e3)^2 x = (x1, x2, 0)``: projection on the body xy plane."""
    return stack([x[0], x[1], 0.0 * x[2]])


def taylor(derivs: Sequence[Any], x: Num) -> Num:
    """``f(x)`` from the derivatives ``f^(k)(x0)`` at ``x0 = real(x)``, exact for nested duals
    of depth < len(derivs) (each perturbation is nilpotent)."""
    x0 = float(real(x))
    if not isinstance(x, Dual):
        return derivs[0]
    delta = x - x0
    out: Num = derivs[0]
    term: Num = 1.0
    for k in range(1, len(derivs)):
        term = term * delta / k
        out = out + term * derivs[k]
    return out
