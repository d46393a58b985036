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

from vision_hover.config import apply_override, load_raw_scenario, validate
from vision_hover.errors import ScenarioError
from vision_hover.scenarios.base import ScenarioBase

SCHEMAS: dict[str, str] = {
    "vision": "vision_hover.scenarios.vision:VisionScenario",
    "hybrid-slope": "vision_hover.hybrid.config:SlopeConfig",
    "tracking": "vision_hover.episode.tracking:Config",
    "path-following": "vision_hover.episode.path_following:Config",
    "se3-landmark": "vision_hover.episode.se3_landmark:Config",
    "double-integrator": "vision_hover.episode.double_integrator:Config",
}
"""Kind -> its scenario schema (a :class:`~vision_hover.scenarios.base.ScenarioBase`)."""


def schema_for(kind: Any) -> type[ScenarioBase]:
    """The scenario schema of ``kind``; one line naming the kinds for an unknown one."""
    if not isinstance(kind, str) or kind not in SCHEMAS:
        raise ScenarioError(f"scenario key 'kind' = {kind!r} is not allowed; kinds: {', '.join(sorted(SCHEMAS))}")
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
    config = validate(schema_for(raw.get("kind")), raw)
    return LoadedScenario(Path(name_or_path).stem, config, tuple(overrides))
