"""PD hover of a fully actuated rigid body at a set point (ours; the worked example of
docs/architecture.md, "Adding a controller").

The law, in simulator frames (W: z up, gravity -z), from one mocap sample (p_W, v_W, R_WB, omega_B):

    f_W = m (g e3 - k_p (p_W - p*) - k_d v_W),      f_B = R_WB^T f_W                      (1)
    n_B = -k_R vee(R_WB - R_WB^T) / 2 - k_omega omega_B                                    (2)

(1) is the linear part of Appendix A's per-axis law u = -sigma(k1 x1 + k2 x2) with sigma the
identity, plus gravity feed-forward: with exact mass and gravity each position axis is the double
integrator x'' = -k_p x - k_d x', stable for k_p, k_d > 0 (natural frequency sqrt(k_p), damping
k_d / (2 sqrt(k_p))). (2) is the attitude hold of the double-integrator kind (a PD on the
rotation's skew part), which holds R_WB at the identity.

Sampled at ``rate_hz`` with the command held (zero-order hold) and the mocap's backward-difference
velocity, each axis is a linear discrete-time system driven by the position noise;
:func:`hover_position_std` gives its stationary standard deviation, the bound the test holds the
flown hover to (tests/test_pd_hover.py).
"""

from __future__ import annotations

import numpy as np
from pydantic import Field

from vision_hover.config import ConfigModel
from vision_hover.control.contract import VehicleParams
from vision_hover.geometry.rotations import vee
from vision_hover.messages import Actuation, MocapSample
from vision_hover.signal_log import Channel

Array = np.ndarray
Vec3 = tuple[float, float, float]


class PDHoverConfig(ConfigModel):
    """Scenario section ``controller`` of kind ``pd-hover``."""

    rate_hz: float = Field(100.0, gt=0, description="controller update rate, Hz")
    target_p_W: Vec3 = Field((0.0, 0.0, 1.0), description="set point p* in W, m")
    kp: float = Field(4.0, gt=0, description="k_p of (1), 1/s^2")
    kd: float = Field(3.0, gt=0, description="k_d of (1), 1/s")
    k_R: float = Field(1.0, gt=0, description="k_R of (2), N m")
    k_omega: float = Field(0.5, gt=0, description="k_omega of (2), N m s")


PD_HOVER_SIGNALS = (
    Channel("ctrl.u_W", (3,), "m/s^2", "W", "controller", "commanded acceleration -k_p (p - p*) - k_d v of (1)"),
)


class PDHover:
    """The law (1)-(2): a :class:`~vision_hover.control.contract.TruthFedController`."""

    signals = PD_HOVER_SIGNALS

    def __init__(self, c: PDHoverConfig, vehicle: VehicleParams) -> None:
        self.rate_hz = c.rate_hz
        self.c, self.mass, self.gravity = c, vehicle.mass_kg, vehicle.gravity
        self.target = np.array(c.target_p_W, dtype=float)
        self._u = np.zeros(3)

    def update(self, sample: MocapSample, /) -> Actuation:
        c = self.c
        u = -c.kp * (sample.p_W - self.target) - c.kd * sample.v_W
        self._u = u
        f_W = self.mass * (u + np.array([0.0, 0.0, self.gravity]))
        R = sample.R_WB
        n_B = -c.k_R * vee(R - R.T) / 2.0 - c.k_omega * sample.omega_B
        return Actuation(R.T @ f_W, n_B)

    def log_signals(self) -> dict[str, Array]:
        return {"u_W": self._u}

    Config = PDHoverConfig

    @staticmethod
    def build(section: PDHoverConfig, vehicle: VehicleParams) -> PDHover:
        """The :class:`~vision_hover.control.contract.ControllerFactory` of the registry."""
        return PDHover(section, vehicle)


def sampled_axis(kp: float, kd: float, period_s: float) -> tuple[Array, Array]:
    """One position axis of (1) sampled every ``period_s`` with the command held and the mocap's
    velocity (p_k - p_(k-1)) / T of noisy positions p_k = x_k + n_k: the state
    z_k = (x_k, v_k, x_(k-1), n_(k-1)) evolves as z_(k+1) = A z_k + b n_k (exact for the held
    acceleration: x+ = x + T v + T^2 u / 2, v+ = v + T u). Returns (A, b)."""
    T = period_s
    # u_k = -kp (x_k + n_k) - kd (x_k + n_k - x_(k-1) - n_(k-1)) / T
    cu = np.array([-kp - kd / T, 0.0, kd / T, kd / T])  # u's dependence on z_k
    du = -kp - kd / T  # and on n_k
    A = np.zeros((4, 4))
    A[0] = np.array([1.0, T, 0.0, 0.0]) + 0.5 * T * T * cu
    A[1] = np.array([0.0, 1.0, 0.0, 0.0]) + T * cu
    A[2, 0] = 1.0
    b = np.array([0.5 * T * T * du, T * du, 0.0, 1.0])
    return A, b


def hover_position_std(kp: float, kd: float, period_s: float, position_sigma_m: float) -> float:
    """Stationary standard deviation [m] of one position axis of the sampled loop
    (:func:`sampled_axis`) driven by white position noise of ``position_sigma_m``: the (0, 0)
    entry of P = A P A^T + sigma^2 b b^T. Raises ValueError if the sampled loop is unstable."""
    A, b = sampled_axis(kp, kd, period_s)
    if max(abs(np.linalg.eigvals(A))) >= 1.0:
        raise ValueError(f"the sampled PD loop (k_p = {kp}, k_d = {kd}, T = {period_s} s) is unstable")
    n = len(b)  # vec(P) = (I - A kron A)^-1 vec(Q), Q = sigma^2 b b^T
    P = np.linalg.solve(np.eye(n * n) - np.kron(A, A), (position_sigma_m**2 * np.outer(b, b)).reshape(-1))
    return float(np.sqrt(P.reshape(n, n)[0, 0]))
