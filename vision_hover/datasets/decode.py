"""Decoding a dataset's images ahead of the sequential filter.

:class:`SharedDecoder` hands the decoding to a long-lived helper process
(:mod:`vision_hover.datasets.decode_process`), into a ring of shared-memory slots. Nothing
crosses a pipe and nothing is pickled: a lock-guarded counter hands out frames, and the filter's
process takes any frame the helper has not claimed yet when it needs it -- so the helper decodes
on the second core while the filter is the slower part, and both cores decode when decoding is.
:class:`ThreadDecoder` (one thread) is the fallback where the helper cannot run (no ``fork`` or
``memfd``); :class:`InlineDecoder` decodes on demand. All three yield ``(image, None)`` or
``(None, reason)`` per frame, in order (:func:`vision_hover.datasets.images.image_problem`).
"""

from __future__ import annotations

from collections import deque
from concurrent.futures import Future, ThreadPoolExecutor

import numpy as np

from vision_hover.datasets import decode_process as dp
from vision_hover.datasets.images import decode_frame
from vision_hover.datasets.reader import FrameRef

Array = np.ndarray


def _decode(frame: FrameRef, shape: tuple[int, int]) -> tuple[Array | None, str | None]:
    return decode_frame(frame.path, shape)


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
    """Decode up to ``ahead`` frames ahead of the consumer on ``threads`` threads (a
    :class:`~concurrent.futures.ThreadPoolExecutor`; OpenCV releases the GIL while it decodes).

    Frames come back in order, each once: frame k is submitted after frame k - 1, and ``next``
    waits for the oldest one. A frame that cannot be read or decoded comes back as
    ``(None, reason)`` like any other (:func:`~vision_hover.datasets.images.decode_frame`); an
    exception the decode itself raises (none expected) is raised by ``next`` for that frame.
    :meth:`close` (in the consumer's ``finally``: after the last frame, an error or Ctrl-C) drops
    the frames not started and waits for the ones being decoded, so no thread outlives it."""

    def __init__(self, frames: list[FrameRef], shape: tuple[int, int], threads: int = 1, ahead: int = 8) -> None:
        if threads < 1 or ahead < 1:
            raise ValueError(f"need threads >= 1 and ahead >= 1 (got {threads}, {ahead})")
        self._frames, self._shape, self._ahead = frames, shape, ahead
        self._pool = ThreadPoolExecutor(max_workers=threads, thread_name_prefix="vision-hover-decode")
        self._queue: deque[Future] = deque()
        self._next = 0
        self._fill()

    def _fill(self) -> None:
        while self._next < len(self._frames) and len(self._queue) < self._ahead:
            self._queue.append(self._pool.submit(_decode, self._frames[self._next], self._shape))
            self._next += 1

    def next(self) -> tuple[Array | None, str | None]:
        future = self._queue.popleft()
        self._fill()  # keep the pool busy while this frame finishes
        return future.result()

    def close(self) -> None:
        self._queue.clear()
        self._pool.shutdown(wait=True, cancel_futures=True)


class SharedDecoder:
    """Decode up to ``ahead`` frames ahead in the decoding process, into shared memory (module
    docstring). Frames are claimed in order from a shared counter, by the helper or by this
    process: the frame needed next if the helper has not claimed it, and one further frame while
    waiting for the helper (at most ``ahead`` held here), so neither core idles. Claimed frames
    not yet taken lie within 2 ``ahead`` of the next one, so frame k uses ring slot k mod 2 ``ahead``."""

    def __init__(self, frames: list[FrameRef], shape: tuple[int, int], ahead: int = 8) -> None:
        self._frames, self._shape, self._ahead = frames, shape, ahead
        self._slots = 2 * ahead
        paths = [str(f.path) for f in frames]
        self._helper = dp.decode_process()
        try:
            self._block = self._helper.submit(paths, shape, self._slots, ahead)
        except RuntimeError:  # that process was stuck and is stopped: a fresh one
            self._helper = dp.decode_process()
            self._block = self._helper.submit(paths, shape, self._slots, ahead)
        self._next = 0
        self._here: dict[int, tuple[Array | None, str | None]] = {}  # decoded here ahead of need
        self.decoded_here = 0
        """Frames this process decoded itself."""

    @property
    def helper(self) -> dp.DecodeProcess:
        """The decoding process of this decoder's job."""
        return self._helper

    def _wait(self, sem) -> None:
        """Acquire ``sem`` (the lock, or a published frame); an error if the helper has died."""
        while not sem.acquire(timeout=1.0):
            if not self._helper.alive():
                raise RuntimeError("the image decoding process ended unexpectedly")

    def _claim(self, k: int | None = None) -> int | None:
        """Claim frame ``k`` (None: the next unclaimed frame) if nobody has; the frame or None."""
        c = self._block.counters
        self._wait(self._helper.lock)
        try:
            j = int(c[dp.NEXT])
            if j >= len(self._frames) or (k is not None and j != k):
                return None
            c[dp.NEXT] = j + 1
        finally:
            self._helper.lock.release()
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
        published = self._helper.published
        while not published.acquire(block=False):
            j = self._claim() if len(self._here) < self._ahead else None
            if j is not None:
                self._here[j] = self._decode_here(j)
                continue
            self._wait(published)
            break
        result = self._block.load(k % self._slots)
        self._helper.free.release()  # the helper may decode one more
        return result

    def close(self) -> None:
        """End the job and free this side's shared block. After the last frame the helper has
        nothing left to decode and answers by itself (the next job waits for that); closed
        early, the helper is waited for until it has stopped."""
        self._helper.finish(self._block, wait=self._next < len(self._frames))


AHEAD_BYTES = 8 << 20
"""How far the helper may decode ahead, in image bytes (8 to 64 frames; the ring holds twice
that): where the helper is the faster side, far enough that it is done before the filter's
last frames."""


def make_decoder(frames: list[FrameRef], shape: tuple[int, int], parallel: bool = True):
    """A decoder for ``frames``: the decoding process where the platform has it (else a thread),
    or inline decoding when ``parallel`` is False or there is next to nothing to decode."""
    if not parallel or len(frames) < 2:
        return InlineDecoder(frames, shape)
    if dp.supported():
        return SharedDecoder(frames, shape, ahead=max(8, min(64, AHEAD_BYTES // (shape[0] * shape[1]))))
    return ThreadDecoder(frames, shape)
