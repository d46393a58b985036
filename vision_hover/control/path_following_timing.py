"""Section 4.3.1: the bump functions and the path timing law (4.23), for numbers or CasADi expressions.

Bump function (corrected; docs/chapter4.md, D4). The printed
``Psi = tanh(-lambda / (1 - lambda^2) + 1/2)`` with ``lambda = (2s - A + B) / (B - A)``
is neither 1 at s = A nor 0 at s = B (lambda is outside (-1, 1) on A < s < B). The
C^inf step with the stated properties (1 on |s| <= A, 0 on |s| >= B, Figure 4.2) is

    Psi_{A,B}(s) = (1 + tanh(-lambda / (1 - lambda^2))) / 2,  lambda = (2|s| - A - B) / (B - A),

and Phi = 1 - Psi.

Timing law (4.23), with v = R(gamma) (-u* + g e3 - gamma'^2 p_d'' + sigma(z0)) (4.21) and
R(gamma) the rotation about e3 that takes p_d' to (|p_d'_h|, 0, p_d'_3) (4.17):

    gamma'' = -(1 - Psi(trigger)) (k1 z_g + k3 z_g^3 - gamma_r'') + Psi(trigger) (v1 - M) / sqrt(1 - (e3^T p_d')^2),

z_g = gamma' - gamma_r'. The printed trigger is v2 alone; F_d = 0 needs v2 = 0 *and*
w = v3 sqrt(1 - s3^2) - v1 s3 = 0 (s3 = e3^T p_d'), so the printed law also perturbs
gamma'' wherever the lateral component v2 crosses zero far from the singularity -- on the
lemniscate at every inflection -- and gamma' never settles at V. ``trigger="v2w"`` (default)
uses |(v2, w)|, which keeps F_d != 0 by the same argument as Lemma 19 (where Psi = 1 the
first component of R(gamma) F_d / m is M != 0; where Psi < 1, v2 != 0 or w != 0) and leaves
gamma'' = the speed-tracking law away from the singular set (D5).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from vision_hover.control import symbolic as sym
from vision_hover.control.symbolic import Expr as Num


@dataclass(frozen=True)
class Bump:
    """Psi_{A,B}: 1 on |s| <= A, 0 on |s| >= B, C^inf in between (A < B)."""

    A: float
    B: float

    def __post_init__(self) -> None:
        if not 0 < self.A < self.B:
            raise ValueError("bump needs 0 < A < B")

    def _lam(self, a: Num) -> Num:
        """lambda at |s| = a, inside (A, B) only: elsewhere 0, where the middle formula stays finite."""
        inside = (a > self.A) * (a < self.B) if sym.is_symbolic(a) else np.logical_and(a > self.A, a < self.B)
        return sym.safe(inside, (2.0 * a - self.A - self.B) / (self.B - self.A), 0.0)

    def psi_of_abs(self, a: Num) -> Num:
        """Psi at |s| = a >= 0."""
        lam = self._lam(a)
        middle = 0.5 * (1.0 + sym.tanh(-lam / (1.0 - lam * lam)))
        return sym.if_else(a <= self.A, 1.0, sym.if_else(a >= self.B, 0.0, middle))

    def dpsi_of_abs(self, a: Num) -> Num:
        """dPsi/d|s| at |s| = a."""
        lam = self._lam(a)
        q = 1.0 - lam * lam
        th = sym.tanh(-lam / q)
        middle = 0.5 * (1.0 - th * th) * (-(1.0 + lam * lam) / (q * q)) * (2.0 / (self.B - self.A))
        return sym.if_else(a <= self.A, 0.0, sym.if_else(a >= self.B, 0.0, middle))

    def __call__(self, s: Num) -> Num:
        return self.psi_of_abs(sym.fabs(s))

    def phi(self, s: Num) -> Num:
        """Phi_{A,B} = 1 - Psi_{A,B}."""
        return 1.0 - self(s)



@dataclass(frozen=True)
class TimingLaw:
    """(4.23) with the reference speed gamma_r' = V Psi_{A_r,B_r}(|z1|) of Section 4.4.1.

    k1, k3: speed-tracking gains [1/s], [s/m^2]; V: path speed [m/s] for a unit-speed path;
    bump: Psi_{A,B} on the trigger [m/s^2]; M: the offset of (4.23) [m/s^2], M != 0;
    wait: Psi_{A_r,B_r} on |z1| [m] that holds the reference back for large errors."""

    k1: float = 1.0
    k3: float = 1.0
    V: float = 1.0
    bump: Bump = field(default_factory=lambda: Bump(0.5, 1.0))
    M: float = 1.0
    wait: Bump = field(default_factory=lambda: Bump(0.5, 1.0))
    trigger: Literal["v2", "v2w"] = "v2w"


    def reference_speed(self, z1: Num, z2: Num) -> tuple[Num, Num]:
        """(gamma_r', gamma_r'') from |z1| with |z1|' = z1^T z2 / |z1| (V, 0 while |z1| <= A_r)."""
        a2 = sym.dot(z1, z1)
        far = a2 > self.wait.A**2
        a = sym.sqrt(sym.safe(far, a2, self.wait.A**2))
        speed = sym.if_else(far, self.V * self.wait.psi_of_abs(a), self.V)
        accel = sym.if_else(far, self.V * self.wait.dpsi_of_abs(a) * sym.dot(z1, z2) / a, 0.0)
        return speed, accel

    def gamma_ddot(self, v: Num, s3: Num, c: Num, gdot: Num, gr_dot: Num, gr_ddot: Num) -> tuple[Num, Num]:
        """(gamma'', Psi(trigger)) from v = (v1, v2, v3) of (4.21), s3 = e3^T p_d', c = sqrt(1 - s3^2)."""
        if self.trigger == "v2":
            psi = self.bump(v[1])
        else:
            w = v[2] * c - v[0] * s3
            trig2 = v[1] * v[1] + w * w
            # Psi = 1 wherever |(v2, w)| <= A: the root is taken only above A (finite derivative)
            psi = self.bump.psi_of_abs(sym.sqrt(sym.safe(trig2 > self.bump.A**2, trig2, self.bump.A**2)))
        zg = gdot - gr_dot
        track = -(self.k1 * zg + self.k3 * zg * zg * zg - gr_ddot)
        return (1.0 - psi) * track + psi * (v[0] - self.M) / c, psi
