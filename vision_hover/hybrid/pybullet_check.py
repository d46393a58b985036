"""Cross-check in PyBullet: the same supervisor flies a rigid body on a sloped plane.

PyBullet world: x right, z up; the planar angle theta is the pitch about +y (the
thrust direction of a body pitched by theta is (sin theta, 0, cos theta), as in
(5.2)). The vehicle is one rigid body with mass m, inertia J about y, and two small
contact spheres at gears A (l_g, 0, -h) and B (-l_g, 0, -h); the motor forces are
applied in the world frame at (-r, 0, 0) (motor 1) and (r, 0, 0) (motor 2) along the
body z axis. The ground is a thin box pitched by -beta. Friction: Bullet multiplies
the two bodies' coefficients; the ground carries mu and the gears 1. The body is kept
in the x-z plane by projecting out y and roll/yaw after every physics step.

The mode is sensed as the thesis assumes: contact switches at A and B (PyBullet
contact points within 0.1 mm) and a slip flag (|tangential velocity of gear A| >
``v_slip``). Both runs are compared on the supervisor's tick grid, and a mode counts
only if it persists ``min_dwell`` ticks (contact points flicker in Bullet's solver;
the hybrid simulator's instantaneous chains such as LLs -> TLs -> FF are below it).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from vision_hover.hybrid.build import build
from vision_hover.hybrid.config import SlopeConfig
from vision_hover.hybrid.metrics import dwell_filtered
from vision_hover.hybrid.model import Mode, cm_from_contact
from vision_hover.hybrid.reference import Maneuver
from vision_hover.hybrid.simulator import Measurement, SimResult
from vision_hover.hybrid.states import native

Array = np.ndarray


class SlopeWorld:
    """PyBullet scene of Chapter 5 (DIRECT mode, no rendering)."""

    def __init__(self, cfg: SlopeConfig, physics_dt: float = 1.0 / 1000.0, gear_radius: float = 0.005):
        import pybullet as p

        self.p = p
        self.cfg = cfg
        c = cfg.vehicle
        self.h = c.l_g * np.tan(c.gamma)
        self.dt = physics_dt
        self.cid = p.connect(p.DIRECT)
        p.setGravity(0, 0, -9.81, physicsClientId=self.cid)
        p.setTimeStep(physics_dt, physicsClientId=self.cid)
        beta = cfg.terrain.beta
        ground_shape = p.createCollisionShape(p.GEOM_BOX, halfExtents=[20, 2, 0.5], physicsClientId=self.cid)
        # box top face through the origin, pitched so that it rises towards +x
        q_ground = p.getQuaternionFromEuler([0, -beta, 0])
        centre = np.array([0.5 * np.sin(beta), 0.0, -0.5 * np.cos(beta)])
        self.ground = p.createMultiBody(0, ground_shape, basePosition=centre.tolist(),
                                        baseOrientation=q_ground, physicsClientId=self.cid)
        r = gear_radius
        self.gear_r = r
        gears = [[c.l_g, 0, -self.h + r], [-c.l_g, 0, -self.h + r]]
        shape = p.createCollisionShapeArray([p.GEOM_SPHERE] * 2, radii=[r, r], collisionFramePositions=gears,
                                            physicsClientId=self.cid)
        self.body = p.createMultiBody(c.m, shape, physicsClientId=self.cid)
        p.changeDynamics(self.body, -1, localInertiaDiagonal=[c.J, c.J, c.J], lateralFriction=1.0,
                         restitution=0.0, linearDamping=0.0, angularDamping=0.0, physicsClientId=self.cid)
        p.changeDynamics(self.ground, -1, lateralFriction=cfg.terrain.mu, restitution=0.0,
                         physicsClientId=self.cid)

    def close(self) -> None:
        self.p.disconnect(self.cid)

    def set_state(self, q: Array) -> None:
        """Place the body at the planar state (x, z, theta, xdot, zdot, thetadot)."""
        p = self.p
        x, z, th, xd, zd, thd = q
        p.resetBasePositionAndOrientation(self.body, [x, 0, z], p.getQuaternionFromEuler([0, th, 0]),
                                          physicsClientId=self.cid)
        p.resetBaseVelocity(self.body, [xd, 0, zd], [0, thd, 0], physicsClientId=self.cid)

    def state(self) -> Array:
        p = self.p
        pos, orn = p.getBasePositionAndOrientation(self.body, physicsClientId=self.cid)
        lin, ang = p.getBaseVelocity(self.body, physicsClientId=self.cid)
        R = np.array(p.getMatrixFromQuaternion(orn)).reshape(3, 3)
        th = np.arctan2(R[0, 2], R[2, 2])  # body z = (sin th, 0, cos th)
        return np.array([pos[0], pos[2], th, lin[0], lin[2], ang[1]])

    def _project_to_plane(self) -> None:
        q = self.state()
        self.set_state(q)

    def contacts(self) -> tuple[bool, bool]:
        """(gear A touches, gear B touches), from PyBullet contact points."""
        pts = self.p.getContactPoints(self.body, self.ground, physicsClientId=self.cid)
        q = self.state()
        jB = np.array([np.cos(q[2]), -np.sin(q[2])])
        a = b = False
        for c in pts:
            pa = np.array([c[5][0], c[5][2]]) - q[:2]
            if c[8] > 1e-4:  # contact distance: touching within 0.1 mm
                continue
            if pa @ jB > 0:
                a = True
            else:
                b = True
        return a, b

    def step(self, F: Array) -> None:
        """One physics step with motor forces F = (F1, F2) along body z."""
        p = self.p
        q = self.state()
        kB = np.array([np.sin(q[2]), 0.0, np.cos(q[2])])
        jB = np.array([np.cos(q[2]), 0.0, -np.sin(q[2])])
        c = np.array([q[0], 0.0, q[1]])
        r = self.cfg.vehicle.r
        for Fi, arm in ((F[0], -r), (F[1], r)):
            p.applyExternalForce(self.body, -1, (Fi * kB).tolist(), (c + arm * jB).tolist(), p.WORLD_FRAME,
                                 physicsClientId=self.cid)
        p.stepSimulation(physicsClientId=self.cid)
        self._project_to_plane()


def sense_mode(world: SlopeWorld, q: Array, v_slip: float) -> tuple[Mode, float]:
    """Mode from contact switches and the slip of gear A along the slope."""
    a, b = world.contacts()
    if not (a or b):
        return Mode.FF, 0.0
    beta = world.cfg.terrain.beta
    c = world.cfg.vehicle
    ell = np.hypot(c.l_g, world.h)
    gam = c.gamma
    # tangential velocity of gear A (or B when only B touches) in the slope frame
    xLd = q[3] * np.cos(beta) + q[4] * np.sin(beta)
    phi = q[2] + gam + beta
    slip = xLd - ell * np.sin(phi) * q[5]
    s = float(np.sign(slip)) if abs(slip) > v_slip else 0.0
    if b:  # both gears, or B alone (a pivot on B is not a mode of the automaton)
        return (Mode.LLs if s else Mode.LL), s
    return (Mode.TLs if s else Mode.TL), s


def cross_check(cfg: SlopeConfig, maneuvers: dict[Mode, Maneuver], hybrid: SimResult | None = None,
                v_slip: float = 0.005, min_dwell: int = 2) -> dict[str, Any]:
    """Fly ``cfg`` in PyBullet with a fresh supervisor; compare the mode sequence."""
    setup = build(cfg, maneuvers)
    v, ter = setup.vehicle, setup.terrain
    rng = np.random.default_rng(np.random.SeedSequence(cfg.seed).spawn(1)[0])
    world = SlopeWorld(cfg)
    if setup.x0.mode is Mode.FF:
        q = setup.x0.y[:6].copy()
    else:
        x, z, _, _ = cm_from_contact(v, ter, 0.0, -ter.beta, 0.0, 0.0)
        q = np.array([x, z + 1e-4, -ter.beta, 0, 0, 0])
    world.set_state(q)
    for _ in range(50):  # settle onto the gears
        world.step(np.zeros(2) if setup.x0.mode.contact else setup.x0.y[6:8])
    if setup.x0.mode.contact:
        world.set_state(np.concatenate([world.state()[:3], np.zeros(3)]))
    F = setup.x0.y[6:8].copy()
    n_sub = max(1, round(cfg.dt / world.dt))
    sensed: list[tuple[float, Mode]] = []
    min_clear, collided = np.inf, False
    t0 = time.perf_counter()
    n_ticks = int(np.ceil(cfg.duration / cfg.dt - 1e-9))
    noise = setup.simulator.noise
    sig = np.array([noise.position, noise.position, noise.angle, noise.velocity, noise.velocity, noise.rate])
    for k in range(n_ticks):
        t = k * cfg.dt
        q = world.state()
        mode, s = sense_mode(world, q, v_slip)
        sensed.append((t, mode))
        y = native(v, ter, mode, q, F)
        w = rng.standard_normal(6) * sig
        if mode.contact:
            w[[1, 4]] = 0.0
        y_meas = y.copy()
        y_meas[:6] += w
        q_meas = q + w
        cmd = setup.controller(Measurement(t, mode, s, y_meas, q_meas))
        if cmd.rate and mode.landed:
            F = np.clip(F + np.asarray(cmd.value) * cfg.dt, v.F_min, v.F_max)
        elif not cmd.rate:
            F = np.clip(np.asarray(cmd.value, float), v.F_min, v.F_max)
        for _ in range(n_sub):
            world.step(F)
        if setup.simulator.obstacle is not None:
            min_clear = min(min_clear, setup.simulator._clearance(world.state()))
            if min_clear <= 0:
                collided = True
                break
    wall = time.perf_counter() - t0
    world.close()
    transitions = _debounced(sensed, min_dwell)
    modes, times, _ = dwell_filtered(transitions, sensed[0][1])
    out: dict[str, Any] = {
        "mode_sequence": modes, "transition_times_s": times, "collided": collided,
        "min_clearance_m": None if not np.isfinite(min_clear) else float(min_clear),
        "physics_dt_s": world.dt, "slip_threshold_m_s": v_slip, "min_dwell_ticks": min_dwell,
        "wall_s": wall,
    }
    if hybrid is not None:
        h_sensed = tick_modes(hybrid, cfg.dt, [t for t, _ in sensed])
        h_modes, h_times, _ = dwell_filtered(_debounced(h_sensed, min_dwell), h_sensed[0][1])
        out["hybrid_mode_sequence"] = h_modes
        out["hybrid_transition_times_s"] = h_times
        out["matches"] = modes == h_modes
        out["matches_up_to_hybrid_final_mode"] = modes[: len(h_modes)] == h_modes
        if len(times) == len(h_times):
            out["transition_time_differences_s"] = [a - b for a, b in zip(times, h_times, strict=True)]
    return out


def tick_modes(res: SimResult, dt: float, ticks: list[float]) -> list[tuple[float, Mode]]:
    """The hybrid run's mode at each supervisor tick (last sample at or before it)."""
    t = np.asarray(res.t)
    idx = np.searchsorted(t, np.asarray(ticks) + 1e-12, side="right") - 1
    return [(tk, res.mode[max(i, 0)]) for tk, i in zip(ticks, idx, strict=True)]


def _debounced(sensed: list[tuple[float, Mode]], min_dwell: int) -> list[tuple[float, Mode, Mode]]:
    """Transitions of the tick-sampled mode that persist at least ``min_dwell`` ticks."""
    out: list[tuple[float, Mode, Mode]] = []
    current = sensed[0][1]
    k = 1
    while k < len(sensed):
        t, m = sensed[k]
        if m is not current:
            run = 1
            while k + run < len(sensed) and sensed[k + run][1] is m:
                run += 1
            if run >= min_dwell or k + run == len(sensed):
                out.append((t, current, m))
                current = m
            k += run
            continue
        k += 1
    return out
