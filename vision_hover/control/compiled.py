"""Compiled CasADi functions with a small call interface: one flat float64 vector in, one out.

A law is built once per process and per parameter set (:func:`cached`) as a CasADi SX
``Function`` of one input vector laid out by a :class:`Layout` (named blocks: scalars, vectors,
row-major matrices), returning one output vector laid out the same way. :class:`FlatCall` holds
preallocated numpy arrays bound to the function's evaluation buffer (``Function.buffer``): a call
copies nothing and converts nothing (about a microsecond of Python around the evaluation).
:class:`BatchCall` evaluates the same function over N states at once (``Function.map``): rows of
an (N, n_in) array in, rows of an (N, n_out) array out -- the batch interface for studies.

Backends (``VISION_HOVER_CASADI``): ``c`` generates C, compiles it once with the system's C
compiler (``CC``, cc, gcc or clang; ``-O1``) into a cache folder (``VISION_HOVER_CACHE``, default
``~/.cache/vision_hover``) keyed by a hash of the source, and loads it (a few seconds the first
time, milliseconds after); ``vm`` evaluates the SX graph in CasADi's virtual machine (no compiler,
5-10x slower per call); ``auto`` (the default) is ``c`` where a compiler is found and ``vm``
elsewhere. When ``c`` fails (no compiler, a compile error, a read-only cache) the law falls back
to ``vm``, with a warning where ``c`` was asked for by name. Compilation happens when a law is
built (a controller's constructor), never inside an episode loop. docs/chapter4.md compares
CasADi with the alternatives.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import os
import shutil
import subprocess
import tempfile
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

from vision_hover.errors import ScenarioError
from vision_hover.signal_log import RowLayout

Array = np.ndarray
Shape = tuple[int, ...]
BACKENDS = ("auto", "c", "vm")


@dataclass(frozen=True)
class Layout:
    """Named blocks of a flat vector: ``()`` a scalar, ``(n,)`` a vector, ``(r, c)`` a row-major matrix."""

    blocks: tuple[tuple[str, Shape], ...]

    @staticmethod
    def of(*blocks: tuple[str, Shape]) -> Layout:
        return Layout(tuple((name, tuple(shape)) for name, shape in blocks))

    @functools.cached_property
    def size(self) -> int:
        return sum(int(np.prod(shape)) for _, shape in self.blocks)

    @functools.cached_property
    def index(self) -> dict[str, slice | int]:
        """Where each block lies in the flat vector: a slice, or an int for a scalar block."""
        out: dict[str, slice | int] = {}
        i = 0
        for name, shape in self.blocks:
            n = int(np.prod(shape))
            out[name] = i if shape == () else slice(i, i + n)
            i += n
        return out

    def slices(self) -> dict[str, slice]:
        """Each block's slice of the flat vector."""
        return {k: v if isinstance(v, slice) else slice(v, v + 1) for k, v in self.index.items()}

    def symbols(self, given: dict[str, ca.SX] | None = None) -> tuple[ca.SX, dict[str, ca.SX]]:
        """The flat SX input and its blocks (matrices reshaped from row-major data). ``given`` supplies
        the symbols of some blocks (purely symbolic, the block's size, row-major): a law's parameters
        keep the symbols it was written with."""
        given = given or {}
        parts, flat = {}, []
        for key, shape in self.blocks:
            n = int(np.prod(shape))
            block = ca.SX(given[key]) if key in given else ca.SX.sym(key, n)
            if block.numel() != n:
                raise ValueError(f"input block {key!r}: {block.numel()} symbols, layout says {shape}")
            flat.append(block)
            parts[key] = ca.reshape(block, shape[1], shape[0]).T if len(shape) == 2 else block
        return ca.vertcat(*flat), parts

    def pack_symbolic(self, values: dict[str, ca.SX]) -> ca.SX:
        """The flat SX output made of ``values`` (each of its block's size; matrices row-major)."""
        cols = []
        for key, shape in self.blocks:
            v = ca.SX(values[key])
            if len(shape) == 2:
                v = v.T
            if v.numel() != int(np.prod(shape)):
                raise ValueError(f"output block {key!r}: {v.numel()} entries, layout says {shape}")
            cols.append(ca.vec(v))
        return ca.vertcat(*cols)

    def views(self, flat: Array) -> dict[str, Array]:
        """Numpy views of ``flat`` per block (a scalar block as a 0-d view, a matrix as (r, c))."""
        shapes = dict(self.blocks)
        return {key: flat[sl].reshape(shapes[key]) for key, sl in self.slices().items()}


def _is_float_field(f: dataclasses.Field[Any]) -> bool:
    return f.type in ("float", float)


def parameters(obj: Any) -> tuple[list[float], tuple[object, ...]]:
    """The fields declared ``float`` of a (nested) dataclass, depth first, and its structure: the
    class names and every other field (an integer order, a trigger name), which select the expression."""
    values: list[float] = []
    structure: list[object] = [type(obj).__name__]
    for f in dataclasses.fields(obj):
        v = getattr(obj, f.name)
        if dataclasses.is_dataclass(v):
            sub_values, sub_structure = parameters(v)
            values.extend(sub_values)
            structure.append(sub_structure)
        elif _is_float_field(f):
            values.append(float(v))
        else:
            structure.append((f.name, v))
    return values, tuple(structure)


def symbolic_copy(obj: Any, prefix: str) -> tuple[Any, list[ca.SX]]:
    """A copy of the dataclass ``obj`` whose float fields (as :func:`parameters` lists them) are SX
    symbols, and those symbols. The copy bypasses ``__init__``: its validation is that of ``obj``."""
    symbols: list[ca.SX] = []
    copy = object.__new__(type(obj))
    for f in dataclasses.fields(obj):
        v = getattr(obj, f.name)
        if dataclasses.is_dataclass(v):
            v, sub = symbolic_copy(v, f"{prefix}.{f.name}")
            symbols.extend(sub)
        elif _is_float_field(f):
            v = ca.SX.sym(f"{prefix}.{f.name}")
            symbols.append(v)
        object.__setattr__(copy, f.name, v)
    return copy, symbols


def backend() -> str:
    """The backend ``VISION_HOVER_CASADI`` names (default ``auto``)."""
    name = os.environ.get("VISION_HOVER_CASADI", "auto").strip().lower() or "auto"
    if name not in BACKENDS:
        raise ScenarioError(f"VISION_HOVER_CASADI = {name!r} is not a backend; allowed: {', '.join(BACKENDS)}")
    return name


def cache_dir() -> Path:
    """Where compiled laws are kept (``VISION_HOVER_CACHE``, default ``~/.cache/vision_hover``)."""
    root = os.environ.get("VISION_HOVER_CACHE")
    return Path(root) if root else Path.home() / ".cache" / "vision_hover"


def c_compiler() -> str | None:
    """The C compiler on PATH (``CC``, then cc, gcc, clang), or None."""
    for name in (os.environ.get("CC"), "cc", "gcc", "clang"):
        if name and shutil.which(name):
            return name
    return None


def compile_c(fn: ca.Function, flags: Sequence[str] = ("-O1",)) -> ca.Function:
    """``fn`` as generated C, compiled into the cache (once per source) and loaded; raises OSError
    when there is no compiler or it fails."""
    cc = c_compiler()
    if cc is None:
        raise OSError("no C compiler on PATH")
    with tempfile.TemporaryDirectory() as tmp:
        gen = ca.CodeGenerator(f"{fn.name()}.c", {"with_header": False})
        gen.add(fn)
        src_path = Path(gen.generate(tmp + os.sep))
        source = src_path.read_bytes()
        version: str = ca.__version__  # type: ignore[attr-defined]  # casadi's stubs omit __version__
        digest = hashlib.sha256(source + " ".join(flags).encode() + version.encode()).hexdigest()[:20]
        target = cache_dir() / "casadi" / f"{fn.name()}_{digest}.so"
        if not target.exists():
            target.parent.mkdir(parents=True, exist_ok=True)
            partial = target.with_suffix(f".{os.getpid()}.tmp")
            cmd = [cc, *flags, "-shared", "-fPIC", "-o", str(partial), str(src_path), "-lm"]
            done = subprocess.run(cmd, capture_output=True, text=True, check=False)
            if done.returncode != 0:
                partial.unlink(missing_ok=True)
                raise OSError(f"{cc} failed on {fn.name()}: {done.stderr.strip()[:300]}")
            os.replace(partial, target)  # atomic: concurrent builders never load a partial file
    return ca.external(fn.name(), str(target))


_CACHE: dict[tuple[object, ...], ca.Function] = {}


def cached(key: tuple[object, ...], build: Callable[[], ca.Function]) -> ca.Function:
    """The function for ``key`` in this process, built (and compiled, for backend ``c``) on first use."""
    which = backend()
    full = (*key, which)
    if full not in _CACHE:
        fn = build()
        if which == "c" or (which == "auto" and c_compiler() is not None):
            try:
                fn = compile_c(fn)
            except OSError as exc:
                if which == "c":
                    warnings.warn(f"CasADi C backend unavailable ({exc}); using the virtual machine", stacklevel=2)
        _CACHE[full] = fn
    return _CACHE[full]


class FlatCall:
    """A one-in, one-out function called through its buffer: fill ``x``, call, read ``y``."""

    def __init__(self, fn: ca.Function) -> None:
        self.fn = fn
        self.x = np.zeros(fn.nnz_in(0))
        self.y = np.zeros(fn.nnz_out(0))
        self._buf, self._eval = fn.buffer()
        # casadi's stubs list the C++ size argument of set_arg / set_res, which the binding fills in
        # from the buffer itself (passing it is a runtime error): hence the ignores. ``.data`` is the
        # array's memoryview (numpy's stubs give ndarray the buffer protocol only on Python >= 3.12).
        self._buf.set_arg(0, self.x.data)  # type: ignore[call-arg]
        self._buf.set_res(0, self.y.data)  # type: ignore[call-arg]

    def __call__(self) -> Array:
        self._eval()
        return self.y


class BatchCall:
    """``fn`` over the rows of an (N, n_in) array at once (``Function.map``): (N, n_out) out."""

    def __init__(self, fn: ca.Function, n: int, parallelization: str = "serial") -> None:
        self.fn = fn.map(n, parallelization)
        self.n = n
        self.x = np.zeros((n, fn.nnz_in(0)))
        self.y = np.zeros((n, fn.nnz_out(0)))
        self._buf, self._eval = self.fn.buffer()
        self._buf.set_arg(0, self.x.reshape(-1).data)  # type: ignore[call-arg]  # as in FlatCall
        self._buf.set_res(0, self.y.reshape(-1).data)  # type: ignore[call-arg]

    def __call__(self, x: Array | None = None) -> Array:
        if x is not None:
            self.x[...] = x
        self._eval()
        return self.y


SAMPLE_FIELDS = ("p_W", "v_W", "R_WB", "omega_B")
"""The fields of a mocap sample a compiled agent reads, in the order of the sample's flat row (p_W, v_W,
R_WB row-major, omega_B: :meth:`vision_hover.messages.RigidBodyState.vector`)."""


@dataclass(frozen=True)
class AgentLaw:
    """A compiled truth-fed agent's update as data, so that N episodes can take theirs in one call
    (:class:`BatchCall`; the lockstep loop of :mod:`vision_hover.episode.truth_fed_batch`).

    The agent's update is: write the mocap sample into ``inputs`` at ``sample`` (each of
    :data:`SAMPLE_FIELDS` -> its slice; R_WB row-major), fill ``noise`` (a slice, or None) with
    ``rng.normal(0, noise_sigma, size)`` when ``noise_sigma > 0``, evaluate ``fn`` (one flat input, one flat
    output), command (f_B, n_B) = the output at ``command``, logged signals = the output as ``rows`` lays
    it out. ``inputs`` is a copy of the agent's flat input with every constant filled in."""

    fn: ca.Function
    inputs: Array
    sample: dict[str, slice]
    command: tuple[slice, slice]
    rows: RowLayout
    noise: slice | None = None
    noise_sigma: float = 0.0
    rng: np.random.Generator | None = None


class InputState:
    """A controller state kept in its law's flat input ``obj._in[name]`` (the law reads it there
    without a copy): reading gives a copy, assigning writes into the input. ``scalar``: read as a
    float."""

    def __init__(self, scalar: bool = False) -> None:
        self.scalar = scalar
        self.name = ""

    def __set_name__(self, owner: type, name: str) -> None:
        self.name = name

    def __get__(self, obj: Any, objtype: type | None = None) -> Any:
        if obj is None:
            return self
        block = obj._in[self.name]
        return float(block) if self.scalar else block.copy()

    def __set__(self, obj: Any, value: Any) -> None:
        obj._in[self.name][...] = value
