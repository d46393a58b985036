"""Chapter 3: trajectory tracking by adaptive backstepping (Theorems 15 and 16).

Thesis frame throughout (z down, :mod:`vision_hover.control.thesis_frames`
converts). Error states and virtual control ((3.9)-(3.14)), elementwise:

    z1 = p - p_d,   z1' = pdot - p_d',   z2 = z1' + sigma(z1),
    u*(z1, z2) = -rho(z2) - sigma(z1) - sigma'(z1) (z2 - sigma(z1))          (3.8), (3.11)
    u_hat = -(T/m) R e3 + g e3 + b1_hat - p_d''                              (3.13)
    z3 = u_hat - u*                                                          (3.14)

(3.8) with Omega(s) = s (the thesis prints no Omega; the identity meets its conditions),
so dV2/dz2 = z2; the printed ``+ sigma' x2 / Omega'`` of (3.8) is ``-`` (docs/chapter3.md, D1).
Estimator (3.17) with the corrected smooth projection
(:class:`~vision_hover.control.projection.SmoothProjection`):

    b1_hat' = k_b1 Proj(xi, b1_hat),  xi = z2 - (du*/dz2)^T z3.

With ``Gamma = k3 z3 + z2 + b1_hat' - p_d''' - u*'_hat`` (u*'_hat: the derivative of u*
with b1_hat in place of b):

- angular-velocity actuation (3.19): ``mu = (T', w1, w2) = -m M(T)^-1 R^T Gamma``;
- torque actuation (3.20)-(3.23): ``z4 = (1/m) R M(T) mu + Gamma``,
  ``nu = (T'', tau1, tau2) = -m M(T)^-1 R^T (z3 + k4 z4 + (1/m) R S(w) M(T) mu
  + (1/m) R M'(T) mu + h_hat)``, ``b2_hat' = k_b2 Proj((dGamma/dz2)^T z4, b2_hat)``,
  h_hat = dGamma/dt along the model with b2_hat for b, and n = J tau + S(w) J w (3.6).

The yaw input is free (omega3 = 0, tau3 = 0 as in Section 3.6). T and T' are controller
states integrated at the update rate. Assumption 14 (T >= T_min > 0) is monitored:
below the floor the law inverts M(T_min) instead, and the step is counted and reported
(``thrust_floor_hits``), never raised.

The law is written once as CasADi expressions (:class:`Chapter3Law`); u*'_hat, h_hat (``jtimes``
along the model) and dGamma/dz2 (``jacobian``) are CasADi's exact derivatives, and each controller
calls one compiled function per update (:mod:`vision_hover.control.compiled`: arrays in, arrays out),
built once per process and law structure, with every gain and model number an input. The same call
gives the command, the logged signals and the states after the hold interval (T and T' with T' or T''
held; the estimates by one Euler step of (3.17) where the step stays inside the projection's ball,
else by the projection's own sub-steps, :meth:`SmoothProjection.step`, in Python).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Protocol

import casadi as ca
import numpy as np

from vision_hover.control import compiled
from vision_hover.control import symbolic as sym
from vision_hover.control.projection import SmoothProjection
from vision_hover.control.references import Curve
from vision_hover.control.sigmoid import AlgebraicSigmoid
from vision_hover.control.signals import RATE_TRACKING_SIGNALS, TORQUE_TRACKING_SIGNALS
from vision_hover.control.symbolic import SX, Expr
from vision_hover.control.thesis_frames import simulator_command, simulator_inputs
from vision_hover.geometry.frames import world_to_thesis_rotation
from vision_hover.messages import Actuation, MocapSample
from vision_hover.signal_log import RowLayout, SignalRow

Array = np.ndarray
E3 = np.array([0.0, 0.0, 1.0])
JET_ORDER = 4  # p_d^(k)(t), k = 0..4: h of the torque law needs the fourth derivative


@dataclass(frozen=True)
class TrackingGains:
    """Gains of Theorems 15/16 (defaults: Section 3.6.1)."""

    k3: float = 4.0
    k4: float = 5.0
    kb1: float = 1.0
    kb2: float = 1.0
    sigma: AlgebraicSigmoid = field(default_factory=lambda: AlgebraicSigmoid(1.0, 1.0))
    rho: AlgebraicSigmoid = field(default_factory=lambda: AlgebraicSigmoid(1.0, 2.0))


@dataclass(frozen=True)
class TrackingModel:
    """What the law knows of the vehicle: mass [kg], gravity [m/s^2], inertia J [kg m^2]
    in the thesis body frame (motor lag is not known)."""

    mass: float
    gravity: float = 9.81
    J: Array = field(default_factory=lambda: np.diag([4.5e-4, 4.5e-4, 9e-4]))


class LawModel(Protocol):
    """What :class:`Chapter3Law` reads of the vehicle: numbers (a :class:`TrackingModel`) or, when the law
    is built as a CasADi function, SX symbols (:class:`_SymbolicModel`)."""

    @property
    def mass(self) -> Expr: ...

    @property
    def gravity(self) -> Expr: ...

    @property
    def J(self) -> Expr: ...


@dataclass(frozen=True)
class _SymbolicModel:
    """The model's numbers as SX symbols: inputs of the compiled law (:func:`build_law`)."""

    mass: SX
    gravity: SX
    J: SX


def M_of(T: float) -> Array:
    """M(T) of Section 3.4: RM(T) mu = -(T' R e3 + T R S(w) e3) for mu = (T', w1, w2)."""
    return np.array([[0.0, 0.0, -T], [0.0, T, 0.0], [-1.0, 0.0, 0.0]])


def M_apply(T: Expr, mu: Expr) -> Expr:
    """M(T) mu = (-T mu3, T mu2, -mu1)."""
    return sym.vector(-T * mu[2], T * mu[1], -mu[0])


def M_inv_apply(T: Expr, y: Expr) -> Expr:
    """M(T)^-1 y = (-y3, y2 / T, -y1 / T)."""
    return sym.vector(-y[2], y[1] / T, -y[0] / T)


class Chapter3Law:
    """The expressions of Section 3.4 as functions of the state, for numbers or CasADi expressions."""

    def __init__(self, gains: TrackingGains, model: LawModel, projection: SmoothProjection) -> None:
        self.g, self.m, self.proj = gains, model, projection

    def terms(self, z1: Expr, z2: Expr, T: Expr, R: Expr, b1: Expr, a_d: Expr, j_d: Expr) -> dict[str, Expr]:
        """u*, its partials, z3, xi, b1_hat', u*'_hat and Gamma at one state.

        Inputs (T frame): z1 [m], z2 [m/s], thrust T [N], R body->T, b1 = b1_hat [m/s^2],
        a_d = p_d'' [m/s^2], j_d = p_d''' [m/s^3]."""
        sig, rho, k = self.g.sigma, self.g.rho, self.g
        s1, ds1 = sig(z1), sig.d1(z1)
        x2 = z2 - s1  # = z1'
        ustar = -rho(z2) - s1 - ds1 * x2
        du1 = -ds1 - sig.d2(z1) * x2 + ds1 * ds1
        du2 = -rho.d1(z2) - ds1
        uhat = -(T / self.m.mass) * R[:, 2] + self.m.gravity * E3 + b1 - a_d
        z3 = uhat - ustar
        xi = z2 - du2 * z3
        b1dot = k.kb1 * self.proj(xi, b1)
        udot_hat = du1 * x2 + du2 * (uhat + ds1 * x2)
        gamma = k.k3 * z3 + z2 + b1dot - j_d - udot_hat
        return {"ustar": ustar, "du2": du2, "uhat": uhat, "z3": z3, "xi": xi, "b1dot": b1dot, "Gamma": gamma}


@dataclass(frozen=True)
class _Symbols:
    """The law's variables as SX symbols (thesis frame); the law is differentiated in these."""

    z1: SX
    z2: SX
    T: SX
    Tdot: SX
    R: SX
    w: SX
    b1: SX
    b2: SX
    jet: list[SX]

    @staticmethod
    def make() -> _Symbols:
        v = SX.sym
        return _Symbols(v("z1", 3), v("z2", 3), v("T"), v("Tdot"), v("R", 3, 3), v("w", 3), v("b1", 3), v("b2", 3),
                        [v(f"jet{k}", 3) for k in range(JET_ORDER + 1)])

    def listed(self) -> list[SX]:
        return [self.z1, self.z2, self.T, self.Tdot, self.R, self.w, self.b1, self.b2, *self.jet]


@dataclass(frozen=True)
class _Hold:
    """What the controller adds around the law, as SX symbols: the thrust state ``T_state`` (the law's T is
    it floored at T_min) and the hold interval ``dt`` [s]."""

    T_state: SX
    dt: SX

    @staticmethod
    def make() -> _Hold:
        return _Hold(SX.sym("T_state"), SX.sym("dt"))


def _held(law: Chapter3Law, s: _Symbols, h: _Hold, drives: list[tuple[SX, Expr, Expr]]) -> dict[str, Expr]:
    """The blocks both laws add after the law: the thrust command (0, 0, T_state) along +z_B, the
    estimates (b_hat, gain, xi) stepped over dt where every step stays inside the ball
    (:meth:`SmoothProjection.euler_inside`), and the logged signals (the estimates before the step, T_state,
    p_d and the floor flag: T floored above T_state exactly when T_min > T_state)."""
    steps = [law.proj.euler_inside(b, xi, gain, h.dt) for b, gain, xi in drives]
    inside = steps[0][0]
    for flag, _ in steps[1:]:
        inside = ca.logic_and(inside, flag)
    return {"f_B": ca.vertcat(0.0, 0.0, h.T_state), "inside": ca.if_else(inside, 1.0, 0.0),
            "b_next": ca.vertcat(*(b for _, b in steps)), "thrust": h.T_state, "p_d": s.jet[0],
            "thrust_floor_hit": ca.if_else(h.T_state < s.T, 1.0, 0.0)}


STATE_IN = (("p_W", (3,)), ("v_W", (3,)), ("R_WB", (3, 3)), ("omega_B", (3,)), ("T", ()), ("T_state", ()),
            ("Tdot", ()), ("b1", (3,)), ("b2", (3,)), ("jet", (JET_ORDER + 1, 3)), ("dt", ()))
_SIGNALS = (("thrust", ()), ("p_d", (3,)), ("thrust_floor_hit", ()))
OUT_RATE = compiled.Layout.of(("z1", (3,)), ("z2", (3,)), ("z3", (3,)), ("Tdot", ()), ("f_B", (3,)), ("n_B", (3,)),
                              ("omega_B", (3,)), ("xi1", (3,)), ("T_next", ()), ("inside", ()), ("b_next", (3,)),
                              ("b1_hat", (3,)), *_SIGNALS)
OUT_TORQUE = compiled.Layout.of(("z1", (3,)), ("z2", (3,)), ("z3", (3,)), ("z4", (3,)), ("Tddot", ()), ("f_B", (3,)),
                                ("n_B", (3,)), ("xi1", (3,)), ("xi2", (3,)), ("T_next", ()), ("Tdot_next", ()),
                                ("inside", ()), ("b_next", (6,)), ("b1_hat", (3,)), ("b2_hat", (3,)), *_SIGNALS)
"""The flat outputs: the errors, T' (rate law) or T'' (torque law), the command in simulator frames, the
drives xi of the estimators (3.17) (b1_hat' = k_b1 Proj(xi1, b1_hat), b2_hat' = k_b2 Proj(xi2, b2_hat)), the
thrust state after the hold interval dt (T_next, and T'_next for the torque law: T'' held), the estimates after
it where every step of (3.17) stays inside the projection's ball (``inside`` 1: b_next = b_hat + dt k xi,
:meth:`SmoothProjection.euler_inside`; 0: the controller steps them with :meth:`SmoothProjection.step`), and
the logged signals: the estimates before the update, the thrust state, p_d and whether T is below the floor."""


def input_layout(n_params: int) -> compiled.Layout:
    """The flat input: the mocap sample (simulator frames), the thrust the law uses (T, floored), the thrust
    state (T_state, as commanded), T', the estimates, the reference jet p_d^(k)(t) (T frame), the hold
    interval dt [s] and the parameters (:func:`parameter_values`)."""
    return compiled.Layout.of(*STATE_IN, ("params", (n_params,)))


def parameter_values(gains: TrackingGains, model: TrackingModel, projection: SmoothProjection) -> list[float]:
    """The law's numeric parameters in the order :func:`build_law` reads them: gains, projection,
    m [kg], g [m/s^2] and J (thesis body frame, row-major) [kg m^2]."""
    return [*compiled.parameters(gains)[0], *compiled.parameters(projection)[0], float(model.mass),
            float(model.gravity), *np.asarray(model.J, dtype=float).ravel()]


def rate_outputs(law: Chapter3Law, s: _Symbols, h: _Hold) -> dict[str, Expr]:
    """Theorem 15, (3.19): mu = (T', w1, w2) = -m M(T)^-1 R^T Gamma (the blocks of :data:`OUT_RATE`)."""
    t = law.terms(s.z1, s.z2, s.T, s.R, s.b1, s.jet[2], s.jet[3])
    mu = M_inv_apply(s.T, -law.m.mass * (s.R.T @ t["Gamma"]))
    omega_B = simulator_command(s.T, omega_T=ca.vertcat(mu[1], mu[2], 0.0))[2]
    return {"z1": s.z1, "z2": s.z2, "z3": t["z3"], "Tdot": mu[0], "n_B": SX.zeros(3), "omega_B": omega_B,
            "xi1": t["xi"], "T_next": h.T_state + mu[0] * h.dt, "b1_hat": s.b1,
            **_held(law, s, h, [(s.b1, law.g.kb1, t["xi"])])}


def torque_outputs(law: Chapter3Law, s: _Symbols, h: _Hold) -> dict[str, Expr]:
    """Theorem 16, (3.20)-(3.23) and n = J tau + S(w) J w (3.6) (the blocks of :data:`OUT_TORQUE`)."""
    m, R, w, T, Tdot = law.m.mass, s.R, s.w, s.T, s.Tdot
    t = law.terms(s.z1, s.z2, T, R, s.b1, s.jet[2], s.jet[3])
    mu = ca.vertcat(Tdot, w[0], w[1])
    z4 = R @ M_apply(T, mu) / m + t["Gamma"]
    # h_hat: dGamma/dt along the model with b2_hat for b (3.21)
    x1dot = s.z2 - law.g.sigma(s.z1)
    z2dot = t["uhat"] - s.b1 + s.b2 + law.g.sigma.d1(s.z1) * x1dot
    h_hat = sym.jvp(t["Gamma"], [s.z1, s.z2, T, R, s.b1, s.jet[2], s.jet[3]],
                    [x1dot, z2dot, Tdot, R @ sym.skew(w), t["b1dot"], s.jet[3], s.jet[4]])
    dG_dz2 = sym.jac(t["Gamma"], s.z2)
    Mdot_mu = ca.vertcat(-Tdot * mu[2], Tdot * mu[1], 0.0)
    inner = t["z3"] + law.g.k4 * z4 + (R @ sym.skew(w) @ M_apply(T, mu) + R @ Mdot_mu) / m + h_hat
    nu = M_inv_apply(T, -m * (R.T @ inner))
    tau = ca.vertcat(nu[1], nu[2], 0.0)
    J = law.m.J
    n_B = simulator_command(T, n_T=J @ tau + sym.cross(w, J @ w))[1]
    xi2, dt = dG_dz2.T @ z4, h.dt
    return {"z1": s.z1, "z2": s.z2, "z3": t["z3"], "z4": z4, "Tddot": nu[0], "n_B": n_B, "xi1": t["xi"], "xi2": xi2,
            "T_next": h.T_state + Tdot * dt + 0.5 * nu[0] * dt * dt, "Tdot_next": Tdot + nu[0] * dt,
            "b1_hat": s.b1, "b2_hat": s.b2, **_held(law, s, h, [(s.b1, law.g.kb1, t["xi"]), (s.b2, law.g.kb2, xi2)])}


def build_law(projection: SmoothProjection, torque: bool) -> ca.Function:
    """The flat function of :func:`input_layout` to :data:`OUT_TORQUE` (``torque``) or :data:`OUT_RATE`:
    the sample converted to thesis frames (:mod:`thesis_frames`), the errors z1 = p - p_d,
    z2 = z1' + sigma(z1), and the law. ``projection`` gives the structure only (its order n); every
    number is an input (:func:`parameter_values`)."""
    g_sym, p_gains = compiled.symbolic_copy(TrackingGains(), "gains")
    proj_sym, p_proj = compiled.symbolic_copy(projection, "projection")
    m, grav, J = SX.sym("mass"), SX.sym("gravity"), SX.sym("J", 3, 3)
    law, s, h = Chapter3Law(g_sym, _SymbolicModel(m, grav, J), proj_sym), _Symbols.make(), _Hold.make()
    out, layout = (torque_outputs(law, s, h), OUT_TORQUE) if torque else (rate_outputs(law, s, h), OUT_RATE)
    scalars = [*p_gains, *p_proj, m, grav]
    name = "tracking_" + ("torque" if torque else "rate")
    core = ca.Function(f"{name}_core", [*s.listed(), h.T_state, h.dt, *scalars, J], [layout.pack_symbolic(out)])
    flat, v = input_layout(len(scalars) + 9).symbols({"params": ca.vertcat(*scalars, ca.vec(J.T))})
    p, pdot, R, w = simulator_inputs(v["p_W"], v["v_W"], v["R_WB"], v["omega_B"])
    jet = [v["jet"][k, :].T for k in range(JET_ORDER + 1)]
    z1 = p - jet[0]
    z2 = (pdot - jet[1]) + g_sym.sigma(z1)
    y = core(z1, z2, v["T"], v["Tdot"], R, w, v["b1"], v["b2"], *jet, v["T_state"], v["dt"], *scalars, J)
    return ca.Function(name, [flat], [y], {"cse": True})


@dataclass
class TrackerStatus:
    """Running record of Assumption 14 and P1 as the controller sees them."""

    thrust_floor_hits: int = 0
    first_floor_hit_t: float | None = None
    min_thrust: float = float("inf")
    max_b1_norm: float = 0.0
    max_b2_norm: float = 0.0


class _TrackerBase:
    """Shared state and frame handling of the two Chapter 3 controllers (controller protocol).

    The estimates live in the flat law input (``b1``, ``b2``: the attributes read and set them); the
    thrust state T (None until the first update) and T' are floats. One compiled call per update gives the
    command, the logged signals and the states after the hold interval (:data:`OUT_RATE`, :data:`OUT_TORQUE`);
    the projection's sub-steps near the ball's boundary are the one step taken outside it."""

    torque = False
    _logged: tuple[str, ...] = ("z1", "z2", "z3", "b1_hat", "thrust", "p_d", "thrust_floor_hit")

    def __init__(
        self,
        reference: Curve,
        gains: TrackingGains,
        model: TrackingModel,
        projection: SmoothProjection,
        rate_hz: float,
        thrust_floor: float,
        initial_thrust: float | None = None,
    ) -> None:
        self.reference, self.law = reference, Chapter3Law(gains, model, projection)
        self.gains, self.model, self.proj = gains, model, projection
        self.rate_hz = float(rate_hz)
        self.dt = 1.0 / self.rate_hz
        self.thrust_floor = float(thrust_floor)
        params = parameter_values(gains, model, projection)
        key = ("chapter3", self.torque, compiled.parameters(projection)[1])
        self._call = compiled.FlatCall(compiled.cached(key, lambda: build_law(projection, self.torque)))
        layout = input_layout(len(params))
        self._in = layout.views(self._call.x)
        self._in["params"][...] = params
        self._in["dt"][...] = self.dt
        self._ix = (OUT_TORQUE if self.torque else OUT_RATE).index
        blocks = layout.slices()
        # the estimates the law steps (b1, and b2 for the torque law): adjacent in the input, as their drives
        # xi1, xi2 in the output
        self._estimates = slice(blocks["b1"].start, (blocks["b2"] if self.torque else blocks["b1"]).stop)
        self._b_rows = self._call.x[self._estimates].reshape(-1, 3)
        out = (OUT_TORQUE if self.torque else OUT_RATE).slices()
        self._xi = slice(out["xi1"].start, (out["xi2"] if self.torque else out["xi1"]).stop)
        self._gains = np.array([gains.kb1, gains.kb2] if self.torque else [gains.kb1], dtype=float)
        self._inside, self._b_next = out["inside"].start, out["b_next"]
        x = self._in
        self._fill = (x["p_W"], x["v_W"], x["R_WB"], x["omega_B"], x["T"], x["T_state"], x["Tdot"], x["jet"])
        shapes = dict((OUT_TORQUE if self.torque else OUT_RATE).blocks)
        self._rows = RowLayout((k, self._ix[k], shapes[k]) for k in self._logged)
        self.T: float | None = initial_thrust
        self.Tdot = 0.0
        self._in["jet"][...] = reference.derivatives(0.0, JET_ORDER)  # loads a compiled curve's kernel
        projection.step(np.full(3, projection.B), np.ones(3), 1.0, 1e-9)  # and the projection's
        self.status = TrackerStatus()
        self._signals: Mapping[str, Array | float] = {}

    # controller states, stored in the law's input
    b1 = compiled.InputState()
    b2 = compiled.InputState()

    def _evaluate(self, sample: MocapSample) -> Array:
        """The law's flat output (:data:`OUT_RATE` / :data:`OUT_TORQUE`, a fresh array) at ``sample`` with the
        current states, T floored at T_min (Assumption 14); its signals become :meth:`log_signals`. Sets T(0) on
        the first call."""
        t = float(sample.t)
        p, v, R, w, T_law, T_state, Tdot, jet = self._fill
        p[...] = sample.p_W
        v[...] = sample.v_W
        R[...] = sample.R_WB
        w[...] = sample.omega_B
        Tdot[...] = self.Tdot
        jet[...] = self.reference.derivatives(t, JET_ORDER)
        if self.T is None:  # T(0) minimizing |z3(0)|: T = m r3^T (g e3 + b1 - p_d'' - u*) = m r3^T z3 at T = 0
            T_law[...] = 0.0
            z3 = self._call()[self._ix["z3"]]
            self.T = float(self.model.mass * world_to_thesis_rotation(sample.R_WB)[:, 2] @ z3)
        T_law[...] = self._safe_thrust(t)
        T_state[...] = self.T
        y: Array = self._call().copy()
        self._signals = SignalRow(y, self._rows)
        return y

    def _safe_thrust(self, t: float) -> float:
        assert self.T is not None
        self.status.min_thrust = min(self.status.min_thrust, self.T)
        if self.thrust_floor <= self.T:
            return self.T
        self.status.thrust_floor_hits += 1
        if self.status.first_floor_hit_t is None:
            self.status.first_floor_hit_t = t
        return self.thrust_floor

    def _step_estimates(self, y: Array) -> None:
        """The estimates after the hold interval: the law's step where it stayed inside the ball, else
        :meth:`SmoothProjection.step` with the law's drives xi (which takes that same step for an estimate
        inside); the largest |b1_hat| (and |b2_hat|) so far, from the estimates after the update."""
        st = self.status
        if y[self._inside]:
            b = y[self._b_next]
            self._call.x[self._estimates] = b
        else:  # (b1, b2) and (xi1, xi2): adjacent in the input and the output
            self.proj.step_rows(self._b_rows, y[self._xi].reshape(-1, 3), self._gains, self.dt)
            b = self._call.x[self._estimates]
        b1 = b[0:3]
        st.max_b1_norm = max(st.max_b1_norm, math.sqrt(b1.dot(b1)))
        if self.torque:
            b2 = b[3:6]
            st.max_b2_norm = max(st.max_b2_norm, math.sqrt(b2.dot(b2)))

    def log_signals(self) -> Mapping[str, Array | float]:
        """Controller signals after the last update (thesis frame): z1..z4, b1_hat, b2_hat, p_d (arrays),
        thrust T and whether the thrust floor was hit (floats), as views of the law's output."""
        return self._signals

    def update(self, sample: MocapSample) -> Actuation:  # pragma: no cover - abstract
        raise NotImplementedError


class RateTracker(_TrackerBase):
    """Theorem 15: angular-velocity-actuated tracking law (3.19) with estimator (3.17).

    update(MocapSample) -> Actuation with thrust T [N] along +z_B and omega_cmd_B [rad/s]."""

    signals = RATE_TRACKING_SIGNALS

    torque = False

    def update(self, sample: MocapSample) -> Actuation:
        y, ix = self._evaluate(sample), self._ix
        cmd = Actuation(y[ix["f_B"]], y[ix["n_B"]], y[ix["omega_B"]])
        self.T = float(y[ix["T_next"]])  # the controller states over the hold interval: T + T' dt
        self._step_estimates(y)
        return cmd


class TorqueTracker(_TrackerBase):
    """Theorem 16: torque-actuated tracking law (3.23) with estimators (3.17) and b2_hat.

    update(MocapSample) -> Actuation with thrust T [N] along +z_B and body torque n_B [N m]."""

    signals = TORQUE_TRACKING_SIGNALS

    torque = True
    _logged = ("z1", "z2", "z3", "z4", "b1_hat", "b2_hat", "thrust", "p_d", "thrust_floor_hit")

    def __init__(
        self,
        reference: Curve,
        gains: TrackingGains,
        model: TrackingModel,
        projection: SmoothProjection,
        rate_hz: float,
        thrust_floor: float,
        initial_thrust: float | None = None,
        initial_thrust_rate: float = 0.0,
    ) -> None:
        super().__init__(reference, gains, model, projection, rate_hz, thrust_floor, initial_thrust)
        self.Tdot = float(initial_thrust_rate)

    def update(self, sample: MocapSample) -> Actuation:
        y, ix = self._evaluate(sample), self._ix
        cmd = Actuation(y[ix["f_B"]], y[ix["n_B"]])
        # the controller states over the hold interval, T'' held: T + T' dt + T'' dt^2 / 2, T' + T'' dt
        self.T, self.Tdot = float(y[ix["T_next"]]), float(y[ix["Tdot_next"]])
        self._step_estimates(y)
        return cmd
