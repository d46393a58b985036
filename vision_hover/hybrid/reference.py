"""Reference maneuvers (xi*(t), u*(t)) on [0, t_f], evaluated on the maneuver's own clock.

State layouts per tracked mode (Section 5.3.3):
LL: (F1, F2) with u = (v1, v2); TL: (theta, thetadot); TLs: (alpha, theta, alphadot,
thetadot); FF: (x, z, theta, xdot, zdot, thetadot); u = (F1, F2) except in LL.

Past t_f: a maneuver with a hold point (``x_hold``, ``u_hold``; the take-off's last one,
a hover) returns that point with zero derivative. Otherwise the state is extrapolated to
first order with the final derivative for at most ``hold_after`` seconds and then held;
the input is held. A robust maneuver's transition is due before t_f, so this only
matters when tracking lags; the tube metric scores a maneuver only on [0, t_f].
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.interpolate import CubicHermiteSpline

from vision_hover.hybrid.model import Mode

Array = np.ndarray


@dataclass(frozen=True)
class Maneuver:
    """A reference maneuver tracked in ``mode`` towards the transition to ``target``;
    ``success`` and ``status`` are those of the solver that planned it."""

    mode: Mode
    target: Mode
    t: Array
    x: Array
    u: Array
    xdot: Array
    solve_time_s: float = 0.0
    success: bool = True
    status: str = ""
    solver: str = ""
    hold_after: float = 0.5
    x_hold: Array | None = None
    u_hold: Array | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "_spline", CubicHermiteSpline(self.t, self.x, self.xdot, axis=0))

    def __getstate__(self) -> dict[str, Any]:
        """Pickled as its fields (arrays and numbers); the spline is rebuilt from them."""
        state = dict(self.__dict__)
        state.pop("_spline", None)
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self.__post_init__()

    @property
    def t_f(self) -> float:
        return float(self.t[-1])

    def __call__(self, tau: float) -> tuple[Array, Array, Array]:
        """(xi*, u*, xidot*) at maneuver time ``tau`` (clamped to [0, t_f], see above)."""
        if tau > self.t_f and self.x_hold is not None and self.u_hold is not None:  # set together
            return self.x_hold.copy(), self.u_hold.copy(), np.zeros_like(self.x_hold)
        extra = float(np.clip(tau - self.t_f, 0.0, self.hold_after))
        tau = float(np.clip(tau, 0.0, self.t_f))
        spline = self.__dict__["_spline"]  # set in __post_init__ (not a field)
        u = np.array([np.interp(tau, self.t, self.u[:, j]) for j in range(self.u.shape[1])])
        x, xd = spline(tau), spline(tau, 1)
        if extra > 0.0:
            x = x + extra * xd
        return x, u, xd


def sampled_maneuver(mode: Mode, target: Mode, t: Array, x: Array, u: Array, xdot: Array,
                     **kw: Any) -> Maneuver:
    """A :class:`Maneuver` from node arrays (copied to float arrays)."""
    for key in ("x_hold", "u_hold"):
        if kw.get(key) is not None:
            kw[key] = np.asarray(kw[key], float)
    return Maneuver(mode, target, np.asarray(t, float), np.asarray(x, float),
                    np.asarray(u, float), np.asarray(xdot, float), **kw)
