"""Decoding a dataset's images ahead of the sequential filter.

:class:`ProcessDecoder` decodes in two helper processes (forked, so they start at once) into a
ring of shared-memory slots inherited from the parent. The image bytes never cross a pipe: only
short text messages do (slot and path out, slot and reason back), so nothing is pickled. The
helpers decode on the second core without competing with the filter for the interpreter lock,
and two of them also use the time the filter leaves free on its own core.
:class:`ThreadDecoder` (one thread) is the fallback where ``fork`` is unavailable;
:class:`InlineDecoder` decodes on demand. All three yield ``(image, None)`` or
``(None, reason)`` per frame, in order (:func:`vision_hover.datasets.reader.image_problem`).
"""

from __future__ import annotations

import contextlib
import multiprocessing as mp
import signal
from collections import deque
from concurrent.futures import Future, ThreadPoolExecutor
from multiprocessing import shared_memory
from pathlib import Path

import numpy as np

from vision_hover.datasets.reader import FrameRef, image_problem

Array = np.ndarray


class InlineDecoder:
    """Decode each frame when it is asked for."""

    def __init__(self, frames: list[FrameRef], shape: tuple[int, int]) -> None:
        self._frames, self._shape, self._next = frames, shape, 0

    def next(self) -> tuple[Array | None, str | None]:
        frame = self._frames[self._next]
        self._next += 1
        return image_problem(frame, self._shape)

    def close(self) -> None:
        pass


class ThreadDecoder:
    """Decode ``lookahead`` frames ahead on one thread."""

    def __init__(self, frames: list[FrameRef], shape: tuple[int, int], lookahead: int = 8) -> None:
        self._frames, self._shape, self._lookahead = frames, shape, lookahead
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="decode")
        self._queue: deque[Future] = deque()
        self._next = 0
        self._fill()

    def _fill(self) -> None:
        while self._next < len(self._frames) and len(self._queue) < self._lookahead:
            self._queue.append(self._pool.submit(image_problem, self._frames[self._next], self._shape))
            self._next += 1

    def next(self) -> tuple[Array | None, str | None]:
        result = self._queue.popleft().result()
        self._fill()
        return result

    def close(self) -> None:
        for f in self._queue:
            f.cancel()
        self._pool.shutdown(wait=True)


def _worker(ring: Array, conn) -> None:
    """Helper process (forked: ``ring`` is the parent's shared mapping): decode 'slot<TAB>path'
    requests into the ring, reply 'slot<TAB>reason' (empty: decoded), until an empty request."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle; it closes us
    shape = ring.shape[1:]
    while True:
        request = conn.recv_bytes().decode("utf-8")
        if not request:
            break
        slot_text, path = request.split("\t", 1)
        slot = int(slot_text)
        try:
            image, reason = image_problem(FrameRef(0, Path(path), ""), shape)
        except Exception as exc:  # reported to the parent as this frame's problem
            image, reason = None, f"image '{Path(path).name}' cannot be decoded ({exc})"
        if image is not None:
            ring[slot] = image
        conn.send_bytes(f"{slot}\t{reason or ''}".encode())


class ProcessDecoder:
    """Decode up to ``slots`` frames ahead in ``helpers`` forked helper processes (module
    docstring); frame k goes to helper k mod helpers, replies are read back in frame order."""

    def __init__(self, frames: list[FrameRef], shape: tuple[int, int], slots: int = 8, helpers: int = 2) -> None:
        self._frames, self._shape = frames, shape
        helpers = max(1, min(helpers, slots))
        slots = helpers * max(1, slots // helpers)
        self._shm = shared_memory.SharedMemory(create=True, size=max(slots * shape[0] * shape[1], 1))
        self._ring = np.ndarray((slots, *shape), dtype=np.uint8, buffer=self._shm.buf)
        ctx = mp.get_context("fork")
        self._conns, self._procs = [], []
        for _ in range(helpers):
            conn, child = ctx.Pipe()
            proc = ctx.Process(target=_worker, args=(self._ring, child), daemon=True)
            proc.start()
            child.close()
            self._conns.append(conn)
            self._procs.append(proc)
        self._slots, self._next, self._done = slots, 0, 0
        for _ in range(min(slots, len(frames))):
            self._request()

    def _request(self) -> None:
        if self._next < len(self._frames):
            k = self._next
            self._conns[k % len(self._conns)].send_bytes(f"{k % self._slots}\t{self._frames[k].path}".encode())
            self._next += 1

    def next(self) -> tuple[Array | None, str | None]:
        helper = self._done % len(self._conns)
        conn, proc = self._conns[helper], self._procs[helper]
        while not conn.poll(1.0):
            if not proc.is_alive():
                raise RuntimeError("an image decoding process ended unexpectedly")
        slot_text, reason = conn.recv_bytes().decode("utf-8").split("\t", 1)
        image = None if reason else self._ring[int(slot_text)].copy()
        self._done += 1
        self._request()
        return image, (reason or None)

    def close(self) -> None:
        for conn in self._conns:
            with contextlib.suppress(BrokenPipeError, OSError):
                conn.send_bytes(b"")
        for proc in self._procs:
            proc.join(timeout=5)
            if proc.is_alive():
                proc.terminate()
                proc.join()
        for conn in self._conns:
            conn.close()
        del self._ring
        self._shm.close()
        self._shm.unlink()


PARALLEL_MIN_PIXELS = 100_000
"""Images smaller than this decode inline: a 188x120 PNG decodes in ~0.25 ms, less than handing it
over from a helper costs (benchmarks/bench_datasets.py: ``process`` at the ``ci`` profile ran at
0.36 of the bare decode rate inline against 0.30 with the helpers; at 752x480, 0.81 against 1.26)."""


def make_decoder(frames: list[FrameRef], shape: tuple[int, int], parallel: bool = True):
    """A decoder for ``frames``: helper processes where ``fork`` exists (else a thread), or
    inline decoding when ``parallel`` is False, the images are small (:data:`PARALLEL_MIN_PIXELS`)
    or there is next to nothing to decode."""
    if not parallel or len(frames) < 2 or shape[0] * shape[1] < PARALLEL_MIN_PIXELS:
        return InlineDecoder(frames, shape)
    if "fork" in mp.get_all_start_methods():
        return ProcessDecoder(frames, shape)
    return ThreadDecoder(frames, shape)
