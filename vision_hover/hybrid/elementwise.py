"""Elementwise math over floats, numpy arrays and CasADi SX, so that one model serves
the simulator (numbers) and the collocation transcription (symbols for IPOPT).

Numbers go to numpy (bit-identical to calling numpy directly); CasADi symbols go to
CasADi's own functions, never through numpy's dispatch. Columns of a node table are
``X[:, j]``: a 1-D array for numpy, an N x 1 SX for CasADi; :func:`columns` stacks
them into an N x k table of the same kind.
"""

from __future__ import annotations

from collections.abc import Sequence

import casadi as ca
import numpy as np

Array = np.ndarray


def symbolic(*xs: object) -> bool:
    """Whether any argument is a CasADi symbolic matrix."""
    return any(isinstance(x, ca.SX | ca.MX) for x in xs)


def sin(x):
    return ca.sin(x) if symbolic(x) else np.sin(x)


def cos(x):
    return ca.cos(x) if symbolic(x) else np.cos(x)


def fabs(x):
    return ca.fabs(x) if symbolic(x) else np.abs(x)


def fmin(a, b):
    return ca.fmin(a, b) if symbolic(a, b) else np.minimum(a, b)


def fmax(a, b):
    return ca.fmax(a, b) if symbolic(a, b) else np.maximum(a, b)


def columns(cols: Sequence) -> Array | ca.SX:
    """Stack node columns (each N values) side by side into an N x k table."""
    if symbolic(*cols):
        return ca.horzcat(*cols)
    return np.stack([np.asarray(c, float).reshape(-1) for c in cols], axis=1)


def constant_column(values: Array, like) -> Array | ca.DM:
    """``values`` (N numbers) as a column that combines elementwise with ``like``."""
    return ca.DM(np.asarray(values, float)) if symbolic(like) else np.asarray(values, float)
