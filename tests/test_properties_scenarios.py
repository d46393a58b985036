"""Property-based: hostile values on every key of every built-in scenario never give a traceback.

The scenario validator (:func:`vision_hover.runner.prepare_scenario`, the path of ``--set``) either
accepts a value or refuses it with one VisionHoverError line; for a subset of kinds, a value the
validator accepts builds and flies the episode for a tiny duration, or ends it with one line
(EpisodeError) and no output folder. Draws are derandomized (tests/conftest.py).
"""

from __future__ import annotations

import math
import tempfile
from functools import cache
from pathlib import Path
from typing import Any

import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from vision_hover.errors import VisionHoverError
from vision_hover.resources import builtin_scenario_names
from vision_hover.runner import prepare_scenario, run_prepared

HOSTILE_NUMBERS = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([math.nan, math.inf, -math.inf, 1e308, -1e308, 1e300, 1e12, -1e12, 1e-300, -1e-300, 0.0, -0.0,
                     -1.0, 10**30, -(10**30), 2**63, 0, -1]),
    st.integers(),
)
HOSTILE = st.one_of(
    HOSTILE_NUMBERS,
    st.none(),
    st.booleans(),
    st.text(max_size=12),
    st.lists(HOSTILE_NUMBERS, max_size=5),
    st.lists(st.lists(HOSTILE_NUMBERS, max_size=3), max_size=5),
    st.dictionaries(st.text(max_size=5), HOSTILE_NUMBERS, max_size=3),
)


def _leaves(value: Any, prefix: str = "") -> list[tuple[str, Any]]:
    if isinstance(value, dict):
        return [leaf for k, v in value.items() for leaf in _leaves(v, f"{prefix}{k}.")]
    return [(prefix[:-1], value)]


@cache
def _keys(name: str) -> list[str]:
    """Every key of the scenario with its defaults resolved (sections' keys included)."""
    resolved = prepare_scenario(name).config.model_dump(mode="json")
    keys = [k for k, _ in _leaves(resolved)]
    sections = sorted({k.rsplit(".", 1)[0] for k in keys if "." in k})
    return keys + sections


def _yaml_text(value: Any) -> str:
    """``value`` as the YAML text a user would type after ``key=``."""
    text = yaml.safe_dump(value, default_flow_style=True, width=10**6)
    return text.removesuffix("\n").removesuffix("\n...").strip()


def _one_line_refusal(exc: VisionHoverError) -> None:
    message = str(exc)
    assert message and "\n" not in message, message


@given(name=st.sampled_from(builtin_scenario_names()), data=st.data())
@settings(max_examples=150)
def test_hostile_value_on_any_key_is_accepted_or_refused_in_one_line(name, data):
    key = data.draw(st.one_of(st.sampled_from(_keys(name)), st.text(min_size=1, max_size=12)), label="key")
    value = data.draw(HOSTILE, label="value")
    try:
        prepare_scenario(name, [f"{key}={_yaml_text(value)}"])
    except VisionHoverError as exc:
        _one_line_refusal(exc)


@given(name=st.sampled_from(builtin_scenario_names()), data=st.data())
@settings(max_examples=60)
def test_several_hostile_overrides_at_once(name, data):
    keys = data.draw(st.lists(st.sampled_from(_keys(name)), min_size=2, max_size=4), label="keys")
    values = [data.draw(HOSTILE_NUMBERS, label=k) for k in keys]
    try:
        prepare_scenario(name, [f"{k}={_yaml_text(v)}" for k, v in zip(keys, values, strict=True)])
    except VisionHoverError as exc:
        _one_line_refusal(exc)


# The kinds flown for a few steps, with what makes them quick (the analytic camera, the numpy plant).
QUICK = {
    "hover": ["camera.profile=ci", "camera.renderer=analytic", "duration=0.1"],
    "hover-wind": ["camera.renderer=analytic", "duration=0.1", "wind.gust.start_s=0"],  # in its gust
    "double-integrator": ["duration=0.05", "metrics.steady_state_start_s=0", "plant.engine=numpy"],
    "tracking-rate": ["duration=0.05", "metrics.steady_state_start_s=0"],
    "tracking-blade-mqx": ["duration=0.05", "metrics.steady_state_start_s=0"],
    "path-following-gust": ["duration=0.05", "metrics.steady_state_start_s=0"],
    "se3-landmark": ["duration=0.05", "metrics.steady_state_start_s=0", "plant.engine=numpy"],
}
FINITE_HOSTILE = st.one_of(st.sampled_from([1e300, -1e300, 1e12, -1e12, 1e9, -1e9, 1e-300, 1e-12, 0.0, -1.0]),
                           st.floats(allow_nan=False, allow_infinity=False))


def _numeric_keys(name: str) -> list[tuple[str, int]]:
    """(key, length) of the numeric keys (length 0: a number; n: a list of n numbers)."""
    resolved = prepare_scenario(name, QUICK[name]).config.model_dump(mode="json")
    out = []
    for key, value in _leaves(resolved):
        if key in ("kind", "seed", "duration") or key.startswith("metrics.") or isinstance(value, bool):
            continue
        if isinstance(value, int | float):
            out.append((key, 0))
        elif isinstance(value, list) and value and all(isinstance(v, int | float) for v in value):
            out.append((key, len(value)))
    return out


@given(name=st.sampled_from(sorted(QUICK)), data=st.data())
@settings(max_examples=6)
def test_accepted_hostile_values_fly_or_end_in_one_line(name, data):
    key, n = data.draw(st.sampled_from(_numeric_keys(name)), label="key")
    x = data.draw(FINITE_HOSTILE, label="value")
    value = [x] * n if n else x
    try:
        prepared = prepare_scenario(name, [*QUICK[name], f"{key}={_yaml_text(value)}"])
    except VisionHoverError as exc:
        _one_line_refusal(exc)
        return
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "run"
        try:
            result = run_prepared(prepared, out, progress=False)
        except VisionHoverError as exc:
            _one_line_refusal(exc)
            assert not out.exists()
            return
        assert (out / "metrics.json").is_file() and result.metrics["kind"] == prepared.config.kind


@cache
def _number_keys(name: str) -> list[tuple[str, int]]:
    """(key, length) of every key of the scenario that holds a number (0) or a list of n numbers (n)."""
    resolved = prepare_scenario(name).config.model_dump(mode="json")
    out = []
    for key, value in _leaves(resolved):
        if isinstance(value, bool):
            continue
        if isinstance(value, int | float):
            out.append((key, 0))
        elif isinstance(value, list) and value and all(isinstance(v, int | float) and not isinstance(v, bool)
                                                       for v in value):
            out.append((key, len(value)))
    return out


@given(name=st.sampled_from(builtin_scenario_names()), data=st.data())
@settings(max_examples=100)
def test_a_boolean_where_a_number_goes_is_refused_naming_the_key(name, data):
    """pydantic's lax mode reads true as 1: ``duration=true`` flew a 1 s episode. Every number is refused a
    boolean, alone or as an element of its list."""
    key, n = data.draw(st.sampled_from(_number_keys(name)), label="key")
    flag = data.draw(st.booleans(), label="flag")
    value: Any = flag
    if n:
        value = [0.5] * n
        value[data.draw(st.integers(0, n - 1), label="at")] = flag
    try:
        prepare_scenario(name, [f"{key}={_yaml_text(value)}"])
    except VisionHoverError as exc:
        _one_line_refusal(exc)
        assert f"'{key}'" in str(exc) or f"entry '{key.rsplit('.', 1)[-1]}'" in str(exc), str(exc)  # a mapping's entry
        assert "not true/false" in str(exc), str(exc)
    else:
        raise AssertionError(f"{name}: {key}={_yaml_text(value)} was accepted")
