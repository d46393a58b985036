"""The compiled laws against the implementations they replaced, on random states.

Chapters 3 and 4 (the compiled laws against the dual-number laws they replaced):

For each of the four controllers (Chapter 3 rate / torque tracker, Chapter 4 rate / torque path
follower) this draws N random situations -- a mocap sample near and far from the reference, a
random attitude and body rate, random controller states (thrust and its rate, disturbance
estimates inside the ball and in the projection's boundary layer, z0, gamma, gamma') -- sets the
controller's state, calls ``update`` once and records the command, the controller state after the
update and every logged signal. It does so twice: with the current tree, and with the tree of a
git revision whose laws still use ``vision_hover/control/tracking_autodiff.py`` (by default the last
one; ``git archive`` into a temporary folder, run in a subprocess with that folder first on the path).
It prints, per controller, the largest difference relative to each output's range over the N
situations (and the stricter difference relative to the value itself), and exits 1 when the first
exceeds ``--tol``.

Chapter 2 and Appendix A (``se3-landmark``, ``double-integrator-prop13``, ``double-integrator-appendix-a``):
the compiled agents against the numpy agents of the last revision that has them
(:func:`numpy_agent_revision`), on N random mocap samples (near and far from the target, slow and fast;
the landmark agent with sigma = 0.3 m landmark noise and its guard, drawn from the same generator in both
trees), comparing the command and every logged signal the same way.

    .venv/bin/python -m benchmarks.check_law_equality            # N = 10000 (minutes: the old laws are slow)
    .venv/bin/python -m benchmarks.check_law_equality -n 500 --rev <commit>
    .venv/bin/python -m benchmarks.check_law_equality --controllers se3-landmark double-integrator-prop13
"""

from __future__ import annotations

import argparse
import os
import pickle
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any, cast

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
DUAL_IMPORT = "tracking_autodiff"
CONTROLLERS = ("tracking-rate", "tracking-torque", "path-following-rate", "path-following-torque")
AGENTS = ("se3-landmark", "double-integrator-prop13", "double-integrator-appendix-a")
"""The Chapter 2 / Appendix A agents, compared with the numpy agents of :func:`numpy_agent_revision`."""
COMPILED_AGENT = "build_agent_law"


def _git(*args: str) -> str:
    return subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True, check=True).stdout


def dual_revision() -> str:
    """The newest revision whose Chapter 4 law still imports the dual-number module: the parent of the
    newest commit that changed that import."""
    law = "vision_hover/control/path_following.py"
    if DUAL_IMPORT in _git("show", f"HEAD:{law}"):
        return "HEAD"
    changed = _git("log", "--format=%H", "-G", DUAL_IMPORT, "--", law).split()
    if not changed:
        raise SystemExit(f"no revision of this repository has a {law} importing the dual-number module")
    return f"{changed[0]}^"


def numpy_agent_revision() -> str:
    """The newest revision whose Chapter 2 agent is still numpy: the parent of the oldest commit that
    brought the compiled agent (``build_agent_law``) into it."""
    agent = "vision_hover/control/se3_landmark.py"
    if COMPILED_AGENT not in _git("show", f"HEAD:{agent}"):
        return "HEAD"
    changed = _git("log", "--format=%H", "-G", COMPILED_AGENT, "--", agent).split()
    return f"{changed[-1]}^"


def export_tree(rev: str, dest: Path) -> None:
    """``git archive`` of the package at ``rev`` into ``dest``."""
    archive = subprocess.run(["git", "archive", rev, "vision_hover"], cwd=ROOT, capture_output=True, check=True)
    subprocess.run(["tar", "-x", "-C", str(dest)], input=archive.stdout, check=True)


def _controllers() -> dict[str, Any]:
    """Factories of the four controllers with the scenarios' parameters (imported from the tree on the path)."""
    from vision_hover.control.path_following import PathGains, RatePathFollower, TorquePathFollower
    from vision_hover.control.path_following_timing import TimingLaw
    from vision_hover.control.projection import SmoothProjection
    from vision_hover.control.references import horizontal_lemniscate, inclined_lemniscate
    try:
        from vision_hover.control.sigmoid import AlgebraicSigmoid
    except ImportError:  # the dual-number tree has it in tracking_sigmoid.py
        from vision_hover.control.tracking_sigmoid import AlgebraicSigmoid  # type: ignore[import-untyped,no-redef]
    from vision_hover.control.tracking import RateTracker, TorqueTracker, TrackingGains, TrackingModel

    proj = SmoothProjection(1.0, 0.2, 0.1, 2)
    model = TrackingModel(0.08, 9.81, np.diag([4.5e-4, 4.5e-4, 9e-4]))
    rate_gains = TrackingGains(k3=4.0, kb1=1.0, sigma=AlgebraicSigmoid(1.5, 3.0), rho=AlgebraicSigmoid(1.0, 2.0))
    J4 = np.eye(3) / 100
    return {
        "tracking-rate": lambda T0: RateTracker(inclined_lemniscate(1.0), rate_gains, model, proj, 200.0, 0.08, T0),
        "tracking-torque": lambda T0: TorqueTracker(inclined_lemniscate(1.0), TrackingGains(), model, proj, 200.0,
                                                    0.08, T0),
        "path-following-rate": lambda _: RatePathFollower(horizontal_lemniscate(1.0), PathGains(), TimingLaw(), 0.08,
                                                          J4, 250.0),
        "path-following-torque": lambda _: TorquePathFollower(horizontal_lemniscate(1.0), PathGains(), TimingLaw(),
                                                              0.08, J4, 250.0),
    }


def situations(n: int, seed: int) -> list[dict[str, Any]]:
    """N random situations (simulator-frame sample and controller states), the same in both trees."""
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(seed)
    F = np.diag([1.0, -1.0, -1.0])
    out = []
    for i in range(n):
        scale = (0.02, 0.3, 0.8, 3.0)[i % 4]  # near the reference, in the bumps' middle ranges, far
        b = rng.normal(size=(2, 3))  # near the reference some in the projection's layer B < |b| < B + eps
        b *= rng.uniform(0.0, 1.2 if scale < 0.5 else 0.9, size=(2, 1)) / np.linalg.norm(b, axis=1, keepdims=True)
        out.append({
            "t": rng.uniform(0.0, 20.0), "gamma": rng.uniform(0.0, 8.0), "gdot": rng.uniform(-0.5, 2.0),
            "dp": rng.normal(size=3) * scale, "dv": rng.normal(size=3) * scale,
            "R": Rotation.from_rotvec(rng.normal(size=3) * (0.4 if i % 5 else 2.5)).as_matrix(), "scale": scale,
            "R_small": Rotation.from_rotvec(rng.normal(size=3) * 0.15).as_matrix(),
            "w": rng.normal(size=3), "w_small": 0.05 * rng.normal(size=3), "Tdot": rng.normal(),
            "T0": None if i % 7 == 0 else rng.uniform(0.02, 1.5),
            "b1": b[0], "b2": b[1], "z0": rng.normal(size=3) * 0.5, "F": F,
        })
    return out


def _agents() -> dict[str, Any]:
    """Factories of the three Chapter 2 / Appendix A agents with their built-in scenarios' parameters."""
    from vision_hover.control.double_integrator import DoubleIntegratorAgent
    from vision_hover.control.se3_landmark import SE3LandmarkAgent
    from vision_hover.episode import double_integrator as di
    from vision_hover.episode import se3_landmark as se3
    from vision_hover.runner import prepare_scenario

    def landmark() -> Any:
        config = cast(se3.Config, prepare_scenario("se3-landmark-noisy").config)
        law, X_T = se3.build_law(config)
        return SE3LandmarkAgent(law, X_T, 240.0, 0.3, np.random.default_rng(0))

    def double_integrator(law: str) -> Any:
        c = cast(di.Config, prepare_scenario("double-integrator", [f"controller.law={law}"]).config)
        vehicle = c.vehicle
        return DoubleIntegratorAgent(di.build_law(c.controller), c.controller, vehicle.mass_kg, vehicle.gravity_m_s2)

    return {"se3-landmark": landmark, "double-integrator-prop13": lambda: double_integrator("prop13"),
            "double-integrator-appendix-a": lambda: double_integrator("appendix-a")}


def evaluate_agents(n: int, seed: int, names: list[str]) -> dict[str, list[dict[str, Any]]]:
    """The Chapter 2 / Appendix A agents' commands and signals on N random samples, one agent per name
    updated in sequence (the landmark noise drawn from its generator as the run would)."""
    from scipy.spatial.transform import Rotation

    from vision_hover.messages import MocapSample

    rng = np.random.default_rng(seed)
    cases = []
    for i in range(n):
        scale = (1e-6, 0.05, 1.0, 5.0, 50.0)[i % 5]
        R = Rotation.from_rotvec(rng.normal(size=3) * (0.2 if i % 3 else 2.5)).as_matrix()
        cases.append((rng.normal(size=3) * scale, R, rng.normal(size=3) * scale, rng.normal(size=3) * min(scale, 5.0)))
    results: dict[str, list[dict[str, Any]]] = {}
    for name, make in _agents().items():
        if name not in names:
            continue
        agent, rows = make(), []
        target = np.array([0.0, 0.0, 1.0]) if name.startswith("double") else np.array([0.5, -0.5, 1.0])
        t0 = time.perf_counter()
        for k, (dp, R, v, w) in enumerate(cases):
            cmd = agent.update(MocapSample(0.01 * k, target + dp, R, v, w))
            row = {"f_B": cmd.f_B, "n_B": cmd.n_B, "omega_cmd_B": cmd.omega_cmd_B}
            row.update({f"signal.{key}": np.asarray(val, dtype=float) for key, val in agent.log_signals().items()})
            rows.append(row)
        print(f"  {name}: {1e6 * (time.perf_counter() - t0) / n:.1f} us per update", file=sys.stderr, flush=True)
        results[name] = rows
    return results


def evaluate(n: int, seed: int, names: list[str] | None = None) -> dict[str, list[dict[str, Any]]]:
    """The controllers' outputs on the situations (run in the tree on the path: the old tree has
    the mocap sample in world/mocap_types.py, the new one in messages.py)."""
    try:
        from vision_hover.messages import MocapSample
    except ImportError:  # a tree from before the messages floor
        from vision_hover.world.mocap_types import MocapSample  # type: ignore[import-untyped,no-redef]

    agents = [a for a in AGENTS if names and a in names]
    results: dict[str, list[dict[str, Any]]] = evaluate_agents(n, seed, agents) if agents else {}
    if names and not set(names) - set(AGENTS):
        return results
    cases = situations(n, seed)
    for name, make in _controllers().items():
        if names and name not in names:
            continue
        rows = []
        t0 = time.perf_counter()
        for c in cases:
            ctl = make(c["T0"])
            F = c["F"]
            if name.startswith("tracking"):  # small errors (T > 0 near the reference), whose estimator drives
                # xi keep the old projection's Euler sub-steps (up to 10^4 per update far away) affordable
                jet = ctl.reference.derivatives(c["t"], 1)
                t, v_ref = c["t"], F @ jet[1]
                ctl.Tdot = 0.1 * c["Tdot"]
                c = {**c, "dp": c["dp"] / c["scale"] * min(c["scale"], 0.15),
                     "dv": c["dv"] / c["scale"] * min(c["scale"], 0.15), "R": c["R_small"], "w": c["w_small"]}
            else:
                jet = ctl.path.derivatives(c["gamma"], 1)
                t, v_ref = 0.0, F @ (c["gdot"] * jet[1])
                ctl.gamma, ctl.gdot, ctl.z0 = c["gamma"], c["gdot"], c["z0"]
            ctl.b1, ctl.b2 = c["b1"], c["b2"]
            sample = MocapSample(t, F @ jet[0] + c["dp"], c["R"], v_ref + c["dv"], c["w"])
            cmd = ctl.update(sample)
            row = {"f_B": cmd.f_B, "n_B": cmd.n_B, "omega_cmd_B": cmd.omega_cmd_B, "b1": ctl.b1, "b2": ctl.b2}
            if name.startswith("tracking"):
                row.update(T=ctl.T, Tdot=ctl.Tdot, floor_hits=ctl.status.thrust_floor_hits)
            else:
                row.update(gamma=ctl.gamma, gdot=ctl.gdot, z0=ctl.z0, yaw_fallback=ctl.status.yaw_fallback_steps)
            row.update({f"signal.{k}": np.asarray(v, dtype=float) for k, v in ctl.log_signals().items()})
            rows.append(row)
        print(f"  {name}: {1e3 * (time.perf_counter() - t0) / n:.3f} ms per update (incl. construction)",
              file=sys.stderr, flush=True)
        results[name] = rows
    return results


def compare(old: dict[str, list[dict[str, Any]]],
            new: dict[str, list[dict[str, Any]]]) -> dict[str, dict[str, tuple[float, float]]]:
    """Per controller and output, two relative differences: max over situations of max|new - old| divided
    by the output's largest magnitude over all situations (relative to its range), and divided by its
    magnitude in that situation (the stricter one, large where the value itself is nearly zero: the
    bumps' tails 1 + tanh(.) -> 0 cancel in both implementations). inf where NaN appears in only one."""
    table: dict[str, dict[str, tuple[float, float]]] = {}
    for name, rows_old in old.items():
        diff: dict[str, list[float]] = {}
        scale: dict[str, float] = {}
        local: dict[str, float] = {}
        for a, b in zip(rows_old, new[name], strict=True):
            if set(a) != set(b):
                raise SystemExit(f"{name}: outputs differ: {sorted(set(a) ^ set(b))}")
            for key, x in a.items():
                y = b[key]
                if x is None or y is None:
                    diff.setdefault(key, []).append(0.0 if x is None and y is None else np.inf)
                    continue
                x, y = np.atleast_1d(np.asarray(x, dtype=float)), np.atleast_1d(np.asarray(y, dtype=float))
                if np.any(np.isnan(x) != np.isnan(y)):
                    diff.setdefault(key, []).append(np.inf)
                    continue
                keep = ~np.isnan(x)
                x, y = x[keep], y[keep]
                d = float(np.max(np.abs(x - y))) if x.size else 0.0
                m = float(np.max(np.abs(x))) if x.size else 0.0
                diff.setdefault(key, []).append(d)
                scale[key] = max(scale.get(key, 0.0), m)
                local[key] = max(local.get(key, 0.0), d / m if m > 0 else d)
        table[name] = {k: (max(v) / scale[k] if scale.get(k, 0.0) > 0 else max(v), local.get(k, max(v)))
                       for k, v in diff.items()}
    return table


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("-n", type=int, default=10_000, help="random situations per controller")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--rev", default=None, help="revision with the old laws (default: the last one with the "
                        "dual-number laws for Chapters 3-4, with the numpy agents for Chapter 2 / App. A)")
    parser.add_argument("--tol", type=float, default=1e-9, help="largest relative difference allowed")
    parser.add_argument("--controllers", nargs="+", default=None, choices=[*CONTROLLERS, *AGENTS],
                        help="only these (default: all seven)")
    parser.add_argument("--dump", type=Path, default=None, help=argparse.SUPPRESS)  # the subprocess's output
    args = parser.parse_args(argv)
    if args.dump is not None:
        args.dump.write_bytes(pickle.dumps(evaluate(args.n, args.seed, args.controllers)))
        return 0
    chosen = args.controllers or [*CONTROLLERS, *AGENTS]
    families = (([c for c in chosen if c in CONTROLLERS], dual_revision),
                ([c for c in chosen if c in AGENTS], numpy_agent_revision))
    groups = [(names, args.rev or find()) for names, find in families if names]
    old: dict[str, list[dict[str, Any]]] = {}
    for names, rev in groups:
        with tempfile.TemporaryDirectory() as tmp:
            export_tree(rev, Path(tmp))
            dump = Path(tmp) / "old.pkl"
            print(f"old laws at {rev[:12]} ({args.n} situations): {', '.join(names)}", file=sys.stderr)
            # run this file by path from the old tree's folder: its vision_hover comes first on the path
            subprocess.run([sys.executable, str(Path(__file__).resolve()), "-n", str(args.n), "--seed", str(args.seed),
                            "--dump", str(dump), "--controllers", *names], cwd=tmp,
                           env={**os.environ, "PYTHONPATH": tmp}, check=True)
            old.update(pickle.loads(dump.read_bytes()))
    print("compiled laws (this tree):", file=sys.stderr)
    new = evaluate(args.n, args.seed, chosen)
    table = compare(old, new)
    ok = True
    for name, worst in table.items():
        top = max(v[0] for v in worst.values())
        ok = ok and top <= args.tol
        key = max(worst, key=lambda k: worst[k][0])
        key_local = max(worst, key=lambda k: worst[k][1])
        print(f"{name:24s} {len(worst)} outputs: max difference relative to the output's range {top:9.2e} ({key}); "
              f"relative to the value itself {worst[key_local][1]:9.2e} ({key_local})")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
