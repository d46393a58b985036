"""Chapter 3: trajectory tracking by adaptive backstepping (Theorems 15 and 16).

Thesis frame throughout (z down, :mod:`vision_hover.control.tracking_boundary`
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
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from vision_hover.control import tracking_autodiff as ad
from vision_hover.control.actuation import Actuation
from vision_hover.control.projection import SmoothProjection
from vision_hover.control.references import Curve
from vision_hover.control.tracking_autodiff import Num
from vision_hover.control.tracking_boundary import ThesisState, to_simulator, to_thesis
from vision_hover.control.tracking_sigmoid import AlgebraicSigmoid
from vision_hover.geometry.rotations import skew
from vision_hover.world.mocap_types import MocapSample

Array = np.ndarray
E3 = np.array([0.0, 0.0, 1.0])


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


def M_of(T: float) -> Array:
    """M(T) of Section 3.4: RM(T) mu = -(T' R e3 + T R S(w) e3) for mu = (T', w1, w2)."""
    return np.array([[0.0, 0.0, -T], [0.0, T, 0.0], [-1.0, 0.0, 0.0]])


def M_inv_apply(T: float, y: Array) -> Array:
    """M(T)^-1 y = (-y3, y2 / T, -y1 / T)."""
    return np.array([-y[2], y[1] / T, -y[0] / T])


class Chapter3Law:
    """The expressions of Section 3.4 as functions of the state, for dual numbers too."""

    def __init__(self, gains: TrackingGains, model: TrackingModel, projection: SmoothProjection) -> None:
        self.g, self.m, self.proj = gains, model, projection

    def terms(self, z1: Num, z2: Num, T: Num, R: Num, b1: Num, a_d: Num, j_d: Num) -> dict[str, Num]:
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

    def gamma(self, z1: Num, z2: Num, T: Num, R: Num, b1: Num, a_d: Num, j_d: Num) -> Num:
        return self.terms(z1, z2, T, R, b1, a_d, j_d)["Gamma"]


@dataclass
class TrackerStatus:
    """Running record of Assumption 14 and P1 as the controller sees them."""

    thrust_floor_hits: int = 0
    first_floor_hit_t: float | None = None
    min_thrust: float = float("inf")
    max_b1_norm: float = 0.0
    max_b2_norm: float = 0.0


class _TrackerBase:
    """Shared state and frame handling of the two Chapter 3 controllers (controller protocol)."""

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
        self.T: float | None = initial_thrust
        self.b1 = np.zeros(3)
        self.status = TrackerStatus()
        self._signals: dict[str, Array] = {}

    def _errors(self, s: ThesisState) -> tuple[Array, Array, Array]:
        jet = self.reference.derivatives(s.t, 4)
        z1 = s.p - jet[0]
        z2 = (s.pdot - jet[1]) + self.gains.sigma(z1)
        return z1, z2, jet

    def _init_thrust(self, z1: Array, z2: Array, R: Array, jet: Array) -> None:
        """T(0) minimizing |z3(0)|: T = m r3^T (g e3 + b1 - p_d'' - u*)."""
        if self.T is None:
            t = self.law.terms(z1, z2, 0.0, R, self.b1, jet[2], jet[3])
            self.T = float(self.model.mass * R[:, 2] @ (t["uhat"] - t["ustar"]))

    def _safe_thrust(self, t: float) -> float:
        assert self.T is not None
        self.status.min_thrust = min(self.status.min_thrust, self.T)
        if self.thrust_floor <= self.T:
            return self.T
        self.status.thrust_floor_hits += 1
        if self.status.first_floor_hit_t is None:
            self.status.first_floor_hit_t = t
        return self.thrust_floor

    def _record_b(self) -> None:
        self.status.max_b1_norm = max(self.status.max_b1_norm, float(np.linalg.norm(self.b1)))

    def log_signals(self) -> dict[str, Array]:
        """Controller signals after the last update (thesis frame): z1..z4, b1_hat, b2_hat,
        thrust T, p_d and whether the thrust floor was hit."""
        return self._signals

    def update(self, sample: MocapSample) -> Actuation:  # pragma: no cover - abstract
        raise NotImplementedError


class RateTracker(_TrackerBase):
    """Theorem 15: angular-velocity-actuated tracking law (3.19) with estimator (3.17).

    update(MocapSample) -> Actuation with thrust T [N] along +z_B and omega_cmd_B [rad/s]."""

    def update(self, sample: MocapSample) -> Actuation:
        s = to_thesis(sample)
        z1, z2, jet = self._errors(s)
        self._init_thrust(z1, z2, s.R, jet)
        T = self._safe_thrust(s.t)
        terms = self.law.terms(z1, z2, T, s.R, self.b1, jet[2], jet[3])
        y = -self.model.mass * (s.R.T @ terms["Gamma"])
        Tdot, w1, w2 = M_inv_apply(T, y)
        omega_cmd = np.array([w1, w2, 0.0])
        thrust_cmd = float(self.T)
        self._signals = {
            "z1": z1, "z2": z2, "z3": terms["z3"], "b1_hat": self.b1.copy(), "thrust": np.array(thrust_cmd),
            "p_d": jet[0], "thrust_floor_hit": np.array(float(self.thrust_floor > self.T)),
        }
        # integrate the controller states over the hold interval
        self.T = float(self.T + Tdot * self.dt)
        self.b1 = self.proj.step(self.b1, terms["xi"], self.gains.kb1, self.dt)
        self._record_b()
        return to_simulator(thrust_cmd, omega_T=omega_cmd)


class TorqueTracker(_TrackerBase):
    """Theorem 16: torque-actuated tracking law (3.23) with estimators (3.17) and b2_hat.

    update(MocapSample) -> Actuation with thrust T [N] along +z_B and body torque n_B [N m]."""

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
        self.b2 = np.zeros(3)

    def update(self, sample: MocapSample) -> Actuation:
        s = to_thesis(sample)
        m, R, w = self.model.mass, s.R, s.omega
        z1, z2, jet = self._errors(s)
        self._init_thrust(z1, z2, R, jet)
        T = self._safe_thrust(s.t)
        terms = self.law.terms(z1, z2, T, R, self.b1, jet[2], jet[3])
        mu = np.array([self.Tdot, w[0], w[1]])
        z4 = R @ M_of(T) @ mu / m + terms["Gamma"]
        # h_hat: dGamma/dt along the model with b2_hat for b (3.21)
        x1dot = z2 - self.gains.sigma(z1)
        uhat2 = terms["uhat"] - self.b1 + self.b2
        z2dot = uhat2 + self.gains.sigma.d1(z1) * x1dot
        args = (z1, z2, T, R, self.b1, jet[2], jet[3])
        dirs = (x1dot, z2dot, self.Tdot, R @ skew(w), terms["b1dot"], jet[3], jet[4])
        _, h_hat = ad.directional(self.law.gamma, args, dirs)
        zero = (np.zeros(3), 0.0, np.zeros((3, 3)), np.zeros(3), np.zeros(3), np.zeros(3))
        dG_dz2 = np.column_stack(
            [ad.directional(self.law.gamma, args, (zero[0], np.eye(3)[k], *zero[1:]))[1] for k in range(3)]
        )
        Mdot_mu = np.array([-self.Tdot * mu[2], self.Tdot * mu[1], 0.0])
        inner = terms["z3"] + self.gains.k4 * z4 + (R @ skew(w) @ M_of(T) @ mu + R @ Mdot_mu) / m + h_hat
        Tddot, tau1, tau2 = M_inv_apply(T, -m * (R.T @ inner))
        tau = np.array([tau1, tau2, 0.0])
        J = self.model.J
        n_T = J @ tau + np.cross(w, J @ w)  # (3.6)
        thrust_cmd = float(self.T)
        self._signals = {
            "z1": z1, "z2": z2, "z3": terms["z3"], "z4": z4, "b1_hat": self.b1.copy(), "b2_hat": self.b2.copy(),
            "thrust": np.array(thrust_cmd), "p_d": jet[0],
            "thrust_floor_hit": np.array(float(self.thrust_floor > self.T)),
        }
        dt = self.dt
        self.T = float(self.T + self.Tdot * dt + 0.5 * Tddot * dt * dt)
        self.Tdot = float(self.Tdot + Tddot * dt)
        self.b1 = self.proj.step(self.b1, terms["xi"], self.gains.kb1, dt)
        self.b2 = self.proj.step(self.b2, dG_dz2.T @ z4, self.gains.kb2, dt)
        self._record_b()
        self.status.max_b2_norm = max(self.status.max_b2_norm, float(np.linalg.norm(self.b2)))
        return to_simulator(thrust_cmd, n_T=n_T)
