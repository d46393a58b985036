"""``process`` throughput with each way of decoding images ahead of the filter, in one run.

    python benchmarks/bench_decoders.py [--repeats 3] [--ci-seconds 20] [--pelican-seconds 6]

Datasets: the 3 s ci sample (188x120) in datasets/sample, and a ci and a pelican (752x480)
recording made here first. Per dataset, files warm in the page cache, the replay of
``vision-hover process`` (:func:`~vision_hover.datasets.replay.replay`, timed from the decoder's
start to the last estimate written) with each decoder, the decoders taking turns within each
repeat so that a change of load on the machine hits them alike; frames per wall second, median
over repeats, and its ratio to the bare single-threaded decode rate (``np.fromfile`` +
``cv2.imdecode``) of the same files.
"""

from __future__ import annotations

import json
import os
import statistics
import sys
import tempfile
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from vision_hover.datasets import decode
from vision_hover.datasets.reader import read_dataset

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_datasets import (  # type: ignore[import-not-found]  # through the sys.path entry above
    dataset_arguments,
    decode_rate,
    over_datasets,
)


def _decoders() -> dict[str, object]:
    """Name -> factory(frames, shape) of every decoder this tree has."""
    out: dict[str, object] = {
        "inline": decode.InlineDecoder,
        "threads=1": lambda f, s: decode.ThreadDecoder(f, s, threads=1),
        "threads=2": lambda f, s: decode.ThreadDecoder(f, s, threads=2),
    }
    if hasattr(decode, "SharedDecoder"):  # the forked decoding process, up to 0b0ef54
        out["shared process"] = lambda f, s: decode.make_decoder(f, s, True)
    return out


def process_rate(root: Path, factory) -> float:
    import vision_hover.datasets.replay as rp

    original = rp.make_decoder
    vars(rp).update(make_decoder=lambda frames, shape, parallel=True: factory(frames, shape))
    try:
        with tempfile.TemporaryDirectory() as tmp:
            s = rp.replay(read_dataset(root), Path(tmp) / "out", progress=False)
    finally:
        vars(rp).update(make_decoder=original)
    return s.frames / s.wall_s


def measure(root: Path, repeats: int) -> dict[str, object]:
    decoders = _decoders()
    decode_rate(root)  # warm the page cache
    process_rate(root, decoders["inline"])  # and the compiled kernels
    fps: dict[str, list[float]] = {name: [] for name in decoders}
    bare = []
    for _ in range(repeats):
        bare.append(decode_rate(root))
        for name, factory in decoders.items():
            fps[name].append(process_rate(root, factory))
    frame = read_dataset(root).frames[0]
    image = cv2.imdecode(np.fromfile(frame.path, dtype=np.uint8), cv2.IMREAD_UNCHANGED)
    if image is None:
        raise SystemExit(f"{frame.path}: not a decodable image")
    h, w = image.shape
    out: dict[str, Any] = {"size": f"{w}x{h}", "frames": len(read_dataset(root).frames),
                              "decode_fps": statistics.median(bare)}
    for name, values in fps.items():
        out[name] = {"fps": statistics.median(values), "ratio": statistics.median(values) / out["decode_fps"],
                     "all_fps": values}
    out["load_average_1min"] = float(Path("/proc/loadavg").read_text().split()[0])
    return out


def main() -> None:
    args = dataset_arguments(__doc__.splitlines()[0], pelican_seconds=6.0)
    results = over_datasets(measure, args, "ci sample")
    names = list(_decoders())
    print(f"{'dataset':<16} {'size':>8} {'frames':>6} {'decode/s':>9} " + " ".join(f"{n:>16}" for n in names))
    for key, r in results.items():
        cells = " ".join(f"{r[n]['fps']:8.0f} ({r[n]['ratio']:4.2f})" for n in names)
        print(f"{key:<16} {r['size']:>8} {r['frames']:6d} {r['decode_fps']:9.0f} {cells}")
    print(f"frames/s of process (ratio to the bare decode rate), median of {args.repeats}; "
          f"{len(os.sched_getaffinity(0))} cores, load average {results['ci sample']['load_average_1min']}")
    print(json.dumps(results))


if __name__ == "__main__":
    main()
