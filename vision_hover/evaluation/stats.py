"""Rates with their Wilson score intervals, and quantiles that say n/a without data."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

Z95 = 1.959963984540054
"""The two-sided 95 % normal quantile."""

QUANTILES = (0.0, 0.05, 0.25, 0.5, 0.75, 0.95, 1.0)


def wilson(successes: int, n: int, z: float = Z95) -> tuple[float | None, float | None, float | None]:
    """(rate, low, high) of ``successes`` in ``n`` with the Wilson score interval; n/a (None) for n = 0.

    low/high = (p + z^2/2n -/+ z sqrt(p(1-p)/n + z^2/4n^2)) / (1 + z^2/n), p = successes / n.
    """
    if n <= 0:
        return None, None, None
    if not 0 <= successes <= n:
        raise ValueError(f"{successes} successes in {n} runs")
    p = successes / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return p, max(0.0, centre - half), min(1.0, centre + half)


def quantiles(values: Sequence[float | None], qs: Sequence[float] = QUANTILES) -> list[float | None]:
    """Quantiles (linear interpolation) of the finite values; None each when there are none."""
    x = np.asarray([v for v in values if v is not None and math.isfinite(v)], dtype=float)
    if x.size == 0:
        return [None] * len(qs)
    return [float(v) for v in np.quantile(x, qs)]
