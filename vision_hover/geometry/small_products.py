"""numpy's small matrix products, in compiled code, rounded as numpy rounds them.

numpy hands a (3, 3) @ (3, 3) product (and (4, 3) @ (3, 3), a transposed factor, (3, 3) @ (3,)) to
OpenBLAS, whose kernels round differently from a plain loop: the FMA kernels (Haswell and later, this
package's default wheel on any x86-64 CPU with FMA) compute each entry of a matrix product as
``fma(a2, b2, fma(a1, b1, a0 b0))`` and each entry of a matrix-vector product (a C-ordered matrix) as
``fma(a2, x2, fma(a0, x0, a1 x1))``; the SSE kernels (``OPENBLAS_CORETYPE=Prescott``) as the plain sums
``a0 b0 + a1 b1 + a2 b2``. :func:`blas_rounding` probes which of the two numpy does here, on random
products of each shape the kernels use, so that a compiled chain (the vision loop's frame: camera pose,
true pixels, the fusion's rotations) equals numpy's bit for bit; where neither matches (another BLAS),
it says so and the callers keep numpy's products.
"""

from __future__ import annotations

from fractions import Fraction
from typing import Any

import numba
import numpy as np
from llvmlite import ir  # type: ignore[import-untyped]
from numba import njit, types
from numba.extending import intrinsic

Array = np.ndarray


@intrinsic
def _fma_llvm(typingctx, a, b, c):  # pragma: no cover - compiled
    """a b + c with one rounding (LLVM's fma: the instruction where the CPU has it, libm's otherwise)."""
    sig = types.float64(types.float64, types.float64, types.float64)

    def codegen(context, builder, signature, args):
        f64 = ir.DoubleType()
        fn = builder.module.declare_intrinsic("llvm.fma", [f64], ir.FunctionType(f64, [f64, f64, f64]))
        return builder.call(fn, args)

    return sig, codegen


def _fma_exact(a: float, b: float, c: float) -> float:
    """a b + c rounded once, in Python (for the kernels run as Python, NUMBA_DISABLE_JIT=1)."""
    return float(Fraction(a) * Fraction(b) + Fraction(c))


fma: Any = _fma_exact if getattr(numba.config, "DISABLE_JIT", 0) else _fma_llvm


@njit(cache=True, error_model="numpy")
def dot3(a0: float, b0: float, a1: float, b1: float, a2: float, b2: float,
         fused: bool) -> float:  # pragma: no cover - compiled
    """One entry of numpy's matrix product (:func:`blas_rounding`): a0 b0 + a1 b1 + a2 b2."""
    if fused:
        return fma(a2, b2, fma(a1, b1, a0 * b0))
    return a0 * b0 + a1 * b1 + a2 * b2


@njit(cache=True, error_model="numpy")
def mm3_into(A: Array, B: Array, C: Array, fused: bool) -> None:  # pragma: no cover - compiled
    """C = A @ B for A (n, 3), B (3, 3) (any strides: a transposed view is numpy's ``.T``), as numpy rounds it."""
    for i in range(A.shape[0]):
        a0, a1, a2 = A[i, 0], A[i, 1], A[i, 2]
        for j in range(3):
            C[i, j] = dot3(a0, B[0, j], a1, B[1, j], a2, B[2, j], fused)


@njit(cache=True, error_model="numpy")
def mv3_into(A: Array, x: Array, y: Array, fused: bool) -> None:  # pragma: no cover - compiled
    """y = A @ x for a C-ordered A (3, 3) and x (3,), as numpy rounds it (its matrix-vector kernel sums in another
    order than the matrix product's; for a transposed A, in yet another: not reproduced here)."""
    for i in range(3):
        if fused:
            y[i] = fma(A[i, 2], x[2], fma(A[i, 0], x[0], A[i, 1] * x[1]))
        else:
            y[i] = A[i, 0] * x[0] + A[i, 1] * x[1] + A[i, 2] * x[2]


_ROUNDING: list[int] = []


def blas_rounding(samples: int = 400) -> int:
    """How numpy's small products round here (probed once per process): 1 fused (FMA kernels), 0 plain sums,
    -1 neither (the compiled chains must not be used). Every shape the kernels use is tried on ``samples``
    random products (each differs between the two roundings with probability ~0.97 per product)."""
    if _ROUNDING:
        return _ROUNDING[0]
    rng = np.random.default_rng(20261224)
    found = -1
    for fused in (True, False):
        if _matches(rng, samples, fused):
            found = int(fused)
            break
    _ROUNDING.append(found)
    return found


def _matches(rng: np.random.Generator, samples: int, fused: bool) -> bool:
    """Whether :func:`mm3_into` and :func:`mv3_into` with ``fused`` equal numpy on random products."""
    for _ in range(samples):
        A, B, X, x = rng.normal(size=(3, 3)), rng.normal(size=(3, 3)), rng.normal(size=(4, 3)), rng.normal(size=3)
        for left, right in ((A, B), (A.T, B), (A, B.T), (X, B)):
            C = np.empty((left.shape[0], 3))
            mm3_into(left, right, C, fused)
            if not np.array_equal(C, left @ right):
                return False
        y = np.empty(3)
        mv3_into(A, x, y, fused)
        if not np.array_equal(y, A @ x):
            return False
    return True
