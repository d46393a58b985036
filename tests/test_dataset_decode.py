"""The three image decoders (shared helper process, thread, inline) deliver the same images and
the same problems, in order, whichever process decodes each frame; the decoding process serves
job after job, survives nothing it should not (a dead parent, Ctrl-C) and leaves nothing behind."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from vision_hover.datasets import decode_process as dp
from vision_hover.datasets import layout
from vision_hover.datasets.decode import InlineDecoder, SharedDecoder, ThreadDecoder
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
    pid = d._helper.proc.pid
    results.append([time.sleep(0.01) or d.next() for _ in frames])
    d.close()
    assert d.decoded_here == 0 and d._helper.wait_idle(timeout=5)
    # ... and this process takes over the frames the helper has not claimed (here: it stopped)
    d = SharedDecoder(frames, shape, ahead=2)
    with d._helper.lock:
        d._block.counters[dp.STOP] = 1
    results.append([d.next() for _ in frames])
    d.close()
    assert d.decoded_here >= len(frames) - 2
    # closed before the last frame, close waits until the helper has stopped; the same process
    # serves every job
    d = SharedDecoder(frames, shape, ahead=2)
    early = [d.next() for _ in range(5)]
    d.close()
    assert d._helper._unanswered == 0 and d._helper.proc.pid == pid and d._helper.alive()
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


def _gone(pid: int) -> bool:
    """No such process, or only its zombie left for whoever reaps orphans here."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    stat = Path(f"/proc/{pid}/stat")
    return stat.exists() and stat.read_text().rsplit(")", 1)[1].split()[0] == "Z"


def _shm_entries() -> set[str]:
    shm = Path("/dev/shm")
    return {p.name for p in shm.iterdir()} if shm.is_dir() else set()


_INTERRUPTED = """
import os, signal, sys
from pathlib import Path
from vision_hover.datasets.decode import SharedDecoder
from vision_hover.datasets.reader import read_dataset
frames = read_dataset(Path(sys.argv[1])).frames
d = SharedDecoder(frames, (120, 188), ahead=2)
print(d._helper.proc.pid, flush=True)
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
    the helper ends with the parent; the shared memory (a memfd) leaves nothing in /dev/shm."""
    before = _shm_entries()
    proc = subprocess.run([sys.executable, "-c", _INTERRUPTED, str(SAMPLE)], capture_output=True, text=True,
                          timeout=60, start_new_session=True)
    pid = int(proc.stdout)
    assert proc.returncode != 0 and proc.stderr.count("Traceback") == 1 and "KeyboardInterrupt" in proc.stderr
    assert _shm_entries() <= before
    assert _gone(pid)


_KILLED = """
import os, signal, sys
from pathlib import Path
from vision_hover.datasets.decode import SharedDecoder
from vision_hover.datasets.reader import read_dataset
frames = read_dataset(Path(sys.argv[1])).frames
d = SharedDecoder(frames, (120, 188), ahead=2)
d.next()
print(d._helper.proc.pid, flush=True)
os.kill(os.getpid(), signal.SIGKILL)  # no clean-up at all
"""


def test_helper_ends_by_itself_when_the_parent_is_killed():
    proc = subprocess.run([sys.executable, "-c", _KILLED, str(SAMPLE)], capture_output=True, text=True, timeout=60)
    pid = int(proc.stdout)
    deadline = time.monotonic() + 10
    while not _gone(pid) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert _gone(pid) and "Traceback" not in proc.stderr


def test_a_dead_helper_is_an_error_not_a_hang_and_is_replaced():
    frames = read_dataset(SAMPLE).frames
    d = SharedDecoder(frames, (120, 188), ahead=2)
    d.next()
    d._helper.proc.kill()
    d._helper.proc.join()
    with pytest.raises(RuntimeError, match="decoding process ended unexpectedly"):
        for _ in frames:
            d.next()
    d.close()
    fresh = SharedDecoder(frames, (120, 188), ahead=2)
    assert fresh._helper is not d._helper and fresh._helper.alive()
    images = [fresh.next()[0] for _ in frames]
    fresh.close()
    assert all(img is not None and img.shape == (120, 188) for img in images)


_EARLY = """
import sys
from vision_hover.datasets.decode_process import _PROCESSES, start_decode_process
start_decode_process()
assert "numpy" not in sys.modules and "cv2" not in sys.modules  # forked from a bare interpreter
from pathlib import Path
from vision_hover.datasets.decode import SharedDecoder
from vision_hover.datasets.reader import read_dataset
frames = read_dataset(Path(sys.argv[1])).frames
d = SharedDecoder(frames, (120, 188))
images = [d.next() for _ in frames]
d.close()
assert d._helper is _PROCESSES[0] and d._helper.wait_idle(timeout=5) and d._helper.cpu_s > 0
print(d.decoded_here, len(frames), sum(img is not None for img, _ in images))
"""


def test_decoding_process_started_early_serves_later_jobs():
    """:func:`start_decode_process` forks before numpy is imported; the decoders use that process."""
    proc = subprocess.run([sys.executable, "-c", _EARLY, str(SAMPLE)], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    here, n, decoded = map(int, proc.stdout.split())
    assert decoded == n == 91 and here < n  # the helper decoded some of them


def test_a_stuck_helper_is_stopped_and_replaced(monkeypatch):
    """A helper that never answers its last job (here: stopped with SIGSTOP) is killed when the
    next job would wait for it, and the next decoder gets a fresh process."""
    monkeypatch.setattr(dp, "IDLE_TIMEOUT_S", 0.5)
    frames = read_dataset(SAMPLE).frames[:20]
    d = SharedDecoder(frames, (120, 188), ahead=2)
    stuck = d.helper
    time.sleep(0.3)  # it has decoded its two frames ahead and waits for a free slot
    os.kill(stuck.proc.pid, signal.SIGSTOP)
    images = [d.next()[0] for _ in frames]  # this process decodes what the helper cannot
    d.close()
    fresh = SharedDecoder(frames, (120, 188), ahead=2)
    try:
        assert fresh.helper is not stuck and not stuck.proc.is_alive() and fresh.helper.alive()
        assert all(np.array_equal(a, fresh.next()[0]) for a in images)
    finally:
        fresh.close()
