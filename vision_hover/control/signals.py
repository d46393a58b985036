"""The internal signals each truth-fed controller logs after an update (``ctrl.<name>``), declared
once beside the laws (docs/log_format.md is generated from them). Vectors are in the thesis frame
T (z down), as the laws are written; clock: every controller update.
"""

from __future__ import annotations

from vision_hover.signal_log import Channel


def _ctrl(name: str, shape: tuple[int, ...], units: str, frame: str, text: str) -> Channel:
    return Channel(f"ctrl.{name}", shape, units, frame, "controller", text)


SE3_LANDMARK_SIGNALS = (
    _ctrl("u_tau", (3,), "N m", "T body", "torque input of (2.15)"),
    _ctrl("u_f", (3,), "N", "T body", "force input of (2.15)"),
    _ctrl("u_tau_norm", (), "N m", "", "|u_tau| (Prop. 6 bound)"),
    _ctrl("u_f_norm", (), "N", "", "|u_f| (Prop. 6 bound)"),
    _ctrl("p_e_landmarks", (3,), "m", "T body", "position error from the landmarks, (2.16)"),
    _ctrl("guard_active", (), "flag", "", "the noise guard of the law acted in this update"),
)

DOUBLE_INTEGRATOR_SIGNALS = (
    _ctrl("u", (3,), "m/s^2", "W", "bounded double-integrator input (3.8) per axis"),
    _ctrl("u_bound", (3,), "m/s^2", "W", "the bound of Prop. 13 per axis"),
    _ctrl("V", (), "1", "", "Lyapunov function of App. A along the measured state"),
)

_TRACKING_COMMON = (
    _ctrl("z1", (3,), "m", "T", "position error p - p_d, (3.9)"),
    _ctrl("z2", (3,), "m/s", "T", "z1' + sigma(z1), (3.11)"),
    _ctrl("z3", (3,), "m/s^2", "T", "u_hat - u*, (3.14)"),
    _ctrl("b1_hat", (3,), "m/s^2", "T", "disturbance estimate of (3.17)"),
    _ctrl("thrust", (), "N", "", "thrust state T"),
    _ctrl("p_d", (3,), "m", "T", "reference position p_d(t)"),
    _ctrl("thrust_floor_hit", (), "flag", "", "T below the floor of Assumption 14 in this update"),
)
RATE_TRACKING_SIGNALS = _TRACKING_COMMON
TORQUE_TRACKING_SIGNALS = (
    *_TRACKING_COMMON,
    _ctrl("z4", (3,), "m/s^3", "T", "(1/m) R M(T) mu + Gamma, (3.20)"),
    _ctrl("b2_hat", (3,), "m/s^3", "T", "estimate of (3.22)"),
)

_PATH_COMMON = (
    _ctrl("z1", (3,), "m", "T", "p - p_d(gamma), (4.1)"),
    _ctrl("z2", (3,), "m/s", "T", "pdot - gamma' p_d'(gamma), (4.1)"),
    _ctrl("z0", (3,), "m s", "T", "integral state, z0' = dV_DI/dz2 (4.3)"),
    _ctrl("sigma_z0", (3,), "m/s^2", "T", "radial saturation sigma(z0) of the integral action (4.6)"),
    _ctrl("z3", (3,), "1", "T", "r3 - r3d"),
    _ctrl("b1_hat", (3,), "1", "T", "estimate of Lemma 17/18"),
    _ctrl("b2_hat", (3,), "1", "T", "estimate of Lemma 17 (torque law; zero for the rate law)"),
    _ctrl("thrust", (), "N", "", "thrust T = T_d r3d^T r3, (4.5) (may be <= 0)"),
    _ctrl("T_d", (), "N", "", "|F_d|, (4.5)"),
    _ctrl("gamma", (), "1", "", "path parameter"),
    _ctrl("gamma_dot", (), "1/s", "", "gamma'"),
    _ctrl("gamma_dot_ref", (), "1/s", "", "gamma_r' = V Psi(|z1|)"),
    _ctrl("psi_timing", (), "1", "", "trigger Psi of the timing law (4.23)"),
    _ctrl("p_d", (3,), "m", "T", "path point p_d(gamma)"),
    _ctrl("yaw_error", (), "1", "", "r2d^T r1 of (4.27)/(4.28) (NaN where undefined)"),
)
RATE_PATH_SIGNALS = _PATH_COMMON
TORQUE_PATH_SIGNALS = (*_PATH_COMMON, _ctrl("z4", (3,), "rad/s", "T body", "P w / k_a + G4, Lemma 17"))
