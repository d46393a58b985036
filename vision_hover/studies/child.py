"""The run process: ``python -m vision_hover.studies.child``, started by a Dask worker (:mod:`.worker`).

A run executes here, not in the worker, so that a run past its timeout can be killed (a Python
thread cannot be) and a run that crashes the interpreter takes down only this process. The process
is started once per worker thread and serves runs until its input closes; it exits on its own when
the worker that started it dies.

Protocol, on the process's stdin and a private copy of its stdout (the run's own prints go to
stderr): 8-byte big-endian length + pickle. It sends ``("ready", pid)`` once, then per request
``{"scenario", "overrides", "seed", "keep_log"}`` (and ``"evaluate"`` when the study has one) a
reply ``("ok", metrics, log_npz, wall_s)`` or ``("failed", one line, traceback, wall_s)``; to
``{"preload": kind, "warm": {"scenario", "overrides", "seed"}}`` (sent before a kind's first run,
outside its timeout: a kind's imports take seconds, and its laws and kernels compile on first use)
``("ready", kind)`` once the kind is imported and the first :data:`~.execute.WARM_UP_S` of that run
flown and dropped (:func:`~.execute.warm_run`; ``warm`` optional); to ``{"batch": [request, ...]}`` (a study's
batch, :func:`~.execute.execute_batch`) ``("batch", [reply, ...])``, one reply per request as above.
"""

from __future__ import annotations

import contextlib
import os
import pickle
import struct
import sys
import threading
import time
import traceback
from typing import IO, Any

THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS",
                    "VECLIB_MAXIMUM_THREADS", "NUMEXPR_NUM_THREADS")
"""Pinned to 1 in the run process (one run per core)."""


def send(stream: IO[bytes], message: Any) -> None:
    """Write one framed message."""
    data = pickle.dumps(message, protocol=pickle.HIGHEST_PROTOCOL)
    stream.write(struct.pack(">Q", len(data)) + data)
    stream.flush()


def read_exact(stream: IO[bytes], n: int) -> bytes | None:
    """``n`` bytes, or None at end of input."""
    chunks, left = [], n
    while left:
        chunk = stream.read(left)
        if not chunk:
            return None
        chunks.append(chunk)
        left -= len(chunk)
    return b"".join(chunks)


def receive(stream: IO[bytes]) -> Any:
    """Read one framed message; None at end of input."""
    header = read_exact(stream, 8)
    if header is None:
        return None
    body = read_exact(stream, struct.unpack(">Q", header)[0])
    return None if body is None else pickle.loads(body)


def one_line(exc: BaseException) -> str:
    """The error as one line: its message (the project's errors are one line), or its type."""
    text = " ".join(str(exc).split())
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def _exit_with_parent(parent: int) -> None:
    while True:
        if os.getppid() != parent:
            os._exit(3)
        time.sleep(0.5)


def main() -> int:
    parent = os.getppid()
    threading.Thread(target=_exit_with_parent, args=(parent,), daemon=True).start()
    out = os.fdopen(os.dup(sys.stdout.fileno()), "wb")
    os.dup2(sys.stderr.fileno(), sys.stdout.fileno())
    for name in THREAD_VARIABLES:
        os.environ[name] = "1"
    from threadpoolctl import threadpool_limits

    from vision_hover.kinds import get_kind
    from vision_hover.studies.execute import execute_batch, execute_run, warm_run

    threadpool_limits(1)
    send(out, ("ready", os.getpid()))
    stdin = sys.stdin.buffer
    while True:
        request = receive(stdin)
        if request is None:
            return 0
        if "preload" in request:
            with contextlib.suppress(Exception):  # an unknown kind fails its run, with its message
                get_kind(request["preload"])
                warm = request.get("warm")
                if warm is not None:  # the kind's compiled parts, outside the first run's timeout
                    warm_run(warm["scenario"], warm["overrides"], warm["seed"])
            send(out, ("ready", request["preload"]))
            continue
        if "batch" in request:  # several runs, each answered as alone (execute_batch)
            send(out, ("batch", [("ok", o.output.metrics, o.output.log_npz, o.wall_s) if o.output is not None
                                 else ("failed", one_line(o.error or RuntimeError("no output")), o.traceback, o.wall_s)
                                 for o in execute_batch(request["batch"])]))
            continue
        t0 = time.perf_counter()
        try:
            result = execute_run(request["scenario"], request["overrides"], request["seed"], request["keep_log"],
                                 request.get("evaluate"))
            reply: tuple[Any, ...] = ("ok", result.metrics, result.log_npz, time.perf_counter() - t0)
        except Exception as exc:
            reply = ("failed", one_line(exc), traceback.format_exc(), time.perf_counter() - t0)
        send(out, reply)


if __name__ == "__main__":
    sys.exit(main())
