"""The image-decoding process: one long-lived helper that decodes a dataset's images ahead of the
sequential filter (the helper side of :class:`~vision_hover.datasets.decode.SharedDecoder`).

Why long-lived, and forked early: a fork costs the parent twice. There is the fork itself,
3-4 ms for the ~100 MB of a loaded ``process``. Then, while the child lives, the parent pays a
page copy on its first write to every page they share; Python writes reference counts
everywhere, so that came to about 10 ms over a 20 s ``ci`` dataset (``benchmarks/bench_datasets.py``).
``vision-hover process`` therefore starts the helper first thing (:func:`start_decode_process`),
while it is still a bare interpreter that shares next to nothing with what it loads later. Every
dataset it decodes then goes to that one process. In library use the helper is forked on first
use and reused after.

Per job the parent sends, over a socket pair, an anonymous shared-memory file (``memfd``) that
holds the job (:class:`JobBlock`): counters, per-slot problem texts, the image ring and the image
paths. Frames are claimed under a lock; ``free`` counts the ring slots the helper may fill,
``published`` the frames it has stored. Nothing is pickled. When a job ends the helper answers
with its CPU time so far. It ignores Ctrl-C (the parent handles that and stops the job), and it
ends when the parent does: terminated at the parent's exit like any daemon process, or on its
own when the parent is gone.

Only the standard library is imported here at module level, so that the early fork happens
before numpy and OpenCV are loaded; :class:`JobBlock` and the helper import them when used.
"""

from __future__ import annotations

import json
import mmap
import multiprocessing as mp
import os
import signal
import socket
import struct
import threading
import time
from pathlib import Path

REASON_BYTES = 480
"""Room for one frame's problem text in the block (UTF-8, cut to fit)."""
NEXT, STOP = range(2)
"""Indices of the block's two counters: the next frame to claim, the stop flag."""
IDLE_TIMEOUT_S = 5.0
"""How long a job's end may take the helper (one frame's decode, normally) before it is stopped."""
_COUNTERS_BYTES = 16
_JOB = struct.Struct("<4q")  # ring slots, image height, width, bytes of the paths (JSON)
_DONE = struct.Struct("<d")  # a finished job: the helper's CPU seconds so far


def supported() -> bool:
    """Whether this platform has what the decoding process needs (fork, memfd, fd passing)."""
    return "fork" in mp.get_all_start_methods() and hasattr(os, "memfd_create") and hasattr(socket, "send_fds")


class JobBlock:
    """One job's shared memory, mapped on both sides: two int64 counters (:data:`NEXT`,
    :data:`STOP`), per ring slot the problem text of the frame it holds (length + 1 in byte 0;
    0: decoded), the ring of images and the image paths (a JSON list)."""

    def __init__(self, fd: int, slots: int, shape: tuple[int, int], paths_bytes: int) -> None:
        import numpy as np

        h, w = shape
        self.fd, self.slots, self.shape, self._paths_bytes = fd, slots, shape, paths_bytes
        self._ring_offset = _COUNTERS_BYTES + slots * REASON_BYTES
        self._paths_offset = self._ring_offset + slots * h * w
        self._map = mmap.mmap(fd, self._paths_offset + paths_bytes)
        self.counters = np.ndarray((2,), np.int64, self._map)
        self.reasons = np.ndarray((slots, REASON_BYTES), np.uint8, self._map, offset=_COUNTERS_BYTES)
        self.ring = np.ndarray((slots, h, w), np.uint8, self._map, offset=self._ring_offset)

    @classmethod
    def create(cls, slots: int, shape: tuple[int, int], paths: list[str]) -> JobBlock:
        """A new block (counters zero) holding ``paths``."""
        text = json.dumps(paths).encode("utf-8")
        h, w = shape
        fd = os.memfd_create("vision-hover-decode", os.MFD_CLOEXEC)
        try:
            os.ftruncate(fd, _COUNTERS_BYTES + slots * (REASON_BYTES + h * w) + len(text))
            block = cls(fd, slots, shape, len(text))
        except BaseException:
            os.close(fd)
            raise
        block._map[block._paths_offset:] = text
        return block

    def paths(self) -> list[str]:
        return json.loads(self._map[self._paths_offset:self._paths_offset + self._paths_bytes])

    def message(self) -> bytes:
        return _JOB.pack(self.slots, *self.shape, self._paths_bytes)

    def store(self, slot: int, image, reason: str | None) -> None:
        import numpy as np

        if image is not None:
            self.ring[slot] = image
            self.reasons[slot, 0] = 0
        else:
            text = (reason or "").encode("utf-8")[: REASON_BYTES - 2]
            self.reasons[slot, 0] = len(text) + 1
            self.reasons[slot, 1:1 + len(text)] = np.frombuffer(text, np.uint8)

    def load(self, slot: int):
        """(image copy, None) or (None, reason) of the frame in ``slot``."""
        n = int(self.reasons[slot, 0])
        if n:
            return None, self.reasons[slot, 1:n].tobytes().decode("utf-8", errors="replace")
        return self.ring[slot].copy(), None

    def release(self) -> None:
        """Unmap and close this side's view (the memory is freed when both sides have)."""
        del self.counters, self.reasons, self.ring
        self._map.close()
        os.close(self.fd)


def _recv_exact(sock: socket.socket, n: int) -> bytes | None:
    data = b""
    while len(data) < n:
        part = sock.recv(n - len(data))
        if not part:
            return None
        data += part
    return data


def _serve(sock: socket.socket, parent_sock: socket.socket, lock, free, published) -> None:
    """The helper's main loop: take a job, decode its frames, answer, until the parent is gone."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle; it stops the job
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})  # held since the fork: now dropped
    parent_sock.close()
    parent = os.getppid()
    from vision_hover.datasets.images import decode_frame  # numpy and OpenCV, after the fork

    while True:
        try:
            message, fds, _, _ = socket.recv_fds(sock, _JOB.size, 1)
            if message and len(message) < _JOB.size:
                message += _recv_exact(sock, _JOB.size - len(message)) or b""
        except OSError:
            return
        if len(message) < _JOB.size or not fds:
            return  # the parent has gone (end of stream)
        slots, h, w, paths_bytes = _JOB.unpack(message)
        block = JobBlock(fds[0], slots, (h, w), paths_bytes)
        paths = [Path(p) for p in block.paths()]
        c = block.counters
        while True:
            while not free.acquire(timeout=1.0):
                if os.getppid() != parent:
                    return
            with lock:
                k = int(c[NEXT])
                if c[STOP] or k >= len(paths):
                    break
                c[NEXT] = k + 1
            block.store(k % slots, *decode_frame(paths[k], (h, w)))
            published.release()
        block.release()
        try:
            sock.sendall(_DONE.pack(time.process_time()))
        except OSError:
            return  # the parent has gone


class DecodeProcess:
    """The parent's handle on one decoding process: its lock and semaphores, the socket, and the
    jobs sent and not yet answered. One job at a time (:attr:`busy` while a decoder holds it)."""

    def __init__(self) -> None:
        ctx = mp.get_context("fork")
        self.lock = ctx.Lock()
        self.free = ctx.Semaphore(0)  # ring slots the helper may fill
        self.published = ctx.Semaphore(0)  # frames the helper stored and the parent has not taken
        self._sock, child_sock = socket.socketpair()
        self.proc = ctx.Process(target=_serve, name="vision-hover-decode", daemon=True,
                                args=(child_sock, self._sock, self.lock, self.free, self.published))
        blocked = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})  # it starts with Ctrl-C held
        try:
            self.proc.start()
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, blocked)
        child_sock.close()
        self._unanswered = 0
        self.busy = False
        self.cpu_s = 0.0
        """The helper's CPU seconds at the end of its last answered job."""

    def submit(self, paths: list[str], shape: tuple[int, int], slots: int, ahead: int) -> JobBlock:
        """Start a job: the helper may decode ``ahead`` frames ahead into a ring of ``slots``.
        A helper that does not finish its previous job within :data:`IDLE_TIMEOUT_S` is stopped
        (RuntimeError)."""
        if not self.wait_idle(timeout=IDLE_TIMEOUT_S):
            self.terminate()
            raise RuntimeError("the image decoding process did not finish its previous job")
        for sem in (self.free, self.published):  # what an earlier job left
            while sem.acquire(block=False):
                pass
        block = JobBlock.create(slots, shape, paths)
        for _ in range(ahead):
            self.free.release()
        try:
            socket.send_fds(self._sock, [block.message()], [block.fd])
        except OSError:
            block.release()
            raise
        self._unanswered += 1
        return block

    def finish(self, block: JobBlock, wait: bool) -> None:
        """End the job of ``block``: stop the helper at its next claim; ``wait``: until it has."""
        locked = self.lock.acquire(timeout=1.0)  # not if the helper died holding it
        block.counters[STOP] = 1
        if locked:
            self.lock.release()
        self.free.release()  # wake the helper if it waits for a slot
        block.release()
        if wait and not self.wait_idle(timeout=IDLE_TIMEOUT_S):
            self.terminate()
        self.busy = False

    def wait_idle(self, timeout: float | None = None) -> bool:
        """Wait until every job sent has been answered: True, or False if the helper died or
        ``timeout`` [s] passed."""
        deadline = None if timeout is None else time.monotonic() + timeout
        while self._unanswered:
            left = 1.0 if deadline is None else min(1.0, deadline - time.monotonic())
            if left <= 0 or not self.proc.is_alive():
                return False
            self._sock.settimeout(left)
            try:
                answer = _recv_exact(self._sock, _DONE.size)
            except TimeoutError:
                continue
            finally:
                self._sock.settimeout(None)
            if answer is None:
                return False
            self.cpu_s = _DONE.unpack(answer)[0]
            self._unanswered -= 1
        return True

    def alive(self) -> bool:
        return self.proc.is_alive()

    def terminate(self) -> None:
        """Stop the process now (it is replaced on next use); killed if SIGTERM does not end it
        within a second (a stopped process)."""
        if self.proc.is_alive():
            self.proc.terminate()
            self.proc.join(timeout=1.0)
        if self.proc.is_alive():
            self.proc.kill()
        self.proc.join()
        self._sock.close()
        with _REGISTRY_LOCK:
            if self in _PROCESSES:
                _PROCESSES.remove(self)


_PROCESSES: list[DecodeProcess] = []
_REGISTRY_LOCK = threading.RLock()


def decode_process() -> DecodeProcess:
    """A decoding process for one decoder, marked :attr:`~DecodeProcess.busy` until its
    :meth:`~DecodeProcess.finish`: an idle running one if there is, else one started now."""
    with _REGISTRY_LOCK:
        for p in list(_PROCESSES):
            if not p.alive():
                p.terminate()
            elif not p.busy:
                p.busy = True
                return p
        p = DecodeProcess()
        p.busy = True
        _PROCESSES.append(p)
        return p


def start_decode_process() -> None:
    """Start the decoding process now, if the platform allows it and none is running: call it
    first thing in a program that will decode datasets (module docstring)."""
    with _REGISTRY_LOCK:
        if supported() and not any(p.alive() for p in _PROCESSES):
            _PROCESSES.append(DecodeProcess())
