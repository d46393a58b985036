"""The saturation functions of Sections 3.6 and 4.4.1, for numbers, numpy arrays or CasADi expressions.

``sigma(s) = M r s / sqrt(1 + r^2 s^2)``: odd, |sigma| < M, sigma'(0) = M r (Section 3.6 says r:
the same only for M = 1; docs/chapter3.md, "The Blade mQX experiment"). The
thesis uses it for sigma and rho of Proposition 13 (Section 3.6: M = 1.5, r = 3;
Section 3.6.1: sigma with M = r = 1, rho with M = 1, r = 2; Section 4.4.1:
``2 s / sqrt(1 + s^2)``, i.e. M = 2, r = 1). Its first and second derivatives are
closed form; every method takes numbers, numpy arrays (elementwise) or CasADi expressions
(:mod:`vision_hover.control.symbolic`), so the laws differentiate them once more.
"""

from __future__ import annotations

from dataclasses import dataclass

from vision_hover.control import symbolic as sym
from vision_hover.control.symbolic import Expr as Num


@dataclass(frozen=True)
class AlgebraicSigmoid:
    """sigma(s) = M r s / sqrt(1 + r^2 s^2), elementwise; bound M, slope M r at 0."""

    M: float
    r: float

    def __call__(self, s: Num) -> Num:
        return self.M * self.r * s / sym.sqrt(1.0 + self.r**2 * s * s)

    def d1(self, s: Num) -> Num:
        """sigma'(s) = M r (1 + r^2 s^2)^(-3/2)."""
        q = 1.0 + self.r**2 * s * s
        return self.M * self.r / (q * sym.sqrt(q))

    def d2(self, s: Num) -> Num:
        """sigma''(s) = -3 M r^3 s (1 + r^2 s^2)^(-5/2)."""
        q = 1.0 + self.r**2 * s * s
        return -3.0 * self.M * self.r**3 * s / (q * q * sym.sqrt(q))

    def integral(self, s: Num) -> Num:
        """phi(s) = int_0^s sigma = (M / r) (sqrt(1 + r^2 s^2) - 1)  (Proposition 13)."""
        return self.M / self.r * (sym.sqrt(1.0 + self.r**2 * s * s) - 1.0)

    def radial(self, x: Num) -> Num:
        """Vector saturation sigma(|x|) x / |x| = M r x / sqrt(1 + r^2 |x|^2): the gradient
        of int_0^|x| sigma, used for the integral term sigma(z0) of (4.3)-(4.6)."""
        return self.M * self.r * x / sym.sqrt(1.0 + self.r**2 * sym.dot(x, x))

