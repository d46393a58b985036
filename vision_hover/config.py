"""Scenario loading: YAML (safe) + ``--set dotted.key=value`` overrides, validated.

A scenario is a YAML mapping whose ``kind`` names the episode type (see
:mod:`vision_hover.kinds`); the kind's pydantic model validates the rest. Unknown
keys and bad values are refused with a single line naming the dotted key and
what is allowed there. Every number of every kind must be finite: NaN and infinity
are refused here, once, for all sections (:class:`ConfigModel`), hybrid-slope included; and a
number is never a boolean (``duration: true`` is refused, not read as 1 s).
"""

from __future__ import annotations

import copy
import types
import typing
from pathlib import Path
from typing import Any

import yaml
from pydantic import BaseModel, ConfigDict, ValidationError, ValidationInfo, field_validator

from vision_hover import yaml_loader
from vision_hover.errors import ScenarioError
from vision_hover.resources import builtin_scenario_names, builtin_scenario_path


class ConfigModel(BaseModel):
    """Base of every scenario section: unknown keys are errors; values are frozen; floats must be
    finite (``allow_inf_nan=False`` reaches every float of the section, in tuples, lists and
    dicts too): a NaN or an infinity is refused with the key that holds it."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    @field_validator("*", mode="before")
    @classmethod
    def _no_boolean_numbers(cls, value: Any, info: ValidationInfo) -> Any:
        """Refuse true/false where the field holds numbers (pydantic's lax mode would read them as 1 and 0)."""
        field = cls.model_fields.get(info.field_name or "")
        where = None if field is None else _boolean_for_number(field.annotation, value)
        if where is not None:
            raise ValueError(f"a number is expected{' at its ' + where if where else ''}, not true/false")
        return value


def _number_parts(annotation: Any) -> tuple[bool, Any]:
    """(whether ``annotation`` admits a bare int or float and no bool, the element type of its list/tuple form or the
    value type of its mapping form)."""
    origin = typing.get_origin(annotation)
    if origin is typing.Annotated:
        return _number_parts(typing.get_args(annotation)[0])
    if origin in (typing.Union, types.UnionType):
        args = typing.get_args(annotation)
        if bool in args:
            return False, None
        parts = [_number_parts(a) for a in args]
        elements = [e for _, e in parts if e is not None]
        return any(n for n, _ in parts), (elements[0] if elements else None)
    if origin in (tuple, list):
        items = [a for a in typing.get_args(annotation) if a is not Ellipsis]
        return False, (items[0] if items and all(a == items[0] for a in items) else None)
    if origin is dict:
        return False, typing.get_args(annotation)[1]
    return annotation in (int, float), None


def _boolean_for_number(annotation: Any, value: Any) -> str | None:
    """Where ``value`` puts a bool where ``annotation`` wants a number ("" for itself, "element i", "entry 'k'" of its
    list/tuple or mapping); None where it does not."""
    number, element = _number_parts(annotation)
    if isinstance(value, bool):
        return "" if number else None
    if element is None or not _number_parts(element)[0]:
        return None
    if isinstance(value, dict):
        return next((f"entry '{printable(k)}'" for k, v in value.items() if isinstance(v, bool)), None)
    if isinstance(value, list | tuple):
        return next((f"element {i}" for i, v in enumerate(value) if isinstance(v, bool)), None)
    return None


YAML_ERRORS = (yaml.YAMLError, ValueError, RecursionError)
"""What PyYAML's safe loader raises on bad text: YAMLError, and ValueError (a date such as
2001-13-01) or RecursionError (deep nesting) from its constructors."""


def _one_line(text: object) -> str:
    return " ".join(str(text).split())


def printable(text: str) -> str:
    """``text`` with control characters (newlines, tabs, ...) escaped, for one-line messages."""
    text = str(text)
    return text if text.isprintable() else "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)


_PARSED: dict[str, Any] = {}
_PARSED_KEEP = 32


def _parsed(text: str) -> Any:
    """``yaml_loader.load(text)``, parsed once per text in this process (a study's runs read the same file):
    a deep copy of the first parse each time (the caller may change it)."""
    if text not in _PARSED:
        if len(_PARSED) >= _PARSED_KEEP:
            _PARSED.pop(next(iter(_PARSED)))
        _PARSED[text] = yaml_loader.load(text)
    return copy.deepcopy(_PARSED[text])


def read_yaml_mapping(path: Path, what: str = "scenario file") -> dict[str, Any]:
    """Read a YAML file that must hold a mapping (safe loader only); any problem with the file
    (missing, a folder, unreadable, not UTF-8, not YAML, not a mapping) is one ScenarioError."""
    try:
        text = Path(path).read_text(encoding="utf-8")
    except FileNotFoundError as exc:
        raise ScenarioError(f"{what} '{path}' does not exist") from exc
    except IsADirectoryError as exc:
        raise ScenarioError(f"{what} '{path}' is a folder, not a YAML file") from exc
    except UnicodeDecodeError as exc:
        raise ScenarioError(f"{what} '{path}' is not UTF-8 text (byte {exc.start}); a scenario is a YAML "
                            "text file") from exc
    except OSError as exc:
        raise ScenarioError(f"{what} '{path}' cannot be read: {exc.strerror or exc}") from exc
    try:
        data = _parsed(text)
    except YAML_ERRORS as exc:
        raise ScenarioError(f"{what} '{path}' is not valid YAML: {_one_line(exc)}") from exc
    if not isinstance(data, dict):
        raise ScenarioError(f"{what} '{path}' must hold a mapping of keys, not {type(data).__name__}")
    return data


def load_raw_scenario(name_or_path: str) -> dict[str, Any]:
    """The raw mapping of a built-in scenario name or a YAML file path."""
    if name_or_path in builtin_scenario_names():
        return read_yaml_mapping(builtin_scenario_path(name_or_path))
    path = Path(name_or_path)
    if path.suffix in (".yaml", ".yml") or path.exists() or path.is_symlink():
        return read_yaml_mapping(path)
    allowed = ", ".join(builtin_scenario_names())
    raise ScenarioError(f"unknown scenario '{name_or_path}'; built-in scenarios: {allowed} (or a .yaml file)")


def apply_override(raw: dict[str, Any], assignment: str) -> None:
    """Apply ``dotted.key=value`` (value in YAML syntax) to ``raw`` in place."""
    if "=" not in assignment:
        raise ScenarioError(f"--set '{printable(assignment)}' must look like dotted.key=value")
    key, _, text = assignment.partition("=")
    key = key.strip()
    if not key or any(not part for part in key.split(".")) or not key.isprintable():
        raise ScenarioError(f"--set '{printable(assignment)}': '{printable(key)}' is not a dotted key")
    try:
        value = yaml_loader.load(text) if text.strip() else None
    except YAML_ERRORS as exc:
        raise ScenarioError(f"--set {key}: '{printable(text)}' is not a YAML value ({exc.__class__.__name__})") from exc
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


def fields_at(model_cls: type[BaseModel], loc: tuple[Any, ...]) -> list[str] | None:
    """Names of the fields of the (sub)model found by following ``loc``."""
    cls: Any = model_cls
    for part in loc:
        fields = getattr(cls, "model_fields", None)
        if fields is None or part not in fields:
            return None
        cls = fields[part].annotation
    fields = getattr(cls, "model_fields", None)
    return sorted(fields) if fields else None


def dotted_key(loc: tuple[Any, ...], prefix: str = "") -> str:
    """``('initial', 'p_W', 0)`` -> ``initial.p_W[0]``."""
    key = prefix
    for part in loc:
        key += f"[{part}]" if isinstance(part, int) else (f".{part}" if key else str(part))
    return key


def _short_repr(value: Any, limit: int = 60) -> str:
    text = _one_line(repr(value))
    return text if len(text) <= limit else text[: limit - 3] + "..."


def format_validation_error(exc: ValidationError, model_cls: type[BaseModel], prefix: str = "") -> str:
    """One line for the first problem in ``exc``: the dotted key and what is allowed."""
    err = exc.errors()[0]
    loc = tuple(p for p in err["loc"] if not isinstance(p, int))
    key = printable(dotted_key(tuple(err["loc"]), prefix))
    if err["type"] == "extra_forbidden":
        allowed = fields_at(model_cls, loc[:-1]) or []
        where = printable(".".join(str(p) for p in loc[:-1])) or "the top level"
        return f"unknown scenario key '{key}'; allowed under {where}: {', '.join(allowed)}"
    msg = err["msg"]
    if err["type"] == "finite_number":
        msg = "it must be a finite number (NaN and infinity are not allowed)"
    elif err["type"] == "value_error":
        msg = msg.removeprefix("Value error, ")
    value = err.get("input")
    if isinstance(value, dict):  # a section's own check (its keys together)
        return f"scenario key '{key}' is not allowed as set: {_one_line(msg)}"
    return f"scenario key '{key}' = {_short_repr(value)} is not allowed: {_one_line(msg)}"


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
