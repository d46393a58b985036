"""Load a scenario: the YAML file or built-in name, the ``--set`` overrides and ``--seed``, validated
against the schema of its ``kind``.

:data:`SCHEMAS` names each kind's schema as ``"module:attribute"``, imported only when a scenario
of that kind is loaded, so that loading a scenario (a dataset's, a run folder's) imports no
episode: the episode kinds themselves are :data:`vision_hover.kinds.KINDS`, and each kind's
``Config`` is the class named here (tests/test_scenario_config.py).
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from vision_hover.config import apply_override, fields_at, load_raw_scenario, validate
from vision_hover.errors import ScenarioError
from vision_hover.scenarios.base import ScenarioBase

SCHEMAS: dict[str, str] = {
    "vision": "vision_hover.scenarios.vision:VisionScenario",
    "hybrid-slope": "vision_hover.hybrid.config:SlopeConfig",
    "tracking": "vision_hover.scenarios.tracking:Config",
    "path-following": "vision_hover.scenarios.path_following:Config",
    "se3-landmark": "vision_hover.scenarios.se3_landmark:Config",
    "double-integrator": "vision_hover.scenarios.double_integrator:Config",
}
"""Kind -> its scenario schema (a :class:`~vision_hover.scenarios.base.ScenarioBase`)."""

_VISION_RENAMED = {
    ("vehicle", "mass"): "vehicle.mass_kg",
    ("vehicle", "inertia"): "vehicle.inertia_diag_kg_m2",
    ("vehicle", "gravity"): "vehicle.gravity_m_s2",
    ("initial", "position"): "initial.p_W",
    ("initial", "velocity"): "initial.v_W",
    ("initial", "attitude_rpy_deg"): "initial.rpy_deg",
    ("sensors", "gyro", "bias"): "sensors.gyro.bias_B",
    ("sensors", "gyro", "noise_sigma"): "sensors.gyro.noise_sigma_rad_s",
    ("sensors", "altimeter", "noise_sigma"): "sensors.altimeter.noise_sigma_m",
}
_TRUTH_FED_RENAMED = {
    ("plant", "mass_kg"): "vehicle.mass_kg",
    ("plant", "inertia_diag"): "vehicle.inertia_diag_kg_m2",
    ("plant", "gravity"): "vehicle.gravity_m_s2",
    ("plant", "initial"): "initial",
    ("mocap", "gyro", "bias_rad_s"): "mocap.gyro.bias_B",
}
RENAMED: dict[str, dict[tuple[str, ...], str]] = {
    "vision": _VISION_RENAMED,
    **{kind: _TRUTH_FED_RENAMED for kind in ("tracking", "path-following", "se3-landmark", "double-integrator")},
}
"""Kind -> {old key path: new dotted key}: the keys renamed when every kind took one vocabulary for
the vehicle, its initial state and the gyro noise (issue 13; docs/conventions.md, "Scenario
vocabulary"). An old key is refused like any unknown key, with its new name."""


def _renamed_key(raw: dict[str, Any], kind: str, schema: type[ScenarioBase]) -> str | None:
    """The refusal of the first old key of :data:`RENAMED` present in ``raw``, or None."""
    for path, new in RENAMED.get(kind, {}).items():
        node: Any = raw
        for part in path:
            if not isinstance(node, dict) or part not in node:
                break
            node = node[part]
        else:
            allowed = fields_at(schema, path[:-1]) or []
            return (f"unknown scenario key '{'.'.join(path)}'; allowed under {'.'.join(path[:-1])}: "
                    f"{', '.join(allowed)} (renamed: it is '{new}' now, docs/conventions.md)")
    return None


def schema_for(kind: Any) -> type[ScenarioBase]:
    """The scenario schema of ``kind``; one line naming the kinds for an unknown one."""
    from vision_hover.control.registry import CONTROLLERS

    if isinstance(kind, str) and kind not in SCHEMAS and kind in CONTROLLERS:
        from vision_hover.scenarios.registered import registered_schema

        return registered_schema(kind)
    if not isinstance(kind, str) or kind not in SCHEMAS:
        kinds = sorted({*SCHEMAS, *CONTROLLERS})
        raise ScenarioError(f"scenario key 'kind' = {kind!r} is not allowed; kinds: {', '.join(kinds)}")
    module_name, _, attr = SCHEMAS[kind].partition(":")
    schema: type[ScenarioBase] = getattr(importlib.import_module(module_name), attr)
    return schema


@dataclass(frozen=True)
class LoadedScenario:
    """A validated scenario: its name (the file's stem), the config, the overrides applied."""

    name: str
    config: Any
    overrides: tuple[str, ...] = ()


def load_scenario(name_or_path: str, overrides: list[str] | tuple[str, ...] = (),
                  seed: int | None = None) -> LoadedScenario:
    """Load ``name_or_path``, apply ``--set`` overrides and ``--seed``, validate against the kind's
    schema; every refusal is one :class:`ScenarioError` line."""
    raw = load_raw_scenario(name_or_path)
    for assignment in overrides:
        apply_override(raw, assignment)
    if seed is not None:
        raw["seed"] = seed
    schema = schema_for(raw.get("kind"))
    renamed = _renamed_key(raw, raw["kind"], schema)
    if renamed is not None:
        raise ScenarioError(renamed)
    config = validate(schema, raw)
    return LoadedScenario(Path(name_or_path).stem, config, tuple(overrides))
