"""The low-level attitude loop of the experiment's Asctec autopilot (Sec. 6.6).

In the experiment the torque law (6.27) was not flown: "we relied on an inner control-loop for the
attitude, which is implemented onboard the vehicle and receives attitude commands, such as the ones
given by the proposed lateral-longitudinal controller (6.31)". The thesis prints nothing of that loop.
Our model (``control.attitude_loop = autopilot``): a PD on the quaternion error in the shape of (6.27),

    n_i = 2 J_i w_n^2 (eta_i - (zeta / w_n) omega_i),   eta = q*_vec - q_vec,

with the vehicle's own attitude and rates (the autopilot's IMU fusion, modelled as exact). Linearised
about hover (q_vec ~ theta / 2) each axis is J theta'' = 2 J w_n^2 (theta*/2 - theta/2) - 2 zeta w_n J
theta', i.e. theta'' + 2 zeta w_n theta' + w_n^2 theta = w_n^2 theta*: a second-order response of natural
frequency w_n and damping zeta whatever the inertia. Thesis body frame (z down), as (6.27).
"""

from __future__ import annotations

import numpy as np

Array = np.ndarray


def autopilot_gains(inertia_diag: Array, bandwidth: float, damping: float) -> tuple[Array, float]:
    """(K_P per axis, K_D) of the (6.27)-shaped law n = K_P (eta - K_D omega) giving the linearised response
    w_n = ``bandwidth`` [rad/s], zeta = ``damping``: K_P = 2 J w_n^2, K_D = zeta / w_n."""
    if bandwidth <= 0 or damping <= 0:
        raise ValueError("the autopilot needs a bandwidth > 0 and a damping > 0")
    return 2.0 * np.asarray(inertia_diag, dtype=float) * bandwidth**2, damping / bandwidth


def autopilot_torque(q_star: Array, q: Array, omega: Array, K_P: Array, K_D: float) -> Array:
    """n = K_P (q*_vec - q_vec - K_D omega) per axis (thesis body frame), from the vector parts of the
    reference q* and of the vehicle's attitude q (scalar part >= 0) and its body rates omega."""
    eta = np.asarray(q_star, dtype=float) - np.asarray(q, dtype=float)
    out: Array = np.asarray(K_P, dtype=float) * (eta - K_D * np.asarray(omega, dtype=float))
    return out
