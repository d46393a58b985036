"""Scenario loading: YAML (safe) + ``--set dotted.key=value`` overrides, validated.

A scenario is a YAML mapping whose ``kind`` names the episode type (see
:mod:`vision_hover.kinds`); the kind's pydantic model validates the rest. Unknown
keys and bad values are refused with a single line naming the dotted key and
what is allowed there.
"""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import yaml
from pydantic import BaseModel, ConfigDict, ValidationError

from vision_hover.errors import ScenarioError
from vision_hover.resources import builtin_scenario_names, builtin_scenario_path


class ConfigModel(BaseModel):
    """Base of every scenario section: unknown keys are errors; values are frozen."""

    model_config = ConfigDict(extra="forbid", frozen=True)


def read_yaml_mapping(path: Path) -> dict[str, Any]:
    """Read a YAML file that must hold a mapping (safe loader only)."""
    try:
        with open(path, encoding="utf-8") as f:
            data = yaml.safe_load(f)
    except FileNotFoundError as exc:
        raise ScenarioError(f"scenario file '{path}' does not exist") from exc
    except yaml.YAMLError as exc:
        raise ScenarioError(f"scenario file '{path}' is not valid YAML: {exc}") from exc
    if not isinstance(data, dict):
        raise ScenarioError(f"scenario file '{path}' must hold a mapping of keys, not {type(data).__name__}")
    return data


def load_raw_scenario(name_or_path: str) -> dict[str, Any]:
    """The raw mapping of a built-in scenario name or a YAML file path."""
    if name_or_path in builtin_scenario_names():
        return read_yaml_mapping(builtin_scenario_path(name_or_path))
    path = Path(name_or_path)
    if path.suffix in (".yaml", ".yml") or path.exists():
        return read_yaml_mapping(path)
    allowed = ", ".join(builtin_scenario_names())
    raise ScenarioError(f"unknown scenario '{name_or_path}'; built-in scenarios: {allowed} (or a .yaml file)")


def apply_override(raw: dict[str, Any], assignment: str) -> None:
    """Apply ``dotted.key=value`` (value in YAML syntax) to ``raw`` in place."""
    if "=" not in assignment:
        raise ScenarioError(f"--set '{assignment}' must look like dotted.key=value")
    key, _, text = assignment.partition("=")
    key = key.strip()
    if not key or any(not part for part in key.split(".")):
        raise ScenarioError(f"--set '{assignment}': '{key}' is not a dotted key")
    try:
        value = yaml.safe_load(text) if text.strip() else None
    except yaml.YAMLError as exc:
        raise ScenarioError(f"--set {key}: '{text}' is not a YAML value ({exc.__class__.__name__})") from exc
    node = raw
    parts = key.split(".")
    for part in parts[:-1]:
        child = node.get(part)
        if child is None:
            child = node[part] = {}
        if not isinstance(child, dict):
            raise ScenarioError(f"--set {key}: '{part}' is a value, not a section")
        node = child
    node[parts[-1]] = value


def _fields_at(model_cls: type[BaseModel], loc: tuple[Any, ...]) -> list[str] | None:
    """Names of the fields of the (sub)model found by following ``loc``."""
    cls: Any = model_cls
    for part in loc:
        fields = getattr(cls, "model_fields", None)
        if fields is None or part not in fields:
            return None
        cls = fields[part].annotation
    fields = getattr(cls, "model_fields", None)
    return sorted(fields) if fields else None


def format_validation_error(exc: ValidationError, model_cls: type[BaseModel], prefix: str = "") -> str:
    """One line for the first problem in ``exc``: the dotted key and what is allowed."""
    err = exc.errors()[0]
    loc = tuple(p for p in err["loc"] if not isinstance(p, int))
    key = prefix + ".".join(str(p) for p in err["loc"])
    if err["type"] == "extra_forbidden":
        allowed = _fields_at(model_cls, loc[:-1]) or []
        where = ".".join(str(p) for p in loc[:-1]) or "the top level"
        return f"unknown scenario key '{key}'; allowed under {where}: {', '.join(allowed)}"
    value = err.get("input")
    return f"scenario key '{key}' = {value!r} is not allowed: {err['msg']}"


def validate(model_cls: type[BaseModel], raw: dict[str, Any]) -> BaseModel:
    """Validate ``raw`` against ``model_cls``; raise :class:`ScenarioError` with one line."""
    try:
        return model_cls.model_validate(raw)
    except ValidationError as exc:
        raise ScenarioError(format_validation_error(exc, model_cls)) from None


def deep_merge(base: dict[str, Any], extra: dict[str, Any]) -> dict[str, Any]:
    """A copy of ``base`` with ``extra`` merged in, recursively for mappings."""
    out = copy.deepcopy(base)
    for k, v in extra.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = deep_merge(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out
