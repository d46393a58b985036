"""The one multi-rate runner (vision_hover/systems/runner.py): its scheduling rule, the order its
blocks fire in, the plant advanced from event to event, and the refusal of a rate above physics."""

from __future__ import annotations

import pytest

from vision_hover.errors import ScenarioError
from vision_hover.resources import builtin_scenario_names
from vision_hover.runner import prepare_scenario
from vision_hover.scenarios.base import ScenarioBase
from vision_hover.systems.runner import Block, event_steps, run_blocks


class RateSchedule:
    """The vision loop's rule before issue 13 (episode/schedule.py, verbatim): fires at t = 0,
    1/rate, 2/rate, ... at the first physics step at or after each instant (a running sum of
    periods, 1e-9 s of slack), skipping the instants a slower physics clock missed."""

    def __init__(self, rate_hz: float, eps: float = 1e-9) -> None:
        self.period = 1.0 / float(rate_hz)
        self._next = 0.0
        self._eps = eps

    def due(self, t: float) -> bool:
        if t + self._eps >= self._next:
            self._next += self.period
            while self._next <= t + self._eps:
                self._next += self.period
            return True
        return False


def _old_rule(n_steps: int, dt: float, rate_hz: float) -> list[int]:
    """Steps 0..n_steps-1 at which the old rule fires, stepping t = k dt as the old loop did."""
    schedule = RateSchedule(rate_hz)
    return [k for k in range(n_steps) if schedule.due(k * dt)]


def _builtin_clocks() -> list[tuple[str, float, float, float]]:
    """(scenario, physics Hz, event Hz, duration) for every clock of every built-in fixed-step scenario."""
    out: list[tuple[str, float, float, float]] = []
    for name in builtin_scenario_names():
        config: ScenarioBase = prepare_scenario(name).config
        rates = config.clock_rates()
        if rates is None:
            continue
        (_, physics_hz), events = rates
        out.extend((name, physics_hz, hz, config.duration) for _, hz in events)
    return out


BUILTIN_CLOCKS = _builtin_clocks()


def test_the_builtin_scenarios_have_clocks() -> None:
    kinds = {prepare_scenario(name).config.kind for name, *_ in BUILTIN_CLOCKS}
    assert {"vision", "tracking", "path-following", "se3-landmark", "double-integrator"} <= kinds


@pytest.mark.parametrize(("name", "physics_hz", "rate_hz", "duration"), BUILTIN_CLOCKS)
def test_the_rule_fires_where_the_old_vision_rule_did(name: str, physics_hz: float, rate_hz: float,
                                                      duration: float) -> None:
    """For every rate pair of the built-in scenarios, over the scenario's whole run (and the last
    step, which the vision loop samples too), the one rule and RateSchedule fire at the same steps."""
    dt = 1.0 / physics_hz
    n = round(duration / dt) + 1
    assert event_steps(n, dt, rate_hz) == _old_rule(n, dt, rate_hz)


@pytest.mark.parametrize("physics_hz", [240.0, 250.0, 333.0, 480.0, 500.0, 1000.0])
@pytest.mark.parametrize("rate_hz", [20.0, 25.0, 30.0, 37.3, 50.0, 60.0, 100.0, 120.0, 125.0, 200.0, 240.0])
def test_the_rules_agree_at_or_below_the_physics_rate(physics_hz: float, rate_hz: float) -> None:
    """A grid of other pairs (every rate at or below every physics rate of the grid), 60 s each: the
    same steps as well."""
    assert rate_hz <= physics_hz  # the grid's pairs; above the physics rate: the next test
    dt = 1.0 / physics_hz
    n = round(60.0 / dt) + 1
    assert event_steps(n, dt, rate_hz) == _old_rule(n, dt, rate_hz)


def test_above_the_physics_rate_a_scenario_is_refused() -> None:
    """Above the physics rate both rules fire at every step (the old one skipping instants, the
    new one falling behind its count), so the block would silently run at the physics rate: a
    scenario is refused with one line naming the key, and the runner refuses such a block."""
    dt = 1.0 / 240.0
    assert event_steps(48, dt, 300.0) == _old_rule(48, dt, 300.0) == list(range(48))
    for name, key in (("hover", "camera.rate_hz"), ("hover", "sensors.gyro.rate_hz"),
                      ("double-integrator", "controller.rate_hz")):
        with pytest.raises(ScenarioError, match=key.replace(".", r"\.")) as err:
            prepare_scenario(name, [f"{key}=300"])
        assert "\n" not in str(err.value)
    with pytest.raises(ValueError, match="above the physics rate"):
        run_blocks([Block("fast", 300.0, lambda i: None)], 10, dt, lambda i, j: None)


def test_blocks_fire_in_order_and_the_plant_advances_between_events() -> None:
    """Due blocks fire in list order at each event step; the plant advances over the hold
    intervals between the union of the event steps; ``final_events`` fires the last step too."""
    calls: list[tuple[str, int]] = []
    advances: list[tuple[int, int]] = []
    blocks = [Block("a", 50.0, lambda i: calls.append(("a", i))),
              Block("b", 100.0, lambda i: calls.append(("b", i)))]
    run_blocks(blocks, 12, 1.0 / 240.0, lambda i, j: advances.append((i, j)), final_events=True)
    assert calls == [("a", 0), ("b", 0), ("b", 3), ("a", 5), ("b", 5), ("b", 8), ("a", 10), ("b", 10), ("b", 12)]
    assert advances == [(0, 3), (3, 5), (5, 8), (8, 10), (10, 12)]
    calls.clear()
    advances.clear()
    blocks.append(Block("hook", None, lambda i: calls.append(("hook", i))))
    run_blocks(blocks, 4, 1.0 / 240.0, lambda i, j: advances.append((i, j)))
    assert advances == [(0, 1), (1, 2), (2, 3), (3, 4)]
    assert calls == [("a", 0), ("b", 0), ("hook", 0), ("hook", 1), ("hook", 2), ("b", 3), ("hook", 3)]
