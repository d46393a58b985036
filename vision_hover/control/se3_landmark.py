"""Landmark-based almost-global stabilization on SE(3) with bounded actuation (Chapter 2).

All quantities are in the **thesis frames** of Chapter 2 (inertial z down, gravity +g e3):
R = {}^I_B R, body velocities (omega, v) in B. Landmarks: X (3, n) in I; body
coordinates Q = R^T (X - p 1^T), desired Q* = R*^T (X - p* 1^T). Error configuration
R_e = R^T R*, p_e = R^T (p - p*), so that Q = R_e Q* - p_e 1^T.

Implemented:

- Proposition 3: vectors a, b with 1^T a = 1, Q* a = 0 and 1^T b = 1, Q* b = R*^T e3;
- the error function (2.6) / its scaled form (2.13) and its differential (2.7);
- the landmark outputs (2.16)-(2.18): p_e = -Q a,
  S^{-1}(R_e Q*Q*^T - Q*Q*^T R_e^T) = S^{-1}(Q Q*^T - Q* Q^T) - S(Q* 1) Q a,
  R_e R*^T e3 = Q (I_n - a 1^T) b;
- the bounded law (2.15) with the dissipative map (2.14), Psi_f taking **v** (the printed
  (2.14) has Psi_f(omega), a typo) and the gravity term -m g R_e R*^T e3 of (2.9);
- a guard for noisy landmarks: Proposition 6 uses ||R_e R*^T e3|| = 1 and the bound of
  (2.17), which hold for exact Q only; with noisy Q the computed (2.18) direction is not unit
  and ||u_f|| can exceed M_f. The guard clips the total just inside the bounds; it is inactive
  for exact landmarks (tested) and rarely active with sigma = 0.3 m (counted in the metrics).
  Normalizing (2.18) instead would bias the hover force by about m g sigma'^2 (docs/chapter2.md).

Bounds (Proposition 6): ||u_tau|| < M_tau and ||u_f|| < M_f, with delta_tau = M_tau,
delta_f = M_f - m g, m_tau = lambda_1 + lambda_2 of Q*Q*^T (Proposition 4) and m_f = n/2:
the force part of (2.7) is n (2 + r) r / (2 (1 + r)^2) = (n/2)(1 - 1/(1+r)^2) < n/2 for
r = ||p_e||, so n/2 is its exact supremum (Proposition 4's n is a factor 2 loose, see
docs/chapter2.md).

:class:`SE3LandmarkAgent` is the :class:`~vision_hover.control.contract.TruthFedController` of
kind ``se3-landmark``: it takes the simulator-frame mocap sample, derives the landmark sensor
from it and converts to and from the thesis frames at its boundary
(:mod:`vision_hover.geometry.frames`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from vision_hover.control import compiled
from vision_hover.control import symbolic as sym
from vision_hover.control.signals import SE3_LANDMARK_SIGNALS
from vision_hover.geometry.frames import F_THESIS_FROM_WORLD as F
from vision_hover.geometry.frames import world_to_thesis_rotation
from vision_hover.geometry.rotations import skew, vee
from vision_hover.messages import Actuation, MocapSample
from vision_hover.signal_log import RowLayout, SignalRow

Array = np.ndarray
E3 = np.array([0.0, 0.0, 1.0])


def landmark_vectors(Q_star: Array, down_D: Array) -> tuple[Array, Array]:
    """Proposition 3: minimum-norm a, b (n,) with 1^T a = 1, Q* a = 0, 1^T b = 1, Q* b = down_D.

    ``Q_star`` (3, n): desired body coordinates of the landmarks; ``down_D`` = R*^T e3, the
    gravity direction in the desired body frame. Needs non-coplanar landmarks (Assumption 1).
    """
    Q_star = np.asarray(Q_star, dtype=float)
    n = Q_star.shape[1]
    A = np.vstack([Q_star, np.ones((1, n))])
    if np.linalg.matrix_rank(A) < 4:
        raise ValueError("the landmarks are coplanar (Assumption 1 of Chapter 2 fails)")
    pinv = np.linalg.pinv(A)
    a = pinv @ np.array([0.0, 0.0, 0.0, 1.0])
    b = pinv @ np.concatenate([np.asarray(down_D, dtype=float), [1.0]])
    return a, b


def phi(x: Array | float) -> Array:
    """Phi(x) = x / (1 + sqrt(x)) of (2.6), x >= 0."""
    return x / (1.0 + np.sqrt(x))


def position_gradient_gain(r: float) -> float:
    """(2 + r) / (2 (1 + r)^2) = Phi'(r^2): the factor of p_e in the force part of (2.7) (without n)."""
    return (2.0 + r) / (2.0 * (1.0 + r) ** 2)


def error_function(R_e: Array, p_e: Array, M_star: Array, n: int) -> float:
    """Unscaled error e(q_e) of (2.6): n/2 Phi(||p_e||^2) + tr((I - R_e) Q*Q*^T)."""
    return float(n / 2.0 * phi(float(p_e @ p_e)) + np.trace((np.eye(3) - R_e) @ M_star))


def error_from_landmarks(Q: Array, Q_star: Array, a: Array) -> float:
    """e(Q), the landmark form of (2.6) (Section 2.4; the printed I_3 in it is I_n)."""
    n = Q.shape[1]
    P = np.eye(n) - np.outer(a, np.ones(n))
    D = (Q - Q_star) @ P
    pa = Q @ a
    return float(n / 2.0 * phi(float(pa @ pa)) + np.trace(D.T @ D) / 2.0)


def differential(R_e: Array, p_e: Array, M_star: Array, n: int) -> tuple[Array, Array]:
    """(T_e L_q)^* de(q_e) of (2.7): (torque part, force part), body frame."""
    r = float(np.linalg.norm(p_e))
    d_tau = -vee(R_e @ M_star - M_star @ R_e.T)
    return d_tau, n * position_gradient_gain(r) * np.asarray(p_e, dtype=float)


def landmark_outputs(Q: Array, Q_star: Array, a: Array, b: Array) -> tuple[Array, Array, Array]:
    """(2.16)-(2.18) from measured Q (3, n): p_e, S^{-1}(R_e M* - M* R_e^T) and R_e R*^T e3."""
    p_e = -Q @ a  # (2.16)
    s_rot = vee(Q @ Q_star.T - Q_star @ Q.T) - skew(Q_star.sum(axis=1)) @ (Q @ a)  # (2.17)
    n = Q.shape[1]
    down_B = Q @ (np.eye(n) - np.outer(a, np.ones(n))) @ b  # (2.18) without -m g
    return p_e, s_rot, down_B


def clip_inside(u: Array, bound: float, margin: float = 1e-6) -> tuple[Array, bool]:
    """``u`` scaled to norm bound (1 - margin) if ||u|| >= bound; returns (u, whether it was clipped)."""
    nu = float(np.linalg.norm(u))
    if nu < bound:
        return u, False
    return u * (bound * (1.0 - margin) / nu), True


def psi(K: Array, x: Array) -> Array:
    """Bounded dissipative map K x / (1 + ||K x||) of Section 2.5.2; norm < 1."""
    y = K @ x
    out: Array = y / (1.0 + np.linalg.norm(y))
    return out


@dataclass(frozen=True)
class SE3LandmarkLaw:
    """The bounded landmark-based law (2.15) for one target and one landmark set.

    Q_star (3, n): desired body landmark coordinates; down_D = R*^T e3; mass [kg], gravity [m/s^2];
    M_tau [N m], M_f [N]: actuation bounds (need M_f > m g, (2.12)); k_tau, k_f in (0, 1);
    Kd_tau, Kd_f (3, 3) positive definite damping matrices of Psi_tau, Psi_f;
    guard_noisy_outputs: clip (u_tau, u_f) just inside the bounds (:func:`clip_inside`); never active
    for exact landmarks, where Proposition 6 already holds.
    """

    Q_star: Array
    down_D: Array
    mass: float
    gravity: float
    M_tau: float
    M_f: float
    k_tau: float = 0.5
    k_f: float = 0.5
    Kd_tau: Array = field(default_factory=lambda: np.eye(3))
    Kd_f: Array = field(default_factory=lambda: np.eye(3))
    guard_noisy_outputs: bool = True
    a: Array = field(init=False, repr=False)
    b: Array = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if not (0 < self.k_tau < 1 and 0 < self.k_f < 1):
            raise ValueError("k_tau and k_f must lie in (0, 1) (Section 2.5.3)")
        if self.M_f <= self.mass * self.gravity:
            raise ValueError(f"M_f = {self.M_f} N must exceed m g = {self.mass * self.gravity:.3f} N, (2.12)")
        if self.M_tau <= 0:
            raise ValueError("M_tau must be positive, (2.11)")
        a, b = landmark_vectors(self.Q_star, self.down_D)
        object.__setattr__(self, "a", a)
        object.__setattr__(self, "b", b)

    @property
    def n(self) -> int:
        """Number of landmarks."""
        return int(self.Q_star.shape[1])

    @property
    def M_star(self) -> Array:
        """Q* Q*^T."""
        out: Array = self.Q_star @ self.Q_star.T
        return out

    @property
    def delta_tau(self) -> float:
        """delta_tau = M_tau (no potential torque)."""
        return float(self.M_tau)

    @property
    def delta_f(self) -> float:
        """delta_f = M_f - m g."""
        return float(self.M_f - self.mass * self.gravity)

    @property
    def m_tau(self) -> float:
        """Bound on the torque norm of (2.7): lambda_1 + lambda_2 of Q*Q*^T (Proposition 4)."""
        lam = np.sort(np.linalg.eigvalsh(self.M_star))[::-1]
        return float(lam[0] + lam[1])

    @property
    def m_f(self) -> float:
        """Bound on the force norm of (2.7): its supremum n/2 (module docstring)."""
        return self.n / 2.0

    def scaled_error(self, R_e: Array, p_e: Array) -> float:
        """e_m(q_e) of (2.13)."""
        pos = self.n * self.k_f * self.delta_f / (2.0 * self.m_f) * phi(float(p_e @ p_e))
        rot = self.k_tau * self.delta_tau / self.m_tau * np.trace((np.eye(3) - R_e) @ self.M_star)
        return float(pos + rot)

    def energy(self, R_e: Array, p_e: Array, omega: Array, v: Array, J: Array) -> float:
        """Total energy W of (2.19): e_m + (omega^T J omega + m v^T v) / 2."""
        kin = 0.5 * (omega @ J @ omega + self.mass * v @ v)
        return self.scaled_error(R_e, p_e) + float(kin)

    def control(self, Q: Array, omega: Array, v: Array) -> tuple[Array, Array]:
        """(u_tau [N m], u_f [N]) of (2.15) from landmarks Q (3, n) and body velocities (omega, v)."""
        u_tau, u_f, _ = self.control_with_guard(Q, omega, v)
        return u_tau, u_f

    def control_with_guard(self, Q: Array, omega: Array, v: Array) -> tuple[Array, Array, bool]:
        """As :meth:`control`, also telling whether the noise guard clipped this command."""
        p_e, s_rot, down_B = landmark_outputs(np.asarray(Q, dtype=float), self.Q_star, self.a, self.b)
        r = float(np.linalg.norm(p_e))
        u_tau = self.k_tau * self.delta_tau / self.m_tau * s_rot - (1.0 - self.k_tau) * self.delta_tau * psi(
            self.Kd_tau, omega
        )
        u_f = (
            -self.n * self.k_f * self.delta_f / self.m_f * position_gradient_gain(r) * p_e
            - self.mass * self.gravity * down_B
            - (1.0 - self.k_f) * self.delta_f * psi(self.Kd_f, v)
        )
        if not self.guard_noisy_outputs:
            return u_tau, u_f, False
        u_tau, clipped_tau = clip_inside(u_tau, self.M_tau)
        u_f, clipped_f = clip_inside(u_f, self.M_f)
        return u_tau, u_f, clipped_tau or clipped_f


def critical_attitudes(M_star: Array) -> list[Array]:
    """The attitude errors R_c of the critical points of (2.6) (Remark 10): I and I + 2 S(v_i)^2."""
    _, V = np.linalg.eigh(M_star)
    return [np.eye(3)] + [np.eye(3) + 2.0 * skew(V[:, i]) @ skew(V[:, i]) for i in range(3)]


# --------------------------------------------------------------------------- the compiled agent law

AGENT_OUT = compiled.Layout.of(("f_B", (3,)), ("n_B", (3,)), ("u_tau", (3,)), ("u_f", (3,)), ("u_tau_norm", ()),
                               ("u_f_norm", ()), ("p_e_landmarks", (3,)), ("guard_active", ()))
"""The compiled agent's flat output: the simulator command, then the logged signals (thesis body frame)."""

AGENT_LOGGED = ("u_tau", "u_f", "u_tau_norm", "u_f_norm", "p_e_landmarks", "guard_active")
"""The outputs of :data:`AGENT_OUT` logged per update (:meth:`SE3LandmarkAgent.log_signals`)."""

AGENT_GAINS = ("c_tau", "d_tau", "c_f", "mg", "d_f", "M_tau", "M_f")
"""The law's scalars as the compiled agent reads them: c_tau = k_tau delta_tau / m_tau, d_tau = (1 - k_tau)
delta_tau, c_f = n k_f delta_f / m_f, m g, d_f = (1 - k_f) delta_f, and the bounds M_tau, M_f of (2.11)."""


def agent_input_layout(n: int) -> compiled.Layout:
    """The compiled agent's flat input: the mocap sample (simulator frames), the landmark noise (3, n) added to
    Q, the landmarks X_T (thesis inertial frame), Q*, a of Proposition 3, (I_n - a 1^T) b of (2.18), the damping
    matrices and the scalars of :data:`AGENT_GAINS`."""
    return compiled.Layout.of(("p_W", (3,)), ("R_WB", (3, 3)), ("v_W", (3,)), ("omega_B", (3,)), ("noise", (3, n)),
                              ("X_T", (3, n)), ("Q_star", (3, n)), ("a", (n,)), ("Pb", (n,)), ("Kd_tau", (3, 3)),
                              ("Kd_f", (3, 3)), ("gains", (len(AGENT_GAINS),)))


def _vee_sym(M: ca.SX) -> ca.SX:
    return 0.5 * ca.vertcat(M[2, 1] - M[1, 2], M[0, 2] - M[2, 0], M[1, 0] - M[0, 1])


def _clip_sym(u: ca.SX, bound: ca.SX, margin: float = 1e-6) -> tuple[ca.SX, ca.SX]:
    """:func:`clip_inside` on SX: (u or u scaled to norm bound (1 - margin), 1 where clipped else 0)."""
    nu = sym.norm(u)
    clipped = nu >= bound
    return ca.if_else(clipped, u * (bound * (1.0 - margin) / sym.safe(clipped, nu, 1.0)), u), clipped


def build_agent_law(n: int, guard: bool) -> ca.Function:
    """The agent's update as one function of :func:`agent_input_layout` to :data:`AGENT_OUT`: the landmark
    sensor Q = R^T (X - p 1^T) + noise (thesis frames, :meth:`SE3LandmarkAgent.measure_landmarks`), the outputs
    (2.16)-(2.18), the law (2.15) with the noise guard when ``guard`` (:meth:`SE3LandmarkLaw.control_with_guard`)
    and the command converted back to simulator frames."""
    flat, v = agent_input_layout(n).symbols()
    Fs = ca.DM(F)
    R_T = Fs @ v["R_WB"] @ Fs
    Q = R_T.T @ (v["X_T"] - ca.repmat(Fs @ v["p_W"], 1, n)) + v["noise"]
    omega, vel = Fs @ v["omega_B"], Fs @ (v["R_WB"].T @ v["v_W"])
    Q_star, a = v["Q_star"], v["a"]
    c_tau, d_tau, c_f, mg, d_f, M_tau, M_f = (v["gains"][i] for i in range(len(AGENT_GAINS)))
    Qa = Q @ a
    p_e = -Qa  # (2.16)
    s_rot = _vee_sym(Q @ Q_star.T - Q_star @ Q.T) - ca.skew(ca.sum2(Q_star)) @ Qa  # (2.17)
    down_B = Q @ v["Pb"]  # (2.18) without -m g
    r = sym.norm(p_e)

    def psi_sym(K: ca.SX, x: ca.SX) -> ca.SX:
        y = K @ x
        out: ca.SX = y / (1.0 + sym.norm(y))
        return out

    u_tau = c_tau * s_rot - d_tau * psi_sym(v["Kd_tau"], omega)
    u_f = -c_f * ((2.0 + r) / (2.0 * (1.0 + r) ** 2)) * p_e - mg * down_B - d_f * psi_sym(v["Kd_f"], vel)
    active: ca.SX = ca.SX(0.0)
    if guard:
        u_tau, hit_tau = _clip_sym(u_tau, M_tau)
        u_f, hit_f = _clip_sym(u_f, M_f)
        active = ca.if_else(ca.logic_or(hit_tau, hit_f), 1.0, 0.0)
    out = {"f_B": Fs @ u_f, "n_B": Fs @ u_tau, "u_tau": u_tau, "u_f": u_f, "u_tau_norm": sym.norm(u_tau),
           "u_f_norm": sym.norm(u_f), "p_e_landmarks": p_e, "guard_active": active}
    return ca.Function(f"se3_landmark_{n}{'_guarded' if guard else ''}", [flat], [AGENT_OUT.pack_symbolic(out)],
                       {"cse": True})


class SE3LandmarkAgent:
    """A :class:`~vision_hover.control.contract.TruthFedController`: mocap sample -> landmark
    sensor -> (2.15) -> simulator command.

    Inputs (simulator frames): the :class:`MocapSample`; ``X_T`` (3, n): the landmarks in the
    thesis inertial frame. Output: :class:`Actuation` with body force f_B = F u_f [N] and torque
    n_B = F u_tau [N m]. The landmark noise (``noise_sigma_m`` [m] per coordinate) draws from ``rng``.

    Each update is one call of a compiled function (:func:`build_agent_law`, :mod:`vision_hover.control.compiled`:
    built once per process and landmark count, every number an input); it equals the numpy functions of this
    module (:meth:`measure_landmarks`, :meth:`SE3LandmarkLaw.control_with_guard`) to rounding
    (tests/test_se3_landmark_law.py, benchmarks/check_law_equality.py).
    """

    signals = SE3_LANDMARK_SIGNALS

    def __init__(
        self, law: SE3LandmarkLaw, X_T: Array, rate_hz: float, noise_sigma_m: float, rng: np.random.Generator
    ) -> None:
        self.law, self.X_T, self.rate_hz = law, X_T, rate_hz
        self.noise_sigma_m, self.rng = noise_sigma_m, rng
        self._signals: Mapping[str, Array] = {}
        n, guard = law.n, bool(law.guard_noisy_outputs)
        self._call = compiled.FlatCall(compiled.cached(("se3-landmark", n, guard), lambda: build_agent_law(n, guard)))
        self._in = agent_input_layout(n).views(self._call.x)
        x = self._in
        x["X_T"][...] = X_T
        x["Q_star"][...] = law.Q_star
        x["a"][...] = law.a
        x["Pb"][...] = (np.eye(n) - np.outer(law.a, np.ones(n))) @ law.b
        x["Kd_tau"][...] = law.Kd_tau
        x["Kd_f"][...] = law.Kd_f
        x["gains"][...] = [law.k_tau * law.delta_tau / law.m_tau, (1.0 - law.k_tau) * law.delta_tau,
                           law.n * law.k_f * law.delta_f / law.m_f, law.mass * law.gravity,
                           (1.0 - law.k_f) * law.delta_f, law.M_tau, law.M_f]
        self._noise_shape = (3, n)
        self._out = AGENT_OUT.index
        shapes = dict(AGENT_OUT.blocks)
        self._rows = RowLayout((k, self._out[k], shapes[k]) for k in AGENT_LOGGED)

    def measure_landmarks(self, sample: MocapSample) -> Array:
        """Q (3, n): landmark coordinates in the thesis body frame, with the sensor noise (numpy; the compiled
        update computes the same from the noise it draws)."""
        R_T = world_to_thesis_rotation(sample.R_WB)
        Q: Array = R_T.T @ (self.X_T - (F @ sample.p_W)[:, None])
        if self.noise_sigma_m > 0:
            Q = Q + self.rng.normal(0.0, self.noise_sigma_m, Q.shape)
        return Q

    def update(self, sample: MocapSample) -> Actuation:
        """One update of (2.15)."""
        x = self._in
        x["p_W"][...] = sample.p_W
        x["R_WB"][...] = sample.R_WB
        x["v_W"][...] = sample.v_W
        x["omega_B"][...] = sample.omega_B
        if self.noise_sigma_m > 0:  # the same draws, in the same order, as measure_landmarks
            x["noise"][...] = self.rng.normal(0.0, self.noise_sigma_m, self._noise_shape)
        y = self._call().copy()
        ix = self._out
        self._signals = SignalRow(y, self._rows)  # views of y, stacked by the loop at the end
        return Actuation(y[ix["f_B"]], y[ix["n_B"]])

    def log_signals(self) -> Mapping[str, Array]:
        """Per update: u_tau, u_f (thesis body frame) and their norms, p_e from (2.16), guard_active (0/1)."""
        return self._signals

    def batch_law(self) -> compiled.AgentLaw:
        """:meth:`update` as data (:class:`~vision_hover.control.compiled.AgentLaw`): the same function, input
        and draws, for N episodes in one call."""
        sl, out = agent_input_layout(self.law.n).slices(), AGENT_OUT.slices()
        return compiled.AgentLaw(self._call.fn, self._call.x.copy(), {k: sl[k] for k in compiled.SAMPLE_FIELDS},
                                 (out["f_B"], out["n_B"]), self._rows, sl["noise"], self.noise_sigma_m, self.rng)
