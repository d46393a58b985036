"""The continuous closed loop of Chapter 4's torque law (4.12): the setting of Lemma 17 (measurement and command at
every instant), for tests and docs (docs/chapter4.md, "Sampling" and "The upside-down start").

The closed-loop state X: p_W (3), v_W (3), R_WB (9), omega_B (3) of the body, the controller state (z0, gamma',
b1_hat, b2_hat) (10) and gamma (1); simulator frames, as the truth-fed loop and the plant have them. The vehicle is
the path-following scenarios' (m = 0.080 kg, J = I3 / 100, Sec. 4.4.1)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from scipy.integrate import solve_ivp

from vision_hover.control.path_following import TorquePathFollower
from vision_hover.geometry.rotations import skew
from vision_hover.messages import MocapSample

Array = np.ndarray
M, J, G = 0.080, np.eye(3) / 100, 9.81
F = np.diag([1.0, -1.0, -1.0])  # thesis frame <-> simulator frame
B2 = slice(25, 28)
"""b2_hat's block of X."""


def law(ctl: TorquePathFollower, X: Array) -> dict[str, Array]:
    """Every output of the law at X (:meth:`TorquePathFollower.evaluate`), ideal measurements."""
    return ctl.evaluate(MocapSample(0.0, X[0:3], X[6:15].reshape(3, 3), X[3:6], X[15:18]), X[18:28], X[28])


def vector_field(ctl: TorquePathFollower, b_T: Array) -> Callable[[float, Array], Array]:
    """dX/dt of the continuous closed loop: (3.1)-(3.4) with the command (4.5), (4.12) of this instant, the
    disturbance force m F b_T, and the controller state's own rates."""
    f_W = M * F @ b_T

    def rhs(_t: float, X: Array) -> Array:
        o = law(ctl, X)
        R, w = X[6:15].reshape(3, 3), X[15:18]
        d = np.empty_like(X)
        d[0:3] = X[3:6]
        d[3:6] = R @ o["f_B"] / M + np.array([0.0, 0.0, -G]) + f_W / M
        d[6:15] = (R @ skew(w)).ravel()
        d[15:18] = np.linalg.solve(J, o["n_B"] - np.cross(w, J @ w))
        d[18:28] = o["rates"]
        d[28] = X[21]  # gamma' = the controller's gamma'
        return d

    return rhs


def initial(ctl: TorquePathFollower, p_W: Array, R_WB: Array) -> Array:
    """X at rest at p_W with attitude R_WB, the controller in its initial state."""
    return np.concatenate([p_W, np.zeros(3), np.asarray(R_WB, dtype=float).ravel(), np.zeros(3),
                           [*ctl.z0, ctl.gdot, *ctl.b1, *ctl.b2], [ctl.gamma]])


def integrate(ctl: TorquePathFollower, b_T: Array, X0: Array, t0: float, t1: float, n_out: int,
              max_step: float = np.inf) -> tuple[Array, Array]:
    """(t, X) of the continuous closed loop from X0 at t0 to t1, n_out samples (LSODA, rtol = atol = 1e-8: the loop
    is stiff far from the path; bound ``max_step`` there)."""
    sol = solve_ivp(vector_field(ctl, b_T), (t0, t1), X0, method="LSODA", rtol=1e-8, atol=1e-8, max_step=max_step,
                    t_eval=np.linspace(t0, t1, n_out))
    if sol.status != 0:
        raise RuntimeError(sol.message)
    return sol.t, sol.y.T
