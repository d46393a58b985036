"""Robustness sweep of Chapter 5: true friction mu and slope beta vs the designed transitions.

For each slope the take-off maneuvers are planned once (beta known, mu in [mu_L, mu_U]
assumed, nominal mu0); the true mu is then swept inside and beyond that interval. The
heuristic take-off and the landing family are swept the same way. Prints a markdown
table (the one in docs/chapter5.md) and writes JSON next to it.

    .venv/bin/python benchmarks/bench_hybrid_sweep.py [--out bench_hybrid_sweep.json] [--quick]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

from vision_hover.hybrid.build import build
from vision_hover.hybrid.metrics import episode_metrics
from vision_hover.runner import prepare_scenario

TAKEOFF_BETAS = [0.1, 0.2, 0.3]
TAKEOFF_MUS = [0.30, 0.40, 0.44, 0.45, 0.50, 0.56, 0.60, 0.80]
LANDING_BETAS_DEG = [15.0, 20.0, 25.0]
LANDING_MUS = [0.6, 0.8, 1.0, 1.2, 1.5]


def run_one(name: str, overrides: list[str], maneuvers=None) -> tuple[dict, dict]:
    cfg = prepare_scenario(name, [*overrides, "animation=false"]).config
    t0 = time.perf_counter()
    setup = build(cfg, maneuvers)
    plan_s = time.perf_counter() - t0
    t1 = time.perf_counter()
    res = setup.simulator.run(setup.controller, setup.x0, cfg.duration, np.random.default_rng(cfg.seed))
    wall = time.perf_counter() - t1
    m = episode_metrics(setup.simulator, res, setup.vehicle, setup.terrain, cfg.tolerance, setup.expected,
                        wall, cfg.duration)
    m["planning_time_s"] = plan_s
    m["solve_times_s"] = {k.value: mv.solve_time_s for k, mv in setup.maneuvers.items()}
    m["plans_feasible"] = all(mv.success for mv in setup.maneuvers.values())
    return m, setup.maneuvers


def landing_geometry(beta: float) -> list[str]:
    """Approach start and halt point so that gear A touches at ~8 s and halts 0.12 m
    further up, whatever the slope (the landing-slope scenario's timing)."""
    c = prepare_scenario("landing-slope").config
    h = c.vehicle.l_g * np.tan(c.vehicle.gamma)
    xA = (c.landing.z0 - h) / np.tan(beta)          # gear A on z = x tan(beta)
    x0 = xA - c.vehicle.l_g - 8.0 * c.landing.speed
    alpha_touch = xA * np.cos(beta) + (c.landing.z0 - h) * np.sin(beta)
    return [f"landing.x0={x0}", f"landing.alpha_stop={alpha_touch + 0.12}"]


def cell(m: dict) -> str:
    if m.get("sequence_as_designed") is None:  # heuristic
        return "collides" if m["collided"] else "clear"
    mark = "ok" if m["sequence_as_designed"] and not m["collided"] else "FAIL"
    if not m["plans_feasible"]:
        mark += " (plan infeasible)"
    if mark.startswith("FAIL"):
        seq = m["mode_sequence"]
        mark += ": " + ("-".join(seq) if len(seq) <= 6 else "-".join(seq[:4]) + f"...({len(seq)} modes)")
        if m["end_reason"] != "duration":
            mark += f" [{m['end_reason']}]"
    return mark


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("bench_hybrid_sweep.json"))
    ap.add_argument("--quick", action="store_true", help="one slope per maneuver")
    args = ap.parse_args()
    betas = [0.2] if args.quick else TAKEOFF_BETAS
    lbetas = [20.0] if args.quick else LANDING_BETAS_DEG
    rows: dict[str, dict] = {"takeoff": {}, "heuristic": {}, "landing": {}}
    jobs = len(betas) * len(TAKEOFF_MUS) * 2 + len(lbetas) * len(LANDING_MUS)
    bar = tqdm(total=jobs, desc="sweep")
    for beta in betas:
        plan = None
        for mu in TAKEOFF_MUS:
            o = [f"terrain.beta={beta}", f"terrain.mu={mu}"]
            m, plan = run_one("takeoff-slope", o, plan)
            rows["takeoff"][f"{beta},{mu}"] = m
            rows["heuristic"][f"{beta},{mu}"] = run_one("takeoff-heuristic", o)[0]
            bar.update(2)
    for bdeg in lbetas:
        for mu in LANDING_MUS:
            o = [f"terrain.beta={np.radians(bdeg)}", f"terrain.mu={mu}", *landing_geometry(np.radians(bdeg))]
            rows["landing"][f"{bdeg},{mu}"] = run_one("landing-slope", o)[0]
            bar.update(1)
    bar.close()
    print("\nTake-off (true mu across; planner assumes mu in [0.44, 0.56], mu0 = 0.5)\n")
    print("| beta [rad] | " + " | ".join(f"mu={mu}" for mu in TAKEOFF_MUS) + " |")
    print("|---" * (len(TAKEOFF_MUS) + 1) + "|")
    for beta in betas:
        robust = [cell(rows["takeoff"][f"{beta},{mu}"]) for mu in TAKEOFF_MUS]
        heur = [cell(rows["heuristic"][f"{beta},{mu}"]) for mu in TAKEOFF_MUS]
        print(f"| {beta} robust | " + " | ".join(robust) + " |")
        print(f"| {beta} heuristic | " + " | ".join(heur) + " |")
    print("\nLanding (true mu across; mu0 = 1)\n")
    print("| beta [deg] | " + " | ".join(f"mu={mu}" for mu in LANDING_MUS) + " |")
    print("|---" * (len(LANDING_MUS) + 1) + "|")
    for bdeg in lbetas:
        print(f"| {bdeg} | " + " | ".join(cell(rows["landing"][f"{bdeg},{mu}"]) for mu in LANDING_MUS) + " |")
    solve = [s for m in rows["takeoff"].values() for s in m["solve_times_s"].values()]
    rtf = [m["real_time_factor"] for r in rows.values() for m in r.values()]
    print(f"\ncollocation solve time per maneuver: median {np.median(solve):.2f} s, max {max(solve):.2f} s; "
          f"real-time factor median {np.median(rtf):.1f}")
    args.out.write_text(json.dumps(rows, indent=1, default=float) + "\n", encoding="utf-8")


if __name__ == "__main__":
    main()
