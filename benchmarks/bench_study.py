"""Study throughput on the embedded LocalCluster, the scheduler's overhead, and what each built-in
study costs here and on 100 cores.

    .venv/bin/python benchmarks/bench_study.py                      # all parts
    .venv/bin/python benchmarks/bench_study.py --runs 24 --builtin-samples 0   # no built-in studies
    .venv/bin/python benchmarks/bench_study.py --builtin-dirs studies/*   # costs from study folders already run

1. Per-run cost outside Dask: ``--runs`` runs of a ~1 s double-integrator episode (numpy plant), in
   this process through the same seam as a study (``vision_hover.studies.execute.execute_run``);
   the median is the baseline.
2. The same runs as a study on a LocalCluster of 1 and of 2 workers (one thread each): runs per
   minute from the first run submitted to the last row (cluster start-up and run-process start-up
   excluded; both are reported), the 2-worker / 1-worker ratio, and the scheduler overhead,
   1 - (sum of run wall times) / (workers x elapsed): the share of worker time not spent in runs.
   ``--repeats`` sittings of the pair, one after the other; each sitting's ratio compares two
   measurements minutes apart, and the figure is their median (a shared machine moves single
   sittings by several per cent).
3. For each built-in study, ``--builtin-samples`` runs on 2 workers: the median per-run cost, the
   projected wall time of the full study here (2 cores) and on a 100-core cluster,
   samples x (cost + overhead) / cores + start-up.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

import pyarrow.parquet as pq

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

BENCH_STUDY = {
    "description": "benchmark: ~1 s runs",
    "scenario": "double-integrator",
    # 400 s of the double integrator: about 1 s of one core (the compiled law and the loop without per-step
    # churn made 100 s take about 0.3 s)
    "set": {"plant.engine": "numpy", "duration": 400.0, "metrics.steady_state_start_s": 200.0},
    "seed": 1,
    "samples": 24,
    "axes": {"initial.p_W": {"direction": {"magnitude": {"uniform": [0.5, 3.0]}, "center": [0.0, 0.0, 1.0]}}},
    "metrics": ["position_error_final_m"],
    "success": [{"metric": "bound_violations", "eq": 0}],
    "timeout_s": 600.0,
}


def _load_bench_study(tmp: Path, samples: int):
    import yaml

    from vision_hover.studies.engine import load_study

    path = tmp / "bench.yaml"
    path.write_text(yaml.safe_dump({**BENCH_STUDY, "samples": samples}), encoding="utf-8")
    return load_study(str(path))


def per_run_baseline(study, runs: int) -> list[float]:
    """Wall time of each run executed in this process (the kind imported and warmed by one run first)."""
    from vision_hover.studies.execute import execute_run

    plan = study.plan
    spec = plan.spec(0)
    execute_run(spec.scenario, spec.overrides, spec.seed)
    times = []
    for i in range(runs):
        spec = plan.spec(i)
        t0 = time.perf_counter()
        execute_run(spec.scenario, spec.overrides, spec.seed)
        times.append(time.perf_counter() - t0)
    return times


def on_cluster(study, workers: int, tmp: Path) -> dict[str, float]:
    """Run the study on a fresh LocalCluster of ``workers``; timings."""
    from vision_hover.studies.engine import dask_client, run_study

    t0 = time.perf_counter()
    with dask_client(workers=workers) as client:
        client.wait_for_workers(workers)
        startup = time.perf_counter() - t0
        out = tmp / f"w{workers}"
        out.parent.mkdir(parents=True, exist_ok=True)
        outcome = run_study(study, out, client=client, progress=False)
    rows = pq.read_table(out / "results.parquet").to_pylist()
    assert all(r["status"] == "ok" for r in rows), [r["error"] for r in rows if r["status"] != "ok"]
    busy = sum(r["wall_s"] for r in rows)
    elapsed = outcome.runs_wall_s
    return {"workers": workers, "startup_s": startup, "elapsed_s": elapsed, "runs": len(rows),
            "runs_per_min": 60 * len(rows) / elapsed, "overhead": 1 - busy / (workers * elapsed),
            "median_run_s": statistics.median(r["wall_s"] for r in rows),
            "setup_s": outcome.wall_s - elapsed}


def _projection(name: str, folder: Path, overhead_s: float, startup_s: float) -> dict:
    from vision_hover.studies.engine import load_study

    full = load_study(name).config.samples
    rows = pq.read_table(folder / "results.parquet").to_pylist()
    cost = statistics.median(r["wall_s"] for r in rows if r["wall_s"] is not None)
    print(f"  {name}: {len(rows)} runs, median {cost:.1f} s per run", flush=True)
    return {"study": name, "samples": full, "measured_runs": len(rows),
            "statuses": ",".join(sorted({r["status"] for r in rows})),
            "cost_s": cost, "here_h": (full * (cost + overhead_s) / 2 + startup_s) / 3600,
            "core100_min": (full * (cost + overhead_s) / 100 + startup_s) / 60}


def builtin_costs(samples: int, tmp: Path, overhead_s: float, startup_s: float) -> list[dict]:
    """A few runs of each built-in study on 2 workers; projections of the full studies."""
    from vision_hover.studies.engine import dask_client, load_study, run_study
    from vision_hover.studies.schema import builtin_study_names

    out = []
    with dask_client(workers=2) as client:
        client.wait_for_workers(2)
        for name in builtin_study_names():
            run_study(load_study(name, samples=samples), tmp / name, client=client, progress=False)
            out.append(_projection(name, tmp / name, overhead_s, startup_s))
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=24, help="runs per throughput measurement (default 24)")
    ap.add_argument("--repeats", type=int, default=3,
                    help="sittings of the 1- and 2-worker pair, one after the other (default 3): the ratio is each "
                         "sitting's, the figure their median")
    ap.add_argument("--builtin-samples", type=int, default=2, help="runs of each built-in study (0: skip)")
    ap.add_argument("--builtin-dirs", nargs="*", type=Path, default=[],
                    help="folders of built-in studies already run (per-run costs read from their tables)")
    args = ap.parse_args()
    print(f"load average {os.getloadavg()[0]:.2f} {os.getloadavg()[1]:.2f} {os.getloadavg()[2]:.2f}, "
          f"{os.cpu_count()} cores", flush=True)
    with tempfile.TemporaryDirectory(prefix="bench-study-") as tmp_name:
        tmp = Path(tmp_name)
        study = _load_bench_study(tmp, args.runs)
        base = per_run_baseline(study, args.runs)
        c = statistics.median(base)
        print(f"per run outside Dask: median {c:.3f} s (min {min(base):.3f}, max {max(base):.3f}) "
              f"over {len(base)} runs", flush=True)
        pairs = [[on_cluster(study, w, tmp / f"r{k}") for w in (1, 2)] for k in range(args.repeats)]
        print("\n| sitting | workers | runs/min | × 1 worker | scheduler overhead | median run s | cluster start s | "
              "run-process start s |")
        print("|---|---|---|---|---|---|---|---|")
        for k, results in enumerate(pairs):
            for r in results:
                ratio = r["runs_per_min"] / results[0]["runs_per_min"]
                print(f"| {k + 1} | {r['workers']} | {r['runs_per_min']:.1f} | {ratio:.2f} | "
                      f"{100 * r['overhead']:.1f} % | {r['median_run_s']:.3f} | {r['startup_s']:.1f} | "
                      f"{r['setup_s']:.1f} |")
        ratios = [b["runs_per_min"] / a["runs_per_min"] for a, b in pairs]
        print(f"\n2 workers / 1 worker, each sitting's pair: {', '.join(f'{x:.2f}' for x in ratios)}; "
              f"median {statistics.median(ratios):.2f}; scheduler overhead median "
              f"{100 * statistics.median(a['overhead'] for a, _ in pairs):.1f} % (1 worker), "
              f"{100 * statistics.median(b['overhead'] for _, b in pairs):.1f} % (2 workers)")
        results = min(pairs, key=lambda pair: abs(pair[1]["runs_per_min"] / pair[0]["runs_per_min"]
                                                  - statistics.median(ratios)))
        one = results[0]
        overhead_s = one["elapsed_s"] / one["runs"] - c
        print(f"\n1 worker: {one['elapsed_s'] / one['runs']:.3f} s per run against {c:.3f} s outside Dask: "
              f"{overhead_s * 1000:+.0f} ms per run ({100 * overhead_s / c:+.1f} %)")
        startup = results[1]["startup_s"] + results[1]["setup_s"]
        rows = []
        if args.builtin_dirs:
            from vision_hover.studies.engine import load_study_dir

            print("\nbuilt-in studies, per-run costs from their folders:", flush=True)
            rows = [_projection(load_study_dir(d).name, d, max(overhead_s, 0.0), startup) for d in args.builtin_dirs]
        elif args.builtin_samples > 0:
            print(f"\nbuilt-in studies, {args.builtin_samples} runs each on 2 workers:", flush=True)
            rows = builtin_costs(args.builtin_samples, tmp, max(overhead_s, 0.0), startup)
        if rows:
            print("\n| study | runs | statuses | median s per run | full study here (2 cores) | on 100 cores |")
            print("|---|---|---|---|---|---|")
            for r in rows:
                print(f"| `{r['study']}` | {r['samples']} | {r['statuses']} | {r['cost_s']:.1f} | "
                      f"{r['here_h']:.2f} h | {r['core100_min']:.1f} min |")
    print(f"\nload average at the end {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
