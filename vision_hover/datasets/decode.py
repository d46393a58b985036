"""Decoding a dataset's images ahead of the sequential filter.

:class:`SharedDecoder` decodes in one helper process (forked, so it starts at once) into a ring
of shared-memory slots inherited from the parent. Nothing crosses a pipe and nothing is pickled:
a lock-guarded counter hands out frames, and the filter's process takes any frame the helper has
not claimed yet when it needs it -- so the helper decodes on the second core while the filter is
the slower part, and both cores decode when decoding is. :class:`ThreadDecoder` (one thread) is
the fallback where ``fork`` is unavailable; :class:`InlineDecoder` decodes on demand. All three
yield ``(image, None)`` or ``(None, reason)`` per frame, in order
(:func:`vision_hover.datasets.reader.image_problem`).
"""

from __future__ import annotations

import multiprocessing as mp
import signal
from collections import deque
from concurrent.futures import Future, ThreadPoolExecutor
from multiprocessing import shared_memory

import numpy as np

from vision_hover.datasets.reader import FrameRef, image_problem

Array = np.ndarray


def _decode(frame: FrameRef, shape: tuple[int, int]) -> tuple[Array | None, str | None]:
    try:
        return image_problem(frame, shape)
    except Exception as exc:  # reported as this frame's problem
        return None, f"image '{frame.path.name}' cannot be decoded ({exc})"


class InlineDecoder:
    """Decode each frame when it is asked for."""

    def __init__(self, frames: list[FrameRef], shape: tuple[int, int]) -> None:
        self._frames, self._shape, self._next = frames, shape, 0

    def next(self) -> tuple[Array | None, str | None]:
        frame = self._frames[self._next]
        self._next += 1
        return _decode(frame, self._shape)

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
            self._queue.append(self._pool.submit(_decode, self._frames[self._next], self._shape))
            self._next += 1

    def next(self) -> tuple[Array | None, str | None]:
        result = self._queue.popleft().result()
        self._fill()
        return result

    def close(self) -> None:
        for f in self._queue:
            f.cancel()
        self._pool.shutdown(wait=True)


REASON_BYTES = 480
"""Room for one frame's problem text in the shared block (UTF-8, cut to fit)."""


class _SharedBlock:
    """The shared-memory block of :class:`SharedDecoder`: counters (next frame to claim, stop
    flag), per ring slot the problem text of the frame it holds (length + 1 in
    byte 0; 0: decoded), and the ring of images."""

    def __init__(self, slots: int, shape: tuple[int, int]) -> None:
        h, w = shape
        self.shm = shared_memory.SharedMemory(create=True, size=16 + slots * (REASON_BYTES + h * w))
        buf, off = self.shm.buf, 16
        self.counters = np.ndarray((2,), np.int64, buf)
        self.reasons = np.ndarray((slots, REASON_BYTES), np.uint8, buf, offset=off)
        self.ring = np.ndarray((slots, h, w), np.uint8, buf, offset=off + slots * REASON_BYTES)
        self.counters[:] = 0

    def store(self, slot: int, image: Array | None, reason: str | None) -> None:
        if image is not None:
            self.ring[slot] = image
            self.reasons[slot, 0] = 0
        else:
            text = (reason or "").encode("utf-8")[: REASON_BYTES - 2]
            self.reasons[slot, 0] = len(text) + 1
            self.reasons[slot, 1:1 + len(text)] = np.frombuffer(text, np.uint8)

    def load(self, slot: int) -> tuple[Array | None, str | None]:
        n = int(self.reasons[slot, 0])
        if n:
            return None, self.reasons[slot, 1:n].tobytes().decode("utf-8", errors="replace")
        return self.ring[slot].copy(), None

    def release(self) -> None:
        del self.counters, self.reasons, self.ring
        self.shm.close()
        self.shm.unlink()


_NEXT, _STOP = range(2)


def _helper(frames: list[FrameRef], shape: tuple[int, int], block: _SharedBlock, lock, free, published) -> None:
    """The forked helper: take a free ring slot (``free``), claim the next unclaimed frame, decode
    it into its slot and post ``published``; until every frame is claimed or the stop flag is set."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle; it stops us
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})  # held since the fork: now dropped
    slots, c = len(block.reasons), block.counters
    while True:
        free.acquire()
        with lock:
            k = int(c[_NEXT])
            if c[_STOP] or k >= len(frames):
                return
            c[_NEXT] = k + 1
        block.store(k % slots, *_decode(frames[k], shape))
        published.release()


class SharedDecoder:
    """Decode up to ``ahead`` frames ahead in one forked helper process, into shared memory
    (module docstring). Frames are claimed in order from a shared counter, by the helper or by
    this process: the frame needed next if the helper has not claimed it, and one further frame
    while waiting for the helper (at most ``ahead`` held here), so neither core idles. Claimed
    frames not yet taken lie within 2 ``ahead`` of the next one, so frame k uses ring slot
    k mod 2 ``ahead``."""

    def __init__(self, frames: list[FrameRef], shape: tuple[int, int], ahead: int = 8) -> None:
        self._frames, self._shape, self._ahead = frames, shape, ahead
        self._slots = 2 * ahead
        self._block = _SharedBlock(self._slots, shape)
        ctx = mp.get_context("fork")
        self._lock = ctx.Lock()
        self._free = ctx.Semaphore(ahead)  # frames the helper may decode ahead
        self._published = ctx.Semaphore(0)  # frames the helper stored and this process has not taken
        self._proc = ctx.Process(target=_helper, daemon=True,
                                 args=(frames, shape, self._block, self._lock, self._free, self._published))
        blocked = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})  # the helper starts with Ctrl-C held
        try:
            self._proc.start()
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, blocked)
        self._next = 0
        self._here: dict[int, tuple[Array | None, str | None]] = {}  # decoded here ahead of need
        self.decoded_here = 0
        """Frames this process decoded itself."""

    def _wait(self, sem) -> None:
        """Acquire ``sem`` (the lock, or a published frame); an error if the helper has died."""
        while not sem.acquire(timeout=1.0):
            if not self._proc.is_alive():
                raise RuntimeError("the image decoding process ended unexpectedly")

    def _claim(self, k: int | None = None) -> int | None:
        """Claim frame ``k`` (None: the next unclaimed frame) if nobody has; the frame or None."""
        c = self._block.counters
        self._wait(self._lock)
        try:
            j = int(c[_NEXT])
            if j >= len(self._frames) or (k is not None and j != k):
                return None
            c[_NEXT] = j + 1
        finally:
            self._lock.release()
        return j

    def _decode_here(self, k: int) -> tuple[Array | None, str | None]:
        self.decoded_here += 1
        return _decode(self._frames[k], self._shape)

    def next(self) -> tuple[Array | None, str | None]:
        k = self._next
        self._next = k + 1
        if k in self._here:
            return self._here.pop(k)
        if self._claim(k) is not None:
            return self._decode_here(k)
        # the helper has claimed frame k: it is the next one it publishes
        while not self._published.acquire(block=False):
            j = self._claim() if len(self._here) < self._ahead else None
            if j is not None:
                self._here[j] = self._decode_here(j)
                continue
            self._wait(self._published)
            break
        result = self._block.load(k % self._slots)
        self._free.release()  # the helper may decode one more
        return result

    def close(self) -> None:
        """Stop the helper and free the shared block. After the last frame the helper has nothing
        left to decode and ends by itself: its exit (3-4 ms, unmapping its forked copy of this
        process) runs on its own core, not waited for here; multiprocessing reaps it (at the next
        process start, or at interpreter exit). Closed early, the helper is waited for."""
        locked = self._lock.acquire(timeout=1.0)  # not if the helper died holding it
        self._block.counters[_STOP] = 1
        if locked:
            self._lock.release()
        self._free.release()  # wake the helper if it waits for a slot
        if self._next < len(self._frames):
            self._proc.join(timeout=5)
            if self._proc.is_alive():
                self._proc.terminate()
                self._proc.join()
        self._block.release()


AHEAD_BYTES = 8 << 20
"""How far the helper may decode ahead, in image bytes (8 to 64 frames; the ring holds twice
that): far enough that it finishes -- and has exited -- before the filter's last frames."""


def make_decoder(frames: list[FrameRef], shape: tuple[int, int], parallel: bool = True):
    """A decoder for ``frames``: a helper process where ``fork`` exists (else a thread), or
    inline decoding when ``parallel`` is False or there is next to nothing to decode."""
    if not parallel or len(frames) < 2:
        return InlineDecoder(frames, shape)
    if "fork" in mp.get_all_start_methods():
        return SharedDecoder(frames, shape, ahead=max(8, min(64, AHEAD_BYTES // (shape[0] * shape[1]))))
    return ThreadDecoder(frames, shape)
