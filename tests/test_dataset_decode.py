"""Decoding ahead of the filter (:mod:`vision_hover.datasets.decode`): the thread pool and the inline
decoder deliver the same images and the same problems, every frame once and in order, whatever the
consumer's pace; a decode that raises surfaces at its frame; closing early (an error, Ctrl-C)
leaves no decoding thread behind."""

from __future__ import annotations

import shutil
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from vision_hover.datasets import decode, layout
from vision_hover.datasets.decode import InlineDecoder, ThreadDecoder, make_decoder
from vision_hover.datasets.reader import read_dataset

SAMPLE = Path(__file__).resolve().parents[1] / "datasets" / "sample"
SHAPE = (120, 188)


def _same(a: np.ndarray | None, b: np.ndarray | None) -> bool:
    """Both missing, or equal images (np.array_equal's answer for None: equal to None only)."""
    return (a is None and b is None) or (a is not None and b is not None and np.array_equal(a, b))


def _decode_threads() -> list[threading.Thread]:
    return [t for t in threading.enumerate() if t.name.startswith("vision-hover-decode")]


def test_decoders_agree_on_images_and_problems(tmp_path):
    ds_dir = tmp_path / "ds"
    shutil.copytree(SAMPLE, ds_dir, ignore=shutil.ignore_patterns("estimates"))
    frames = read_dataset(ds_dir).frames[:30]
    frames[7].path.write_bytes(b"\x89PNG\r\n\x1a\n garbage")
    frames[12].path.unlink()
    results = []
    for make in (InlineDecoder, lambda f, s: ThreadDecoder(f, s, threads=1),
                 lambda f, s: ThreadDecoder(f, s, threads=2, ahead=3)):
        d = make(frames, SHAPE)
        results.append([d.next() for _ in frames])
        d.close()
    ref = results[0]
    assert ref[7][0] is None and ref[7][1] == f"image '{frames[7].path.name}' is corrupt (cannot be decoded)"
    img, missing = ref[12]
    assert img is None and missing is not None and missing.startswith(f"image '{frames[12].path.name}' cannot be read")
    assert all(img is not None and img.shape == SHAPE and img.dtype == np.uint8 for k, (img, _) in enumerate(ref)
               if k not in (7, 12))
    for other in results[1:]:
        for (a, ra), (b, rb) in zip(ref, other, strict=True):
            assert ra == rb
            assert _same(a, b)
    assert layout.CAM_IMAGES in str(frames[0].path)
    assert not _decode_threads()


@pytest.mark.parametrize("threads", [1, 2])
def test_every_frame_once_in_order_at_any_pace(threads):
    """A consumer of uneven speed (sometimes slower than the pool, sometimes faster): every frame
    comes back once, in order, equal to the inline decode."""
    frames = read_dataset(SAMPLE).frames
    inline = InlineDecoder(frames, SHAPE)
    reference = [inline.next()[0] for _ in frames]
    delays = np.random.default_rng(threads).exponential(3e-4, len(frames))
    d = ThreadDecoder(frames, SHAPE, threads=threads, ahead=2)
    got = []
    for delay in delays:
        got.append(d.next()[0])
        time.sleep(delay)
    d.close()
    assert all(_same(a, b) for a, b in zip(reference, got, strict=True))
    assert not _decode_threads()


def test_a_decode_that_raises_surfaces_at_its_frame(monkeypatch):
    frames = read_dataset(SAMPLE).frames[:10]
    original = decode._decode

    def failing(frame, shape):
        if frame is frames[4]:
            raise MemoryError("no room")
        return original(frame, shape)

    monkeypatch.setattr(decode, "_decode", failing)
    d = ThreadDecoder(frames, SHAPE, threads=2, ahead=4)
    try:
        assert all(d.next()[0] is not None for _ in range(4))
        with pytest.raises(MemoryError, match="no room"):
            d.next()
    finally:
        d.close()
    assert not _decode_threads()


def test_make_decoder():
    frames = read_dataset(SAMPLE).frames
    assert isinstance(make_decoder(frames, SHAPE, parallel=False), InlineDecoder)
    assert isinstance(make_decoder(frames[:1], SHAPE), InlineDecoder)
    d = make_decoder(frames, SHAPE)
    assert isinstance(d, ThreadDecoder)
    d.close()
    with pytest.raises(ValueError, match="threads >= 1"):
        ThreadDecoder(frames, SHAPE, threads=0)


_INTERRUPTED = """
import os, signal, sys, threading
signal.signal(signal.SIGINT, signal.default_int_handler)  # Ctrl-C raises, even if started with SIGINT ignored
from pathlib import Path
from vision_hover.datasets.decode import ThreadDecoder
from vision_hover.datasets.reader import read_dataset
frames = read_dataset(Path(sys.argv[1])).frames
d = ThreadDecoder(frames, (120, 188), threads=2, ahead=8)
try:
    try:
        for k in range(len(frames)):
            d.next()
            if k == 5:
                os.kill(os.getpid(), signal.SIGINT)  # Ctrl-C
    finally:
        d.close()
finally:
    print(sum(t.name.startswith("vision-hover-decode") for t in threading.enumerate()), flush=True)
"""


def test_ctrl_c_stops_the_pool():
    """Ctrl-C while frames are being decoded ahead: one KeyboardInterrupt, the pool closed, no
    decoding thread left, the interpreter exits."""
    proc = subprocess.run([sys.executable, "-c", _INTERRUPTED, str(SAMPLE)], capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode != 0 and proc.stderr.count("Traceback") == 1 and "KeyboardInterrupt" in proc.stderr
    assert proc.stdout.split() == ["0"]
