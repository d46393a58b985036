"""Scenario values as YAML text for ``--set key=value`` that reads back as the same value.

A sampled float must reach the run through the same text as the printed reproduce line, so the
study applies its sampled values through this text too, and checks that :func:`vision_hover.yaml_loader.load` gives
back the same bits (:func:`yaml_float` writes ``1.0e-05``, which plain PyYAML, reading YAML 1.1, also reads as a float).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import yaml

from vision_hover import yaml_loader
from vision_hover.errors import ScenarioError


def plain(value: Any) -> Any:
    """numpy scalars and arrays as Python numbers and lists."""
    if isinstance(value, np.ndarray):
        return [plain(v) for v in value.tolist()]
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, list | tuple):
        return [plain(v) for v in value]
    if isinstance(value, dict):
        return {str(k): plain(v) for k, v in value.items()}
    return value


def yaml_text(value: Any) -> str:
    """``value`` (None, bool, int, finite float, str, list, mapping) as one line of YAML flow text."""
    value = plain(value)
    if value is None or isinstance(value, bool | str):
        return yaml.safe_dump(value, default_flow_style=True, width=10**9).removesuffix("\n...\n").strip()
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            raise ScenarioError(f"value {value!r} is not a finite number")
        from vision_hover.datasets.calibration import yaml_float  # (imports the scene: only when needed)

        return yaml_float(value)
    if isinstance(value, list):
        return "[" + ", ".join(yaml_text(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{yaml_text(k)}: {yaml_text(v)}" for k, v in value.items()) + "}"
    raise ScenarioError(f"value {value!r} of type {type(value).__name__} cannot be a scenario value")


def same_bits(a: Any, b: Any) -> bool:
    """Whether two plain values are equal, floats bit for bit (so 0.0 != -0.0, nan == nan)."""
    if isinstance(a, float) or isinstance(b, float):
        return type(a) is type(b) and np.float64(a).tobytes() == np.float64(b).tobytes()
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(same_bits(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(same_bits(a[k], b[k]) for k in a)
    return type(a) is type(b) and a == b


def as_override(key: str, value: Any) -> tuple[str, Any]:
    """``(key=text, value as read back from text)``; the read-back value is what the run uses."""
    try:
        text = yaml_text(value)
    except ScenarioError as exc:
        raise ScenarioError(f"{key}: {exc}") from None
    back = yaml_loader.load(text)
    return f"{key}={text}", back
