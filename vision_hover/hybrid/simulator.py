"""Hybrid simulator of the slope automaton with precise guard location.

Sampled-data loop: every ``dt`` the supervisor reads a measurement (noisy state, exact
motor forces, the contact-sensed mode) and returns a command held until the next tick.
Between ticks the mode's flow is integrated by ``scipy.integrate.solve_ivp`` with the
mode's guards as terminal events, so a transition is located to the integrator's root
tolerance, not to the tick. At a transition the reset map is applied, the supervisor
is called again at once (the contact sensors trigger it), and then the guards already
satisfied under the new input fire (chains such as TL -> TLs -> FF at one instant).

Contact sensing: the simulator reports the true discrete mode to the supervisor, as
the thesis assumes (switches at A and B + a slip flag).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.integrate import solve_ivp
from tqdm import tqdm

from vision_hover.hybrid.elementwise import fmax
from vision_hover.hybrid.guards import B_lift_sliding, F_perp, F_slide, F_tau, lift_off, slide_direction
from vision_hover.hybrid.model import (
    Mode,
    body_points,
    ff_accel,
    gear_A,
    gear_B,
    lls_accel,
    tl_accel,
    tls_accel,
)
from vision_hover.hybrid.params import Terrain, Vehicle
from vision_hover.hybrid.resets import reset
from vision_hover.hybrid.states import HybridState, inertial

Array = np.ndarray
TOL = 1e-9
# contact events fire 1 nm (or 1 nrad) inside the slope: a gear resting exactly on it
# (just lifted off, zero normal velocity and acceleration) must not re-trigger at once
PENETRATION = 1e-9
# more guard events than this inside one supervisor period ends the run as "zeno"
MAX_EVENTS_PER_TICK = 100


@dataclass(frozen=True)
class Command:
    """Held input: motor forces (F1, F2) [N], or in LL/LLs their rates (v1, v2) [N/s] (5.11)."""

    value: Array
    rate: bool = False
    info: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Measurement:
    """What the supervisor sees: time, sensed mode and sliding sign, noisy native state
    ``y`` (8 slots, forces exact) and the matching inertial state ``q``."""

    t: float
    mode: Mode
    s: float
    y: Array
    q: Array


Controller = Callable[[Measurement], Command]


@dataclass(frozen=True)
class Obstacle:
    """Axis-aligned box in {I}: x in [x_min, x_max], z <= z_max (it stands on the ground)."""

    x_min: float
    x_max: float
    z_max: float

    def signed_distance(self, p: Array) -> float:
        dx = max(self.x_min - p[0], 0.0, p[0] - self.x_max)
        dz = max(p[1] - self.z_max, 0.0)
        if dx == 0.0 and dz == 0.0:
            return -min(p[0] - self.x_min, self.x_max - p[0], self.z_max - p[1])
        return float(np.hypot(dx, dz))

    def outside(self, px, pz):
        """max(x_min - px, px - x_max, pz - z_max), elementwise (floats, arrays or CasADi):
        a value >= d > 0 puts the point at least d outside the box, so at Euclidean
        distance >= d (the planner's smooth-enough form of :meth:`signed_distance`)."""
        return fmax(fmax(self.x_min - px, px - self.x_max), pz - self.z_max)


@dataclass(frozen=True)
class Noise:
    """Std. dev. of the additive Gaussian measurement noise (Section 5.4)."""

    position: float = 0.0
    velocity: float = 0.0
    angle: float = 0.0
    rate: float = 0.0


@dataclass
class SimResult:
    """Samples at every tick and transition, and the transitions themselves."""

    t: list[float] = field(default_factory=list)
    mode: list[Mode] = field(default_factory=list)
    q: list[Array] = field(default_factory=list)
    y: list[Array] = field(default_factory=list)
    info: list[dict[str, Any]] = field(default_factory=list)
    transitions: list[tuple[float, Mode, Mode]] = field(default_factory=list)
    guards: list[str] = field(default_factory=list)  # the guard that fired each transition
    end_reason: str = "duration"
    flags: dict[str, float] = field(default_factory=dict)

    @property
    def mode_sequence(self) -> list[str]:
        seq = [self.mode[0].value] if self.mode else []
        seq += [b.value for _, _, b in self.transitions]
        return seq

    @property
    def transition_times(self) -> list[float]:
        return [t for t, _, _ in self.transitions]


def _log_transition(res: SimResult, t: float, old: HybridState, new: HybridState, guard: str) -> None:
    """Record a mode change and the guard that caused it (slides with their direction)."""
    if new.mode is old.mode:
        return
    res.transitions.append((t, old.mode, new.mode))
    res.guards.append(f"{guard}_{'up' if new.s > 0 else 'down'}" if guard == "slide" else guard)


class HybridSimulator:
    """Integrates the automaton of Section 5.2.2 under a sampled-data supervisor."""

    def __init__(self, vehicle: Vehicle, terrain: Terrain, c_E: float = 1.0, dt: float = 0.01,
                 obstacle: Obstacle | None = None, noise: Noise | None = None,
                 rtol: float = 1e-8, atol: float = 1e-10) -> None:
        self.v, self.ter, self.c_E, self.dt = vehicle, terrain, c_E, dt
        self.obstacle, self.noise = obstacle, noise or Noise()
        self.rtol, self.atol = rtol, atol

    # ------------------------------------------------------------------ flows

    def rhs(self, mode: Mode, s: float, y: Array, rate: Array) -> Array:
        """Flow map f(q, xi, u) of mode ``mode`` in native coordinates."""
        v, ter, mu = self.v, self.ter, self.ter.mu
        F1, F2 = y[6], y[7]
        d = np.zeros(8)
        if mode is Mode.FF:
            d[0:3] = y[3:6]
            d[3:6] = ff_accel(v, y[2], F1, F2)
        elif mode is Mode.TLs:
            d[0], d[2] = y[3], y[5]
            d[3], d[5] = tls_accel(v, ter, y[2], y[5], F1, F2, mu, s)
        elif mode is Mode.TL:
            d[2] = y[5]
            d[5] = tl_accel(v, ter, y[2], F1, F2)
        elif mode is Mode.LLs:
            d[0] = y[3]
            d[3] = lls_accel(v, ter, F1, F2, mu, s)
        if mode.landed:
            d[6:8] = rate
        return d

    # ------------------------------------------------------------------ guards

    def _clearance(self, q: Array) -> float:
        if self.obstacle is None:
            return np.inf
        pts = body_points(self.v, q[0], q[1], q[2])
        seg = [pts["M1"] + k / 4 * (pts["M2"] - pts["M1"]) for k in range(1, 4)]
        return min(self.obstacle.signed_distance(p) for p in [*pts.values(), *seg])

    def clearance(self, mode: Mode, y: Array) -> float:
        """Smallest signed distance of the airframe (gears, motors, arm) to the obstacle."""
        return self._clearance(inertial(self.v, self.ter, mode, y))

    def events(self, mode: Mode, s: float) -> list[tuple[str, Callable, int]]:
        """(name, g(t, y), direction) of the guards that can fire while flowing in ``mode``."""
        v, ter, mu = self.v, self.ter, self.ter.mu
        ev: list[tuple[str, Callable, int]] = []
        if mode.landed:
            ev.append(("tau", lambda t, y: self._lift_B(mode, s, y), 1))
            ev.append(("lift", lambda t, y: F_perp(v, ter, -ter.beta, y[6], y[7]), 1))
            if mode is Mode.LL:
                ev.append(("slide", lambda t, y: F_slide(v, ter, -ter.beta, 0.0, y[6], y[7], mu, True), 1))
        if mode is Mode.TL:
            ev.append(("slide", lambda t, y: F_slide(v, ter, y[2], y[5], y[6], y[7], mu), 1))
        if mode in (Mode.TL, Mode.TLs):
            ev.append(("touch_B", lambda t, y: y[2] + ter.beta + PENETRATION, -1))
        if mode is Mode.TLs:
            ev.append(("lift", lambda t, y: lift_off(v, ter, y[2], y[5], y[6], y[7]), 1))
        if mode.sliding:
            ev.append(("stop", lambda t, y: y[3], -1 if s > 0 else 1))
        if mode is Mode.FF:
            ev.append(("touch_A", lambda t, y: gear_A(v, ter, *y[:3])[1] + PENETRATION, -1))
            ev.append(("touch_B_first", lambda t, y: gear_B(v, ter, *y[:3])[1] + PENETRATION, -1))
        if self.obstacle is not None:
            ev.append(("collision", lambda t, y: self.clearance(mode, y), -1))
        return ev

    # ------------------------------------------------------------------ transitions

    def _lift_B(self, mode: Mode, s: float, y: Array) -> float:
        """Guard LL -> TL (F_tau) or LLs -> TLs (thetadd of the TLs flow)."""
        if mode is Mode.LLs:
            return B_lift_sliding(self.v, self.ter, y[6], y[7], self.ter.mu, s)
        return F_tau(self.v, -self.ter.beta, y[6], y[7])

    def _theta_acc(self, mode: Mode, s: float, y: Array) -> float:
        """thetadd of the one-contact flows (TL: pivot; TLs: (5.5))."""
        if mode is Mode.TLs:
            return tls_accel(self.v, self.ter, y[2], y[5], y[6], y[7], self.ter.mu, s)[1]
        return tl_accel(self.v, self.ter, y[2], y[6], y[7])

    def _immediate(self, st: HybridState) -> str | None:
        """Name of a guard already satisfied in ``st`` (checked after ticks and jumps)."""
        v, ter, mu = self.v, self.ter, self.ter.mu
        y, mode = st.y, st.mode
        F1, F2 = y[6], y[7]
        if mode.landed:
            if self._lift_B(mode, st.s, y) > TOL:
                return "tau"
            if mode is Mode.LL and F_slide(v, ter, -ter.beta, 0.0, F1, F2, mu, True) > TOL:
                return "slide"
            if F_perp(v, ter, -ter.beta, F1, F2) > TOL:
                return "lift"
        elif mode in (Mode.TL, Mode.TLs):
            on_B = y[2] + ter.beta <= TOL and y[5] <= 0.0 and self._theta_acc(mode, st.s, y) < -TOL
            if on_B:
                return "touch_B"
            if mode is Mode.TL and F_slide(v, ter, y[2], y[5], F1, F2, mu) > TOL:
                return "slide"
            if mode is Mode.TLs and lift_off(v, ter, y[2], y[5], F1, F2) > TOL:
                return "lift"
        return None

    def _fire(self, st: HybridState, name: str) -> HybridState:
        """Apply the edge selected by guard ``name`` (with its reset map)."""
        v, ter, mu = self.v, self.ter, self.ter.mu
        mode, y = st.mode, st.y
        s = st.s
        if name == "tau":
            target = Mode.TLs if mode is Mode.LLs else Mode.TL
        elif name == "slide":
            theta, thd = (-ter.beta, 0.0) if mode.landed else (y[2], y[5])
            s = slide_direction(v, ter, theta, thd, y[6], y[7], mode.landed)
            target = Mode.LLs if mode.landed else Mode.TLs
        elif name == "lift":
            target = Mode.FF
            if mode.landed:
                self.flags["lift_off_from_landed"] = 1.0
        elif name == "touch_B":
            target = Mode.LLs if mode is Mode.TLs else Mode.LL
        elif name == "stop":
            theta, thd = (-ter.beta, 0.0) if mode.landed else (y[2], y[5])
            if F_slide(v, ter, theta, thd, y[6], y[7], mu, mode.landed) > TOL:
                s = slide_direction(v, ter, theta, thd, y[6], y[7], mode.landed)
                return HybridState(mode, s, y)
            target = Mode.LL if mode.landed else Mode.TL
        elif name == "touch_A":
            alpha_dot = None
            y_new = reset(v, ter, mode, Mode.TLs, y, self.c_E)
            alpha_dot = y_new[3]
            if abs(alpha_dot) > TOL:
                return HybridState(Mode.TLs, float(np.sign(alpha_dot)), y_new)
            return HybridState(Mode.TL, 0.0, y_new)
        else:
            raise ValueError(f"unknown guard {name}")
        s = s if target.sliding else 0.0
        return HybridState(target, s, reset(v, ter, mode, target, y, self.c_E))

    def settle(self, t: float, st: HybridState, res: SimResult, fired: str | None = None) -> HybridState:
        """Fire ``fired`` (if given) and then every immediate guard, logging transitions."""
        for _ in range(8):
            name = fired or self._immediate(st)
            fired = None
            if name is None:
                return st
            new = self._fire(st, name)
            _log_transition(res, t, st, new, name)
            st = new
        return st

    # ------------------------------------------------------------------ loop

    def measure(self, t: float, st: HybridState, rng: np.random.Generator) -> Measurement:
        n = self.noise
        sig = np.array([n.position, n.position, n.angle, n.velocity, n.velocity, n.rate])
        w = rng.standard_normal(6) * sig
        if st.mode.contact:
            w[[1, 4]] = 0.0
        y = st.y.copy()
        y[:6] += w
        return Measurement(t, st.mode, st.s, y, inertial(self.v, self.ter, st.mode, y))

    def _hold(self, st: HybridState, cmd: Command) -> tuple[HybridState, Array]:
        """Apply a command: forces are clipped to [F_min, F_max]; in the landed modes a
        rate command drives the integrators (5.11), clipped so F stays in bounds."""
        v = self.v
        y = st.y.copy()
        if st.mode.landed:
            if cmd.rate:
                rate = np.clip(cmd.value, (v.F_min - y[6:8]) / self.dt, (v.F_max - y[6:8]) / self.dt)
            else:
                rate = (np.clip(cmd.value, v.F_min, v.F_max) - y[6:8]) / self.dt
            return HybridState(st.mode, st.s, y), rate
        if not cmd.rate:
            y[6:8] = np.clip(cmd.value, v.F_min, v.F_max)
        return HybridState(st.mode, st.s, y), np.zeros(2)

    def _record(self, res: SimResult, t: float, st: HybridState, cmd: Command) -> None:
        res.t.append(t)
        res.mode.append(st.mode)
        res.q.append(inertial(self.v, self.ter, st.mode, st.y))
        res.y.append(st.y.copy())
        info = dict(cmd.info)
        if not cmd.rate:
            info["cmd"] = np.asarray(cmd.value, float).copy()
        res.info.append(info)

    def _react(self, t: float, st: HybridState, res: SimResult, controller: Controller,
               rng: np.random.Generator) -> tuple[HybridState, Command, Array]:
        """Ask the supervisor, apply its command, fire the guards it satisfies; repeat while
        the mode changes (the contact sensors re-trigger the supervisor at once)."""
        for _ in range(6):
            cmd = controller(self.measure(t, st, rng))
            st, rate = self._hold(st, cmd)
            before = st.mode
            st = self.settle(t, st, res)
            if st.mode is before:
                break
        return st, cmd, rate

    def run(self, controller: Controller, x0: HybridState, t_end: float,
            rng: np.random.Generator, progress: bool = False) -> SimResult:
        """Simulate from ``x0`` for ``t_end`` seconds under ``controller``."""
        res = SimResult()
        self.flags = res.flags
        t, st = 0.0, x0
        n_ticks = int(np.ceil(t_end / self.dt - 1e-9))
        bar = tqdm(total=n_ticks, desc="hybrid sim", unit="tick", disable=not progress, leave=False)
        for k in range(n_ticks):
            t_next = min((k + 1) * self.dt, t_end)
            st, cmd, rate = self._react(t, st, res, controller, rng)
            self._record(res, t, st, cmd)
            events_this_tick = 0
            while t < t_next - 1e-12:
                events_this_tick += 1
                if events_this_tick > MAX_EVENTS_PER_TICK:
                    res.end_reason = "zeno"  # transitions accumulate at one instant
                    self._record(res, t, st, cmd)
                    bar.close()
                    return res
                evs = self.events(st.mode, st.s)
                funcs = []
                for _, g, direction in evs:
                    event: Any = g  # solve_ivp reads .terminal and .direction off the event function
                    event.terminal, event.direction = True, direction
                    funcs.append(event)
                mode, s = st.mode, st.s
                sol = solve_ivp(lambda _t, y, m=mode, s=s, r=rate: self.rhs(m, s, y, r),
                                (t, t_next), st.y, method="RK45", events=funcs,
                                rtol=self.rtol, atol=self.atol)
                hit = [(te[0], i) for i, te in enumerate(sol.t_events) if len(te)]
                if not hit:
                    t, st = t_next, HybridState(st.mode, st.s, sol.y[:, -1])
                    break
                te, i = min(hit)
                name = evs[i][0]
                st = HybridState(st.mode, st.s, sol.y_events[i][0])
                t = float(te)
                if name in ("collision", "touch_B_first"):
                    res.end_reason = name
                    self._record(res, t, st, cmd)
                    bar.close()
                    return res
                # the fired edge only; the input-dependent guards are checked once the
                # supervisor has reacted to the new contact state at this same instant
                new = self._fire(st, name)
                _log_transition(res, t, st, new, name)
                st, cmd, rate = self._react(t, new, res, controller, rng)
                self._record(res, t, st, cmd)
            bar.update(1)
        self._record(res, t, st, cmd)
        bar.close()
        return res
