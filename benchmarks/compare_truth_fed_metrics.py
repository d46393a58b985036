"""Record and compare the metrics of every truth-fed built-in scenario (the laws must stay the same laws).

``record`` runs each truth-fed built-in scenario (double-integrator, path-following*, se3-landmark*,
tracking-*) at one seed with its own settings and keeps each ``metrics.json`` in a folder;
``compare`` reads two such folders and prints, per scenario, the largest relative difference over
every numeric metric (timing figures such as ``real_time_factor`` excluded) and the metric it
occurs in. Record the "before" folder from an older checkout (``PYTHONPATH=<that checkout>``) and
the "after" folder from this one:

    PYTHONPATH=/tmp/old python -m benchmarks.compare_truth_fed_metrics record /tmp/before
    python -m benchmarks.compare_truth_fed_metrics record /tmp/after
    python -m benchmarks.compare_truth_fed_metrics compare /tmp/before /tmp/after --tol 1e-6

``compare`` exits 1 when a difference exceeds ``--tol`` (relative, with ``--atol`` as the floor
of the scale) or the two folders disagree on which metrics exist.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from vision_hover.episode.base import TIMING_METRICS


def truth_fed_scenarios() -> list[str]:
    """Built-in scenarios whose kind runs on the truth-fed loop (as the benchmark finds them)."""
    from benchmarks.bench_truth_fed import truth_fed_scenarios as names

    return names()


def record(out: Path, names: list[str], seed: int) -> None:
    """Run each scenario at ``seed`` and write ``out/<name>.json`` (its metrics.json)."""
    from vision_hover.runner import prepare_scenario, run_prepared

    out.mkdir(parents=True, exist_ok=True)
    for name in names:
        prepared = prepare_scenario(name, seed=seed)
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            run_prepared(prepared, Path(tmp) / "run", progress=False)
            wall = time.perf_counter() - t0
            text = (Path(tmp) / "run" / "metrics.json").read_text(encoding="utf-8")
        (out / f"{name}.json").write_text(text, encoding="utf-8")
        print(f"{name:28s} {wall:7.1f} s wall", flush=True)


def _flatten(value: Any, prefix: str = "") -> dict[str, Any]:
    if isinstance(value, dict):
        out: dict[str, Any] = {}
        for k, v in value.items():
            out.update(_flatten(v, f"{prefix}.{k}" if prefix else str(k)))
        return out
    if isinstance(value, list):
        out = {}
        for i, v in enumerate(value):
            out.update(_flatten(v, f"{prefix}[{i}]"))
        return out
    return {prefix: value}


def compare_metrics(a: dict[str, Any], b: dict[str, Any], atol: float) -> tuple[float, str, list[str]]:
    """(largest relative difference, where, problems) between two metrics dicts."""
    fa, fb = _flatten(a), _flatten(b)
    problems = [f"only in one: {k}" for k in sorted(set(fa) ^ set(fb))]
    worst, where = 0.0, "-"
    for key in sorted(set(fa) & set(fb)):
        if key.split(".")[0].split("[")[0] in TIMING_METRICS:
            continue
        x, y = fa[key], fb[key]
        numeric = all(isinstance(v, int | float) and not isinstance(v, bool) for v in (x, y))
        if not numeric:
            if x != y:
                problems.append(f"{key}: {x!r} != {y!r}")
            continue
        if math.isnan(x) and math.isnan(y):
            continue
        rel = abs(x - y) / max(abs(x), abs(y), atol)
        if rel > worst:
            worst, where = rel, key
    return worst, where, problems


def compare(before: Path, after: Path, tol: float, atol: float) -> bool:
    """Print the per-scenario table; True when every scenario is within ``tol``."""
    ok = True
    print(f"{'scenario':28s} {'max rel diff':>13s}  metric")
    for path in sorted(before.glob("*.json")):
        other = after / path.name
        if not other.exists():
            print(f"{path.stem:28s} {'missing':>13s}")
            ok = False
            continue
        a = json.loads(path.read_text(encoding="utf-8"))
        b = json.loads(other.read_text(encoding="utf-8"))
        worst, where, problems = compare_metrics(a, b, atol)
        print(f"{path.stem:28s} {worst:13.3g}  {where}")
        for p in problems:
            print(f"{'':28s} {p}")
        ok = ok and worst <= tol and not problems
    return ok


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="cmd", required=True)
    rec = sub.add_parser("record", help="run the scenarios and keep their metrics")
    rec.add_argument("out", type=Path)
    rec.add_argument("scenarios", nargs="*", help="default: every truth-fed built-in")
    rec.add_argument("--seed", type=int, default=0)
    cmp_ = sub.add_parser("compare", help="largest relative difference per scenario")
    cmp_.add_argument("before", type=Path)
    cmp_.add_argument("after", type=Path)
    cmp_.add_argument("--tol", type=float, default=1e-6, help="relative tolerance (exit 1 above it)")
    cmp_.add_argument("--atol", type=float, default=1e-9, help="floor of the scale of a relative difference")
    args = parser.parse_args(argv)
    if args.cmd == "record":
        record(args.out, args.scenarios or truth_fed_scenarios(), args.seed)
        return 0
    return 0 if compare(args.before, args.after, args.tol, args.atol) else 1


if __name__ == "__main__":
    sys.exit(main())
