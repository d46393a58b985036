"""Chapter 3 tracker vs a geometric SE(3) tracking controller on the same trajectory.

Baseline: Lee, Leok & McClamroch, "Geometric tracking control of a quadrotor UAV on SE(3)",
CDC 2010 -- implemented here from the paper's equations (rotorpy ships a variant but pulls in
gymnasium, pandas and cvxopt, so it is not a dependency). Lee et al. write the vehicle in the same
z-down convention as the thesis (m v' = m g e3 - f R e3), so both controllers share the boundary
:mod:`vision_hover.control.thesis_frames`:

    e_x = p - p_d, e_v = v - v_d,  A = -k_x e_x - k_v e_v - m g e3 + m p_d'',
    f = -A . R e3,  b3d = -A / |A|,  b2d = b3d x b1d / |.|,  R_d = [b2d x b3d, b2d, b3d],
    e_R = vee(R_d^T R - R^T R_d) / 2,  e_W = W - R^T R_d W_d,
    M = -k_R e_R - k_W e_W + W x J W - J (S(W) R^T R_d W_d - R^T R_d W_d').

W_d = vee(R_d^T R_d') and W_d' are exact (CasADi derivatives along the model, as the Chapter 3 law's),
not finite differences. Gains: the paper's k_x = 16 m, k_v = 5.6 m; k_R, k_W scaled from the paper's
(8.81, 2.54 for J_xx = 0.082 kg m^2) by J_xx to keep the same attitude bandwidth. No
integral action: under the constant disturbance b its position error is biased (m b / k_x).

Run: ``.venv/bin/python benchmarks/bench_tracking.py [--duration 30] [--engine numpy|pybullet]``.
Prints a table: steady-state RMS / max position error and wall time, for ideal motors and for the
1.5 Hz thrust lag of Section 3.6.1, with and without the disturbance b = (0.3, 0.2, 0.1).
"""

from __future__ import annotations

import argparse
import time
from typing import cast

import casadi as ca
import numpy as np

from vision_hover.control import compiled
from vision_hover.control import symbolic as sym
from vision_hover.control.contract import TruthFedController
from vision_hover.control.references import Curve, inclined_lemniscate
from vision_hover.control.thesis_frames import to_simulator, to_thesis
from vision_hover.episode import truth_fed_metrics as tm
from vision_hover.episode.tracking import build_controller, with_thesis_disturbance
from vision_hover.episode.truth_fed import run_truth_fed
from vision_hover.geometry.rotations import skew, vee
from vision_hover.messages import Actuation, MocapSample
from vision_hover.runner import prepare_scenario
from vision_hover.scenarios.tracking import Config as TrackingConfig

E3 = np.array([0.0, 0.0, 1.0])


class LeeGeometricTracker:
    """Lee et al. (2010) geometric tracking controller, torque actuated, thesis frame inside."""

    def __init__(self, reference: Curve, mass: float, J: np.ndarray, rate_hz: float, gravity: float = 9.81) -> None:
        self.ref, self.m, self.J = reference, mass, np.asarray(J)
        self.rate_hz = rate_hz
        self.kx, self.kv = 16.0 * mass, 5.6 * mass
        scale = self.J[0, 0] / 0.082
        self.kR, self.kW = 8.81 * scale, 2.54 * scale
        key = ("lee2010", float(mass), float(gravity), self.kx, self.kv)
        self._call = compiled.FlatCall(compiled.cached(key, lambda: _desired_attitude(mass, gravity, self.kx, self.kv)))
        self._signals: dict[str, np.ndarray] = {}

    def update(self, sample: MocapSample) -> Actuation:
        s = to_thesis(sample)
        jet = self.ref.derivatives(s.t, 4)
        ex, ev, R, W = s.p - jet[0], s.pdot - jet[1], s.R, s.omega
        self._call.x[:] = np.concatenate([ex, ev, jet[2], jet[3], jet[4], R.ravel(), W])
        y = self._call()
        f, Rd, Rd_dot, Rd_ddot = y[0], y[1:10].reshape(3, 3), y[10:19].reshape(3, 3), y[19:28].reshape(3, 3)
        Wd = vee(Rd.T @ Rd_dot)
        Wd_dot = vee(Rd.T @ Rd_ddot - skew(Wd) @ skew(Wd))
        eR = 0.5 * vee(Rd.T @ R - R.T @ Rd)
        eW = W - R.T @ Rd @ Wd
        M = (-self.kR * eR - self.kW * eW + np.cross(W, self.J @ W)
             - self.J @ (skew(W) @ R.T @ Rd @ Wd - R.T @ Rd @ Wd_dot))
        self._signals = {"z1": ex, "thrust": np.array(f), "p_d": jet[0]}
        return to_simulator(f, n_T=M)

    def log_signals(self) -> dict[str, np.ndarray]:
        return self._signals


def _desired_attitude(m: float, g: float, kx: float, kv: float) -> ca.Function:
    """(e_x, e_v, and the reference's 2nd, 3rd, 4th derivatives, R row-major, W) -> (f, R_d, R_d', R_d''),
    matrices row-major: R_d and its first two derivatives along the closed loop (R' = R S(W)), exact."""
    x = ca.SX.sym("x", 27)
    ex, ev, a_d, j_d, s_d = (x[3 * k : 3 * k + 3] for k in range(5))
    R, W = ca.reshape(x[15:24], 3, 3).T, x[24:27]
    b1d = ca.DM([1.0, 0.0, 0.0])

    def desired(ex_: ca.SX, ev_: ca.SX, ad_: ca.SX) -> tuple[ca.SX, ca.SX]:
        A = -kx * ex_ - kv * ev_ - m * g * E3 + m * ad_
        b3 = -A / sym.norm(A)
        b2 = sym.cross(b3, b1d)
        b2 = b2 / sym.norm(b2)
        return ca.horzcat(sym.cross(b2, b3), b2, b3), A

    Rd, A = desired(ex, ev, a_d)
    f = -sym.dot(A, R[:, 2])
    flow = [ev, g * E3 - (f / m) * R[:, 2] - a_d, j_d]  # (e_x, e_v, p_d'')' along the model
    Rd_dot = sym.jvp(ca.vec(Rd.T), [ex, ev, a_d], flow)
    Rd_ddot = sym.jvp(Rd_dot, [ex, ev, a_d, j_d, R], [*flow, s_d, R @ sym.skew(W)])
    return ca.Function("lee2010_desired", [x], [ca.vertcat(f, ca.vec(Rd.T), Rd_dot, Rd_ddot)], {"cse": True})


def run_one(name: str, controller: str, lag: bool, disturbed: bool, duration: float, engine: str) -> dict:
    overrides = [f"duration={duration}", f"plant.engine={engine}"]
    if not lag:
        overrides.append("actuators.lag_pole_hz=null")
    else:  # the table's "1.5 Hz thrust" rows: the lag on the thrust only (docs/chapter3.md, D7)
        overrides.append("actuators.channels=force")
    if not disturbed:
        overrides.append("thesis_disturbance.b=[0,0,0]")
    cfg = cast(TrackingConfig, prepare_scenario(name, overrides).config)
    ctl: TruthFedController
    if controller == "chapter3":
        ctl = build_controller(cfg)
    else:
        J_T = np.diag(cfg.vehicle.inertia_diag_kg_m2)
        ctl = LeeGeometricTracker(inclined_lemniscate(cfg.reference.speed_m_s), cfg.vehicle.mass_kg, J_T,
                                  cfg.controller.rate_hz, cfg.vehicle.gravity_m_s2)
    loop_cfg = with_thesis_disturbance(cfg, cfg.thesis_disturbance)
    t0 = time.perf_counter()
    res = run_truth_fed(loop_cfg, ctl)
    wall = time.perf_counter() - t0
    t, z1 = res.log.get("ctrl.z1")
    window = (cfg.metrics.steady_state_start_s, duration)
    return {
        "rms": tm.position_error_rms_m(t, z1, window),
        "max": tm.position_error_max_m(t, z1, window),
        "wall": wall,
        "per_update_ms": 1e3 * wall / max(1, res.n_controller_updates),
        "rtf": res.real_time_factor,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=30.0)
    ap.add_argument("--engine", choices=["numpy", "pybullet"], default="numpy")
    args = ap.parse_args()
    print(f"tracking-torque trajectory, {args.engine} plant, {args.duration:.0f} s, steady state from 10 s")
    print(f"{'controller':<12} {'motors':<14} {'b':<6} {'RMS [cm]':>9} {'max [cm]':>9} {'wall [s]':>9} {'RTF':>6}")
    for lag in (False, True):
        for disturbed in (False, True):
            for controller in ("chapter3", "lee2010"):
                r = run_one("tracking-torque", controller, lag, disturbed, args.duration, args.engine)
                motors = "1.5 Hz thrust" if lag else "ideal"
                print(f"{controller:<12} {motors:<14} {('on' if disturbed else 'off'):<6} {100 * r['rms']:9.2f} "
                      f"{100 * r['max']:9.2f} {r['wall']:9.2f} {r['rtf']:6.2f}")
    print("thesis, Section 3.6.1 (chapter3, 1.5 Hz motors, b on): RMS 3.4 cm, max 7.0 cm")


if __name__ == "__main__":
    main()
