"""Where the package's data lives: camera profiles, rendering assets, scenarios.

An installed wheel carries ``camera/`` and ``rendering/`` under
``vision_hover/_data``; a source checkout (editable install) finds them at the
repository root. Scenarios ship inside the package.
"""

from __future__ import annotations

from functools import cache
from pathlib import Path

_PACKAGE = Path(__file__).resolve().parent


@cache
def data_dir(name: str) -> Path:
    """The folder of packaged data ``name`` ('camera' or 'rendering')."""
    for candidate in (_PACKAGE / "_data" / name, _PACKAGE.parent / name):
        if candidate.is_dir():
            return candidate
    raise FileNotFoundError(f"vision_hover data folder '{name}' is missing from the installation")


def scenarios_dir() -> Path:
    """The folder of built-in scenario YAML files."""
    return _PACKAGE / "scenarios"


def builtin_scenario_names() -> list[str]:
    """Names of the built-in scenarios, sorted."""
    return sorted(p.stem for p in scenarios_dir().glob("*.yaml"))


def builtin_scenario_path(name: str) -> Path:
    """The YAML file of built-in scenario ``name``."""
    return scenarios_dir() / f"{name}.yaml"
