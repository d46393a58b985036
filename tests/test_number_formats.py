"""The dataset number formats against Python's own: CSV rows (orjson) read back to the same bits
with the same shortest digits as ``repr``; YAML numbers load back as the same floats in PyYAML."""

from __future__ import annotations

import math
from decimal import Decimal

import numpy as np
import yaml

from vision_hover.datasets.calibration import yaml_float
from vision_hover.datasets.layout import fmt, fmt_row


def _random_doubles(n: int) -> list[float]:
    """Every exponent and sign: random bit patterns (finite), plus typical magnitudes and edge values."""
    rng = np.random.default_rng(7)
    bits = rng.integers(0, 2**64 - 1, size=n, dtype=np.uint64, endpoint=True).view(np.float64)
    x = np.concatenate([bits[np.isfinite(bits)], rng.normal(size=n), rng.normal(size=n) * 1e-3,
                        [0.0, -0.0, 5e-324, -5e-324, 2.2250738585072014e-308, 1.7976931348623157e308, 1e-7, 1e16]])
    return x.tolist()


def test_rows_read_back_bit_for_bit_with_the_shortest_digits():
    values = _random_doubles(100_000)
    for start in range(0, len(values), 1000):
        chunk = values[start:start + 1000]
        fields = fmt_row(chunk).split(",")
        back = [float(f) for f in fields]
        assert np.array_equal(np.array(back).view(np.int64), np.array(chunk).view(np.int64))
        # the same decimal as repr: repr writes the shortest digits that round-trip
        assert all(Decimal(f) == Decimal(repr(v)) for f, v in zip(fields, chunk, strict=True))


def test_rows_of_ints_numpy_scalars_and_non_finite_values():
    ns = 1_403_636_579_758_555_392
    text = fmt_row([ns, np.int64(-3), np.float64(0.1), np.float32(0.1), math.nan, math.inf, -math.inf, 2.5])
    assert text.split(",") == [str(ns), "-3", "0.1", repr(float(np.float32(0.1))), "nan", "inf", "-inf", "2.5"]
    assert fmt_row([1.5, -0.25, 3], " ") == "1.5 -0.25 3"
    assert fmt(np.float32(0.1)) == repr(float(np.float32(0.1))) and fmt(-0.0) == "-0.0"


def test_yaml_numbers_load_back_as_the_same_floats():
    values = [v for v in _random_doubles(3000)] + [1e-5, 1.8e-5, 1e-7, 1e16, 1.5e300, -2e-310]
    text = "values: [" + ", ".join(yaml_float(v) for v in values) + "]\n"
    loaded = yaml.safe_load(text)["values"]
    assert all(type(x) is float for x in loaded)  # '1e-07' would load as a string
    assert loaded == [v + 0.0 for v in values]  # same floats (signed zeros dropped)
    assert yaml.safe_load(yaml_float(-0.0)) == 0.0 and not yaml_float(-0.0).startswith("-")
