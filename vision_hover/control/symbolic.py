"""Expressions that are numbers or CasADi symbols, and their derivatives.

The laws of Chapters 3 and 4 are written once, as plain expressions of the state, and
differentiated by CasADi (``jacobian`` / ``jtimes`` on SX graphs): the estimated derivative of
the virtual control (3.16), the function ``h`` of (3.21) / (4.11), the Jacobians that drive the
estimators (3.17) and Lemma 17, the yaw references of (4.27). The same expression code also
evaluates on plain floats and numpy arrays (vectors as 1-D arrays, batches along the first axis),
so that a saturation, a bump or the projection is one definition for both uses.

Conventions: a vector is a (3,) numpy array or a (3, 1) SX column; a matrix is (3, 3) either way;
``*`` is elementwise and ``@`` the matrix product for both. Branches of a law (a bump's flat
parts, the projection's identity inside the ball, the yaw fallback) are :func:`if_else`: CasADi
differentiates the branch that is taken, as the thesis's piecewise definitions mean. An argument
that would make an untaken branch infinite is replaced there by a harmless value (``safe``), so
that no inf or NaN is ever formed, not even in a branch that is thrown away.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import casadi as ca
import numpy as np

Expr = Any  # float | np.ndarray | ca.SX
SX = ca.SX


_SYMBOLIC = (ca.SX, ca.MX)


def is_symbolic(*xs: Expr) -> bool:
    """Whether any argument is a CasADi expression."""
    return any(isinstance(x, _SYMBOLIC) for x in xs)


def sqrt(x: Expr) -> Expr:
    return ca.sqrt(x) if is_symbolic(x) else np.sqrt(x)


def tanh(x: Expr) -> Expr:
    return ca.tanh(x) if is_symbolic(x) else np.tanh(x)


def fabs(x: Expr) -> Expr:
    return ca.fabs(x) if is_symbolic(x) else np.abs(x)


def dot(a: Expr, b: Expr) -> Expr:
    """Inner product of two vectors (numeric: over the last axis)."""
    if is_symbolic(a, b):
        return ca.dot(a, b)
    return np.sum(np.asarray(a) * np.asarray(b), axis=-1)


def norm(a: Expr) -> Expr:
    """Euclidean norm (not differentiable at 0: guard with :func:`if_else`)."""
    return sqrt(dot(a, a))


def cross(a: Expr, b: Expr) -> Expr:
    """``a x b`` of two 3-vectors."""
    if is_symbolic(a, b):
        return ca.cross(SX(a), SX(b))
    return np.cross(a, b)


def vector(*items: Expr) -> Expr:
    """A column of scalars (numeric: a 1-D array)."""
    if is_symbolic(*items):
        return ca.vertcat(*items)
    return np.array(items, dtype=float)


def if_else(cond: Expr, a: Expr, b: Expr) -> Expr:
    """``a`` where ``cond`` holds, else ``b``; the derivative is that of the branch taken."""
    if is_symbolic(cond, a, b):
        return ca.if_else(cond, a, b)
    if np.ndim(cond) == 0:
        return a if bool(cond) else b
    return np.where(cond, a, b)


def safe(cond: Expr, x: Expr, fallback: float) -> Expr:
    """``x`` where ``cond`` holds, else the constant ``fallback``: the argument of a branch that is
    used only where ``cond`` holds, kept finite elsewhere."""
    if is_symbolic(cond, x):
        return ca.if_else(cond, x, fallback)
    if np.ndim(cond) == 0:
        return x if bool(cond) else fallback
    return np.where(cond, x, fallback)


def skew_e3(x: Expr) -> Expr:
    """``S(e3) x = e3 x x = (-x2, x1, 0)``."""
    return vector(-x[1], x[0], 0.0 * x[2])


def horizontal(x: Expr) -> Expr:
    """``-S(e3)^2 x = (x1, x2, 0)``: the projection on the body xy plane."""
    return vector(x[0], x[1], 0.0 * x[2])


def skew(w: Expr) -> Expr:
    """``S(w)`` with ``S(w) x = w x x``."""
    if is_symbolic(w):
        return ca.skew(SX(w))
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


# --------------------------------------------------------------------------- derivatives (symbolic only)
def _flat(parts: Sequence[Expr]) -> SX:
    return ca.vertcat(*[ca.vec(SX(p)) for p in parts])


def jvp(expr: Expr, wrt: Sequence[SX], dirs: Sequence[Expr]) -> SX:
    """The derivative of ``expr`` along ``dirs``: sum_i d expr / d wrt[i] [dirs[i]] (forward mode).

    ``wrt`` are symbols (every other symbol is held constant); ``dirs[i]`` has the shape of
    ``wrt[i]`` or is a number."""
    seeds = [SX(d) if SX(d).shape == SX(w).shape else SX(d) * ca.DM.ones(*SX(w).shape)
             for w, d in zip(wrt, dirs, strict=True)]
    return ca.jtimes(SX(expr), _flat(wrt), _flat(seeds))


def jac(expr: Expr, wrt: SX) -> SX:
    """``d expr / d wrt``: rows the entries of ``expr``, columns those of the symbol ``wrt``."""
    return ca.jacobian(SX(expr), wrt)
