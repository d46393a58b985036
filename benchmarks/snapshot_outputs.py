"""Snapshot every built-in scenario's outputs, and compare two snapshots.

A refactor that must not change behaviour is checked with it: snapshot before, snapshot after,
compare. Each scenario runs at its own seed (or ``--seed``) through the same code path as
``vision-hover run``; a snapshot keeps ``metrics.json`` (timing keys dropped: they measure the
machine, not the method) and ``log.npz`` per scenario.

    .venv/bin/python benchmarks/snapshot_outputs.py snapshot /tmp/before            # all scenarios
    .venv/bin/python benchmarks/snapshot_outputs.py snapshot /tmp/b --only hover --set duration=5
    .venv/bin/python benchmarks/snapshot_outputs.py compare /tmp/before /tmp/after  # exit 1 on a difference

``compare`` reports per scenario: metric keys only in one snapshot, the largest relative
difference of the numeric metrics (and which key), metrics that differ otherwise, log channels
only in one snapshot, channels whose shapes differ and the largest relative difference of the
logged values. Numbers count as equal within ``--rtol`` (default 1e-12, relative to
max(|a|, |b|, 1e-300); NaN equals NaN).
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

import numpy as np

from vision_hover.episode.base import TIMING_METRICS
from vision_hover.signal_log import CHANNELS_KEY


def _strip_timing(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _strip_timing(v) for k, v in value.items() if k not in TIMING_METRICS}
    if isinstance(value, list):
        return [_strip_timing(v) for v in value]
    return value


def snapshot(out: Path, only: list[str], overrides: list[str], seed: int | None) -> int:
    """Run the scenarios and write ``out/<name>/{metrics.json,log.npz}``; returns the exit code."""
    from vision_hover.resources import builtin_scenario_names
    from vision_hover.runner import prepare_scenario, run_prepared

    names = only or builtin_scenario_names()
    out.mkdir(parents=True, exist_ok=True)
    for name in names:
        t0 = time.perf_counter()
        prepared = prepare_scenario(name, overrides, seed)
        with tempfile.TemporaryDirectory() as tmp:
            result = run_prepared(prepared, Path(tmp) / "run", progress=False)
            folder = out / name
            folder.mkdir(exist_ok=True)
            metrics = _strip_timing(json.loads((Path(tmp) / "run" / "metrics.json").read_text(encoding="utf-8")))
            (folder / "metrics.json").write_text(json.dumps(metrics, indent=1, sort_keys=True), encoding="utf-8")
            result.log.save(folder / "log.npz")
        print(f"{name}: {time.perf_counter() - t0:.1f} s", flush=True)
    return 0


def _flatten(value: Any, prefix: str = "") -> dict[str, Any]:
    if isinstance(value, dict):
        out: dict[str, Any] = {}
        for k, v in value.items():
            out.update(_flatten(v, f"{prefix}{k}."))
        return out
    if isinstance(value, list) and value and all(isinstance(v, int | float) and not isinstance(v, bool)
                                                 for v in value):
        return {prefix[:-1]: np.asarray(value, dtype=float)}
    if isinstance(value, list):
        out = {}
        for i, v in enumerate(value):
            out.update(_flatten(v, f"{prefix}{i}."))
        return out if value else {prefix[:-1]: value}
    return {prefix[:-1]: value}


def _rel_diff(a: Any, b: Any) -> float:
    """Largest relative difference of two numbers or arrays (inf on a shape mismatch)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if a.shape != b.shape:
        return math.inf
    if a.size == 0:
        return 0.0
    both_nan = np.isnan(a) & np.isnan(b)
    same = (a == b) | both_nan
    scale = np.maximum(np.maximum(np.abs(a), np.abs(b)), 1e-300)
    diff = np.where(same, 0.0, np.abs(a - b) / scale)
    return float(np.nan_to_num(diff, nan=math.inf).max())


def _is_number(v: Any) -> bool:
    return (isinstance(v, int | float) and not isinstance(v, bool)) or isinstance(v, np.ndarray) or v is None


def compare_one(a: Path, b: Path, rtol: float) -> list[str]:
    """Differences between the snapshots of one scenario (empty: equal)."""
    problems: list[str] = []
    ma = _flatten(json.loads((a / "metrics.json").read_text(encoding="utf-8")))
    mb = _flatten(json.loads((b / "metrics.json").read_text(encoding="utf-8")))
    for key in sorted(set(ma) ^ set(mb)):
        problems.append(f"metric '{key}' only in {'first' if key in ma else 'second'}")
    worst, worst_key = 0.0, ""
    for key in sorted(set(ma) & set(mb)):
        va, vb = ma[key], mb[key]
        if _is_number(va) and _is_number(vb) and va is not None and vb is not None:
            d = _rel_diff(va, vb)
            if d > worst:
                worst, worst_key = d, key
        elif not (isinstance(va, np.ndarray) or isinstance(vb, np.ndarray)) and va != vb:
            problems.append(f"metric '{key}': {va!r} != {vb!r}")
    if worst > rtol:
        problems.append(f"metrics: largest relative difference {worst:.3g} ('{worst_key}')")
    with np.load(a / "log.npz") as la, np.load(b / "log.npz") as lb:
        # the channel declarations are metadata (docs/log_format.md): equal where both have them
        ka, kb = set(la.files) - {CHANNELS_KEY}, set(lb.files) - {CHANNELS_KEY}
        if CHANNELS_KEY in la.files and CHANNELS_KEY in lb.files and str(la[CHANNELS_KEY]) != str(lb[CHANNELS_KEY]):
            problems.append("log: the channel declarations differ")
        for key in sorted(ka ^ kb):
            problems.append(f"log channel '{key}' only in {'first' if key in ka else 'second'}")
        worst, worst_key = 0.0, ""
        for key in sorted(ka & kb):
            d = _rel_diff(la[key], lb[key])
            if d > worst:
                worst, worst_key = d, key
        if worst > rtol:
            problems.append(f"log: largest relative difference {worst:.3g} ('{worst_key}')")
    return problems


def compare(a: Path, b: Path, rtol: float) -> int:
    names_a = {p.name for p in a.iterdir() if (p / "metrics.json").is_file()}
    names_b = {p.name for p in b.iterdir() if (p / "metrics.json").is_file()}
    failed = False
    for name in sorted(names_a ^ names_b):
        print(f"{name}: only in {'first' if name in names_a else 'second'} snapshot")
        failed = True
    for name in sorted(names_a & names_b):
        problems = compare_one(a / name, b / name, rtol)
        print(f"{name}: {'same' if not problems else 'DIFFERENT'}")
        for p in problems:
            print(f"    {p}")
        failed |= bool(problems)
    return 1 if failed else 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    p_snap = sub.add_parser("snapshot", help="run the built-in scenarios into a snapshot folder")
    p_snap.add_argument("out", type=Path)
    p_snap.add_argument("--only", nargs="*", default=[], help="scenario names (default: all built-in)")
    p_snap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override for every scenario")
    p_snap.add_argument("--seed", type=int, help="seed for every scenario (default: each scenario's own)")
    p_cmp = sub.add_parser("compare", help="compare two snapshot folders")
    p_cmp.add_argument("a", type=Path)
    p_cmp.add_argument("b", type=Path)
    p_cmp.add_argument("--rtol", type=float, default=1e-12)
    args = parser.parse_args(argv)
    if args.command == "snapshot":
        return snapshot(args.out, args.only, args.set, args.seed)
    return compare(args.a, args.b, args.rtol)


if __name__ == "__main__":
    sys.exit(main())
