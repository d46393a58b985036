"""Chapter 4: global path following with integral action (Lemmas 17-19, Section 4.3.2).

Thesis frame throughout (z down; :mod:`vision_hover.control.thesis_frames` converts).
States and virtual control ((4.1)-(4.7), Section 4.4.1), elementwise where vector:

    z1 = p - p_d(gamma),  z2 = pdot - gamma' p_d'(gamma),  z0' = dV_DI/dz2 = z2 + sigma(z1),
    u* = -k2 (z2 + sigma(z1)) - sigma(z1) - sigma'(z1) z2,
    F_d = m (-u* + g e3 - p_d'' + sigma(z0)),   p_d'' = gamma'^2 p_d'' + gamma'' p_d',
    T_d = |F_d|,  r3d = F_d / T_d,   T = T_d r3d^T r3                                (4.5)-(4.7)

with sigma(z0) the radial saturation sigma(|z0|) z0/|z0| (the gradient of the term
int_0^|z0| sigma of (4.3), whose missing d tau is restored) and gamma'' from the timing law
(4.23) (:mod:`vision_hover.control.path_following_timing`). T may be zero or negative.

Angular-velocity actuation, Lemma 18 / (4.13):
    w = P (R^T S(r3d) r3d'_hat + k_a S(e3) R^T ((T_d/m) dV_DI/dz2 + k3 r3d)) + w3 e3,
P = -S(e3)^2 = diag(1, 1, 0); b1_hat' = -(k_b1/k_a) (dr3d/dz2)^T r3 (Lemma 17's estimator
derived again: the printed ``(dr3d/dz2) S(e3) R^T r3d`` mixes frames; docs/chapter4.md, D2).

Torque actuation, Lemma 17 / (4.10)-(4.12):
    z4 = P w / k_a + G4,  G4 = P (-(1/k_a) R^T S(r3d) r3d'_hat - S(e3) R^T ((T_d/m) dV_DI/dz2 + k3 r3d)),
    tau = k_a P (-h_hat + S(e3) R^T r3d - k4 z4) + tau3 e3,  h_hat = G4' along the model with b2_hat,
    b2_hat' = k_b2 (dz4/dz2)^T z4,  n = J tau + S(w) J w (3.6).

Yaw (4.26)-(4.28): R_d = [r1d r2d r3d] with r1d along the part of p_d' normal to r3d and
r2d = r3d x p_d' / |.|; w3d = r2d^T r1d'; rate: w3 = w3d - l1 r2d^T r1 (4.28); torque:
tau3 = -l2 (w3 - w3d + l1 r2d^T r1) + w3d' - l1 (r2d^T r1)' (4.27).

Every derivative (r3d'_hat, h_hat, dr3d/dz2, dz4/dz2, w3d, w3d') is exact: the law is written once
as CasADi expressions (:class:`Chapter4Law`) and differentiated by CasADi (``jtimes`` along the model,
``jacobian`` in z2); each controller calls one compiled function per update
(:mod:`vision_hover.control.compiled`: arrays in, arrays out), built once per process and parameter set.
The path enters as its derivatives p_d^(k)(gamma0), k <= 4, at the current gamma0: the law's
gamma is gamma0 + dgamma with p_d' and p_d'' expanded to second order in dgamma (exact for the
second derivatives the torque law takes), evaluated at dgamma = 0.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from vision_hover.control import compiled
from vision_hover.control import symbolic as sym
from vision_hover.control.path_following_timing import TimingLaw
from vision_hover.control.references import Curve
from vision_hover.control.sigmoid import AlgebraicSigmoid
from vision_hover.control.signals import RATE_PATH_SIGNALS, TORQUE_PATH_SIGNALS
from vision_hover.control.symbolic import SX, Expr
from vision_hover.control.thesis_frames import simulator_command, simulator_inputs
from vision_hover.messages import Actuation, MocapSample
from vision_hover.signal_log import RowLayout, SignalRow

Array = np.ndarray
E3 = np.array([0.0, 0.0, 1.0])
JET_ORDER = 4  # p_d^(k)(gamma), k = 0..4: (4.21) needs p_d'', the torque law its second derivative


@dataclass(frozen=True)
class PathGains:
    """Gains of Section 4.4.1 (k_b2 = k_b1 / k_a)."""

    k2: float = 3.0
    k3: float = 1.0
    k4: float = 3.0
    ka: float = 20.0
    kb1: float = 1.0
    kb2: float = 1.0 / 20.0
    l1: float = 1.0
    l2: float = 1.0
    sigma: AlgebraicSigmoid = field(default_factory=lambda: AlgebraicSigmoid(2.0, 1.0))



def _taylor(derivs: list[Expr], dgamma: Expr) -> Expr:
    """f(gamma0 + dgamma) to second order from f(gamma0), f'(gamma0), f''(gamma0)."""
    return derivs[0] + dgamma * derivs[1] + (dgamma * dgamma / 2.0) * derivs[2]


class Chapter4Law:
    """The expressions of Section 4.3 as CasADi expressions of (z1, z2, z0, gamma, gamma', R, b_hat).

    ``jet``: p_d^(k)(gamma0), k = 0..4, at gamma0 (T frame, unit-speed path); ``dgamma`` = gamma - gamma0."""

    def __init__(self, gains: PathGains, timing: TimingLaw, mass: Expr, gravity: Expr) -> None:
        """``mass`` and ``gravity``: numbers, or SX symbols when the law is built as a CasADi function."""
        self.g, self.timing, self.m, self.grav = gains, timing, mass, gravity

    # -- (4.5)-(4.7), (4.21)-(4.23), (4.26) --------------------------------------------
    def virtual(self, z1: Expr, z2: Expr, z0: Expr, dgamma: Expr, gdot: Expr, jet: list[Expr]) -> dict[str, Expr]:
        """u*, F_d, T_d, r3d, gamma'', p_d'', dV_DI/dz2 and the yaw references r1d, r2d (zero where
        r3d is parallel to p_d': ``yaw_ok`` 0)."""
        g, sig = self.g, self.g.sigma
        p1 = _taylor([jet[1], jet[2], jet[3]], dgamma)
        p2 = _taylor([jet[2], jet[3], jet[4]], dgamma)
        s1, ds1 = sig(z1), sig.d1(z1)
        ustar = -g.k2 * (z2 + s1) - s1 - ds1 * z2
        sz0 = sig.radial(z0)
        y = -ustar + self.grav * E3 - gdot * gdot * p2 + sz0
        ph = sym.sqrt(p1[0] * p1[0] + p1[1] * p1[1])  # = sqrt(1 - (e3^T p_d')^2)
        ct, st = p1[0] / ph, p1[1] / ph  # R(gamma) of (4.17) takes p_d' to (ph, 0, p1_3)
        v = sym.vector(ct * y[0] + st * y[1], -st * y[0] + ct * y[1], y[2])
        gr_dot, gr_ddot = self.timing.reference_speed(z1, z2)
        gdd, psi = self.timing.gamma_ddot(v, p1[2], ph, gdot, gr_dot, gr_ddot)
        pdd = gdot * gdot * p2 + gdd * p1
        Fd = self.m * (-ustar + self.grav * E3 - pdd + sz0)
        Td = sym.norm(Fd)
        r3d = Fd / Td
        normal = p1 - sym.dot(r3d, p1) * r3d
        side = sym.cross(r3d, p1)
        yaw_ok = sym.norm(side) > 1e-3
        r1d = sym.if_else(yaw_ok, normal / sym.norm(sym.safe(yaw_ok, normal, 1.0)), 0.0 * normal)
        r2d = sym.if_else(yaw_ok, side / sym.norm(sym.safe(yaw_ok, side, 1.0)), 0.0 * side)
        return {"ustar": ustar, "Fd": Fd, "Td": Td, "r3d": r3d, "gdd": gdd, "psi": psi, "pdd": pdd,
                "dV": z2 + s1, "sz0": sz0, "r1d": r1d, "r2d": r2d, "yaw_ok": yaw_ok, "gr_dot": gr_dot}

    def state_rates(self, vals: dict[str, Expr], z2: Expr, gdot: Expr, R: Expr, b: Expr) -> list[Expr]:
        """(z1', z2', z0', gamma', gamma'') along (4.2) with the thrust (4.5) and ``b`` for the disturbance."""
        r3 = R[:, 2]
        T = vals["Td"] * sym.dot(vals["r3d"], r3)
        z2dot = -(T / self.m) * r3 + self.grav * E3 - vals["pdd"] + b
        return [z2, z2dot, vals["dV"], gdot, vals["gdd"]]

    def with_rates(
        self, z1: SX, z2: SX, z0: SX, dgamma: SX, gdot: SX, R: SX, b: SX, jet: list[SX]
    ) -> tuple[dict[str, Expr], Expr, Expr]:
        """``(vals, r3d'_hat, r1d'_hat)``: the derivatives along the model with ``b`` for the disturbance."""
        vals = self.virtual(z1, z2, z0, dgamma, gdot, jet)
        rates = self.state_rates(vals, z2, gdot, R, b)
        d = sym.jvp(ca.vertcat(vals["r3d"], vals["r1d"]), [z1, z2, z0, dgamma, gdot], rates)
        return vals, d[0:3], d[3:6]

    def attitude_terms(self, vals: dict[str, Expr], r3d_dot: Expr, R: Expr) -> tuple[Expr, Expr]:
        """(R^T S(r3d) r3d'_hat, R^T ((T_d/m) dV_DI/dz2 + k3 r3d))."""
        a = R.T @ sym.cross(vals["r3d"], r3d_dot)
        c = R.T @ ((vals["Td"] / self.m) * vals["dV"] + self.g.k3 * vals["r3d"])
        return a, c

    def g4_and_yaw(self, z1: SX, z2: SX, z0: SX, dgamma: SX, gdot: SX, R: SX, b1: SX, jet: list[SX]) -> Expr:
        """(G4_1, G4_2, w3d, r2d^T r1, r3d): the torque law's z4 - P w / k_a of (4.10), the yaw signals
        and r3d (so that one Jacobian in z2 also gives dr3d/dz2)."""
        vals, r3d_dot, r1d_dot = self.with_rates(z1, z2, z0, dgamma, gdot, R, b1, jet)
        a, c = self.attitude_terms(vals, r3d_dot, R)
        g4 = -(1.0 / self.g.ka) * a - sym.skew_e3(c)
        w3d = sym.dot(vals["r2d"], r1d_dot)
        yaw = sym.dot(vals["r2d"], R[:, 0])
        return ca.vertcat(g4[0], g4[1], w3d, yaw, vals["r3d"])


@dataclass(frozen=True)
class _Symbols:
    """The law's variables as SX symbols (thesis frame); the law is differentiated in these."""

    z1: SX
    z2: SX
    z0: SX
    dgamma: SX
    gdot: SX
    R: SX
    w: SX
    b1: SX
    b2: SX
    jet: list[SX]

    @staticmethod
    def make() -> _Symbols:
        v = SX.sym
        return _Symbols(v("z1", 3), v("z2", 3), v("z0", 3), v("dgamma"), v("gdot"), v("R", 3, 3), v("w", 3),
                        v("b1", 3), v("b2", 3), [v(f"jet{k}", 3) for k in range(JET_ORDER + 1)])

    def listed(self) -> list[SX]:
        return [self.z1, self.z2, self.z0, self.dgamma, self.gdot, self.R, self.w, self.b1, self.b2, *self.jet]


STATE = (("z0", (3,)), ("gdot", ()), ("b1", (3,)), ("b2", (3,)))  # the controller state, and then gamma
STATE_IN = (("p_W", (3,)), ("v_W", (3,)), ("R_WB", (3, 3)), ("omega_B", (3,)), *STATE, ("gamma", ()),
            ("jet", (JET_ORDER + 1, 3)), ("dt", ()))
SIGNALS = (("z1", (3,)), ("z2", (3,)), ("sigma_z0", (3,)), ("z3", (3,)), ("z4", (3,)), ("T_d", ()),
           ("gamma_dot_ref", ()), ("psi_timing", ()), ("yaw_ok", ()), ("yaw_error", ()), ("p_d", (3,)),
           ("thrust", ()))
BEFORE = (("z0", (3,)), ("b1_hat", (3,)), ("b2_hat", (3,)), ("gamma", ()), ("gamma_dot", ()))
OUT = compiled.Layout.of(("f_B", (3,)), ("n_B", (3,)), ("omega_B", (3,)), ("next", (10,)), ("gamma_next", ()),
                         ("gdd", ()), *SIGNALS, *BEFORE, ("finite", ()))
"""The flat output of both laws: the command in simulator frames (the unused one of n_B, omega_B zero), the
controller state (z0, gamma', b1_hat, b2_hat) and gamma after the hold interval dt, gamma'', the logged
signals (z4 zero for the rate law; the yaw error NaN on the yaw fallback, yaw_ok 0), the state before the
update (:data:`BEFORE`, logged too) and ``finite``: 1 where the command and every logged signal but the yaw
error are finite (what :class:`vision_hover.episode.path_following.SampledLoopGuard` checks)."""


def input_layout(n_params: int) -> compiled.Layout:
    """The flat input: the mocap sample (simulator frames), the controller state, gamma0, the path's jet
    p_d^(k)(gamma0) (T frame), the hold interval dt [s] and the parameters (:func:`parameter_values`)."""
    return compiled.Layout.of(*STATE_IN, ("params", (n_params,)))


def parameter_values(gains: PathGains, timing: TimingLaw, mass: float, gravity: float, J: Array) -> list[float]:
    """The law's numeric parameters in the order :func:`build_law` reads them: the gains, the timing
    law, m [kg], g [m/s^2] and J (thesis body frame, row-major) [kg m^2]."""
    return [*compiled.parameters(gains)[0], *compiled.parameters(timing)[0], float(mass), float(gravity),
            *np.asarray(J, dtype=float).ravel()]


def _common(law: Chapter4Law, s: _Symbols, vals: dict[str, Expr]) -> dict[str, Expr]:
    """Signals both laws log, and the rates of z0, gamma' and b1_hat (Lemma 17's b1 law)."""
    r3 = s.R[:, 2]
    J_r3d = sym.jac(vals["r3d"], s.z2)
    return {
        "thrust": vals["Td"] * sym.dot(vals["r3d"], r3), "z1": s.z1, "z2": s.z2, "sigma_z0": vals["sz0"],
        "z3": r3 - vals["r3d"], "T_d": vals["Td"], "gamma_dot_ref": vals["gr_dot"], "psi_timing": vals["psi"],
        "yaw_ok": vals["yaw_ok"], "yaw_error": 1.0 - sym.dot(vals["r2d"], s.R[:, 1]), "p_d": s.jet[0],
        "dV": vals["dV"], "gdd": vals["gdd"], "b1dot": -(law.g.kb1 / law.g.ka) * (J_r3d.T @ r3),
    }


def rate_outputs(law: Chapter4Law, s: _Symbols) -> dict[str, Expr]:
    """Lemma 18: thrust (4.5), body rate (4.13) omega_T, yaw (4.28); signals and state rates."""
    g = law.g
    vals, r3d_dot, r1d_dot = law.with_rates(s.z1, s.z2, s.z0, s.dgamma, s.gdot, s.R, s.b1, s.jet)
    a, c = law.attitude_terms(vals, r3d_dot, s.R)
    w = sym.horizontal(a + g.ka * sym.skew_e3(c))
    w3 = sym.dot(vals["r2d"], r1d_dot) - g.l1 * sym.dot(vals["r2d"], s.R[:, 0])
    out = _common(law, s, vals)
    out.update(omega_T=ca.vertcat(w[0], w[1], sym.if_else(vals["yaw_ok"], w3, 0.0)), b2dot=SX.zeros(3),
               z4=SX.zeros(3))
    return out


def torque_outputs(law: Chapter4Law, s: _Symbols, J: SX) -> dict[str, Expr]:
    """Lemma 17: thrust (4.5), torque (4.12) n_T with b2_hat, yaw (4.27); signals and state rates. ``J`` the
    inertia in the thesis body frame."""
    g, R, w = law.g, s.R, s.w
    vals = law.virtual(s.z1, s.z2, s.z0, s.dgamma, s.gdot, s.jet)
    G = law.g4_and_yaw(s.z1, s.z2, s.z0, s.dgamma, s.gdot, R, s.b1, s.jet)
    out = _common(law, s, vals)
    rates = law.state_rates(vals, s.z2, s.gdot, R, s.b2)
    dG = sym.jvp(G, [s.z1, s.z2, s.z0, s.dgamma, s.gdot, R, s.b1], [*rates, R @ sym.skew(w), out["b1dot"]])
    z4 = ca.vertcat(w[0] / g.ka + G[0], w[1] / g.ka + G[1], 0.0)
    h_hat = ca.vertcat(dG[0], dG[1], 0.0)
    rt_r3d = R.T @ vals["r3d"]
    tau12 = g.ka * (-h_hat + ca.vertcat(-rt_r3d[1], rt_r3d[0], 0.0) - g.k4 * z4)
    w3d, yaw, w3d_dot, yaw_dot = G[2], G[3], dG[2], dG[3]
    tau3 = sym.if_else(vals["yaw_ok"], -g.l2 * (w[2] - w3d + g.l1 * yaw) + w3d_dot - g.l1 * yaw_dot, -g.l2 * w[2])
    tau = ca.vertcat(tau12[0], tau12[1], tau3)
    dG_dz2 = sym.jac(G[0:2], s.z2)
    out.update(n_T=J @ tau + sym.cross(w, J @ w), z4=z4, b2dot=g.kb2 * (dG_dz2.T @ z4[0:2]))  # (3.6)
    return out


def build_law(gains: PathGains, timing: TimingLaw, torque: bool) -> ca.Function:
    """The flat function of :func:`input_layout` to :data:`OUT`: the sample converted to thesis frames
    (:mod:`thesis_frames`), the errors z1 = p - p_d, z2 = pdot - gamma' p_d', the law at dgamma = 0,
    the state integrated over dt (Euler, as the controller holds its command) and the command converted
    back. ``gains`` and ``timing`` give the structure only (the trigger); every number is an input."""
    g_sym, p_gains = compiled.symbolic_copy(gains, "gains")
    t_sym, p_timing = compiled.symbolic_copy(timing, "timing")
    m, grav, J, dt = SX.sym("mass"), SX.sym("gravity"), SX.sym("J", 3, 3), SX.sym("dt")
    law, s = Chapter4Law(g_sym, t_sym, m, grav), _Symbols.make()
    out = torque_outputs(law, s, J) if torque else rate_outputs(law, s)
    out["f_B"], out["n_B"], out["omega_B"] = simulator_command(out["thrust"], out.get("n_T"), out.get("omega_T"))
    out["next"] = ca.vertcat(s.z0 + dt * out["dV"], s.gdot + dt * out["gdd"], s.b1 + dt * out["b1dot"],
                             s.b2 + dt * out["b2dot"])
    gamma = SX.sym("gamma")  # gamma0: the law reads the path at it through the jet; held here, with gamma'' held
    out["gamma_next"] = gamma + (s.gdot * dt + 0.5 * out["gdd"] * dt * dt)
    out["yaw_error"] = ca.if_else(out["yaw_ok"], out["yaw_error"], np.nan)
    out.update(z0=s.z0, b1_hat=s.b1, b2_hat=s.b2, gamma=gamma, gamma_dot=s.gdot)
    checked = ["f_B", "n_B", *([] if torque else ["omega_B"]),
               *(k for k, _ in (*SIGNALS, *BEFORE) if k not in ("yaw_ok", "yaw_error") and (torque or k != "z4"))]
    finite = [ca.fabs(e) < ca.inf for k in checked for e in ca.vertsplit(ca.vec(SX(out[k])))]
    out["finite"] = ca.if_else(ca.logic_all(ca.vertcat(*finite)), 1.0, 0.0)
    scalars = [*p_gains, *p_timing, m, grav]
    name = "path_following_" + ("torque" if torque else "rate")
    core = ca.Function(f"{name}_core", [*s.listed(), gamma, dt, *scalars, J], [OUT.pack_symbolic(out)])
    given = {"params": ca.vertcat(*scalars, ca.vec(J.T)), "dt": dt}
    flat, v = input_layout(len(scalars) + 9).symbols(given)
    p, pdot, R, w = simulator_inputs(v["p_W"], v["v_W"], v["R_WB"], v["omega_B"])
    jet = [v["jet"][k, :].T for k in range(JET_ORDER + 1)]
    y = core(p - jet[0], pdot - v["gdot"] * jet[1], v["z0"], 0.0, v["gdot"], R, w, v["b1"], v["b2"], *jet,
             v["gamma"], dt, *scalars, J)
    return ca.Function(name, [flat], [y], {"cse": True})


@dataclass
class PathStatus:
    """Running record: thrust sign and the smallest |F_d| (the timing law keeps it > 0)."""

    min_thrust: float = float("inf")
    max_thrust: float = float("-inf")
    min_Td: float = float("inf")
    yaw_fallback_steps: int = 0


class _PathFollowerBase:
    """Shared state (z0, gamma, gamma', b1_hat, b2_hat) of the two Chapter 4 controllers (controller protocol).

    The controller state lives in the flat law input (``z0``, ``gdot``, ``b1``, ``b2``, ``gamma`` blocks); the
    attributes ``z0``, ``gamma``, ``gdot``, ``b1``, ``b2`` read and set it. One compiled call per update gives
    the command, the logged signals and the state after the hold interval (:data:`OUT`)."""

    torque = False

    def __init__(
        self,
        path: Curve,
        gains: PathGains,
        timing: TimingLaw,
        mass: float,
        J: Array,
        rate_hz: float,
        gravity: float = 9.81,
        gamma0: float = 0.0,
        gamma_dot0: float = 1.0,
    ) -> None:
        self.path, self.gains, self.timing = path, gains, timing
        self.m, self.J = float(mass), np.asarray(J, dtype=float)
        self.rate_hz = float(rate_hz)
        self.dt = 1.0 / self.rate_hz
        params = parameter_values(gains, timing, mass, gravity, self.J)
        key = ("chapter4", self.torque, compiled.parameters(gains)[1], compiled.parameters(timing)[1])
        self._call = compiled.FlatCall(compiled.cached(key, lambda: build_law(gains, timing, self.torque)))
        layout_in = input_layout(len(params))
        self._in = layout_in.views(self._call.x)
        self._in["params"][...] = params
        self._in["dt"][...] = self.dt
        blocks = layout_in.slices()
        self._state = slice(blocks["z0"].start, blocks["b2"].stop)  # z0, gdot, b1, b2
        self._held = slice(blocks["z0"].start, blocks["gamma"].stop)  # and gamma: "next", "gamma_next" of OUT
        self._ix = OUT.index
        self._next = slice(OUT.slices()["next"].start, OUT.slices()["gamma_next"].stop)
        logged = [name for name, _ in (*SIGNALS, *BEFORE) if name != "yaw_ok" and (self.torque or name != "z4")]
        self._rows = RowLayout((k, self._ix[k], dict(OUT.blocks)[k]) for k in logged)
        self._last: Array | None = None
        self.gamma = float(gamma0)
        self.gdot = float(gamma_dot0)
        self._in["jet"][...] = path.derivatives(self.gamma, JET_ORDER)  # also loads a compiled curve's kernel
        self.status = PathStatus()
        self._signals: Mapping[str, Array] = {}

    # controller state, stored in the law's input
    z0 = compiled.InputState()
    gdot = compiled.InputState(scalar=True)
    b1 = compiled.InputState()
    b2 = compiled.InputState()
    gamma = compiled.InputState(scalar=True)

    def update(self, sample: MocapSample) -> Actuation:
        """One update: thrust T [N] along +z_B (may be <= 0) and the body-rate or torque command."""
        x, ix = self._in, self._ix
        x["p_W"][...] = sample.p_W
        x["v_W"][...] = sample.v_W
        x["R_WB"][...] = sample.R_WB
        x["omega_B"][...] = sample.omega_B
        x["jet"][...] = self.path.derivatives(float(x["gamma"]), JET_ORDER)
        self._last = y = self._call().copy()
        T, Td = float(y[ix["thrust"]]), float(y[ix["T_d"]])
        st = self.status
        st.min_thrust, st.max_thrust, st.min_Td = min(st.min_thrust, T), max(st.max_thrust, T), min(st.min_Td, Td)
        if not y[ix["yaw_ok"]]:
            st.yaw_fallback_steps += 1
        self._signals = SignalRow(y, self._rows)
        self._call.x[self._held] = y[self._next]  # the state over the hold interval (gamma'' held)
        return Actuation(y[ix["f_B"]], y[ix["n_B"]], None if self.torque else y[ix["omega_B"]])

    def last_update_finite(self) -> bool:
        """Whether the last update's command and logged signals (the yaw error aside: NaN by design on the yaw
        fallback) are all finite -- what :class:`vision_hover.episode.path_following.SampledLoopGuard` checks,
        here the law's own flag (``finite`` of :data:`OUT`)."""
        assert self._last is not None, "no update yet"
        return bool(self._last[self._ix["finite"]])

    def evaluate(self, sample: MocapSample, state: Array, gamma: float) -> dict[str, Array]:
        """The law at one situation, the controller left as it was: ``sample`` (simulator frames),
        ``state`` = (z0, gamma', b1_hat, b2_hat) (10,) and gamma. Every block of :data:`OUT` (``next`` as
        after an update) and ``rates``: d/dt of ``state`` along the law ((4.3), (4.23), the estimators),
        for integrating the continuous closed loop (tests, docs/chapter4.md)."""
        x, saved = self._in, self._call.x.copy()
        try:
            x["p_W"][...], x["v_W"][...] = sample.p_W, sample.v_W
            x["R_WB"][...], x["omega_B"][...] = sample.R_WB, sample.omega_B
            self._call.x[self._state] = state
            x["gamma"][...] = gamma
            x["jet"][...] = self.path.derivatives(float(gamma), JET_ORDER)
            x["dt"][...] = 1.0  # next = state + dt * rate, so with dt = 1 the rate is next - state
            y = self._call().copy()
            out = {k: y[i].copy() for k, i in self._ix.items()}
            out["rates"] = out["next"] - np.asarray(state, dtype=float)
            x["dt"][...] = self.dt
            self._call.x[self._state] = state
            out["next"] = self._call()[self._ix["next"]].copy()
        finally:
            self._call.x[...] = saved
        return out

    def log_signals(self) -> Mapping[str, Array]:
        """Controller signals after the last update (thesis frame): z1, z2, z0, sigma(z0), z3 = r3 - r3d,
        (z4), b1_hat, b2_hat, thrust, T_d, gamma, gamma', gamma_r', Psi(trigger), p_d, yaw error; views of
        the law's output."""
        return self._signals


class RatePathFollower(_PathFollowerBase):
    """Lemma 18: thrust (4.5) and body-rate command (4.13) with yaw (4.28).

    update(MocapSample) -> Actuation: thrust T [N] along +z_B (may be <= 0), omega_cmd_B [rad/s]."""

    signals = RATE_PATH_SIGNALS

    torque = False


class TorquePathFollower(_PathFollowerBase):
    """Lemma 17: thrust (4.5), torque (4.12) with b2_hat, yaw (4.27).

    update(MocapSample) -> Actuation: thrust T [N] along +z_B (may be <= 0), body torque n_B [N m]."""

    signals = TORQUE_PATH_SIGNALS

    torque = True
