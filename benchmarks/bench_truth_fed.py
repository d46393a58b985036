"""Benchmark: every built-in truth-fed scenario on the numpy model and on PyBullet, in one run.

Reports, per scenario and engine, the loop's real-time factor (simulated time / wall time of the
truth-fed loop, ``metrics.json``'s ``real_time_factor``; also per CPU second of the process, which a
shared machine's preemptions inflate less), the median wall time of one controller
update (``update`` as the loop calls it: frames, reference, law, bookkeeping; the median over the
run's updates, robust to the preemptions of a shared machine; also the median in CPU time of the
process) and, on PyBullet, the share of the loop spent in the PyBullet plant's own ``step`` and
``state``. Each figure is the median of ``--repeats`` runs (3), measured in the same process on the same
machine.

``--baseline [REV]`` runs the same scenarios, in the same invocation, on the numpy model on the tree of
the git revision REV (default: the last revision whose laws are still the dual-number ones, found by
:func:`benchmarks.check_law_equality.dual_revision`; ``git archive`` into a temporary folder, this
file run from there in a subprocess), and prints old and new side by side with their ratio.

    .venv/bin/python -m benchmarks.bench_truth_fed --duration 5 --baseline 3b48501   # the README table
    .venv/bin/python -m benchmarks.bench_truth_fed --duration 5 --baseline           # vs the dual-number laws
    .venv/bin/python -m benchmarks.bench_truth_fed se3-landmark --duration 10 --json out.json

Speed is never asserted (no timed tests); the numbers go into the README.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from vision_hover.errors import ScenarioError
from vision_hover.resources import builtin_scenario_names
from vision_hover.runner import PreparedScenario, prepare_scenario, run_prepared
from vision_hover.scenarios.truth_fed import TruthFedScenario

ENGINES = ("numpy", "pybullet")
EPISODE_MODULES = ("tracking", "path_following", "se3_landmark", "double_integrator")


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


class _Probe:
    """Wraps the episode modules' ``run_truth_fed`` to time every controller update and the PyBullet plant."""

    def __init__(self) -> None:
        import importlib

        self.modules: list[Any] = [importlib.import_module(f"vision_hover.episode.{m}") for m in EPISODE_MODULES]
        self.update_times: list[float] = []
        self.update_cpu_times: list[float] = []
        self.plant_s = self.loop_cpu_s = 0.0

    def __enter__(self) -> _Probe:
        self._saved = [(m, m.run_truth_fed) for m in self.modules]
        probe = self

        def wrapped(config: Any, controller: Any, *args: Any, **kwargs: Any) -> Any:
            inner = controller.update

            def update(sample: Any) -> Any:
                c0, t0 = time.process_time(), time.perf_counter()
                out = inner(sample)
                probe.update_times.append(time.perf_counter() - t0)
                probe.update_cpu_times.append(time.process_time() - c0)
                return out

            controller.update = update
            c0 = time.process_time()
            out = probe._saved[0][1](config, controller, *args, **kwargs)
            probe.loop_cpu_s += time.process_time() - c0
            return out

        for m in self.modules:
            m.run_truth_fed = wrapped
        try:
            from vision_hover.world.pybullet_plant import PyBulletPlant
        except ImportError:
            return self
        self._pb = [(PyBulletPlant, n, getattr(PyBulletPlant, n)) for n in ("step", "state")]
        for cls, n, f in self._pb:
            setattr(cls, n, self._timed(f))
        return self

    def _timed(self, f: Any) -> Any:
        def g(*a: Any, **k: Any) -> Any:
            t0 = time.perf_counter()
            out = f(*a, **k)
            self.plant_s += time.perf_counter() - t0
            return out

        return g

    def __exit__(self, *exc: object) -> None:
        for m, f in self._saved:
            m.run_truth_fed = f
        for cls, n, f in getattr(self, "_pb", []):
            setattr(cls, n, f)


def bench(name: str, engine: str, duration: float | None, repeats: int = 3) -> dict[str, Any]:
    """Run one scenario on one engine ``repeats`` times; the medians of its timing figures."""
    prepared = _prepare(name, engine, duration)
    rtf, cpu_rtf, update_us, update_cpu_us, share, walls = [], [], [], [], [], []
    for _ in range(repeats):
        with tempfile.TemporaryDirectory() as tmp, _Probe() as probe:
            t0 = time.perf_counter()
            result = run_prepared(prepared, Path(tmp) / "run", progress=False)
            walls.append(time.perf_counter() - t0)
        r = float(result.metrics["real_time_factor"])
        rtf.append(r)
        cpu_rtf.append(prepared.config.duration / probe.loop_cpu_s)
        update_us.append(1e6 * statistics.median(probe.update_times))
        update_cpu_us.append(1e6 * statistics.median(probe.update_cpu_times))
        loop_s = prepared.config.duration / r
        share.append(probe.plant_s / loop_s if engine == "pybullet" else float("nan"))
    return {
        "scenario": name,
        "engine": engine,
        "sim_time_s": prepared.config.duration,
        "real_time_factor": statistics.median(rtf),
        "cpu_real_time_factor": statistics.median(cpu_rtf),
        "update_us": statistics.median(update_us),
        "update_cpu_us": statistics.median(update_cpu_us),
        "pybullet_share": statistics.median(share),
        "run_wall_s": statistics.median(walls),
        "repeats": repeats,
    }


def baseline_rows(names: list[str], duration: float | None, repeats: int, rev: str | None) -> list[dict[str, Any]]:
    """The numpy rows of ``names`` measured on the tree of ``rev`` (default: the dual-number revision; a
    subprocess, its own tree first)."""
    from benchmarks.check_law_equality import dual_revision, export_tree

    rev = rev or dual_revision()
    with tempfile.TemporaryDirectory() as tmp:
        export_tree(rev, Path(tmp))
        cmd = [sys.executable, str(Path(__file__).resolve()), *names, "--worker", "--repeats", str(repeats),
               "--engines", "numpy"]
        if duration is not None:
            cmd += ["--duration", str(duration)]
        done = subprocess.run(cmd, cwd=tmp, env={**os.environ, "PYTHONPATH": tmp}, capture_output=True, text=True,
                              check=True)
    rows = json.loads(done.stdout.strip().splitlines()[-1])
    for row in rows:
        row["revision"] = rev
    return rows


def main(argv: list[str] | None = None) -> list[dict[str, Any]]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenarios", nargs="*", help="scenario names (default: every truth-fed built-in)")
    parser.add_argument("--duration", type=float, default=None, help="override each scenario's duration, s")
    parser.add_argument("--repeats", type=int, default=3, help="runs per scenario and engine (medians)")
    parser.add_argument("--engines", nargs="+", default=list(ENGINES), choices=ENGINES)
    parser.add_argument("--baseline", nargs="?", const="", default=None, metavar="REV",
                        help="also run the numpy rows on the tree of REV (default: the last revision with the "
                        "dual-number laws)")
    parser.add_argument("--json", type=Path, default=None, help="also write the rows as JSON here")
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)  # print rows as JSON only
    args = parser.parse_args(argv)
    names = args.scenarios or truth_fed_scenarios()
    if args.worker:
        print(json.dumps([bench(n, e, args.duration, args.repeats) for n in names for e in args.engines]))
        return []
    old: dict[str, dict[str, Any]] = {}
    if args.baseline is not None:
        print(f"measuring the baseline revision {args.baseline or '(the dual-number laws)'} ...", file=sys.stderr,
              flush=True)
        old = {r["scenario"]: r for r in baseline_rows(names, args.duration, args.repeats, args.baseline or None)}
    rows: list[dict[str, Any]] = []
    head = f"{'scenario':28s} {'sim s':>6s}"
    if old:
        head += f" {'RTF numpy (base)':>17s} {'(cpu)':>6s} {'update us (base)':>17s}"
    head += f" {'RTF numpy':>10s} {'(cpu)':>6s} {'update us':>10s} {'(cpu)':>6s}"
    if old:
        head += f" {'x base':>7s}"
    if "pybullet" in args.engines:
        head += f" {'RTF pybullet':>13s} {'pybullet share':>15s}"
    print(head)
    for name in names:
        by_engine = {engine: bench(name, engine, args.duration, args.repeats) for engine in args.engines}
        rows.extend(by_engine.values())
        line = f"{name:28s} {next(iter(by_engine.values()))['sim_time_s']:6.1f}"
        if old:
            rows.append({**old[name], "engine": f"numpy (baseline {old[name]['revision']})"})
            o = old[name]
            line += f" {o['real_time_factor']:17.1f} {o['cpu_real_time_factor']:6.1f} {o['update_us']:17.0f}"
        if "numpy" in by_engine:
            n = by_engine["numpy"]
            line += (f" {n['real_time_factor']:10.1f} {n['cpu_real_time_factor']:6.0f} {n['update_us']:10.1f}"
                     f" {n.get('update_cpu_us', float('nan')):6.1f}")
            if old:
                line += f" {n['real_time_factor'] / old[name]['real_time_factor']:7.1f}"
        if "pybullet" in by_engine:
            p = by_engine["pybullet"]
            line += f" {p['real_time_factor']:13.1f} {100 * p['pybullet_share']:14.0f}%"
        print(line, flush=True)
    if args.json is not None:
        meta = {"python": platform.python_version(), "machine": platform.machine(), "processor": platform.processor(),
                "load_average": os.getloadavg()}
        args.json.write_text(json.dumps({"meta": meta, "rows": rows}, indent=2) + "\n", encoding="utf-8")
    return rows


if __name__ == "__main__":
    main()
