"""Decoding a dataset's images ahead of the sequential filter.

:class:`ProcessDecoder` decodes in a helper process (forked, so it starts at once) into a ring
of shared-memory slots: the image bytes never cross a pipe, only (slot, reason) replies do, and
decoding runs on the second core without competing for the interpreter lock with the filter.
:class:`ThreadDecoder` (one thread) is the fallback where ``fork`` is unavailable;
:class:`InlineDecoder` decodes on demand. All three yield ``(image, None)`` or
``(None, reason)`` per frame, in order (:func:`vision_hover.datasets.reader.image_problem`).
"""

from __future__ import annotations

import contextlib
import multiprocessing as mp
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
    """Decode up to ``slots`` frames ahead in a forked helper process (module docstring)."""

    def __init__(self, frames: list[FrameRef], shape: tuple[int, int], slots: int = 8) -> None:
        self._frames, self._shape, self._slots = frames, shape, slots
        self._shm = shared_memory.SharedMemory(create=True, size=max(slots * shape[0] * shape[1], 1))
        self._ring = np.ndarray((slots, *shape), dtype=np.uint8, buffer=self._shm.buf)
        ctx = mp.get_context("fork")
        self._conn, child = ctx.Pipe()
        self._proc = ctx.Process(target=_worker, args=(self._ring, child), daemon=True)
        self._proc.start()
        child.close()
        self._next = 0
        for slot in range(min(slots, len(frames))):
            self._request(slot)

    def _request(self, slot: int) -> None:
        if self._next < len(self._frames):
            self._conn.send_bytes(f"{slot}\t{self._frames[self._next].path}".encode())
            self._next += 1

    def next(self) -> tuple[Array | None, str | None]:
        while not self._conn.poll(1.0):
            if not self._proc.is_alive():
                raise RuntimeError("the image decoding process ended unexpectedly")
        slot_text, reason = self._conn.recv_bytes().decode("utf-8").split("\t", 1)
        slot = int(slot_text)
        image = None if reason else self._ring[slot].copy()
        self._request(slot)
        return image, (reason or None)

    def close(self) -> None:
        with contextlib.suppress(BrokenPipeError, OSError):
            self._conn.send_bytes(b"")
        self._proc.join(timeout=5)
        if self._proc.is_alive():
            self._proc.terminate()
            self._proc.join()
        self._conn.close()
        del self._ring
        self._shm.close()
        self._shm.unlink()


def make_decoder(frames: list[FrameRef], shape: tuple[int, int], parallel: bool = True):
    """A decoder for ``frames``: a helper process where ``fork`` exists (else a thread), or
    inline decoding when ``parallel`` is False or there is next to nothing to decode."""
    if not parallel or len(frames) < 2:
        return InlineDecoder(frames, shape)
    if "fork" in mp.get_all_start_methods():
        return ProcessDecoder(frames, shape)
    return ThreadDecoder(frames, shape)
