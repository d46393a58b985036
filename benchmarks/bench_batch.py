"""Lockstep batches of truth-fed episodes (vision_hover/episode/truth_fed_batch.py) against runs alone.

    .venv/bin/python benchmarks/bench_batch.py                    # both parts, 3 sittings
    .venv/bin/python benchmarks/bench_batch.py --samples 0        # per-episode part only

1. Per-episode cost in this process: ``simulate`` + ``score`` of 40 s episodes of ``se3-landmark`` and
   ``double-integrator`` (numpy plant, initial poses drawn from a seed), alone (the baseline, 8 episodes)
   and as lockstep batches of N = 1, 8, 32 (:func:`simulate_batch`); each sitting measures all of them one
   after the other, the figures are medians over the sittings, the ratios baseline / batch per sitting.
   Kernels, compiled laws and the mapped functions are loaded by one untimed round first.
2. Study throughput: ``--samples`` runs of ``ch2-almost-global`` on a LocalCluster of 2 workers with
   ``batch: 1`` (off) and ``batch: --batch`` (on), one after the other in each sitting on the same cluster;
   runs per minute from the first run submitted to the last row (cluster and run-process start-up excluded),
   and whether the two tables agree (every column but the timing ones).
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

SIZES = (1, 8, 32)
KINDS = ("se3-landmark", "double-integrator")


def _configs(scenario: str, n: int, duration: float) -> list:
    import numpy as np

    from vision_hover.runner import prepare_scenario

    rng = np.random.default_rng(1)
    out = []
    for k in range(n):
        p, r = rng.uniform(-3, 3, 3).tolist(), rng.uniform(-170, 170, 3).tolist()
        out.append(prepare_scenario(scenario, [
            "plant.engine=numpy", f"duration={duration}", f"metrics.steady_state_start_s={duration / 2}",
            f"initial.p_W=[{p[0]}, {p[1]}, {p[2]}]", f"initial.rpy_deg=[{r[0]}, {r[1]}, {r[2]}]"], k).config)
    return out


def per_episode(scenario: str, duration: float) -> dict[str, float]:
    """Seconds per episode (simulate + score): alone, and in batches of each of :data:`SIZES`."""
    from vision_hover.episode.truth_fed_batch import simulate_batch
    from vision_hover.kinds import get_kind

    configs = _configs(scenario, max(SIZES), duration)
    kind = get_kind(configs[0].kind)
    out = {}
    t0 = time.perf_counter()
    for c in configs[:8]:
        kind.score(c, kind.simulate(c))
    out["alone"] = (time.perf_counter() - t0) / 8
    for n in SIZES:
        t0 = time.perf_counter()
        for c, s in zip(configs[:n], simulate_batch(kind, configs[:n]), strict=True):
            kind.score(c, s)
        out[f"N={n}"] = (time.perf_counter() - t0) / n
    return out


def study_throughput(client, samples: int, batch: int, out: Path) -> tuple[float, list[dict]]:
    """Runs per minute of ``samples`` runs of ch2-almost-global with ``batch``; the table's rows."""
    import pyarrow.parquet as pq
    import yaml

    from vision_hover.studies.engine import load_study, run_study
    from vision_hover.studies.execute import is_timing
    from vision_hover.studies.schema import builtin_studies_dir

    raw = yaml.safe_load((builtin_studies_dir() / "ch2-almost-global.yaml").read_text(encoding="utf-8"))
    path = out.with_suffix(".yaml")
    path.write_text(yaml.safe_dump({**raw, "samples": samples, "batch": batch}), encoding="utf-8")
    outcome = run_study(load_study(str(path)), out, client=client, progress=False)
    table = pq.read_table(out / "results.parquet")
    keep = [c for c in table.column_names if c != "wall_s" and not (c.startswith("metric.") and is_timing(c))]
    return 60 * outcome.ran / outcome.runs_wall_s, table.select(keep).to_pylist()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3, help="sittings (default 3)")
    ap.add_argument("--duration", type=float, default=40.0, help="simulated seconds per episode, part 1")
    ap.add_argument("--samples", type=int, default=96, help="runs of ch2-almost-global per study, part 2 (0: skip)")
    ap.add_argument("--batch", type=int, default=16, help="the study's batch when on (default 16)")
    args = ap.parse_args()
    print(f"load average {os.getloadavg()[0]:.2f} {os.getloadavg()[1]:.2f} {os.getloadavg()[2]:.2f}, "
          f"{os.cpu_count()} cores", flush=True)
    for scenario in KINDS:
        per_episode(scenario, 1.0)  # untimed: kernels, laws and the mapped functions of every N loaded
        for n in SIZES:
            from vision_hover.episode.truth_fed_batch import simulate_batch
            from vision_hover.kinds import get_kind

            configs = _configs(scenario, n, 0.5)
            simulate_batch(get_kind(configs[0].kind), configs)
    for scenario in KINDS:
        sittings = [per_episode(scenario, args.duration) for _ in range(args.repeats)]
        print(f"\n{scenario}, {args.duration:g} s episodes, seconds per episode (simulate + score), "
              f"median of {args.repeats} sittings:")
        print("| path | s per episode | alone / this (median of the sittings' ratios) |")
        print("|---|---|---|")
        for key in sittings[0]:
            ratio = statistics.median(s["alone"] / s[key] for s in sittings)
            print(f"| {key} | {statistics.median(s[key] for s in sittings):.4f} | {ratio:.2f} |")
    if args.samples > 0:
        from vision_hover.studies.engine import dask_client

        rates: dict[int, list[float]] = {1: [], args.batch: []}
        same = True
        with tempfile.TemporaryDirectory(prefix="bench-batch-") as tmp, dask_client(workers=2) as client:
            client.wait_for_workers(2)
            for k in range(args.repeats):
                tables = {}
                for b in (1, args.batch):
                    rate, tables[b] = study_throughput(client, args.samples, b, Path(tmp) / f"s{k}-b{b}")
                    rates[b].append(rate)
                    print(f"sitting {k + 1}, batch {b}: {rate:.0f} runs/min", flush=True)
                same = same and tables[1] == tables[args.batch]
        ratios = [on / off for off, on in zip(rates[1], rates[args.batch], strict=True)]
        print(f"\nch2-almost-global, {args.samples} runs on 2 workers: batch off {statistics.median(rates[1]):.0f} "
              f"runs/min, batch {args.batch} {statistics.median(rates[args.batch]):.0f} runs/min (medians of "
              f"{args.repeats}); on / off per sitting {', '.join(f'{r:.2f}' for r in ratios)}, median "
              f"{statistics.median(ratios):.2f}; tables identical (timing columns aside): {same}")
    print(f"\nload average at the end {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
