"""The frame boundary of the Chapter 3 and 4 controllers.

The laws run in the thesis frames (z down; inertial frame T, body frame with z
down, thrust ``-T e3`` in the body). The simulator (mocap samples, plant
commands) is z up. Every conversion goes through
:mod:`vision_hover.geometry.frames` (F = diag(1, -1, -1)):

    p_T = F p_W,  pdot_T = F v_W,  R_T = F R_WB F,  omega_T = F omega_B,

and back: the thesis body force ``-T e3`` is ``F (-T e3) = (0, 0, T)`` in B (so the
thrust value T is the same number in both frames), ``n_B = F n_T``,
``omega_cmd_B = F omega_T``. A world force disturbance ``m b`` with b in T is
``f_W = m F b``. :func:`simulator_inputs` and :func:`simulator_command` are the same conversions on
CasADi expressions, for the compiled laws that take the mocap sample and return the command as the
simulator has them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from vision_hover.geometry.frames import F_THESIS_FROM_WORLD, world_to_thesis_rotation, world_to_thesis_vector
from vision_hover.messages import Actuation, MocapSample

Array = np.ndarray


@dataclass(frozen=True)
class ThesisState:
    """A mocap sample in thesis frames: t [s], p [m] and pdot [m/s] in T (pdot = R v of (3.1)),
    R (body -> T), omega [rad/s] in the thesis body frame."""

    t: float
    p: Array
    pdot: Array
    R: Array
    omega: Array


def to_thesis(sample: MocapSample) -> ThesisState:
    """Convert a simulator-frame mocap sample to thesis frames."""
    return ThesisState(
        float(sample.t),
        world_to_thesis_vector(sample.p_W),
        world_to_thesis_vector(sample.v_W),
        world_to_thesis_rotation(sample.R_WB),
        world_to_thesis_vector(sample.omega_B),
    )


def simulator_inputs(p_W: Any, v_W: Any, R_WB: Any, omega_B: Any) -> tuple[Any, Any, Any, Any]:
    """(p, pdot, R, omega) in thesis frames from simulator-frame CasADi expressions (as :func:`to_thesis`)."""
    F = ca.DM(F_THESIS_FROM_WORLD)
    return F @ p_W, F @ v_W, F @ R_WB @ F, F @ omega_B


def simulator_command(thrust: Any, n_T: Any = None, omega_T: Any = None) -> tuple[Any, Any, Any]:
    """(f_B, n_B, omega_cmd_B) of a thesis-frame command, for CasADi expressions (as :func:`to_simulator`;
    the absent one of n_T, omega_T is zero)."""
    F = ca.DM(F_THESIS_FROM_WORLD)
    zero = ca.SX.zeros(3)
    return (ca.vertcat(0.0, 0.0, thrust), zero if n_T is None else F @ n_T,
            zero if omega_T is None else F @ omega_T)


def to_simulator(thrust: float, n_T: Array | None = None, omega_T: Array | None = None) -> Actuation:
    """A thesis-frame command (thrust T [N], torque n_T [N m] or body rate omega_T [rad/s])
    as a simulator :class:`Actuation`."""
    n_B = np.zeros(3) if n_T is None else world_to_thesis_vector(n_T)
    w_B = None if omega_T is None else world_to_thesis_vector(omega_T)
    return Actuation(np.array([0.0, 0.0, float(thrust)]), n_B, w_B)


def disturbance_force_W(mass: float, b_T: Array) -> Array:
    """World force [N] of the disturbance acceleration b [m/s^2] given in the thesis frame (3.5)."""
    return mass * world_to_thesis_vector(b_T)
