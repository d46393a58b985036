"""Wire a :class:`SlopeConfig` into vehicle, terrain, simulator, supervisor and x0."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from vision_hover.errors import ScenarioError
from vision_hover.hybrid.config import SlopeConfig
from vision_hover.hybrid.controllers import FFController, LLController, TLController, TLsController
from vision_hover.hybrid.landing import LandingPlanner, LandingSpec
from vision_hover.hybrid.maneuvers import Margins, TakeoffSpec, plan_takeoff
from vision_hover.hybrid.model import Mode, gear_A
from vision_hover.hybrid.params import Terrain, Vehicle
from vision_hover.hybrid.reference import Maneuver
from vision_hover.hybrid.simulator import Command, Controller, HybridSimulator, Measurement, Noise, Obstacle
from vision_hover.hybrid.states import HybridState
from vision_hover.hybrid.supervisor import Supervisor, fixed_plan

Array = np.ndarray


@dataclass
class Setup:
    """Everything an episode needs, built from the scenario."""

    vehicle: Vehicle
    terrain: Terrain
    terrain_nominal: Terrain
    simulator: HybridSimulator
    controller: Controller
    x0: HybridState
    maneuvers: dict[Mode, Maneuver]
    expected: list[str] | None
    plan_failures: dict[str, str] = field(default_factory=dict)  # mode -> solver status


def vehicle_of(cfg: SlopeConfig) -> Vehicle:
    c = cfg.vehicle
    return Vehicle(m=c.m, J=c.J, l_g=c.l_g, gamma=c.gamma, r=c.r, F_min=c.F_min, F_max=c.F_max)


def low_level(cfg: SlopeConfig, v: Vehicle, ter0: Terrain) -> dict:
    """The four controllers of Section 5.3.3 with the scenario's gains."""
    g = cfg.gains
    return {
        Mode.LL: LLController(g.k_LL),
        Mode.TL: TLController(v, g.tl_Kp, g.tl_Kd),
        Mode.TLs: TLsController(v, ter0, g.tls_Kp_alpha, g.tls_Kd_alpha, g.tls_Kp_theta, g.tls_Kd_theta,
                                g.tls_contact_floor),
        Mode.FF: FFController(v, g.ff_Kp, g.ff_Kd, g.ff_k1, g.ff_k2, g.ff_K1, g.ff_K2, g.ff_lam1, g.ff_lam2),
    }


class HeuristicController:
    """Open-loop equal motor forces ramped to a large constant (Figs. 5.1, 5.5)."""

    def __init__(self, ramp_rate: float, thrust_per_motor: float, dt: float) -> None:
        self.rate, self.top, self.dt = ramp_rate, thrust_per_motor, dt

    def target(self, t: float) -> float:
        return min(self.rate * t, self.top)

    def __call__(self, meas: Measurement) -> Command:
        if meas.mode.landed:
            F_next = self.target(meas.t + self.dt)
            return Command((F_next - meas.y[6:8]) / self.dt, rate=True)
        return Command(np.full(2, self.target(meas.t)))


class MotorsOff:
    """What a take-off whose plan failed does: nothing. The motors stay off (zero force
    rates while landed, zero forces otherwise); the vehicle stays in LL."""

    def __call__(self, meas: Measurement) -> Command:
        return Command(np.zeros(2), rate=meas.mode.landed)


def landing_spec(cfg: SlopeConfig) -> LandingSpec:
    c = cfg.landing
    return LandingSpec(x0=c.x0, z0=c.z0, speed=c.speed, alpha_stop=c.alpha_stop, theta0=c.theta0,
                       v_theta=c.v_theta, F2_end=c.F2_end, approach_time=cfg.duration + 1.0,
                       tilt_time=c.tilt_time, rate_blend=c.rate_blend, level_past=c.level_past,
                       touchdown_decel=c.touchdown_decel)


def takeoff_spec(cfg: SlopeConfig, obstacle: Obstacle | None) -> TakeoffSpec:
    c, t = cfg.takeoff, cfg.terrain
    margins = Margins(force=c.margin_force, torque=c.margin_torque, contact=c.margin_contact,
                      liftoff=c.margin_liftoff,
                      angle=c.margin_angle, speed=c.margin_speed, distance=c.margin_distance,
                      actuator=c.margin_actuator, actuator_ff=c.margin_actuator_ff)
    return TakeoffSpec(mu0=t.mu0, mu_lo=t.mu_lo, mu_hi=t.mu_hi, margins=margins,
                       hover_offset=(c.hover_dx, c.hover_dz), getaway=c.getaway,
                       tilt_at_slip=c.tilt_at_slip, rate_at_liftoff=c.rate_at_liftoff,
                       rate_max=c.rate_max, w_u=c.w_u, n_nodes=c.n_nodes, solver=c.solver,
                       obstacle=obstacle)


def build(cfg: SlopeConfig, maneuvers: dict[Mode, Maneuver] | None = None) -> Setup:
    """Build the episode; take-off maneuvers are planned unless given (reuse in sweeps).

    A take-off plan with a maneuver whose solver did not converge is not flown
    (:class:`MotorsOff`); ``plan_failures`` names the maneuvers and their solver status."""
    v = vehicle_of(cfg)
    if v.F_max * 2 <= v.weight:
        raise ScenarioError(f"vehicle.F_max = {v.F_max} N cannot lift m g = {v.weight:.2f} N with two motors")
    ter = Terrain(cfg.terrain.beta, cfg.terrain.mu)
    ter0 = Terrain(cfg.terrain.beta, cfg.terrain.mu0)
    obst = None if cfg.obstacle is None else Obstacle(cfg.obstacle.x_min, cfg.obstacle.x_max, cfg.obstacle.z_max)
    n = cfg.noise
    sim = HybridSimulator(v, ter, c_E=cfg.c_E, dt=cfg.dt, obstacle=obst,
                          noise=Noise(n.position, n.velocity, n.angle, n.rate))
    maneuvers = dict(maneuvers or {})
    if cfg.maneuver == "landing":
        c = cfg.landing
        x0 = HybridState(Mode.FF, 0.0, np.array([c.x0, c.z0, 0.0, c.speed, 0.0, 0.0,
                                                 v.weight / 2, v.weight / 2]))
        _, zA, _, _ = gear_A(v, ter, c.x0, c.z0, 0.0)
        if zA <= 0:
            raise ScenarioError("landing.z0 puts gear A below the slope at landing.x0")
        controllers = low_level(cfg, v, ter0)
        controllers[Mode.LLs] = controllers[Mode.LL]  # landed and slipping: motors off too
        ctrl: Controller = Supervisor(controllers, LandingPlanner(v, ter0, landing_spec(cfg)), v, ter0,
                                      cfg.switch_dwell)
        return Setup(v, ter, ter0, sim, ctrl, x0, maneuvers, ["FF", "TLs", "TL", "LL"])
    x0 = HybridState(Mode.LL, 0.0, np.array([0.0, 0.0, -ter.beta, 0.0, 0.0, 0.0, 0.0, 0.0]))
    if cfg.maneuver == "heuristic":
        ctrl = HeuristicController(cfg.heuristic.ramp_rate, cfg.heuristic.thrust_per_motor, cfg.dt)
        return Setup(v, ter, ter0, sim, ctrl, x0, {}, None)
    if not maneuvers:
        maneuvers = plan_takeoff(v, ter0, takeoff_spec(cfg, obst))
    failed = {mode.value: mv.status for mode, mv in maneuvers.items() if not mv.success}
    ctrl = MotorsOff() if failed else Supervisor(low_level(cfg, v, ter0), fixed_plan(maneuvers), v, ter0,
                                                 cfg.switch_dwell)
    return Setup(v, ter, ter0, sim, ctrl, x0, maneuvers, ["LL", "TL", "TLs", "FF"], failed)
