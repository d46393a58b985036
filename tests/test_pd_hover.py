"""The worked example of docs/architecture.md ("Adding a controller"): the PD hover law in
control/pd_hover.py, its registry line, the scenario examples/pd-hover.yaml, and a flight that
holds the hover its linear analysis predicts."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from vision_hover.control.contract import TruthFedController
from vision_hover.control.pd_hover import hover_position_std, sampled_axis
from vision_hover.control.registry import CONTROLLERS, get_factory
from vision_hover.errors import ScenarioError
from vision_hover.kinds import get_kind, kind_names
from vision_hover.runner import prepare_scenario

EXAMPLE = str(Path(__file__).resolve().parents[1] / "examples" / "pd-hover.yaml")


@pytest.mark.parametrize("name", sorted(CONTROLLERS))
def test_every_registered_controller_is_a_kind(name: str) -> None:
    factory = get_factory(name)
    assert name in kind_names()
    kind = get_kind(name)
    assert kind.Config.model_fields["controller"].annotation is factory.Config
    section = factory.Config()
    assert {"rate_hz", "target_p_W"} <= set(type(section).model_fields)


def test_the_example_scenario_loads_and_refuses_unknown_keys() -> None:
    prepared = prepare_scenario(EXAMPLE)
    assert prepared.config.kind == "pd-hover"
    from vision_hover.episode.registered import vehicle

    config: Any = prepared.config  # a schema made at run time (registered_schema): no static type
    ctrl = get_factory("pd-hover").build(config.controller, vehicle(config))
    assert isinstance(ctrl, TruthFedController)
    with pytest.raises(ScenarioError, match="controller"):
        prepare_scenario(EXAMPLE, ["controller.k_p=1"])


def test_the_sampled_axis_is_the_continuous_pd_for_a_short_hold() -> None:
    """The noise-free part of the sampled model: its dominant poles are exp(lambda T) of
    x'' = -k_p x - k_d x' as T -> 0 (k_p = 4, k_d = 5: lambda = -1, -4)."""
    T = 1e-4
    A, _ = sampled_axis(4.0, 5.0, T)
    poles = np.sort(np.abs(np.linalg.eigvals(A)))[-2:]
    assert np.allclose(poles, np.exp(np.array([-4.0, -1.0]) * T), rtol=0, atol=1e-6)
    with pytest.raises(ValueError, match="unstable"):
        hover_position_std(4.0, 400.0, 0.01, 0.002)  # k_d T > 2: the held derivative term overshoots


def _flight(seed: int) -> tuple[np.ndarray, float]:
    """(per-axis RMS, per-axis max |error|) over the steady-state window of the example at
    ``seed`` from an initial position perturbed by 1e-9 m, and the predicted std."""
    prepared = prepare_scenario(EXAMPLE, ["initial.p_W=[0.500000001, -0.5, 0.5]"], seed=seed)
    c: Any = prepared.config  # a schema made at run time (registered_schema): no static type
    kind = prepared.kind
    sim = kind.simulate(c)
    t, p = sim.log.get("truth.p_W")
    err = p - np.array(c.controller.target_p_W)
    inside = t >= c.metrics.steady_state_start_s
    sigma = hover_position_std(c.controller.kp, c.controller.kd, 1.0 / c.controller.rate_hz,
                               c.mocap.position_sigma_m)
    rms = np.sqrt(np.mean(err[inside] ** 2, axis=0))
    worst = np.max(np.abs(err[inside]), axis=0)
    return np.concatenate([rms, worst]), sigma


@pytest.mark.closed_loop
def test_the_hover_holds_the_predicted_spread_over_seeds() -> None:
    """Seeds 0-4, 1e-9 m initial perturbation, 2 mm mocap noise: each axis's RMS error over the
    steady-state window is the stationary std of the sampled linear loop (hover_position_std)
    within sampling error (each within 0.6-1.5x, the mean of the 15 within 10 %), and no axis
    leaves 5 predicted std."""
    ratios: list[float] = []
    worst: list[float] = []
    for seed in range(5):
        values, sigma = _flight(seed)
        ratios.extend(values[:3] / sigma)
        worst.extend(values[3:] / sigma)
    ratios_a = np.array(ratios)
    assert np.all((ratios_a > 0.6) & (ratios_a < 1.5)), ratios_a
    assert abs(ratios_a.mean() - 1.0) < 0.1, ratios_a.mean()
    assert max(worst) < 5.0, worst
