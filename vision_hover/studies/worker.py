"""What a Dask worker runs: :func:`run_task`, one run in the worker's run process, with its timeout.

Each worker keeps a run process per thread (:mod:`.child`), started before the run's clock starts
(the imports cost seconds once per worker, not per run). The timeout is enforced here: a run that
has not answered within ``timeout_s`` is killed with its process (SIGKILL) and recorded as timed
out; the next run starts a fresh process. A run process that dies (a crash in compiled code)
makes a failed row. Nothing here raises for a bad run: only a dying worker loses its task, and
the scheduler gives that task to another worker.
"""

from __future__ import annotations

import os
import select
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Sequence
from typing import IO, Any

from vision_hover.studies.child import THREAD_VARIABLES, receive, send

START_TIMEOUT_S = 300.0
"""How long a run process may take to import and report ready."""

class RunProcessError(RuntimeError):
    """The run process died or misbehaved."""


class RunProcess:
    """A child process that runs scenarios on request (:mod:`.child`)."""

    def __init__(self) -> None:
        self.proc: subprocess.Popen | None = None
        self.stderr: IO[bytes] | None = None
        self.preloaded: set[str] = set()
        self.token: str | None = None
        """The study whose run this process is running (None when idle)."""
        self.stopped = False
        """Whether :func:`stop_runs` killed the process's current run."""

    def ensure_started(self) -> int:
        """Start the process if it is not running; its pid."""
        if self.proc is not None and self.proc.poll() is None:
            return self.proc.pid
        self.close()
        self.preloaded = set()
        env = dict(os.environ, MPLBACKEND="Agg", **{name: "1" for name in THREAD_VARIABLES})
        self.stderr = tempfile.TemporaryFile()  # noqa: SIM115 (lives as long as the process; closed by close())
        self.proc = subprocess.Popen([sys.executable, "-m", "vision_hover.studies.child"], stdin=subprocess.PIPE,
                                     stdout=subprocess.PIPE, stderr=self.stderr, env=env, start_new_session=True)
        reply = self._read(START_TIMEOUT_S)
        if reply is None or reply[0] != "ready":
            raise RunProcessError(f"the run process did not start: {self._died()}")
        return self.proc.pid

    def _read(self, timeout_s: float) -> Any:
        """The next message, or None if none came within ``timeout_s`` or the process died."""
        assert self.proc is not None and self.proc.stdout is not None
        ready, _, _ = select.select([self.proc.stdout], [], [], timeout_s)
        if not ready:
            return None
        return receive(self.proc.stdout)

    def _died(self) -> str:
        """Why the process ended: its exit status and the last line it wrote to stderr."""
        assert self.proc is not None
        code = self.proc.wait()
        why = f"killed by {signal.Signals(-code).name}" if code < 0 else f"exit status {code}"
        tail = ""
        if self.stderr is not None:
            self.stderr.seek(0)
            lines = [x for x in self.stderr.read().decode(errors="replace").splitlines() if x.strip()]
            tail = f"; last output: {lines[-1].strip()}" if lines else ""
        return f"run process ended ({why}){tail}"

    def preload(self, kind: str, warm: dict[str, Any] | None = None) -> None:
        """Import episode kind ``kind`` in the run process (once), and warm it on the first ``scenario``,
        ``overrides``, ``seed`` of ``warm`` (:func:`~.execute.warm_run`: its compiled parts load or
        compile here, not inside that run's timeout)."""
        self.ensure_started()
        assert self.proc is not None and self.proc.stdin is not None
        if kind in self.preloaded:
            return
        message: dict[str, Any] = {"preload": kind}
        if warm is not None:
            message["warm"] = {key: warm[key] for key in ("scenario", "overrides", "seed")}
        send(self.proc.stdin, message)
        if self._read(START_TIMEOUT_S) is None:
            why = self._died() if self.proc.poll() is not None else "no answer"
            self.close()
            raise RunProcessError(f"the run process could not import kind {kind!r}: {why}")
        self.preloaded.add(kind)

    def run(self, request: dict[str, Any], timeout_s: float) -> dict[str, Any]:
        """One run: ``{"status", "error", "traceback", "metrics", "log_npz", "wall_s"}``. ``request["kind"]``
        (optional) is imported first, outside the timeout."""
        self.ensure_started()
        assert self.proc is not None and self.proc.stdin is not None
        request = dict(request)
        kind = request.pop("kind", None)
        token = request.pop("token", None)
        if kind is not None:
            self.preload(kind, request)
        t0 = time.perf_counter()
        self.token = token
        try:
            send(self.proc.stdin, request)
            reply = self._read(timeout_s)
        except (BrokenPipeError, EOFError, OSError):
            reply = None
        finally:
            self.token = None
        wall = time.perf_counter() - t0
        if reply is None:
            if self.proc.poll() is None and wall >= timeout_s:
                self.close()
                return {"status": "timed out", "error": f"no result within timeout_s = {timeout_s:g} s (killed)",
                        "wall_s": wall}
            why = self._died()
            self.close()
            return {"status": "failed", "error": why, "wall_s": wall}
        return _result(reply)

    def run_batch(self, requests: list[dict[str, Any]], timeout_s: float) -> list[dict[str, Any]]:
        """Several runs in one request (:func:`~.execute.execute_batch`), one result each as :meth:`run` gives it.
        The batch has ``timeout_s`` as a whole (one run's limit); past it, or when the process dies, the process
        is killed and every run of the batch runs again alone, each with its own ``timeout_s``: a run is
        reported timed out only when it timed out alone, and a crash is the crashing run's failed row. A batch
        stopped by :func:`stop_runs` (the study interrupted) returns no rows."""
        self.ensure_started()
        assert self.proc is not None and self.proc.stdin is not None
        token = requests[0].get("token")
        bare = [{k: v for k, v in r.items() if k not in ("kind", "token")} for r in requests]
        for r, b in zip(requests, bare, strict=True):
            if r.get("kind") is not None:
                self.preload(r["kind"], b)
        self.token, self.stopped = token, False
        t0 = time.perf_counter()
        try:
            send(self.proc.stdin, {"batch": bare})
            reply = self._read(timeout_s)
        except (BrokenPipeError, EOFError, OSError):
            reply = None
        finally:
            self.token = None
        if reply is not None and reply[0] == "batch" and len(reply[1]) == len(requests):
            return [_result(r) for r in reply[1]]
        self.close()
        if self.stopped:
            raise RunProcessError(f"batch stopped after {time.perf_counter() - t0:.1f} s (study interrupted)")
        return [self.run(r, timeout_s) for r in requests]  # each preloads its kind outside its timeout

    def close(self) -> None:
        """Kill the process (if running) and forget it."""
        if self.proc is not None:
            if self.proc.poll() is None:
                self.proc.kill()
            self.proc.wait()
            for stream in (self.proc.stdin, self.proc.stdout):
                if stream is not None:
                    stream.close()
            self.proc = None
        if self.stderr is not None:
            self.stderr.close()
            self.stderr = None


def _result(reply: tuple[Any, ...]) -> dict[str, Any]:
    """A result of :meth:`RunProcess.run` from the run process's reply to one run."""
    if reply[0] == "ok":
        return {"status": "ok", "metrics": reply[1], "log_npz": reply[2], "wall_s": reply[3]}
    return {"status": "failed", "error": reply[1], "traceback": reply[2], "wall_s": reply[3]}


class _Pool:
    """The idle run processes of this worker process (one in use per running task)."""

    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.idle: list[RunProcess] = []
        self.all: list[RunProcess] = []

    def take(self) -> RunProcess:
        with self.lock:
            if self.idle:
                return self.idle.pop()
            proc = RunProcess()
            self.all.append(proc)
            return proc

    def give(self, proc: RunProcess) -> None:
        with self.lock:
            self.idle.append(proc)


_POOL = _Pool()


def warm_up(kinds: Sequence[str] = ()) -> int:
    """Start a run process and import ``kinds`` ahead of the first run (a task pinned to each worker
    thread); the process's pid."""
    proc = _POOL.take()
    try:
        for kind in kinds:
            proc.preload(kind)
        return proc.ensure_started()
    finally:
        _POOL.give(proc)


def stop_runs(token: str) -> int:
    """Kill this worker's run processes that are running a run of study ``token`` (``Client.run``, when
    that study is interrupted: its running tasks then return at once); how many were killed. Runs of
    other studies sharing the cluster are left alone."""
    killed = 0
    for proc in list(_POOL.all):
        p = proc.proc
        if proc.token == token and p is not None and p.poll() is None:
            proc.stopped = True
            p.kill()
            killed += 1
    return killed


def run_task(request: dict[str, Any], timeout_s: float) -> dict[str, Any]:
    """The Dask task of one run (``request`` as :mod:`.child` takes it)."""
    proc = _POOL.take()
    try:
        return proc.run(request, timeout_s)
    finally:
        _POOL.give(proc)


def run_batch_task(requests: list[dict[str, Any]], timeout_s: float) -> list[dict[str, Any]]:
    """The Dask task of a study's batch of runs (:meth:`RunProcess.run_batch`): one result per request."""
    proc = _POOL.take()
    try:
        return proc.run_batch(requests, timeout_s)
    finally:
        _POOL.give(proc)
