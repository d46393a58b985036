"""PyBullet cross-check: an independent rigid-body engine gives the same mode sequences."""

from typing import cast

import numpy as np
import pytest

from vision_hover.hybrid.build import build
from vision_hover.hybrid.config import SlopeConfig
from vision_hover.hybrid.pybullet_check import cross_check
from vision_hover.runner import prepare_scenario


@pytest.mark.parametrize("name, designed", [("takeoff-slope", ["LL", "TL", "TLs", "FF"]),
                                            ("takeoff-heuristic", None)])
def test_pybullet_mode_sequence_matches_the_hybrid_simulator(name, designed):
    cfg = cast(SlopeConfig, prepare_scenario(name).config)
    setup = build(cfg)
    res = setup.simulator.run(setup.controller, setup.x0, cfg.duration, np.random.default_rng(cfg.seed))
    out = cross_check(cfg, setup.maneuvers, res)
    assert out["matches"], out
    if designed is not None:
        assert out["mode_sequence"] == designed and not out["collided"]
        assert max(abs(d) for d in out["transition_time_differences_s"]) < 0.3
    else:
        assert out["collided"]
