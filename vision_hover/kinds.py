"""Registry of episode kinds: the ``kind`` key of a scenario picks one.

Each entry is ``"module:attribute"`` of an object with

- ``Config``: the pydantic scenario model (a :class:`vision_hover.scenarios.base.ScenarioBase`);
- the three stages ``simulate``, ``score``, ``report`` (:mod:`vision_hover.episode.base`);
- ``run(config, out_dir, progress, **options) -> EpisodeResult``: the stages chained
  (:func:`vision_hover.episode.base.run_stages`), with the kind's own options (``--video``).

A truth-fed controller registered in :mod:`vision_hover.control.registry` is a kind of the same
name (its episode: :mod:`vision_hover.episode.registered`).

Imports are lazy so that a kind's dependencies load only when it runs.
"""

from __future__ import annotations

import importlib
from typing import Any

from vision_hover.errors import ScenarioError

KINDS: dict[str, str] = {
    "vision": "vision_hover.episode.vision:VisionEpisode",
    "hybrid-slope": "vision_hover.hybrid.episode:SlopeEpisode",
    "tracking": "vision_hover.episode.tracking:TrackingEpisode",
    "path-following": "vision_hover.episode.path_following:PathFollowingEpisode",
    "se3-landmark": "vision_hover.episode.se3_landmark:SE3LandmarkEpisode",
    "double-integrator": "vision_hover.episode.double_integrator:DoubleIntegratorEpisode",
}


def kind_names() -> list[str]:
    """Every kind: those above and one per registered truth-fed controller."""
    from vision_hover.control.registry import CONTROLLERS

    return sorted({*KINDS, *CONTROLLERS})


def get_kind(name: Any) -> Any:
    """The episode kind registered under ``name``: an entry above, or a registered truth-fed
    controller (:mod:`vision_hover.control.registry`) flown by :mod:`vision_hover.episode.registered`."""
    if not isinstance(name, str) or name not in kind_names():
        raise ScenarioError(f"scenario key 'kind' = {name!r} is not allowed; kinds: {', '.join(kind_names())}")
    if name not in KINDS:
        from vision_hover.episode.registered import registered_kind

        return registered_kind(name)
    module_name, _, attr = KINDS[name].partition(":")
    return getattr(importlib.import_module(module_name), attr)
