"""The motion-capture sample that truth-fed controllers read (simulator frames)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

Array = np.ndarray


@dataclass(frozen=True)
class MocapSample:
    """One mocap-like measurement at time t [s]: position p_W [m], attitude R_WB,
    linear velocity v_W [m/s] (backward difference, Section 3.5) and body rate omega_B [rad/s]."""

    t: float
    p_W: Array
    R_WB: Array
    v_W: Array
    omega_B: Array
