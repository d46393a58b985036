"""Bounded control laws for the double integrator x1' = x2, x2' = u, with their Lyapunov functions.

Two reusable pieces, both elementwise on numpy arrays (one double integrator per component):

- :class:`SaturatedPD` -- Appendix A.1: u = -sigma(k1 x1 + k2 x2), |u| <= sigma_max, with the
  strict Lyapunov function V = 1/2 y^T P y + int_0^s sigma, y = (sigma(s), x2), s = k1 x1 + k2 x2,
  and V' = y^T Q y.  Two printed typos are corrected (docs/chapter2.md, App. A): (A.1) needs the
  minus sign (with k1, k2 > 0, u = +sigma(s) is positive feedback; the printed P and Q are those
  of u = -sigma(s)), and the weight must satisfy 0 < a < k2^2 / k1, not a > k2^2 / k1 (det P =
  a k1 (1 - a k1 / k2^2) > 0 and Q11 < 0 where sigma' -> 0 both need a < k2^2 / k1).
- :class:`NestedDI` -- Proposition 13, (3.8): with z = x2 + sigma(x1),
  u = -[z / (Omega(x2) + Omega(sigma(x1)))] (rho(z) + sigma(x1)) / Omega'(x2) - sigma'(x1) x2 / Omega'(x2),
  V = phi(x1) + 1/2 (Omega(x2) + Omega(sigma(x1)))^2, V' = -sigma(x1)^2 - z rho(z) exactly.
  The printed second term of (3.8) has ``+``; differentiating V gives ``-`` (it must cancel
  Omega'(sigma) sigma'(x1) x2 (Omega(x2) + Omega(sigma)), and Omega'(sigma) = 1 since |sigma| < 2 sigma_max).
  The quotient z / (Omega(x2) + Omega(sigma)) is in (0, 1] for an odd Omega with Omega' >= 1, so
  |u| <= (rho_max + sigma_max + sigma'_max |x2|) / Omega'(x2), the bound of Proposition 13.

Saturations are objects with ``__call__``, ``d1`` (derivative), ``integral`` (int_0^s) and bound
``M``, e.g. :class:`vision_hover.control.sigmoid.AlgebraicSigmoid`
(M r s / sqrt(1 + r^2 s^2): sigma_max = M, sigma'_max = M r).

:class:`DoubleIntegratorAgent` flies the fully actuated rigid body with one of these laws per
world axis (the :class:`~vision_hover.control.contract.TruthFedController` of kind
``double-integrator``): x1 = p_i - p*_i, x2 = v_i from the mocap sample, the world force
m (u + g e3) (simulator world W, z up) sent as the body force R^T m (u + g e3), and a bounded
attitude PD that holds R_WB at the identity. The laws are frame-free, so no thesis-frame
conversion is needed.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Protocol

import casadi as ca
import numpy as np

from vision_hover.control import compiled
from vision_hover.control import symbolic as sym
from vision_hover.control.sigmoid import AlgebraicSigmoid
from vision_hover.control.signals import DOUBLE_INTEGRATOR_SIGNALS
from vision_hover.geometry.rotations import vee
from vision_hover.messages import Actuation, MocapSample
from vision_hover.signal_log import RowLayout, SignalRow

Array = np.ndarray
Vec3 = tuple[float, float, float]


class Saturation(Protocol):
    """A C^2 odd saturation with |s(x)| < M, derivative ``d1`` and integral from 0."""

    @property
    def M(self) -> float: ...

    def __call__(self, s: Array) -> Array: ...

    def d1(self, s: Array) -> Array: ...

    def integral(self, s: Array) -> Array: ...


def max_slope(sat: Saturation) -> float:
    """sup |sat'|: for the algebraic sigmoid, M r at 0; otherwise sat'(0) (odd, bell-shaped slope)."""
    return float(sat.d1(np.array(0.0)))


# --------------------------------------------------------------------------- Appendix A.1


@dataclass(frozen=True, init=False)
class SaturatedPD:
    """u = -sigma(k1 x1 + k2 x2) (A.1, sign corrected); |u| < sigma.M.

    k1 [1/s^2], k2 [1/s] > 0; ``a`` in (0, k2^2 / k1) weights the Lyapunov function (default: half
    the upper limit); sigma defaults to ``AlgebraicSigmoid(1, 1)``. The constructor resolves the
    defaults, so the fields always hold a saturation and a number.
    """

    k1: float
    k2: float
    sigma: Saturation
    a: float

    def __init__(self, k1: float, k2: float, sigma: Saturation | None = None, a: float | None = None) -> None:
        if k1 <= 0 or k2 <= 0:
            raise ValueError("k1 and k2 must be positive (Appendix A.1)")
        a_max = k2**2 / k1
        if a is None:
            a = 0.5 * a_max
        elif not 0 < a < a_max:
            raise ValueError(f"a = {a} must lie in (0, k2^2/k1 = {a_max}) for P > 0 and Q < 0")
        object.__setattr__(self, "k1", k1)
        object.__setattr__(self, "k2", k2)
        object.__setattr__(self, "sigma", AlgebraicSigmoid(1.0, 1.0) if sigma is None else sigma)
        object.__setattr__(self, "a", a)

    @property
    def bound(self) -> float:
        """sup |u| = sigma_max."""
        return float(self.sigma.M)

    def s(self, x1: Array | float, x2: Array | float) -> Array:
        """s = k1 x1 + k2 x2."""
        return self.k1 * np.asarray(x1) + self.k2 * np.asarray(x2)

    def u(self, x1: Array, x2: Array) -> Array:
        """The control (A.1)."""
        return -self.sigma(self.s(x1, x2))

    def P(self) -> Array:
        """P = [[a, -a k1/k2], [-a k1/k2, k1]] (positive definite for a < k2^2/k1)."""
        a, k1, k2 = self.a, self.k1, self.k2
        return np.array([[a, -a * k1 / k2], [-a * k1 / k2, k1]])

    def Q(self, x1: float, x2: float) -> Array:
        """Q(x) of Appendix A.1, with V' = y^T Q y, y = (sigma(s), x2)."""
        a, k1, k2 = self.a, self.k1, self.k2
        ds = float(self.sigma.d1(self.s(x1, x2)))
        return np.array([[a * k1 / k2 - k2 - a * k2 * ds, a * k1 * ds], [a * k1 * ds, -a * k1**2 / k2 * ds]])

    def V(self, x1: Array, x2: Array) -> Array:
        """Lyapunov function 1/2 y^T P y + int_0^s sigma (elementwise)."""
        a, k1, k2 = self.a, self.k1, self.k2
        s = self.s(x1, x2)
        y1, y2 = self.sigma(s), np.asarray(x2)
        quad = 0.5 * (a * y1**2 - 2 * a * k1 / k2 * y1 * y2 + k1 * y2**2)
        out: Array = quad + self.sigma.integral(s)
        return out

    def V_dot(self, x1: Array, x2: Array) -> Array:
        """V' along the closed loop: -(k2 - a k1/k2) sigma^2 - a k2 sigma' (sigma - k1 x2 / k2)^2 = y^T Q y."""
        a, k1, k2 = self.a, self.k1, self.k2
        s = self.s(x1, x2)
        y1, ds = self.sigma(s), self.sigma.d1(s)
        return -(k2 - a * k1 / k2) * y1**2 - a * k2 * ds * (y1 - k1 / k2 * np.asarray(x2)) ** 2


# --------------------------------------------------------------------------- Proposition 13


@dataclass(frozen=True)
class QuadraticTail:
    """Omega(s) = s + sign(s) h(|s| - c), h(r) = k r^4 / (1 + r^2) for r > 0 (else 0): odd, C^3,
    Omega(s) = s for |s| <= c, Omega' >= 1, asymptotically quadratic (k |s|^2) -- as Proposition 13 asks
    with c >= 2 sigma_max."""

    c: float
    k: float = 1.0

    def __call__(self, s: Array) -> Array:
        s = np.asarray(s, dtype=float)
        r = np.maximum(np.abs(s) - self.c, 0.0)
        out: Array = s + np.sign(s) * self.k * r**4 / (1.0 + r**2)
        return out

    def d1(self, s: Array) -> Array:
        """Omega'(s) = 1 + k (4 r^3 + 2 r^5) / (1 + r^2)^2 >= 1."""
        r = np.maximum(np.abs(np.asarray(s, dtype=float)) - self.c, 0.0)
        out: Array = 1.0 + self.k * (4 * r**3 + 2 * r**5) / (1.0 + r**2) ** 2
        return out


@dataclass(frozen=True, init=False)
class NestedDI:
    """Proposition 13's bounded law (3.8) (sign of its second term corrected), elementwise.

    sigma, rho: C^2 saturations (default ``AlgebraicSigmoid(1, 1)`` and ``AlgebraicSigmoid(1, 2)``);
    omega: Omega of Proposition 13 (default :class:`QuadraticTail` with c = 2 sigma_max, which makes
    sup |u| finite a priori). The constructor resolves the defaults, so the fields are never None.
    """

    sigma: Saturation
    rho: Saturation
    omega: QuadraticTail

    def __init__(
        self, sigma: Saturation | None = None, rho: Saturation | None = None, omega: QuadraticTail | None = None
    ) -> None:
        sigma = AlgebraicSigmoid(1.0, 1.0) if sigma is None else sigma
        if omega is None:
            omega = QuadraticTail(2.0 * sigma.M)
        elif omega.c < 2.0 * sigma.M:
            raise ValueError("Omega must be the identity on |s| < 2 sigma_max (Proposition 13)")
        object.__setattr__(self, "sigma", sigma)
        object.__setattr__(self, "rho", AlgebraicSigmoid(1.0, 2.0) if rho is None else rho)
        object.__setattr__(self, "omega", omega)

    def _quotient(self, x2: Array, sx1: Array) -> Array:
        """(x2 + sigma) / (Omega(x2) + Omega(sigma)) in (0, 1]; its limit 1/Omega'(x2) at x2 = -sigma."""
        num = x2 + sx1
        den = self.omega(x2) + self.omega(sx1)
        small = np.abs(num) < 1e-12
        return np.where(small, 1.0 / self.omega.d1(x2), num / np.where(small, 1.0, den))

    def u(self, x1: Array, x2: Array) -> Array:
        """The control (3.8) with the corrected sign."""
        x1, x2 = np.asarray(x1, dtype=float), np.asarray(x2, dtype=float)
        sx1 = self.sigma(x1)
        z = x2 + sx1
        dO = self.omega.d1(x2)
        out: Array = -self._quotient(x2, sx1) * (self.rho(z) + sx1) / dO - self.sigma.d1(x1) * x2 / dO
        return out

    def bound(self, x2: Array) -> Array:
        """|u| <= (rho_max + sigma_max + sigma'_max |x2|) / Omega'(x2) (Proposition 13)."""
        x2 = np.asarray(x2, dtype=float)
        out: Array = (self.rho.M + self.sigma.M + max_slope(self.sigma) * np.abs(x2)) / self.omega.d1(x2)
        return out

    def global_bound(self) -> float:
        """sup over x2 of :meth:`bound` (finite because Omega is asymptotically quadratic), numerically."""
        x2 = np.concatenate([np.linspace(0.0, 50.0 * (self.omega.c + 1.0), 20001), [1e6]])
        return float(np.max(self.bound(x2)))

    def V(self, x1: Array, x2: Array) -> Array:
        """V = phi(x1) + 1/2 (Omega(x2) + Omega(sigma(x1)))^2."""
        x1, x2 = np.asarray(x1, dtype=float), np.asarray(x2, dtype=float)
        out: Array = self.sigma.integral(x1) + 0.5 * (self.omega(x2) + self.omega(self.sigma(x1))) ** 2
        return out

    def V_dot(self, x1: Array, x2: Array) -> Array:
        """V' = -sigma(x1)^2 - z rho(z), z = x2 + sigma(x1) (Proposition 13, equality for the corrected law)."""
        x1, x2 = np.asarray(x1, dtype=float), np.asarray(x2, dtype=float)
        sx1 = self.sigma(x1)
        z = x2 + sx1
        out: Array = -(sx1**2) - z * self.rho(z)
        return out


# --------------------------------------------------------------------------- the controller


def input_bound(law: SaturatedPD | NestedDI, x2: Array) -> Array:
    """The proven bound on |u| at velocity x2: sigma_max (A.1) or Proposition 13's bound."""
    if isinstance(law, SaturatedPD):
        return np.full(np.shape(x2), law.bound)
    return law.bound(x2)


class DIControllerSettings(Protocol):
    """What :class:`DoubleIntegratorAgent` reads of its settings (the scenario's ``controller``
    section of kind ``double-integrator`` is one): rate [Hz], target p* in W [m], attitude-hold
    gains [N m per unit vee(R - R^T)/2] and [N m s]."""

    @property
    def rate_hz(self) -> float: ...

    @property
    def target_p_W(self) -> Vec3: ...

    @property
    def attitude_kp(self) -> float: ...

    @property
    def attitude_kd(self) -> float: ...


# --------------------------------------------------------------------------- the compiled agent law

AGENT_IN = compiled.Layout.of(("p_W", (3,)), ("v_W", (3,)), ("R_WB", (3, 3)), ("omega_B", (3,)), ("target", (3,)),
                              ("hold", (4,)))
"""The compiled agent's flat input before the law's parameters: the mocap sample, the target p* [m] and
(m [kg], g [m/s^2], attitude_kp, attitude_kd); then the float fields of the law (:func:`compiled.parameters`)."""
AGENT_OUT = compiled.Layout.of(("f_B", (3,)), ("n_B", (3,)), ("u", (3,)), ("u_bound", (3,)), ("V", ()))
"""The compiled agent's flat output: the command (simulator frames), then the logged signals."""


def _omega_sym(om: Any, s: ca.SX) -> tuple[ca.SX, ca.SX]:
    """:class:`QuadraticTail` (Omega, Omega') on SX (``om``: its symbolic copy)."""
    r = ca.fmax(ca.fabs(s) - om.c, 0.0)
    return s + ca.sign(s) * om.k * r**4 / (1.0 + r**2), 1.0 + om.k * (4 * r**3 + 2 * r**5) / (1.0 + r**2) ** 2


def _law_sym(law: Any, x1: ca.SX, x2: ca.SX) -> tuple[Any, Any, Any]:
    """(u, its proven bound, V) per axis on SX, as :meth:`SaturatedPD.u` / :meth:`NestedDI.u`, :func:`input_bound`
    and ``V`` compute them (``law``: a symbolic copy, :func:`compiled.symbolic_copy`)."""
    if isinstance(law, SaturatedPD):
        a, k1, k2 = law.a, law.k1, law.k2
        sigma: Any = law.sigma
        s = k1 * x1 + k2 * x2
        y1 = sigma(s)
        V = 0.5 * (a * y1**2 - 2 * a * k1 / k2 * y1 * x2 + k1 * x2**2) + sigma.integral(s)
        return -y1, sigma.M * ca.DM.ones(3), V
    sigma, rho = law.sigma, law.rho
    sx1 = sigma(x1)
    z = x2 + sx1
    om2, dO = _omega_sym(law.omega, x2)
    om1 = _omega_sym(law.omega, sx1)[0]
    small = ca.fabs(z) < 1e-12
    quotient = ca.if_else(small, 1.0 / dO, z / sym.safe(ca.logic_not(small), om2 + om1, 1.0))
    u = -quotient * (rho(z) + sx1) / dO - sigma.d1(x1) * x2 / dO
    bound = (rho.M + sigma.M + sigma.d1(0.0) * ca.fabs(x2)) / dO
    V = sigma.integral(x1) + 0.5 * (om2 + om1) ** 2
    return u, bound, V


def compilable(law: SaturatedPD | NestedDI) -> bool:
    """Whether the agent can compile ``law``: its saturations are the algebraic sigmoid (and Omega the
    :class:`QuadraticTail`), whose formulas :func:`_law_sym` knows."""
    sats = [law.sigma] if isinstance(law, SaturatedPD) else [law.sigma, law.rho]
    tail_ok = isinstance(law, SaturatedPD) or type(law.omega) is QuadraticTail
    return tail_ok and all(type(s) is AlgebraicSigmoid for s in sats)


def build_agent_law(law: SaturatedPD | NestedDI) -> ca.Function:
    """The agent's update as one function of :data:`AGENT_IN` + the law's parameters to :data:`AGENT_OUT`:
    x1 = p - p*, x2 = v per world axis, the law, f_B = R^T m (u + g e3) and the attitude hold. ``law`` gives
    the structure only; its numbers are inputs."""
    law_sym, p_law = compiled.symbolic_copy(law, "law")
    layout = compiled.Layout.of(*AGENT_IN.blocks, ("law", (len(p_law),)))
    flat, v = layout.symbols({"law": ca.vertcat(*p_law)})
    mass, grav, kp, kd = (v["hold"][i] for i in range(4))
    x1, x2, R = v["p_W"] - v["target"], v["v_W"], v["R_WB"]
    u, bound, V = _law_sym(law_sym, x1, x2)
    f_W = mass * (u + ca.vertcat(0.0, 0.0, grav))
    A = R - R.T
    n_B = -kp * 0.5 * ca.vertcat(A[2, 1] - A[1, 2], A[0, 2] - A[2, 0], A[1, 0] - A[0, 1]) / 2.0 - kd * v["omega_B"]
    out = {"f_B": R.T @ f_W, "n_B": n_B, "u": u, "u_bound": bound, "V": ca.sum1(V)}
    return ca.Function(f"double_integrator_{type(law).__name__.lower()}", [flat], [AGENT_OUT.pack_symbolic(out)],
                       {"cse": True})


class DoubleIntegratorAgent:
    """A :class:`~vision_hover.control.contract.TruthFedController`: mocap sample -> per-axis
    bounded law -> body force and torque.

    Output: f_B = R^T m (u + g e3) [N], n_B = attitude hold [N m] (simulator frames).

    Each update is one call of a compiled function (:func:`build_agent_law`; built once per process and law
    structure, every number an input) where the law is :func:`compilable`, else the numpy methods of the
    law (:meth:`update_numpy`); the two agree to rounding (tests/test_double_integrator.py).
    """

    signals = DOUBLE_INTEGRATOR_SIGNALS

    def __init__(self, law: SaturatedPD | NestedDI, c: DIControllerSettings, mass: float, gravity: float,
                 compiled_law: bool = True) -> None:
        self.law, self.c, self.rate_hz = law, c, c.rate_hz
        self.mass, self.gravity = mass, gravity
        self.target = np.array(c.target_p_W, dtype=float)
        self._signals: Mapping[str, Array] = {}
        self._call: compiled.FlatCall | None = None
        if compiled_law and compilable(law):
            values, structure = compiled.parameters(law)
            self._call = compiled.FlatCall(compiled.cached(("double-integrator", structure),
                                                           lambda: build_agent_law(law)))
            layout = compiled.Layout.of(*AGENT_IN.blocks, ("law", (len(values),)))
            self._in = layout.views(self._call.x)
            self._in["target"][...] = self.target
            self._in["hold"][...] = [mass, gravity, c.attitude_kp, c.attitude_kd]
            self._in["law"][...] = values
            self._out = AGENT_OUT.index
            shapes = dict(AGENT_OUT.blocks)
            self._rows = RowLayout((k, self._out[k], shapes[k]) for k in ("u", "u_bound", "V"))

    def update(self, sample: MocapSample) -> Actuation:
        """One update: u per axis, gravity compensation, attitude hold."""
        if self._call is None:
            return self.update_numpy(sample)
        x = self._in
        x["p_W"][...] = sample.p_W
        x["v_W"][...] = sample.v_W
        x["R_WB"][...] = sample.R_WB
        x["omega_B"][...] = sample.omega_B
        y = self._call().copy()
        ix = self._out
        self._signals = SignalRow(y, self._rows)  # views of y, stacked by the loop at the end
        return Actuation(y[ix["f_B"]], y[ix["n_B"]])

    def update_numpy(self, sample: MocapSample) -> Actuation:
        """:meth:`update` by the law's numpy methods (the reference of the compiled update)."""
        x1, x2 = sample.p_W - self.target, sample.v_W
        u = self.law.u(x1, x2)
        f_W = self.mass * (u + np.array([0.0, 0.0, self.gravity]))
        R = sample.R_WB
        n_B = -self.c.attitude_kp * vee(R - R.T) / 2.0 - self.c.attitude_kd * sample.omega_B
        self._signals = {
            "u": u,
            "u_bound": input_bound(self.law, x2),
            "V": np.array(float(np.sum(self.law.V(x1, x2)))),
        }
        return Actuation(R.T @ f_W, n_B)

    def log_signals(self) -> Mapping[str, Array]:
        """u [m/s^2], its proven bound per axis, V summed over the axes (from the measured state)."""
        return self._signals

    def batch_law(self) -> compiled.AgentLaw | None:
        """:meth:`update` as data (:class:`~vision_hover.control.compiled.AgentLaw`) for N episodes in one call;
        None where the law is not compiled (:func:`compilable`)."""
        if self._call is None:
            return None
        sl, out = AGENT_IN.slices(), AGENT_OUT.slices()
        return compiled.AgentLaw(self._call.fn, self._call.x.copy(), {k: sl[k] for k in compiled.SAMPLE_FIELDS},
                                 (out["f_B"], out["n_B"]), self._rows)
