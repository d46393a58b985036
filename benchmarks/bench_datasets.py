"""Offline processing throughput against the bare image-decode rate on the same files.

    python benchmarks/bench_datasets.py [--repeats 3] [--ci-seconds 20] [--pelican-seconds 3]

For each dataset (the 3 s ci sample in datasets/sample, and a ci and a pelican recording made
here first), all in one run on the same machine, files warm in the page cache:

- decode: frames/s of a bare single-threaded ``np.fromfile`` + ``cv2.imdecode`` loop;
- pipeline: frames/s of the onboard pipeline alone on pre-decoded images (all events);
- process: frames/s of ``replay`` (what ``vision-hover process`` runs: images decoded by the
  decoding process and by the filter's process, see ``decode.SharedDecoder``, estimates written;
  timed from the job's start, after the set-up, see ``replay.warm_up``), and serial (decode
  inline, one core). As in ``vision-hover process``, the decoding process is started first thing,
  before the heavy imports (``decode_process``);
- ratio: process / decode, wall clock (the target is >= 0.9);
- CPU split of ``process``: CPU seconds per frame of the filter's process (its own decodes
  included) and of the helper, and the bound they set on two free cores, bare decode CPU over
  max(pipeline alone, (filter + helper) / 2) CPU (``cpu_bound_ratio``): what the wall-clock
  ratio becomes when no other load competes for the two cores.

Medians over repeats; ratios are the figures to compare across machines.
"""

from __future__ import annotations

from vision_hover.datasets import decode_process

decode_process.start_decode_process()  # first thing, as `vision-hover process` does

import argparse  # noqa: E402
import json  # noqa: E402
import resource  # noqa: E402
import shutil  # noqa: E402
import statistics  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import cv2  # noqa: E402
import numpy as np  # noqa: E402

from vision_hover.datasets.reader import read_dataset  # noqa: E402
from vision_hover.datasets.replay import replay  # noqa: E402

SAMPLE = Path(__file__).resolve().parents[1] / "datasets" / "sample"


def decode_rate(root: Path, cpu: bool = False) -> float:
    """Bare decode: frames per wall second (or per CPU second with ``cpu``)."""
    frames = read_dataset(root).frames
    t0, c0 = time.perf_counter(), time.process_time()
    for f in frames:
        cv2.imdecode(np.fromfile(f.path, dtype=np.uint8), cv2.IMREAD_UNCHANGED)
    return len(frames) / ((time.process_time() - c0) if cpu else (time.perf_counter() - t0))


def _cpu(who: int) -> float:
    r = resource.getrusage(who)
    return r.ru_utime + r.ru_stime


def process_cpu_split(root: Path) -> tuple[float, float]:
    """CPU seconds per frame of the filter process (from the job's start) and of the decoding
    process in ``process``."""
    import vision_hover.datasets.replay as rp

    ds = read_dataset(root)
    start: dict[str, object] = {}
    original = rp.make_decoder

    def make_decoder(*args, **kw):
        start["cpu"] = _cpu(resource.RUSAGE_SELF)
        decoder = original(*args, **kw)
        start["helper"] = decoder.helper  # submitted: its CPU time is that at the end of its last job
        start["helper_cpu"] = decoder.helper.cpu_s
        return decoder

    rp.make_decoder = make_decoder
    try:
        with tempfile.TemporaryDirectory() as tmp:
            s = replay(ds, Path(tmp) / "out", progress=False, parallel=True)
            filter_cpu = _cpu(resource.RUSAGE_SELF) - start["cpu"]
    finally:
        rp.make_decoder = original
    helper = start["helper"]
    helper.wait_idle()
    return filter_cpu / s.frames, (helper.cpu_s - start["helper_cpu"]) / s.frames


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


def measure(root: Path, repeats: int) -> dict[str, float]:
    decode_rate(root)  # warm the page cache
    r = {
        "frames": len(read_dataset(root).frames),
        "decode_fps": statistics.median(decode_rate(root) for _ in range(repeats)),
        "pipeline_fps": statistics.median(pipeline_rate(root) for _ in range(repeats)),
        "process_fps": statistics.median(process_rate(root, True) for _ in range(repeats)),
        "process_serial_fps": statistics.median(process_rate(root, False) for _ in range(repeats)),
    }
    r["ratio_process_over_decode"] = r["process_fps"] / r["decode_fps"]
    splits = [process_cpu_split(root) for _ in range(repeats)]
    r["filter_cpu_ms_per_frame"] = 1e3 * statistics.median(a for a, _ in splits)
    r["helper_cpu_ms_per_frame"] = 1e3 * statistics.median(b for _, b in splits)
    r["decode_cpu_ms_per_frame"] = 1e3 / statistics.median(decode_rate(root, cpu=True) for _ in range(repeats))
    r["pipeline_cpu_ms_per_frame"] = 1e3 / statistics.median(pipeline_rate(root, cpu=True) for _ in range(repeats))
    f, h = r["filter_cpu_ms_per_frame"], r["helper_cpu_ms_per_frame"]
    slowest = max(r["pipeline_cpu_ms_per_frame"], (f + h) / 2)  # the filter is sequential; decoding is shared
    r["cpu_bound_ratio"] = r["decode_cpu_ms_per_frame"] / slowest
    loadavg = Path("/proc/loadavg")
    r["load_average_1min"] = float(loadavg.read_text().split()[0]) if loadavg.exists() else None
    return r


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--ci-seconds", type=float, default=20.0, help="0: skip the ci recording")
    parser.add_argument("--pelican-seconds", type=float, default=3.0, help="0: skip the pelican recording")
    args = parser.parse_args()
    results = {"ci (datasets/sample)": measure(SAMPLE, args.repeats)}
    from vision_hover.record import record
    from vision_hover.runner import prepare_scenario

    tmp = Path(tempfile.mkdtemp())
    try:
        for profile, seconds in (("ci", args.ci_seconds), ("pelican", args.pelican_seconds)):
            if seconds > 0:
                prep = prepare_scenario("hover", [f"camera.profile={profile}", f"duration={seconds}"])
                record(prep, tmp / profile, progress=False)
                results[f"{profile} ({seconds:g} s)"] = measure(tmp / profile, args.repeats)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    print(f"{'dataset':<22} {'frames':>6} {'decode/s':>9} {'filter/s':>9} {'process/s':>10} {'serial/s':>9} "
          f"{'ratio':>6} | CPU ms/frame: {'decode':>6} {'filter':>6} {'helper':>6} {'bound':>6}")
    for name, r in results.items():
        print(f"{name:<22} {r['frames']:6d} {r['decode_fps']:9.0f} {r['pipeline_fps']:9.0f} {r['process_fps']:10.0f} "
              f"{r['process_serial_fps']:9.0f} {r['ratio_process_over_decode']:6.2f} | {'':13} "
              f"{r['decode_cpu_ms_per_frame']:6.2f} {r['filter_cpu_ms_per_frame']:6.2f} "
              f"{r['helper_cpu_ms_per_frame']:6.2f} {r['cpu_bound_ratio']:6.2f}")
    print(f"load average during the run: {results[next(iter(results))]['load_average_1min']} on "
          f"{len(__import__('os').sched_getaffinity(0))} cores")
    print(json.dumps(results))


if __name__ == "__main__":
    main()
