"""Chapter 4: global path following with integral action (Lemmas 17-19, Section 4.3.2).

Thesis frame throughout (z down; :mod:`vision_hover.control.tracking_boundary` converts).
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

Every derivative (r3d'_hat, h_hat, dr3d/dz2, dz4/dz2, w3d, w3d') is exact, by the nested
dual numbers of :mod:`vision_hover.control.tracking_autodiff`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from vision_hover.control import tracking_autodiff as ad
from vision_hover.control.actuation import Actuation
from vision_hover.control.path_following_timing import TimingLaw
from vision_hover.control.references import Curve
from vision_hover.control.tracking_autodiff import Num
from vision_hover.control.tracking_boundary import ThesisState, to_simulator, to_thesis
from vision_hover.control.tracking_sigmoid import AlgebraicSigmoid
from vision_hover.geometry.rotations import skew
from vision_hover.world.mocap_types import MocapSample

Array = np.ndarray
E3 = np.array([0.0, 0.0, 1.0])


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


class Chapter4Law:
    """The expressions of Section 4.3 as functions of (z1, z2, z0, gamma, gamma', R, b_hat)."""

    def __init__(self, path: Curve, gains: PathGains, timing: TimingLaw, mass: float, gravity: float) -> None:
        self.path, self.g, self.timing, self.m, self.grav = path, gains, timing, mass, gravity

    # -- (4.5)-(4.7), (4.21)-(4.23), (4.26) --------------------------------------------
    def virtual(self, z1: Num, z2: Num, z0: Num, gamma: Num, gdot: Num, jet: Array) -> dict[str, Num]:
        """u*, F_d, T_d, r3d, gamma'', p_d'', dV_DI/dz2 and the yaw references r1d, r2d.

        ``jet``: p_d^(k)(gamma0), k = 0..5, at gamma0 = real(gamma) (T frame, unit-speed path)."""
        g, sig = self.g, self.g.sigma
        p1 = ad.taylor([jet[1], jet[2], jet[3]], gamma)
        p2 = ad.taylor([jet[2], jet[3], jet[4]], gamma)
        s1, ds1 = sig(z1), sig.d1(z1)
        ustar = -g.k2 * (z2 + s1) - s1 - ds1 * z2
        sz0 = sig.radial(z0)
        y = -ustar + self.grav * E3 - gdot * gdot * p2 + sz0
        ph = ad.sqrt(p1[0] * p1[0] + p1[1] * p1[1])  # = sqrt(1 - (e3^T p_d')^2)
        ct, st = p1[0] / ph, p1[1] / ph  # R(gamma) of (4.17) takes p_d' to (ph, 0, p1_3)
        v = ad.stack([ct * y[0] + st * y[1], -st * y[0] + ct * y[1], y[2]])
        gr_dot, gr_ddot = self.timing.reference_speed(z1, z2)
        gdd, psi = self.timing.gamma_ddot(v, p1[2], ph, gdot, gr_dot, gr_ddot)
        pdd = gdot * gdot * p2 + gdd * p1
        Fd = self.m * (-ustar + self.grav * E3 - pdd + sz0)
        Td = ad.norm(Fd)
        r3d = Fd / Td
        normal = p1 - ad.dot(r3d, p1) * r3d
        side = ad.cross(r3d, p1)
        yaw_ok = float(np.linalg.norm(ad.real(side))) > 1e-3
        r1d = normal / ad.norm(normal) if yaw_ok else 0.0 * normal
        r2d = side / ad.norm(side) if yaw_ok else 0.0 * side
        return {"ustar": ustar, "Fd": Fd, "Td": Td, "r3d": r3d, "gdd": gdd, "psi": psi, "pdd": pdd,
                "dV": z2 + s1, "sz0": sz0, "r1d": r1d, "r2d": r2d, "yaw_ok": yaw_ok, "gr_dot": gr_dot}

    def state_rates(self, vals: dict[str, Num], z2: Num, gdot: Num, R: Num, b: Num) -> tuple[Num, ...]:
        """(z1', z2', z0', gamma', gamma'') along (4.2) with the thrust (4.5) and ``b`` for the disturbance."""
        r3 = R[:, 2]
        T = vals["Td"] * ad.dot(vals["r3d"], r3)
        z2dot = -(T / self.m) * r3 + self.grav * E3 - vals["pdd"] + b
        return z2, z2dot, vals["dV"], gdot, vals["gdd"]

    def with_rates(
        self, z1: Num, z2: Num, z0: Num, gamma: Num, gdot: Num, R: Num, b: Num, jet: Array
    ) -> tuple[dict[str, Num], Num, Num]:
        """``(vals, r3d'_hat, r1d'_hat)``: the derivatives along the model with ``b`` for the disturbance."""
        vals = self.virtual(z1, z2, z0, gamma, gdot, jet)
        rates = self.state_rates(vals, z2, gdot, R, b)

        def frame(*x: Num) -> Num:
            out = self.virtual(*x, jet)
            return ad.stack([out["r3d"], out["r1d"]])

        _, d = ad.directional(frame, (z1, z2, z0, gamma, gdot), rates)
        return vals, d[0], d[1]

    def attitude_terms(self, vals: dict[str, Num], r3d_dot: Num, R: Num) -> tuple[Num, Num]:
        """(R^T S(r3d) r3d'_hat, R^T ((T_d/m) dV_DI/dz2 + k3 r3d))."""
        Rt = ad.transpose(R)
        a = ad.matvec(Rt, ad.cross(vals["r3d"], r3d_dot))
        c = ad.matvec(Rt, (vals["Td"] / self.m) * vals["dV"] + self.g.k3 * vals["r3d"])
        return a, c

    def g4_and_yaw(self, z1: Num, z2: Num, z0: Num, gamma: Num, gdot: Num, R: Num, b1: Num, jet: Array) -> Num:
        """(G4_1, G4_2, w3d, r2d^T r1, r3d): the torque law's z4 - P w / k_a of (4.10), the yaw signals
        and r3d (so that one pass along z2 also gives dr3d/dz2)."""
        vals, r3d_dot, r1d_dot = self.with_rates(z1, z2, z0, gamma, gdot, R, b1, jet)
        a, c = self.attitude_terms(vals, r3d_dot, R)
        g4 = -(1.0 / self.g.ka) * a - ad.skew_apply_e3(c)
        w3d = ad.dot(vals["r2d"], r1d_dot)
        yaw = ad.dot(vals["r2d"], R[:, 0])
        r3d = vals["r3d"]
        return ad.stack([g4[0], g4[1], w3d, yaw, r3d[0], r3d[1], r3d[2]])

    def dr3d_dz2(self, z1: Array, z2: Array, z0: Array, gamma: float, gdot: float, jet: Array) -> Array:
        """Jacobian dr3d/dz2 (3, 3) at fixed z1, z0, gamma, gamma'."""
        cols = []
        for k in range(3):
            dirs = (np.zeros(3), np.eye(3)[k], np.zeros(3), 0.0, 0.0)
            cols.append(ad.directional(lambda *x: self.virtual(*x, jet)["r3d"], (z1, z2, z0, gamma, gdot), dirs)[1])
        return np.column_stack(cols)


@dataclass
class PathStatus:
    """Running record: thrust sign and the smallest |F_d| (the timing law keeps it > 0)."""

    min_thrust: float = float("inf")
    max_thrust: float = float("-inf")
    min_Td: float = float("inf")
    yaw_fallback_steps: int = 0


class _PathFollowerBase:
    """Shared state (z0, gamma, gamma', b1_hat) of the two Chapter 4 controllers (controller protocol)."""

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
        self.law = Chapter4Law(path, gains, timing, mass, gravity)
        self.path, self.gains, self.m, self.J = path, gains, mass, np.asarray(J, dtype=float)
        self.rate_hz = float(rate_hz)
        self.dt = 1.0 / self.rate_hz
        self.gamma, self.gdot = float(gamma0), float(gamma_dot0)
        self.z0 = np.zeros(3)
        self.b1 = np.zeros(3)
        self.b2 = np.zeros(3)
        self.status = PathStatus()
        self._signals: dict[str, Array] = {}

    def _prepare(self, sample: MocapSample) -> tuple[ThesisState, Array, Array, Array]:
        s = to_thesis(sample)
        jet = self.path.derivatives(self.gamma, 5)
        z1 = s.p - jet[0]
        z2 = s.pdot - self.gdot * jet[1]
        return s, jet, z1, z2

    def _common_signals(
        self, s: ThesisState, jet: Array, z1: Array, z2: Array, vals: dict[str, Num], T: float
    ) -> dict[str, Array]:
        self.status.min_thrust = min(self.status.min_thrust, T)
        self.status.max_thrust = max(self.status.max_thrust, T)
        self.status.min_Td = min(self.status.min_Td, float(vals["Td"]))
        r2d = np.asarray(vals["r2d"])
        return {
            "z1": z1, "z2": z2, "z0": self.z0.copy(), "sigma_z0": np.asarray(vals["sz0"]),
            "z3": s.R[:, 2] - vals["r3d"], "b1_hat": self.b1.copy(), "b2_hat": self.b2.copy(),
            "thrust": np.array(T), "T_d": np.array(float(vals["Td"])), "gamma": np.array(self.gamma),
            "gamma_dot": np.array(self.gdot), "gamma_dot_ref": np.array(float(vals["gr_dot"])),
            "psi_timing": np.array(float(vals["psi"])), "p_d": jet[0],
            "yaw_error": np.array(1.0 - float(r2d @ s.R[:, 1]) if vals["yaw_ok"] else np.nan),
        }

    def _advance(self, vals: dict[str, Num], z1: Array, z2: Array, R: Array, J_r3d: Array) -> None:
        """Integrate z0, gamma, gamma' and b1_hat over the hold interval (Lemma 17's b1 law)."""
        dt, gdd = self.dt, float(vals["gdd"])
        b1dot = -(self.gains.kb1 / self.gains.ka) * (J_r3d.T @ R[:, 2])
        self.z0 = self.z0 + dt * np.asarray(vals["dV"])
        self.gamma += self.gdot * dt + 0.5 * gdd * dt * dt
        self.gdot += gdd * dt
        self.b1 = self.b1 + dt * b1dot

    def log_signals(self) -> dict[str, Array]:
        """Controller signals after the last update (thesis frame)."""
        return self._signals

    def update(self, sample: MocapSample) -> Actuation:  # pragma: no cover - abstract
        raise NotImplementedError


class RatePathFollower(_PathFollowerBase):
    """Lemma 18: thrust (4.5) and body-rate command (4.13) with yaw (4.28).

    update(MocapSample) -> Actuation: thrust T [N] along +z_B (may be <= 0), omega_cmd_B [rad/s]."""

    def update(self, sample: MocapSample) -> Actuation:
        s, jet, z1, z2 = self._prepare(sample)
        law, g = self.law, self.gains
        vals, r3d_dot, r1d_dot = law.with_rates(z1, z2, self.z0, self.gamma, self.gdot, s.R, self.b1, jet)
        T = float(vals["Td"] * (vals["r3d"] @ s.R[:, 2]))
        a, c = law.attitude_terms(vals, r3d_dot, s.R)
        w = np.asarray(ad.horizontal(a + g.ka * ad.skew_apply_e3(c)), dtype=float)
        if vals["yaw_ok"]:
            w[2] = float(vals["r2d"] @ r1d_dot) - g.l1 * float(vals["r2d"] @ s.R[:, 0])
        else:
            self.status.yaw_fallback_steps += 1
        self._signals = self._common_signals(s, jet, z1, z2, vals, T)
        J_r3d = law.dr3d_dz2(z1, z2, self.z0, self.gamma, self.gdot, jet)
        self._advance(vals, z1, z2, s.R, J_r3d)
        return to_simulator(T, omega_T=w)


class TorquePathFollower(_PathFollowerBase):
    """Lemma 17: thrust (4.5), torque (4.12) with b2_hat, yaw (4.27).

    update(MocapSample) -> Actuation: thrust T [N] along +z_B (may be <= 0), body torque n_B [N m]."""

    def update(self, sample: MocapSample) -> Actuation:
        s, jet, z1, z2 = self._prepare(sample)
        law, g, R, w = self.law, self.gains, s.R, s.omega
        vals = law.virtual(z1, z2, self.z0, self.gamma, self.gdot, jet)
        T = float(vals["Td"] * (vals["r3d"] @ R[:, 2]))
        args = (z1, z2, self.z0, self.gamma, self.gdot, R, self.b1)

        def packed(*x: Num) -> Num:
            return law.g4_and_yaw(*x, jet)

        dG_dz2, J_r3d = np.zeros((3, 3)), np.zeros((3, 3))
        for k in range(3):
            dirs = (np.zeros(3), np.eye(3)[k], np.zeros(3), 0.0, 0.0, np.zeros((3, 3)), np.zeros(3))
            col = ad.directional(packed, args, dirs)[1]
            dG_dz2[:2, k], J_r3d[:, k] = col[:2], col[4:]
        b1dot = -(g.kb1 / g.ka) * (J_r3d.T @ R[:, 2])
        rates = law.state_rates(vals, z2, self.gdot, R, self.b2)
        G, dG = ad.directional(packed, args, (*rates, R @ skew(w), b1dot))
        z4 = np.array([w[0] / g.ka + G[0], w[1] / g.ka + G[1], 0.0])
        h_hat = np.array([dG[0], dG[1], 0.0])
        rt_r3d = R.T @ np.asarray(vals["r3d"])
        s_e3_c = np.array([-rt_r3d[1], rt_r3d[0], 0.0])  # S(e3) R^T r3d
        tau = g.ka * (-h_hat + s_e3_c - g.k4 * z4)
        tau[2] = 0.0
        if vals["yaw_ok"]:
            w3d, yaw, w3d_dot, yaw_dot = G[2], G[3], dG[2], dG[3]
            tau[2] = -g.l2 * (w[2] - w3d + g.l1 * yaw) + w3d_dot - g.l1 * yaw_dot
        else:
            self.status.yaw_fallback_steps += 1
            tau[2] = -g.l2 * w[2]
        n_T = self.J @ tau + np.cross(w, self.J @ w)  # (3.6)
        self._signals = self._common_signals(s, jet, z1, z2, vals, T)
        self._signals["z4"] = z4
        self._advance(vals, z1, z2, R, J_r3d)
        self.b2 = self.b2 + self.dt * g.kb2 * (dG_dz2.T @ z4)
        return to_simulator(T, n_T=n_T)
