"""Decoding a dataset's images ahead of the sequential filter.

OpenCV releases the GIL while it decodes an image (and numpy while it reads the file), so a thread
pool decodes on the other core while the filter runs: :class:`ThreadDecoder`, a bounded read-ahead
on a :class:`~concurrent.futures.ThreadPoolExecutor`. :class:`InlineDecoder` decodes on demand
(``process`` serial, tiny datasets). Both yield ``(image, None)`` or ``(None, reason)`` per frame,
in order (:func:`vision_hover.datasets.images.image_problem`). docs/datasets.md ("Throughput") has
the benchmark against the forked decoding process this replaced.
"""

from __future__ import annotations

from collections import deque
from concurrent.futures import Future, ThreadPoolExecutor

import numpy as np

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


AHEAD_BYTES = 8 << 20
"""How far the pool may decode ahead of the filter, in image bytes (8 to 64 frames: 23 at 752x480)."""

DECODE_THREADS = 2
"""Decoding threads of :func:`make_decoder`: at 752x480 decoding costs ~10x the filter per frame, so
both cores decode (docs/datasets.md, "Throughput")."""


def make_decoder(frames: list[FrameRef], shape: tuple[int, int], parallel: bool = True,
                 threads: int = DECODE_THREADS):
    """A decoder for ``frames``: a pool of ``threads`` decoding ahead, or inline decoding when
    ``parallel`` is False or there is next to nothing to decode."""
    if not parallel or len(frames) < 2:
        return InlineDecoder(frames, shape)
    return ThreadDecoder(frames, shape, threads, ahead=max(8, min(64, AHEAD_BYTES // (shape[0] * shape[1]))))
