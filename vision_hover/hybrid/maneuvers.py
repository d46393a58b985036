"""Robust take-off reference maneuvers LL -> TL -> TLs -> FF (Sections 5.3.2, 5.4).

Each transition is the optimal control problem of Section 5.3.2 solved by
:func:`vision_hover.hybrid.collocation.solve_ocp` on the *nominal* model (mu0), with the
epsilon-margins taken against the worst friction in [mu_L, mu_U]:

- LL -> TL (dynamics (5.10)-(5.11), x = F, u = v): stay eps away from LLs
  (m g sin(beta) - mu_L F_N <= -eps) and from lift-off; end eps inside F_tau > 0.
- TL -> TLs (corrected (5.8)): start with F_tau >= eps (the forces may jump at the
  switch, as in the thesis's Fig. 5.7), keep theta + beta >= eps (away from LL), the
  normal force >= eps (away from FF) and no down-slope slip even for mu_L; end with an
  up-slope slip margin eps for mu_U, tilted by at least ``tilt_at_slip`` (Fig. 5.5) and
  with a bounded rate |thetadot|.
- TLs -> FF ((5.5), s = +1): keep alphadot >= eps (away from TL), theta + beta >= eps
  (away from LLs), the normal force >= eps until the last interval; slide a getaway
  distance up-slope (away from the obstacle), end eps inside the lift-off guard with
  0 <= thetadot <= a bound (the CM must not be moving towards the slope at lift-off).
- FF ((5.2)): climb to a hover point, gears eps above the slope, clear of the obstacle.

Consecutive maneuvers are chained: each starts from the previous one's final nominal
state and force, so the references are continuous at the nominal switch.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vision_hover.hybrid.collocation import OcpProblem, OcpSolution, solve_ocp
from vision_hover.hybrid.elementwise import columns, constant_column, fmin
from vision_hover.hybrid.guards import F_perp, F_tau, friction_required, separation
from vision_hover.hybrid.model import (
    Mode,
    body_point_coords,
    cm_from_contact,
    ff_accel,
    gear_A,
    gear_B,
    normal_force,
    tl_accel,
    tls_accel,
)
from vision_hover.hybrid.params import Terrain, Vehicle
from vision_hover.hybrid.reference import Maneuver, sampled_maneuver
from vision_hover.hybrid.simulator import Obstacle

Array = np.ndarray


@dataclass(frozen=True)
class Margins:
    """epsilon-margins of Section 5.3.2, one per physical unit."""

    force: float = 0.15      # N
    torque: float = 0.4      # N m (F_tau)
    contact: float = 1.0     # N, normal force kept while sliding, and F_perp at lift-off
    liftoff: float = 1.0     # N, m zetadd_A of gear A at lift-off (guards.separation)
    angle: float = 0.05      # rad
    speed: float = 0.05      # m/s
    distance: float = 0.05   # m
    actuator: float = 0.0    # N kept below F_max in TL and TLs (room for feedback)
    actuator_ff: float = 0.0  # N kept inside [F_min, F_max] in FF (room for the FF law's feedback)


@dataclass(frozen=True)
class TakeoffSpec:
    """What the take-off planner needs besides the vehicle and the slope."""

    mu0: float
    mu_lo: float
    mu_hi: float
    margins: Margins
    hover_offset: tuple[float, float] = (0.5, 1.0)   # m, from the lift-off CM
    getaway: float = 0.3                              # m slid up-slope before lift-off
    tilt_at_slip: float = 0.3                         # rad, theta + beta when slipping starts
    rate_at_liftoff: float = 0.5                      # rad/s, |thetadot| bound at slip and lift-off
    rate_max: float = 40.0                            # N/s, |v| in LL
    w_u: float = 1.0                                  # weight of integral ||u||^2
    n_nodes: int = 16
    solver: str = "ipopt"                             # collocation NLP solver (collocation.SOLVERS)
    obstacle: Obstacle | None = None


def _ramp(t, t_ramp: float = 0.5):
    """Margin weights min(1, (t / t_ramp)^2): a maneuver starts on a guard and leaves it
    with bounded acceleration, so a margin can only be asked for after a while."""
    return fmin(1.0, (t / t_ramp) ** 2)


def _u_bounds(v: Vehicle, m: Margins) -> tuple[Array, Array]:
    """Motor force bounds of the maneuvers: [F_min, F_max - eps]. No margin above F_min:
    pivoting on A with the slip margin for mu_L needs motor 2 at F_min at the start of TL
    (with the Section 5.4 parameters); the TL law then saturates its torque, not its thrust."""
    return np.full(2, v.F_min), np.full(2, v.F_max - m.actuator)


def _to_maneuver(sol: OcpSolution, mode: Mode, target: Mode, f, **kw) -> Maneuver:
    return sampled_maneuver(mode, target, sol.t, sol.x, sol.u, f(sol.x, sol.u),
                            solve_time_s=sol.solve_time_s, success=sol.success, status=sol.status,
                            solver=sol.solver, **kw)


def plan_ll(v: Vehicle, ter: Terrain, spec: TakeoffSpec, F0: Array) -> tuple[Maneuver, OcpSolution]:
    """LL -> TL: ramp the motor forces (5.11) until F_tau >= eps."""
    m, b = spec.margins, ter.beta

    def f(X, U):
        return U

    def path(X, U, t):
        F1, F2 = X[:, 0], X[:, 1]
        fn = normal_force(v, ter, -b, F1 + F2)
        no_slide = spec.mu_lo * fn - v.weight * np.sin(b) - m.force
        return columns([no_slide, -F_perp(v, ter, -b, F1, F2) - m.force])

    def terminal(X, U):
        return columns([F_tau(v, -b, X[:, 0], X[:, 1]) - m.torque])

    # guess: motor 1 only, enough for F_tau = eps
    F1_goal = (v.weight * v.ell * np.cos(v.gamma - b) + m.torque) / (v.r + v.l_g) * 1.1
    prob = OcpProblem(f, np.asarray(F0, float), -np.full(2, spec.rate_max), np.full(2, spec.rate_max),
                      path, terminal, (0.05, 10.0), np.array([F0, [F1_goal, F0[1]]]),
                      np.array([[F1_goal, 0.0]] * 2), 1.0, w_u=spec.w_u,
                      x_lo=np.full(2, v.F_min), x_hi=np.full(2, v.F_max))
    sol = solve_ocp(prob, spec.n_nodes, spec.solver)
    return _to_maneuver(sol, Mode.LL, Mode.TL, f), sol


def plan_tl(v: Vehicle, ter: Terrain, spec: TakeoffSpec, u0: Array) -> tuple[Maneuver, OcpSolution]:
    """TL -> TLs: pivot on gear A until it slips up-slope robustly."""
    m, b = spec.margins, ter.beta

    def f(X, U):
        return columns([X[:, 1], tl_accel(v, ter, X[:, 0], U[:, 0], U[:, 1])])

    def path(X, U, t):
        th, thd, F1, F2 = X[:, 0], X[:, 1], U[:, 0], U[:, 1]
        fn = normal_force(v, ter, th, F1 + F2)
        ff = friction_required(v, ter, th, thd, F1, F2)
        return columns([th + b - m.angle * _ramp(t), fn - m.force, spec.mu_lo * fn - ff - m.force])

    def initial(X, U):  # B leaves the slope at once
        return columns([F_tau(v, X[:, 0], U[:, 0], U[:, 1]) - m.torque])

    def terminal(X, U):
        th, thd, F1, F2 = X[:, 0], X[:, 1], U[:, 0], U[:, 1]
        fn = normal_force(v, ter, th, F1 + F2)
        ff = friction_required(v, ter, th, thd, F1, F2)
        w = spec.rate_at_liftoff
        return columns([-ff - spec.mu_hi * fn - m.force, w - thd, w + thd, th + b - spec.tilt_at_slip,
                        fn - m.contact])  # TLs starts with this force and keeps F_N >= eps

    x0 = np.array([-b, 0.0])
    prob = OcpProblem(f, x0, *_u_bounds(v, m), path, terminal, (0.1, 6.0),
                      np.array([x0, [0.5 - b, 0.0]]), np.array([u0, [4.0, 4.0]]), 1.0,
                      w_u=spec.w_u, initial=initial)
    sol = solve_ocp(prob, spec.n_nodes, spec.solver)
    return _to_maneuver(sol, Mode.TL, Mode.TLs, f), sol


def plan_tls(v: Vehicle, ter: Terrain, spec: TakeoffSpec, x0: Array, u0: Array
             ) -> tuple[Maneuver, OcpSolution]:
    """TLs -> FF: slide up-slope on gear A and lift off (F_perp >= eps)."""
    m, b = spec.margins, ter.beta

    def f(X, U):
        add, tdd = tls_accel(v, ter, X[:, 1], X[:, 3], U[:, 0], U[:, 1], spec.mu0, 1.0)
        return columns([X[:, 2], X[:, 3], add, tdd])

    def path(X, U, t):
        before_last = np.ones(t.shape[0])
        before_last[-2:] = 0.0  # the last interval is where lift-off is forced
        contact = (-F_perp(v, ter, X[:, 1], U[:, 0], U[:, 1]) - m.contact) * constant_column(before_last, t)
        return columns([X[:, 2] - m.speed * _ramp(t, 0.15), X[:, 1] + b - m.angle, contact])

    def terminal(X, U):  # lift-off guard min(F_perp, separation) > 0 (guards.lift_off), eps inside
        th, thd, F1, F2 = X[:, 1], X[:, 3], U[:, 0], U[:, 1]
        return columns([F_perp(v, ter, th, F1, F2) - m.contact,
                        separation(v, ter, th, thd, F1, F2) - m.liftoff,
                        X[:, 0] - x0[0] - spec.getaway, thd * (spec.rate_at_liftoff - thd)])

    guess_x = np.array([x0, np.asarray(x0) + np.array([0.2, 0.0, 0.4, 0.0])])
    prob = OcpProblem(f, np.asarray(x0, float), *_u_bounds(v, m), path,
                      terminal, (0.1, 6.0), guess_x, np.array([u0, u0 * 1.3]), 1.0, w_u=spec.w_u,
                      fix_u0=np.asarray(u0, float))
    sol = solve_ocp(prob, spec.n_nodes, spec.solver)
    return _to_maneuver(sol, Mode.TLs, Mode.FF, f), sol


def plan_ff(v: Vehicle, ter: Terrain, spec: TakeoffSpec, q0: Array, u0: Array
            ) -> tuple[Maneuver, OcpSolution]:
    """Free flight: climb from the lift-off state to a hover point, clear of slope and obstacle.

    Past its t_f the maneuver holds a hover at its final position (zero velocity, theta = 0,
    F1 = F2 = m g / 2)."""
    m = spec.margins
    goal = np.array([q0[0] + spec.hover_offset[0], q0[1] + spec.hover_offset[1], 0, 0, 0, 0])

    def f(X, U):
        xdd, zdd, tdd = ff_accel(v, X[:, 2], U[:, 0], U[:, 1])
        return columns([X[:, 3], X[:, 4], X[:, 5], xdd, zdd, tdd])

    def path(X, U, t):
        x, z, th = X[:, 0], X[:, 1], X[:, 2]
        cols = [gear_A(v, ter, x, z, th)[1] - m.distance * _ramp(t),
                gear_B(v, ter, x, z, th)[1] - m.distance * _ramp(t)]
        if spec.obstacle is not None:
            cols += [spec.obstacle.outside(px, pz) - m.distance for px, pz in body_point_coords(v, x, z, th).values()]
        return columns(cols)

    def terminal(X, U):
        dev = [X[:, j] - goal[j] for j in range(6)] + [U[:, 0] + U[:, 1] - v.weight, U[:, 0] - U[:, 1]]
        return columns([0.03 - d for d in dev] + [0.03 + d for d in dev])

    prob = OcpProblem(f, np.asarray(q0, float), np.full(2, v.F_min + m.actuator_ff),
                      np.full(2, v.F_max - m.actuator_ff), path,
                      terminal, (0.3, 8.0), np.array([q0, 0.5 * (q0 + goal), goal]),
                      np.array([u0, [v.weight / 2] * 2]), 2.0, w_u=spec.w_u, fix_u0=np.asarray(u0, float))
    sol = solve_ocp(prob, max(spec.n_nodes, 20), spec.solver)
    hover = np.array([sol.x[-1, 0], sol.x[-1, 1], 0.0, 0.0, 0.0, 0.0])
    return _to_maneuver(sol, Mode.FF, Mode.FF, f, x_hold=hover, u_hold=np.full(2, v.weight / 2)), sol


def plan_takeoff(v: Vehicle, ter_nominal: Terrain, spec: TakeoffSpec, F0: Array | tuple[float, float] = (0.0, 0.0)
                 ) -> dict[Mode, Maneuver]:
    """The chained maneuvers for LL, TL, TLs and FF (keyed by the mode they are tracked in).

    Each maneuver starts where the previous one's nodes end; a maneuver whose solve
    failed is still returned (``success`` False) so that every status is reported."""
    F0 = np.asarray(F0, float)
    ll, _ = plan_ll(v, ter_nominal, spec, F0)
    tl, _ = plan_tl(v, ter_nominal, spec, ll.x[-1])
    x0_tls = np.array([0.0, tl.x[-1, 0], 0.0, tl.x[-1, 1]])
    tls, _ = plan_tls(v, ter_nominal, spec, x0_tls, tl.u[-1])
    a, th, ad, thd = tls.x[-1]
    q0 = np.array([*cm_from_contact(v, ter_nominal, a, th, ad, thd)])
    q0 = np.array([q0[0], q0[1], th, q0[2], q0[3], thd])
    ff, _ = plan_ff(v, ter_nominal, spec, q0, tls.u[-1])
    return {Mode.LL: ll, Mode.TL: tl, Mode.TLs: tls, Mode.FF: ff}
