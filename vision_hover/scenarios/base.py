"""The scenario header every kind shares (``kind``, ``description``, ``seed``, ``duration``) and
the limits of its clock.

Clock limits (checked for every kind that declares its clock, :meth:`ScenarioBase.clock_rates`):

- the physics rate is at most :data:`MAX_PHYSICS_HZ`;
- every event rate (sensors, controllers) is at most the physics rate: events happen on physics
  steps (docs/conventions.md), so a faster rate would silently run at the physics rate while the
  code that consumes it (a controller's integrator, a rate filter) assumed the rate it was given;
- ``duration`` x physics rate is at most :data:`MAX_PHYSICS_STEPS` steps; a kind without a fixed
  physics clock whose loop ticks every ``dt`` seconds (hybrid-slope) gets the same budget for
  ``duration`` / ``dt``.
"""

from __future__ import annotations

from pydantic import Field, model_validator

from vision_hover.config import ConfigModel
from vision_hover.errors import ScenarioError

MAX_PHYSICS_HZ = 10_000.0
"""Upper bound of a physics rate [Hz]: ten times the fastest plant of the built-in scenarios (the
tracking kinds' 1 kHz) and 40 times PyBullet's 240 Hz design rate; every sensor and controller of
the scenarios runs at 250 Hz or less, so a finer step resolves nothing more, while each step
costs about 1 ms of wall time here (a 40 s episode at 10 kHz already takes ~7 min)."""

MAX_PHYSICS_STEPS = 1_000_000
"""Upper bound of ``duration`` x physics rate: each physics step costs ~1 ms and ~2 kB of
in-memory signal log here (measured on the double-integrator and tracking kinds), so the longest
run allowed takes ~20 min and ~2 GB; the built-in scenarios use at most 30 000 steps."""


class ScenarioBase(ConfigModel):
    """Keys every scenario has."""

    kind: str
    description: str = ""
    seed: int = Field(0, ge=0, description="root of every random draw of the episode")
    duration: float = Field(..., gt=0, description="simulated time, s")

    def clock_rates(self) -> tuple[tuple[str, float], list[tuple[str, float]]] | None:
        """``((physics key, Hz), [(event key, Hz), ...])`` of a fixed-step kind, keys dotted as in
        the scenario; None for a kind without a fixed physics clock (hybrid-slope)."""
        return None

    @model_validator(mode="after")
    def _clock_limits(self) -> ScenarioBase:
        rates = self.clock_rates()
        if rates is None:
            return self._tick_limit()
        (physics_key, physics_hz), events = rates
        if physics_hz > MAX_PHYSICS_HZ:
            raise ScenarioError(
                f"scenario key '{physics_key}' = {physics_hz:g} Hz is not allowed: at most {MAX_PHYSICS_HZ:g} Hz "
                "(ten times the fastest plant of the built-in scenarios; a finer step resolves nothing more "
                "and costs ~1 ms per step)"
            )
        for key, hz in events:
            if hz > physics_hz:
                raise ScenarioError(
                    f"scenario key '{key}' = {hz:g} Hz is not allowed: at most {physics_key} = {physics_hz:g} Hz "
                    "(events happen on physics steps, so a faster rate would silently run at the physics rate); "
                    f"lower it or raise {physics_key}"
                )
        steps = self.duration * physics_hz
        if steps > MAX_PHYSICS_STEPS:
            raise ScenarioError(
                f"scenario key 'duration' = {self.duration:g} s is not allowed at {physics_key} = {physics_hz:g} Hz: "
                f"{steps:.3g} physics steps, at most {MAX_PHYSICS_STEPS:,} (~20 min and ~2 GB of log); "
                f"at this rate duration <= {MAX_PHYSICS_STEPS / physics_hz:g} s"
            )
        return self

    def _tick_limit(self) -> ScenarioBase:
        """A kind whose loop ticks every ``dt`` seconds (hybrid-slope's supervisor) gets the same
        step budget: ``duration`` / ``dt`` at most :data:`MAX_PHYSICS_STEPS`."""
        dt = getattr(self, "dt", None)
        if isinstance(dt, float) and dt > 0 and self.duration / dt > MAX_PHYSICS_STEPS:
            raise ScenarioError(
                f"scenario key 'dt' = {dt:g} s is not allowed with duration = {self.duration:g} s: "
                f"{self.duration / dt:.3g} steps, at most {MAX_PHYSICS_STEPS:,}; dt >= "
                f"{self.duration / MAX_PHYSICS_STEPS:g} s"
            )
        return self
