"""Scenario sections ``command_link`` and ``gust`` (the Blade mQX experiments of Sections 3.5 and 4.4): the radio
period, command saturation and motor lag between controller and vehicle, and a fan's gust with onset, rise,
duration and turbulence. Absent (the default), nothing changes. The model:
:mod:`vision_hover.world.command_link`."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from pydantic import Field, field_validator

from vision_hover.config import ConfigModel
from vision_hover.control.thesis_frames import disturbance_force_W
from vision_hover.randomness import rng_for
from vision_hover.scenarios.truth_fed import TruthFedScenario
from vision_hover.world.command_link import GustSettings, LinkedPlant, LinkSettings
from vision_hover.world.plant import Plant

Vec3 = tuple[float, float, float]


class CommandLinkConfig(ConfigModel):
    """Radio, saturation and motors of a rate-actuated vehicle (:mod:`vision_hover.world.command_link`)."""

    period_s: float | None = Field(None, gt=0, description="radio period: the command is resampled and held, s "
                                   "(Sec. 3.5: 0.0225); None: every controller command goes through")
    thrust_max_n: float | None = Field(None, gt=0, description="thrust saturation [0, max], N (Sec. 3.5: 1.37)")
    rate_max_deg_s: Vec3 | None = Field(None, description="body-rate saturation per axis, deg/s "
                                        "(Sec. 3.5: 200, 200, 300)")
    lag_pole_hz: float | None = Field(None, gt=0, description="first-order motor lag, Hz (Sec. 3.5: 1.5)")
    lag_rates: bool = Field(True, description="the lag acts on the body rates too, not on the thrust alone")
    start_in_hover: bool = Field(True, description="the thrust lag starts at m g (a hovering vehicle); else at 0")

    @field_validator("rate_max_deg_s")
    @classmethod
    def _positive_bounds(cls, v: Vec3 | None) -> Vec3 | None:
        if v is not None and min(v) <= 0:
            raise ValueError("the body-rate bounds must be three numbers > 0 (deg/s)")
        return v

    def settings(self, mass_kg: float, gravity: float) -> LinkSettings:
        rates = None if self.rate_max_deg_s is None else tuple(math.radians(x) for x in self.rate_max_deg_s)
        return LinkSettings(self.period_s, self.thrust_max_n, rates, self.lag_pole_hz,  # type: ignore[arg-type]
                            self.lag_rates, mass_kg * gravity if self.start_in_hover else 0.0)


class GustConfig(ConfigModel):
    """A fan's gust as an acceleration b in the thesis frame T (z down), m/s^2 (world force m F b), with its time
    profile and turbulence (:func:`vision_hover.world.command_link.gust_factor`)."""

    b: Vec3 = Field(..., description="mean gust acceleration in T once risen, m/s^2")
    start_s: float = Field(..., ge=0, description="fan switched on, s")
    rise_s: float = Field(0.0, ge=0, description="linear rise to the full force, s")
    duration_s: float | None = Field(None, ge=0, description="full force held this long after the rise; None: "
                                     "to the end of the run")
    fall_s: float = Field(0.0, ge=0, description="linear fall after the hold, s")
    turbulence_fraction: float = Field(0.0, ge=0, description="turbulence std per world axis / |mean force|")
    turbulence_time_s: float = Field(0.1, gt=0, description="turbulence correlation time, s")

    def settings(self, mass_kg: float) -> GustSettings:
        force = disturbance_force_W(mass_kg, np.array(self.b, dtype=float))
        return GustSettings(tuple(float(x) for x in force), self.start_s, self.rise_s,  # type: ignore[arg-type]
                            self.duration_s, self.fall_s, self.turbulence_fraction, self.turbulence_time_s)


def plant_wrapper(config: TruthFedScenario, link: CommandLinkConfig | None, gust: GustConfig | None,
                  ) -> tuple[Callable[[Plant], Plant] | None, list[LinkedPlant]]:
    """The ``wrap_plant`` of :func:`vision_hover.episode.truth_fed.run_truth_fed` for these sections (None where both
    are absent) and a list that holds the wrapped plant once the loop made it (for its counts)."""
    made: list[LinkedPlant] = []
    if link is None and gust is None:
        return None, made
    v, d = config.vehicle, config.disturbance

    def wrap(plant: Plant) -> Plant:
        linked = LinkedPlant(plant, None if link is None else link.settings(v.mass_kg, v.gravity_m_s2),
                             None if gust is None else gust.settings(v.mass_kg),
                             np.asarray(d.force_W, dtype=float), d.start_s, rng_for(config.seed, "gust"))
        made.append(linked)
        return linked

    return wrap, made
