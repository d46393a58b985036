"""The three image decoders (shared helper process, thread, inline) deliver the same images and
the same problems, in order, whichever process decodes each frame; the helper is gone after close."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from vision_hover.datasets import layout
from vision_hover.datasets.decode import _STOP, InlineDecoder, SharedDecoder, ThreadDecoder
from vision_hover.datasets.reader import read_dataset

SAMPLE = Path(__file__).resolve().parents[1] / "datasets" / "sample"


def test_decoders_agree_on_images_and_problems(tmp_path):
    ds_dir = tmp_path / "ds"
    shutil.copytree(SAMPLE, ds_dir, ignore=shutil.ignore_patterns("estimates"))
    frames = read_dataset(ds_dir).frames[:30]
    frames[7].path.write_bytes(b"\x89PNG\r\n\x1a\n garbage")
    shape = (120, 188)
    results = []
    for cls in (InlineDecoder, ThreadDecoder):
        d = cls(frames, shape)
        results.append([d.next() for _ in frames])
        d.close()
    # the helper decodes every frame while the consumer is slow ...
    d = SharedDecoder(frames, shape)
    results.append([time.sleep(0.01) or d.next() for _ in frames])
    d.close()
    d._proc.join(timeout=5)  # after the last frame, close does not wait: the helper ends by itself
    assert d.decoded_here == 0 and d._proc.exitcode == 0
    # ... and this process takes over the frames the helper has not claimed (here: it stopped)
    d = SharedDecoder(frames, shape, ahead=2)
    with d._lock:
        d._block.counters[_STOP] = 1
    results.append([d.next() for _ in frames])
    d.close()
    d._proc.join(timeout=5)
    assert d.decoded_here >= len(frames) - 2 and d._proc.exitcode == 0
    # closed before the last frame, close waits for the helper to stop
    d = SharedDecoder(frames, shape, ahead=2)
    early = [d.next() for _ in range(5)]
    d.close()
    assert not d._proc.is_alive() and d._proc.exitcode == 0
    ref = results[0]
    assert ref[7][0] is None and "corrupt" in ref[7][1]
    assert all(img is not None and img.shape == shape and img.dtype == np.uint8 for k, (img, _) in enumerate(ref)
               if k != 7)
    for other in results[1:]:
        for (a, ra), (b, rb) in zip(ref, other, strict=True):
            assert ra == rb
            assert (a is None and b is None) or np.array_equal(a, b)
    assert all(np.array_equal(a, b) for (a, _), (b, _) in zip(ref[:5], early, strict=True))
    assert layout.CAM_IMAGES in str(frames[0].path)


def test_shared_decoder_in_order_when_both_processes_decode():
    """A consumer of uneven speed makes the helper and this process take frames in turn; every
    frame still comes back once, in order, equal to the inline decode (ring slots never collide)."""
    frames = read_dataset(SAMPLE).frames
    shape = (120, 188)
    inline = InlineDecoder(frames, shape)
    reference = [inline.next()[0] for _ in frames]
    delays = np.random.default_rng(0).exponential(3e-4, len(frames))
    d = SharedDecoder(frames, shape, ahead=2)
    got = []
    for delay in delays:
        got.append(d.next()[0])
        time.sleep(delay)
    d.close()
    assert 0 < d.decoded_here < len(frames)
    assert all(np.array_equal(a, b) for a, b in zip(reference, got, strict=True))


_INTERRUPTED = """
import os, signal, sys
from pathlib import Path
from vision_hover.datasets.decode import SharedDecoder
from vision_hover.datasets.reader import read_dataset
frames = read_dataset(Path(sys.argv[1])).frames
d = SharedDecoder(frames, (120, 188), ahead=2)
print(d._block.shm.name, d._proc.pid, flush=True)
try:
    for k in range(len(frames)):
        d.next()
        if k == 5:
            os.killpg(os.getpgid(0), signal.SIGINT)  # Ctrl-C: the whole foreground process group
finally:
    d.close()
"""


def test_ctrl_c_leaves_no_helper_and_no_shared_memory():
    """Ctrl-C reaches the helper too: it ignores it, the parent alone reports the interrupt, and
    closing ends the helper and releases the shared memory."""
    proc = subprocess.run([sys.executable, "-c", _INTERRUPTED, str(SAMPLE)], capture_output=True, text=True,
                          timeout=60, start_new_session=True)
    name, pid = proc.stdout.split()
    assert proc.returncode != 0 and proc.stderr.count("Traceback") == 1 and "KeyboardInterrupt" in proc.stderr
    assert not (Path("/dev/shm") / name).exists()
    with pytest.raises(ProcessLookupError):
        os.kill(int(pid), 0)
