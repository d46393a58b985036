"""Benchmark: every built-in truth-fed scenario on the numpy model and on PyBullet, in one run.

Reports, per scenario and engine, the loop's real-time factor (simulated time / wall time of
the truth-fed loop, ``metrics.json``'s ``real_time_factor``) and the whole run's wall time
(loop + metrics + plots), then the ratio PyBullet / numpy of the loop's real-time factor --
ratios measured in the same process on the same machine, so comparable across machines.

    .venv/bin/python -m benchmarks.bench_truth_fed                # all truth-fed scenarios
    .venv/bin/python -m benchmarks.bench_truth_fed se3-landmark --duration 10 --json out.json

Speed is never asserted (no timed tests); the numbers go into the README.
"""

from __future__ import annotations

import argparse
import json
import platform
import tempfile
import time
from pathlib import Path
from typing import Any

from vision_hover.episode.truth_fed import TruthFedScenario
from vision_hover.errors import ScenarioError
from vision_hover.resources import builtin_scenario_names
from vision_hover.runner import PreparedScenario, prepare_scenario, run_prepared

ENGINES = ("numpy", "pybullet")


def truth_fed_scenarios() -> list[str]:
    """Built-in scenarios whose kind runs on the truth-fed loop."""
    names = []
    for name in builtin_scenario_names():
        try:
            prepared = prepare_scenario(name)
        except (ScenarioError, ImportError):
            continue
        if isinstance(prepared.config, TruthFedScenario):
            names.append(name)
    return names


def _prepare(name: str, engine: str, duration: float | None) -> PreparedScenario:
    overrides = [f"plant.engine={engine}"]
    if duration is None:
        return prepare_scenario(name, overrides)
    overrides.append(f"duration={duration}")
    try:
        return prepare_scenario(name, overrides)
    except ScenarioError:  # a steady-state window past the shortened end
        return prepare_scenario(name, [*overrides, f"metrics.steady_state_start_s={0.5 * duration}"])


def bench(name: str, engine: str, duration: float | None) -> dict[str, Any]:
    """Run one scenario on one engine; its timing figures."""
    prepared = _prepare(name, engine, duration)
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        result = run_prepared(prepared, Path(tmp) / "run", progress=False)
        wall = time.perf_counter() - t0
    return {
        "scenario": name,
        "engine": engine,
        "sim_time_s": prepared.config.duration,
        "real_time_factor": float(result.metrics["real_time_factor"]),
        "run_wall_s": wall,
    }


def main(argv: list[str] | None = None) -> list[dict[str, Any]]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenarios", nargs="*", help="scenario names (default: every truth-fed built-in)")
    parser.add_argument("--duration", type=float, default=None, help="override each scenario's duration, s")
    parser.add_argument("--json", type=Path, default=None, help="also write the rows as JSON here")
    args = parser.parse_args(argv)
    names = args.scenarios or truth_fed_scenarios()
    rows: list[dict[str, Any]] = []
    print(f"{'scenario':28s} {'sim s':>6s} {'RTF numpy':>10s} {'RTF pybullet':>13s} {'pybullet/numpy':>15s}")
    for name in names:
        by_engine = {engine: bench(name, engine, args.duration) for engine in ENGINES}
        rows.extend(by_engine.values())
        rn, rp = by_engine["numpy"]["real_time_factor"], by_engine["pybullet"]["real_time_factor"]
        print(f"{name:28s} {by_engine['numpy']['sim_time_s']:6.1f} {rn:10.1f} {rp:13.1f} {rp / rn:15.2f}")
    if args.json is not None:
        meta = {"python": platform.python_version(), "machine": platform.machine(), "processor": platform.processor()}
        args.json.write_text(json.dumps({"meta": meta, "rows": rows}, indent=2) + "\n", encoding="utf-8")
    return rows


if __name__ == "__main__":
    main()
