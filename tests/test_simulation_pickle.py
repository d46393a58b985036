"""Every kind's ``simulate(config)`` is picklable in and out (docs/architecture.md, "A run in three
stages"): the config and the :class:`~vision_hover.episode.base.Simulation` survive a pickle round
trip, and the unpickled simulation scores exactly as the original (studies ship both to workers)."""

from __future__ import annotations

import math
import pickle
from typing import Any

import pytest

from vision_hover import api
from vision_hover.kinds import KINDS

SHORT = {
    "hover": ["camera.renderer=analytic", "camera.profile=ci", "duration=1"],
    "double-integrator": ["duration=1", "metrics.steady_state_start_s=0.5"],
    "tracking-rate": ["duration=1", "metrics.steady_state_start_s=0.5"],
    "path-following": ["duration=1", "metrics.steady_state_start_s=0.5"],
    "se3-landmark": ["duration=1", "metrics.steady_state_start_s=0.5"],
    "takeoff-slope": ["duration=3", "pybullet_check=true"],  # planned maneuvers flown, and in PyBullet
    "landing-slope": ["duration=2"],  # the landing planner
    "takeoff-heuristic": ["duration=1"],
}
"""Built-in scenarios cut short, together every kind (the take-off's plans and cross-check, the
landing planner and the open-loop heuristic of the hybrid kind)."""


def _same(a: Any, b: Any) -> bool:
    """Equal, NaN equal to NaN, recursively through dicts and lists."""
    if isinstance(a, dict):
        return isinstance(b, dict) and a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, list | tuple):
        return isinstance(b, list | tuple) and len(a) == len(b) and all(map(_same, a, b))
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return bool(a == b) and type(a) is type(b)


def test_the_scenarios_cover_every_kind():
    assert {api.load_scenario(name).config.kind for name in SHORT} == set(KINDS)


@pytest.mark.parametrize("name", list(SHORT))
def test_simulation_pickles_and_scores_the_same(name):
    scenario = api.load_scenario(name, SHORT[name])
    config = pickle.loads(pickle.dumps(scenario.config))
    assert config == scenario.config
    simulation = scenario.kind.simulate(config)
    again = pickle.loads(pickle.dumps(simulation, protocol=pickle.HIGHEST_PROTOCOL))
    assert again.log.names() == simulation.log.names()
    original = scenario.kind.score(config, simulation)
    assert _same(scenario.kind.score(config, again), original)
    if name == "takeoff-slope":
        assert original["plan_success"] and "pybullet" in original
