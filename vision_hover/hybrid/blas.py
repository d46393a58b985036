"""Run small dense linear algebra single-threaded (OpenBLAS thread spin-up dominates).

The collocation NLPs are ~100-200 variables; SLSQP's subproblems call LAPACK on
matrices that small, and a multi-threaded OpenBLAS on a loaded 2-core machine made
planning ~8x slower (measured: 23.7 s vs 2.9 s for the take-off). Without
``threadpoolctl`` in the environment we call the bundled OpenBLAS setters directly;
if none is found this is a no-op.
"""

from __future__ import annotations

import contextlib
import ctypes
import re
from collections.abc import Iterator
from pathlib import Path

_NAMES = ("scipy_openblas_{}_num_threads64_", "scipy_openblas_{}_num_threads", "openblas_{}_num_threads")


def _handles() -> list[tuple[ctypes._CFuncPtr, ctypes._CFuncPtr]]:
    try:
        maps = Path("/proc/self/maps").read_text(encoding="utf-8")
    except OSError:
        return []
    out = []
    for lib in sorted(set(re.findall(r"(/\S*openblas\S*\.so\S*)", maps))):
        try:
            dll = ctypes.CDLL(lib)
        except OSError:
            continue
        for pattern in _NAMES:
            get, put = pattern.format("get"), pattern.format("set")
            if hasattr(dll, get) and hasattr(dll, put):
                out.append((getattr(dll, get), getattr(dll, put)))
                break
    return out


@contextlib.contextmanager
def single_threaded_blas() -> Iterator[None]:
    """Limit every loaded OpenBLAS to one thread inside the block, then restore."""
    handles = _handles()
    saved = [get() for get, _ in handles]
    for _, put in handles:
        put(1)
    try:
        yield
    finally:
        for (_, put), n in zip(handles, saved, strict=True):
            put(int(n))
