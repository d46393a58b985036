"""Robustness sweep of Chapter 5: true friction mu and slope beta vs the designed transitions.

For each slope the take-off maneuvers are planned once (beta known, mu in [mu_L, mu_U]
assumed, nominal mu0); the true mu is then swept inside and beyond that interval, each cell
over several seeds. The heuristic take-off and the landing family are swept the same way.
Prints markdown tables (the ones in docs/chapter5.md) and writes JSON.

    .venv/bin/python benchmarks/bench_hybrid_sweep.py [--solver ipopt|slsqp] [--seeds 3] [--quick]
    .venv/bin/python benchmarks/bench_hybrid_sweep.py --plans-only --out plans_haswell.json   # both solvers
    .venv/bin/python benchmarks/bench_hybrid_sweep.py --compare plans_haswell.json plans_prescott.json
    .venv/bin/python benchmarks/bench_hybrid_sweep.py --seed-table 10
    .venv/bin/python benchmarks/bench_hybrid_sweep.py --noise-figures

``--seed-table N`` runs the three scenarios as shipped over seeds 0..N-1 and prints the
ranges of docs/chapter5.md's results table.

``--plans-only`` plans a grid of slopes and friction intervals (no closed loop): success
rate and solve times of the collocation solver. ``--compare`` prints how far two such runs
(e.g. under OPENBLAS_CORETYPE=Haswell and Prescott) differ, maneuver by maneuver.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import cast

import numpy as np
from tqdm import tqdm

from vision_hover.hybrid.build import build, low_level
from vision_hover.hybrid.config import SlopeConfig
from vision_hover.hybrid.episode import maneuver_metrics
from vision_hover.hybrid.guards import friction_required
from vision_hover.hybrid.metrics import episode_metrics
from vision_hover.hybrid.model import Mode, gear_A, gear_B, normal_force
from vision_hover.hybrid.noise_margins import guard_noise
from vision_hover.hybrid.simulator import Noise
from vision_hover.runner import prepare_scenario

TAKEOFF_BETAS = [0.1, 0.2, 0.3]
TAKEOFF_MUS = [0.30, 0.40, 0.44, 0.45, 0.50, 0.56, 0.60, 0.80]
LANDING_BETAS_DEG = [15.0, 20.0, 25.0]
LANDING_MUS = [0.6, 0.8, 1.0, 1.2, 1.5]
PLAN_BETAS = [0.05, 0.1, 0.15, 0.2, 0.25, 0.3]
PLAN_MU0S = [0.4, 0.5, 0.6]  # mu interval mu0 -/+ 0.06


def run_one(name: str, overrides: list[str], maneuvers=None, seed: int = 0) -> tuple[dict, dict]:
    cfg = cast(SlopeConfig, prepare_scenario(name, [*overrides, "animation=false"], seed).config)
    t0 = time.perf_counter()
    setup = build(cfg, maneuvers)
    plan_s = time.perf_counter() - t0
    t1 = time.perf_counter()
    res = setup.simulator.run(setup.controller, setup.x0, cfg.duration, np.random.default_rng(cfg.seed))
    wall = time.perf_counter() - t1
    m = episode_metrics(setup.simulator, res, setup.vehicle, setup.terrain, cfg.tolerance, setup.expected,
                        wall, cfg.duration)
    m["planning_time_s"] = plan_s
    m.update(maneuver_metrics(setup))
    if cfg.maneuver == "takeoff" and m.get("flown", True):
        m["closed_loop_guards"] = closed_loop_guards(setup, res, cfg.terrain.mu_lo)
    return m, setup.maneuvers


def closed_loop_guards(setup, res, mu_lo: float) -> dict:
    """The planner's guard margins as flown: true state and applied forces at every tick.

    Input-dependent guards [N]: TL, largest down-slope slip value F_f - mu_L F_N (planned
    <= -margin_force); TLs before its last interval, smallest normal force (5.1) (planned
    >= margin_contact; the law keeps >= tls_contact_floor commanded). State guards, once
    the planner's margin ramp is complete: TL, smallest theta + beta [rad] (B touchdown at
    0; planned >= margin_angle); TLs, smallest slide speed [m/s] (halt at 0; planned >=
    margin_speed); FF, smallest gear height above the slope and airframe clearance [m]
    (planned >= margin_distance). Same sign conventions as noise_margins.py.
    """
    v, ter, mv = setup.vehicle, setup.terrain, setup.maneuvers
    out: dict[str, list] = {k: [] for k in ("TL_slip_max_N", "TLs_normal_min_N", "TL_tilt_min_rad",
                                            "TLs_speed_min_mps", "FF_gear_height_min_m", "FF_clearance_min_m")}
    for mode, y, q, info in zip(res.mode, res.y, res.q, res.info, strict=True):
        F1, F2, tau = y[6], y[7], info.get("tau", 0.0)
        if mode is not info.get("ref_mode"):
            continue
        if mode is Mode.TL:
            out["TL_slip_max_N"].append(friction_required(v, ter, y[2], y[5], F1, F2)
                                        - mu_lo * normal_force(v, ter, y[2], F1 + F2))
            if tau >= 0.5:
                out["TL_tilt_min_rad"].append(y[2] + ter.beta)
        elif mode is Mode.TLs:
            if tau < mv[Mode.TLs].t[-2]:
                out["TLs_normal_min_N"].append(normal_force(v, ter, y[2], F1 + F2))
            if tau >= 0.15:
                out["TLs_speed_min_mps"].append(y[3])
        elif mode is Mode.FF:
            if tau >= 0.5:
                out["FF_gear_height_min_m"].append(min(gear_A(v, ter, *q[:3])[1], gear_B(v, ter, *q[:3])[1]))
            if setup.simulator.obstacle is not None:
                out["FF_clearance_min_m"].append(setup.simulator._clearance(q))
    return {k: (max if k.endswith("max_N") else min)(vals, default=None) for k, vals in out.items()}


def plan_record(maneuvers) -> dict:
    """A plan's figures and nodes (for the spread between two runs)."""
    return {k.value: {"t_f_s": mv.t_f, "success": mv.success, "status": mv.status,
                      "solve_time_s": mv.solve_time_s, "x": mv.x.tolist(), "u": mv.u.tolist()}
            for k, mv in maneuvers.items()}


def landing_geometry(beta: float) -> list[str]:
    """Approach start and halt point so that gear A touches at ~8 s and halts 0.12 m
    further up, whatever the slope (the landing-slope scenario's timing)."""
    c = cast(SlopeConfig, prepare_scenario("landing-slope").config)
    h = c.vehicle.l_g * np.tan(c.vehicle.gamma)
    xA = (c.landing.z0 - h) / np.tan(beta)          # gear A on z = x tan(beta)
    x0 = xA - c.vehicle.l_g - 8.0 * c.landing.speed
    alpha_touch = xA * np.cos(beta) + (c.landing.z0 - h) * np.sin(beta)
    return [f"landing.x0={x0}", f"landing.alpha_stop={alpha_touch + 0.12}"]


def ok(m: dict) -> bool:
    return bool(m["sequence_as_designed"]) and not m["collided"] and m.get("flown", True)


def cell(ms: list[dict]) -> str:
    """'ok k/n', or the first failure's sequence and end reason; heuristic: collisions."""
    if ms[0].get("sequence_as_designed") is None:  # heuristic
        hits = sum(m["collided"] for m in ms)
        return f"collides {hits}/{len(ms)}"
    if not ms[0].get("flown", True):
        return "plan failed: not flown"
    good = sum(ok(m) for m in ms)
    mark = f"ok {good}/{len(ms)}"
    bad = next((m for m in ms if not ok(m)), None)
    if bad is not None:
        seq = bad["mode_sequence"]
        mark += "; " + ("-".join(seq) if len(seq) <= 6 else "-".join(seq[:4]) + f"...({len(seq)} modes)")
        if bad["end_reason"] != "duration":
            mark += f" [{bad['end_reason']}]"
    return mark


def sweep(args) -> dict:
    betas = [0.2] if args.quick else TAKEOFF_BETAS
    lbetas = [20.0] if args.quick else LANDING_BETAS_DEG
    seeds = range(args.seeds)
    solver = [f"takeoff.solver={args.solver}"]
    rows: dict[str, dict] = {"takeoff": {}, "heuristic": {}, "landing": {}, "plans": {}}
    jobs = (len(betas) * len(TAKEOFF_MUS) * 2 + len(lbetas) * len(LANDING_MUS)) * len(seeds)
    bar = tqdm(total=jobs, desc="sweep")
    for beta in betas:
        plan = None
        for mu in TAKEOFF_MUS:
            o = [f"terrain.beta={beta}", f"terrain.mu={mu}", *solver]
            rows["takeoff"][f"{beta},{mu}"], rows["heuristic"][f"{beta},{mu}"] = [], []
            for seed in seeds:
                m, plan = run_one("takeoff-slope", o, plan, seed)
                rows["takeoff"][f"{beta},{mu}"].append(m)
                if not args.takeoff_only:
                    rows["heuristic"][f"{beta},{mu}"].append(run_one("takeoff-heuristic", o, seed=seed)[0])
                bar.update(2)
        rows["plans"][str(beta)] = plan_record(plan)
    for bdeg in [] if args.takeoff_only else lbetas:
        for mu in LANDING_MUS:
            o = [f"terrain.beta={np.radians(bdeg)}", f"terrain.mu={mu}", *landing_geometry(np.radians(bdeg))]
            rows["landing"][f"{bdeg},{mu}"] = [run_one("landing-slope", o, seed=seed)[0] for seed in seeds]
            bar.update(len(seeds))
    bar.close()
    print(f"\nTake-off, {args.solver} (true mu across; planner assumes mu in [0.44, 0.56], mu0 = 0.5; "
          f"seeds 0-{args.seeds - 1})\n")
    print("| beta [rad] | " + " | ".join(f"mu={mu}" for mu in TAKEOFF_MUS) + " |")
    print("|---" * (len(TAKEOFF_MUS) + 1) + "|")
    for beta in betas:
        robust = [cell(rows["takeoff"][f"{beta},{mu}"]) for mu in TAKEOFF_MUS]
        print(f"| {beta} robust | " + " | ".join(robust) + " |")
        if not args.takeoff_only:
            heur = [cell(rows["heuristic"][f"{beta},{mu}"]) for mu in TAKEOFF_MUS]
            print(f"| {beta} heuristic | " + " | ".join(heur) + " |")
    print(f"\nLanding (true mu across; mu0 = 1; seeds 0-{args.seeds - 1})\n")
    print("| beta [deg] | " + " | ".join(f"mu={mu}" for mu in LANDING_MUS) + " |")
    print("|---" * (len(LANDING_MUS) + 1) + "|")
    for bdeg in lbetas:
        print(f"| {bdeg} | " + " | ".join(cell(rows["landing"][f"{bdeg},{mu}"]) for mu in LANDING_MUS) + " |")
    for beta in betas:
        p = rows["plans"][str(beta)]
        print(f"plan beta={beta}: " + ", ".join(f"{k} {v['t_f_s']:.3f} s {v['status']}" for k, v in p.items()))
    inside = [m for k, ms in rows["takeoff"].items() for m in ms
              if 0.44 <= float(k.split(",")[1]) <= 0.56 and m.get("flown", True)]
    if inside:
        tube = [m["max_tracking_error_over_eps"] for m in inside if m["max_tracking_error_over_eps"] is not None]
        print(f"take-off with mu in [mu_L, mu_U], plan flown: designed sequence {sum(ok(m) for m in inside)}"
              f"/{len(inside)}, tube/eps {min(tube):.2f}-{max(tube):.2f}")
    rtf = [m["real_time_factor"] for r in ("takeoff", "heuristic", "landing") for ms in rows[r].values() for m in ms]
    print(f"real-time factor median {np.median(rtf):.1f}")
    return rows


def _span(xs: list, fmt: str = "{:.2f}") -> str:
    xs = [x for x in xs if x is not None]
    if not xs:
        return "n/a"
    lo, hi = min(xs), max(xs)
    a, b = fmt.format(lo), fmt.format(hi)
    return a if a == b else f"{a} to {b}"


UNIT = {"x": "position", "z": "position", "alpha": "position", "theta": "angle", "xdot": "velocity",
        "zdot": "velocity", "alphadot": "velocity", "thetadot": "rate", "F1": "force", "F2": "force"}


def _error_span(ms: list[dict], mode: str, comp: str) -> str:
    """Range over runs of a component's largest tracking error, in its own unit (m, m/s, rad, rad/s, N)."""
    return _span([m["tracking_error_over_eps_by_component"][mode][comp] * m["tracking_eps"][UNIT[comp]]
                  for m in ms if mode in m["tracking_error_over_eps_by_component"]], "{:.3f}")


def seed_table(args) -> dict:
    """The scenarios as shipped over seeds 0..N-1: ranges for docs/chapter5.md."""
    rows: dict[str, list] = {}
    seeds = range(args.seed_table)
    for name in ("takeoff-slope", "takeoff-heuristic", "landing-slope"):
        plan = None
        rows[name] = []
        for seed in tqdm(seeds, desc=name):
            m, plan = run_one(name, args.set, plan, seed)
            rows[name].append(m)
        ms = rows[name]
        seqs = {" -> ".join(m["mode_sequence"]) for m in ms}
        n_t = max(len(m["transition_times_s"]) for m in ms)
        times = [_span([m["transition_times_s"][k] for m in ms if len(m["transition_times_s"]) > k])
                 for k in range(n_t)]
        print(f"\n{name}, seeds 0-{args.seed_table - 1}: sequences {sorted(seqs)}")
        print(f"  transition times [s]: {', '.join(times)}")
        print(f"  collided {sum(m['collided'] for m in ms)}/{len(ms)}, min clearance "
              f"{_span([m['min_clearance_m'] for m in ms], '{:.3f}')} m, force bound violations "
              f"{_span([m['force_bound_violations'] for m in ms], '{:d}')}")
        if ms[0]["expected_sequence"] is not None:
            print(f"  tube/eps {_span([m['max_tracking_error_over_eps'] for m in ms])}; by mode: "
                  + ", ".join(f"{k} {_span([m['tracking_error_over_eps_by_mode'].get(k) for m in ms])}"
                              for k in ms[0]['tracking_error_over_eps_by_mode'])
                  + f"; hover after {_span([m['hover_error_over_eps'] for m in ms])}")
            kinds = sorted({f"{e['modes']} {e['guard']}" for m in ms for e in m["zero_dwell_excursion_list"]})
            designed = sum(m["supervisor_mode_sequence"] == m["expected_sequence"] for m in ms)
            print(f"  supervisor as designed {designed}/{len(ms)}, zero-dwell crossings "
                  f"{_span([m['zero_dwell_excursions'] for m in ms], '{:d}')} {kinds}")
            comps = ms[0]["tracking_error_over_eps_by_component"]
            print("  largest error by component (physical units): "
                  + "; ".join(f"{mode} " + ", ".join(f"{c} {_error_span(ms, mode, c)}" for c in comps[mode])
                              for mode in comps))
        if "closed_loop_guards" in ms[0]:
            g = [m["closed_loop_guards"] for m in ms]
            print("  as flown: " + ", ".join(f"{k} {_span([x[k] for x in g], '{:+.3f}')}" for k in g[0]))
        if ms[0]["maneuvers"]:
            print("  maneuvers: " + ", ".join(f"{k} t_f {v['t_f_s']:.3f} s {v['status'] or '-'}"
                                              for k, v in ms[0]["maneuvers"].items()))
        print(f"  F applied {_span([m['F_applied_min_N'] for m in ms], '{:.3f}')} .. "
              f"{_span([m['F_applied_max_N'] for m in ms])} N")
    return rows


def noise_figures(args) -> dict:
    """The Sec. 5.4 noise through the laws at the shipped take-off plan's nodes (noise_margins)."""
    cfg = cast(SlopeConfig, prepare_scenario("takeoff-slope", args.set).config)
    setup = build(cfg)
    n, c = cfg.noise, cfg.takeoff
    figs = guard_noise(setup.vehicle, setup.terrain_nominal, cfg.terrain.mu_lo,
                       low_level(cfg, setup.vehicle, setup.terrain_nominal), setup.maneuvers,
                       Noise(n.position, n.velocity, n.angle, n.rate), c.margin_force, c.margin_contact,
                       c.margin_liftoff, draws=args.draws)
    print(f"\n| guard | margin [N] | std [N] | mean shift [N] | distance [std] | largest draw [N], {args.draws}/node |")
    print("|---|---|---|---|---|---|")
    for g in figs:
        print(f"| {g.guard} | {g.margin_N:.2f} | {g.std_N:.3f} | {g.mean_shift_N:+.3f} | {g.sigmas:.1f} "
              f"| {g.worst_N:+.3f} |")
    return {"noise_figures": [g.as_dict() for g in figs]}


def plans_only(args) -> dict:
    """Every grid point planned by each solver in turn (same process, same load)."""
    solvers = args.solvers.split(",")
    rows: dict[str, dict] = {f"plans_{sv}": {} for sv in solvers}
    grid = [(b, mu0) for b in ([0.1, 0.2] if args.quick else PLAN_BETAS) for mu0 in PLAN_MU0S]
    for beta, mu0 in tqdm(grid, desc="plans"):
        o = [f"terrain.beta={beta}", f"terrain.mu0={mu0}", f"terrain.mu_lo={mu0 - 0.06:.2f}",
             f"terrain.mu_hi={mu0 + 0.06:.2f}", f"terrain.mu={mu0}"]
        for sv in solvers:
            cfg = cast(SlopeConfig, prepare_scenario("takeoff-slope", [*o, f"takeoff.solver={sv}"]).config)
            rows[f"plans_{sv}"][f"{beta},{mu0}"] = plan_record(build(cfg).maneuvers)
    whole = {}
    for sv in solvers:
        plans = rows[f"plans_{sv}"].values()
        solve = [mv["solve_time_s"] for p in plans for mv in p.values()]
        whole[sv] = np.array([sum(mv["solve_time_s"] for mv in p.values()) for p in plans])
        n_ok = sum(all(mv["success"] for mv in p.values()) for p in plans)
        n_mv = sum(mv["success"] for p in plans for mv in p.values())
        print(f"\n{sv}: plans converged {n_ok}/{len(grid)} (maneuvers {n_mv}/{len(solve)}); "
              f"solve time per maneuver median {np.median(solve):.2f} s, max {max(solve):.2f} s; "
              f"per plan median {np.median(whole[sv]):.2f} s")
        for key, p in rows[f"plans_{sv}"].items():
            failed = {k: v["status"] for k, v in p.items() if not v["success"]}
            if failed:
                print(f"  beta,mu0 = {key}: {failed}")
    if len(solvers) == 2:
        a, b = solvers
        print(f"\nper-plan time ratio {b}/{a}: median {np.median(whole[b] / whole[a]):.1f}")
        rows["plans"] = rows[f"plans_{a}"]
    return rows


def compare(a_path: Path, b_path: Path) -> None:
    a_all, b_all = (json.loads(p.read_text(encoding="utf-8")) for p in (a_path, b_path))
    for key in sorted(k for k in a_all if k.startswith("plans_") and k in b_all):
        print(f"\n{key}:")
        _compare_plans(a_all[key], b_all[key], a_path.stem, b_path.stem)
    if "plans" in a_all and not any(k.startswith("plans_") for k in a_all):
        _compare_plans(a_all["plans"], b_all["plans"], a_path.stem, b_path.stem)


def _compare_plans(a: dict, b: dict, a_name: str, b_name: str) -> None:
    worst: dict[str, float] = {}
    differ, flips = set(), set()
    keys = [k for k in a if k in b]  # a --quick run holds part of the grid
    print(f"| plan | maneuver | t_f {a_name} | t_f {b_name} | max node diff | success |")
    print("|---|---|---|---|---|---|")
    for key in keys:
        for mode, ma in a[key].items():
            mb = b[key][mode]
            d = max(np.max(np.abs(np.subtract(ma["x"], mb["x"]))), np.max(np.abs(np.subtract(ma["u"], mb["u"]))))
            worst[mode] = max(worst.get(mode, 0.0), abs(ma["t_f_s"] - mb["t_f_s"]))
            if d > 1e-6:
                differ.add(key)
            if ma["success"] != mb["success"]:
                flips.add(key)
            print(f"| {key} | {mode} | {ma['t_f_s']:.6f} | {mb['t_f_s']:.6f} | {d:.1e} | "
                  f"{ma['success']}/{mb['success']} |")
    print("max |delta t_f| per maneuver: " + ", ".join(f"{k} {v:.1e} s" for k, v in worst.items()))
    print(f"plans whose nodes differ by > 1e-6: {len(differ)}/{len(keys)}; success differs: {len(flips)}/{len(keys)}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("bench_hybrid_sweep.json"))
    ap.add_argument("--quick", action="store_true", help="one slope per maneuver; --plans-only: slopes 0.1, 0.2")
    ap.add_argument("--solver", choices=["ipopt", "slsqp"], default="ipopt")
    ap.add_argument("--seeds", type=int, default=3, help="seeds 0..N-1 per cell")
    ap.add_argument("--plans-only", action="store_true", help="plan a grid of slopes / friction intervals")
    ap.add_argument("--solvers", default="ipopt,slsqp", help="--plans-only: solvers, comma-separated")
    ap.add_argument("--compare", nargs=2, type=Path, metavar=("A", "B"), help="spread between two JSON outputs")
    ap.add_argument("--takeoff-only", action="store_true", help="sweep the robust take-off only")
    ap.add_argument("--seed-table", type=int, default=0, metavar="N", help="the shipped scenarios over N seeds")
    ap.add_argument("--noise-figures", action="store_true", help="noise at the commanded inputs vs the margins")
    ap.add_argument("--draws", type=int, default=4000, help="--noise-figures: noise draws per node")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="--noise-figures, --seed-table: scenario override (repeatable)")
    args = ap.parse_args()
    if args.compare:
        compare(*args.compare)
        return
    run = (noise_figures if args.noise_figures else seed_table if args.seed_table
           else plans_only if args.plans_only else sweep)
    rows = run(args)
    args.out.write_text(json.dumps(rows, indent=1, default=float) + "\n", encoding="utf-8")


if __name__ == "__main__":
    main()
