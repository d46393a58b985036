"""Offline processing throughput against the bare image-decode rate on the same files.

    python benchmarks/bench_datasets.py [--repeats 3] [--ci-seconds 20] [--pelican-seconds 3]

For each dataset (the 3 s ci sample in datasets/sample, and a ci and a pelican recording made
here first), all in one run on the same machine, files warm in the page cache:

- decode: frames/s of a bare single-threaded ``np.fromfile`` + ``cv2.imdecode`` loop;
- pipeline: frames/s of the onboard pipeline alone on pre-decoded images (all events);
- process: frames/s of ``replay`` (what ``vision-hover process`` runs: images decoded ahead of
  the filter by ``decode.DECODE_THREADS`` threads, estimates written; timed from the decoder's
  start, after the set-up, see ``replay.warm_up``), and serial (decode inline, one core);
- ratio: process / decode, wall clock (the target is >= 0.9);
- CPU of ``process``: CPU seconds per frame of the whole process (filter and decoding threads),
  and the bound it sets on two free cores, bare decode CPU over max(pipeline alone, process / 2)
  CPU (``cpu_bound_ratio``): what the wall-clock ratio becomes when no other load competes for
  the two cores. ``benchmarks/bench_decoders.py`` compares the decoders themselves.

Medians over repeats; ratios are the figures to compare across machines.
"""

from __future__ import annotations

import argparse
import json
import shutil
import statistics
import tempfile
import time
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from vision_hover.datasets.reader import read_dataset
from vision_hover.datasets.replay import replay

SAMPLE = Path(__file__).resolve().parents[1] / "datasets" / "sample"


def decode_rate(root: Path, cpu: bool = False) -> float:
    """Bare decode: frames per wall second (or per CPU second with ``cpu``)."""
    frames = read_dataset(root).frames
    t0, c0 = time.perf_counter(), time.process_time()
    for f in frames:
        cv2.imdecode(np.fromfile(f.path, dtype=np.uint8), cv2.IMREAD_UNCHANGED)
    return len(frames) / ((time.process_time() - c0) if cpu else (time.perf_counter() - t0))


def process_cpu(root: Path) -> float:
    """CPU seconds per frame of ``process`` (the filter and the decoding threads), from the
    decoder's start (where the replay's wall time starts)."""
    import vision_hover.datasets.replay as rp

    ds = read_dataset(root)
    start: dict[str, float] = {}
    original = rp.make_decoder

    def make_decoder(*args, **kw):
        start["cpu"] = time.process_time()
        return original(*args, **kw)

    rp.make_decoder = make_decoder
    try:
        with tempfile.TemporaryDirectory() as tmp:
            s = replay(ds, Path(tmp) / "out", progress=False, parallel=True)
            cpu = time.process_time() - start["cpu"]
    finally:
        rp.make_decoder = original
    return cpu / s.frames


def process_rate(root: Path, parallel: bool) -> float:
    with tempfile.TemporaryDirectory() as tmp:
        s = replay(read_dataset(root), Path(tmp) / "out", progress=False, parallel=parallel)
    return s.frames / s.wall_s


def pipeline_rate(root: Path, cpu: bool = False) -> float:
    """The filter alone: the replay with its decoder swapped for pre-decoded images (frames per
    wall second, or per CPU second with ``cpu``)."""
    import vision_hover.datasets.replay as rp

    ds = read_dataset(root)
    images = [cv2.imdecode(np.fromfile(f.path, dtype=np.uint8), cv2.IMREAD_UNCHANGED) for f in ds.frames]

    start_cpu = [0.0]

    class Predecoded:
        def __init__(self, *_args, **_kw) -> None:
            self._it = iter(images)
            start_cpu[0] = time.process_time()  # where the replay's wall time starts

        def next(self):
            return next(self._it), None

        def close(self) -> None:
            pass

    original = rp.make_decoder
    rp.make_decoder = Predecoded
    try:
        with tempfile.TemporaryDirectory() as tmp:
            s = replay(ds, Path(tmp) / "out", progress=False)
            c = time.process_time() - start_cpu[0]
    finally:
        rp.make_decoder = original
    return s.frames / (c if cpu else s.wall_s)


def measure(root: Path, repeats: int) -> dict[str, Any]:
    decode_rate(root)  # warm the page cache
    r: dict[str, Any] = {
        "frames": len(read_dataset(root).frames),
        "decode_fps": statistics.median(decode_rate(root) for _ in range(repeats)),
        "pipeline_fps": statistics.median(pipeline_rate(root) for _ in range(repeats)),
        "process_fps": statistics.median(process_rate(root, True) for _ in range(repeats)),
        "process_serial_fps": statistics.median(process_rate(root, False) for _ in range(repeats)),
    }
    r["ratio_process_over_decode"] = r["process_fps"] / r["decode_fps"]
    r["process_cpu_ms_per_frame"] = 1e3 * statistics.median(process_cpu(root) for _ in range(repeats))
    r["decode_cpu_ms_per_frame"] = 1e3 / statistics.median(decode_rate(root, cpu=True) for _ in range(repeats))
    r["pipeline_cpu_ms_per_frame"] = 1e3 / statistics.median(pipeline_rate(root, cpu=True) for _ in range(repeats))
    slowest = max(r["pipeline_cpu_ms_per_frame"], r["process_cpu_ms_per_frame"] / 2)  # the filter is sequential
    r["cpu_bound_ratio"] = r["decode_cpu_ms_per_frame"] / slowest
    loadavg = Path("/proc/loadavg")
    r["load_average_1min"] = float(loadavg.read_text().split()[0]) if loadavg.exists() else None
    return r


def dataset_arguments(description: str, pelican_seconds: float) -> argparse.Namespace:
    """``--repeats``, ``--ci-seconds``, ``--pelican-seconds`` (the recordings of :func:`over_datasets`)."""
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--ci-seconds", type=float, default=20.0, help="0: skip the ci recording")
    parser.add_argument("--pelican-seconds", type=float, default=pelican_seconds,
                        help="0: skip the pelican recording")
    return parser.parse_args()


def over_datasets(measure, args: argparse.Namespace, sample_name: str) -> dict[str, dict]:
    """``measure(root, repeats)`` of the ci sample and of a ci and a pelican recording made here
    first (of ``args.ci_seconds`` and ``args.pelican_seconds``; 0: none), by dataset name."""
    from vision_hover.record import record
    from vision_hover.runner import prepare_scenario

    results = {sample_name: measure(SAMPLE, args.repeats)}
    tmp = Path(tempfile.mkdtemp())
    try:
        for profile, seconds in (("ci", args.ci_seconds), ("pelican", args.pelican_seconds)):
            if seconds > 0:
                prep = prepare_scenario("hover", [f"camera.profile={profile}", f"duration={seconds}"])
                record(prep, tmp / profile, progress=False)
                results[f"{profile} ({seconds:g} s)"] = measure(tmp / profile, args.repeats)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return results


def main() -> None:
    args = dataset_arguments(__doc__.splitlines()[0], pelican_seconds=3.0)
    results = over_datasets(measure, args, "ci (datasets/sample)")
    print(f"{'dataset':<22} {'frames':>6} {'decode/s':>9} {'filter/s':>9} {'process/s':>10} {'serial/s':>9} "
          f"{'ratio':>6} | CPU ms/frame: {'decode':>6} {'filter':>6} {'process':>7} {'bound':>6}")
    for name, r in results.items():
        print(f"{name:<22} {r['frames']:6d} {r['decode_fps']:9.0f} {r['pipeline_fps']:9.0f} {r['process_fps']:10.0f} "
              f"{r['process_serial_fps']:9.0f} {r['ratio_process_over_decode']:6.2f} | {'':13} "
              f"{r['decode_cpu_ms_per_frame']:6.2f} {r['pipeline_cpu_ms_per_frame']:6.2f} "
              f"{r['process_cpu_ms_per_frame']:7.2f} {r['cpu_bound_ratio']:6.2f}")
    print(f"load average during the run: {results[next(iter(results))]['load_average_1min']} on "
          f"{len(__import__('os').sched_getaffinity(0))} cores")
    print(json.dumps(results))


if __name__ == "__main__":
    main()
