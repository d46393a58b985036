"""Registry of truth-fed controllers: a scenario whose ``kind`` names one flies it on the truth-fed loop.

Each line is ``name: "module:Factory"``, a :class:`~vision_hover.control.contract.ControllerFactory`
in ``control/``: ``Factory.Config`` is the schema of the scenario's ``controller`` section (with
``rate_hz`` and the set point ``target_p_W``), ``Factory.build(section, vehicle)`` makes the
controller. The episode of such a kind (``vision_hover/episode/registered.py``) is the same for
every entry: the truth-fed loop, set-point metrics, the position-error plot. Adding a controller
is one module in ``control/``, its schema, and one line here (docs/architecture.md, "Adding a
controller").

The Chapter 2-4 kinds (``tracking``, ``path-following``, ``se3-landmark``, ``double-integrator``)
keep their own episode modules (their own metrics and figures) in :mod:`vision_hover.kinds`.
"""

from __future__ import annotations

import importlib
from typing import Any

CONTROLLERS: dict[str, str] = {
    "pd-hover": "vision_hover.control.pd_hover:PDHover",
}


def get_factory(name: str) -> Any:
    """The :class:`~vision_hover.control.contract.ControllerFactory` registered under ``name``."""
    module_name, _, attr = CONTROLLERS[name].partition(":")
    return getattr(importlib.import_module(module_name), attr)
