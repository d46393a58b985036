"""Scenario sections ``command_link`` and ``gust`` (the Blade mQX experiments of Sections 3.5-3.6 and 4.4; kinds
``tracking`` and ``path-following``): the radio link between controller and vehicle (transmission period, command
ranges, resolution, thrust and body-rate response lags) and a fan's gust (onset, rise, hold, fall, turbulence).
Absent (the default), the plant is not wrapped and nothing changes. The models: :mod:`vision_hover.world.command_link`,
:mod:`vision_hover.world.gust`; :func:`with_link_and_gust` builds them for the truth-fed loop
(:func:`vision_hover.episode.truth_fed.make_plant`)."""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field, field_validator

from vision_hover.config import ConfigModel
from vision_hover.control.thesis_frames import disturbance_force_W
from vision_hover.randomness import rng_for
from vision_hover.scenarios.sections import GustProfileConfig
from vision_hover.scenarios.truth_fed import TruthFedScenario
from vision_hover.world.command_link import CommandLink
from vision_hover.world.gust import GustPlant, GustSettings
from vision_hover.world.numpy_plant import Surroundings
from vision_hover.world.plant import Plant

Vec3 = tuple[float, float, float]


class CommandLinkConfig(ConfigModel):
    """The radio link between controller and vehicle (Sec. 3.5; :mod:`vision_hover.world.command_link`); each field
    None: that part off."""

    period_s: float | None = Field(None, gt=0, description="transmission period: the command is latched and held, "
                                   "s (Sec. 3.5: 0.0225); None: every controller command goes through")
    thrust_max_n: float | None = Field(None, gt=0, description="thrust of command 1: thrust clipped to [0, max], N "
                                       "(Sec. 3.5: 1.37)")
    rate_max_deg_s: Vec3 | None = Field(None, description="body rate of command +-1 per axis: rates clipped, deg/s "
                                        "(Sec. 3.5: 200, 200, 300)")
    levels: int | None = Field(None, ge=2, description="resolution: values per command range (None: continuous)")
    thrust_pole_hz: float | None = Field(None, gt=0, description="first-order lag of the thrust response, Hz "
                                         "(Sec. 3.5: 1.5)")
    rate_pole_hz: float | None = Field(None, gt=0, description="first-order lag of the body-rate response, Hz "
                                       "(Sec. 3.5: 1.5)")
    thrust_lag_start: Literal["hover", "zero"] = Field("hover", description="the thrust lag's start: m g (a vehicle "
                                                       "hovering when the run starts) or 0 (landed, motors off)")

    @field_validator("rate_max_deg_s")
    @classmethod
    def _positive_rates(cls, v: Vec3 | None) -> Vec3 | None:
        if v is not None and min(v) <= 0:
            raise ValueError("the full-scale body rates must be three numbers > 0 (deg/s)")
        return v

    def around(self, plant: Plant, mass_kg: float, gravity_m_s2: float) -> CommandLink:
        """``plant`` behind this link (the vehicle's m g for the hover start of the thrust lag)."""
        rate_max = None if self.rate_max_deg_s is None else np.radians(np.asarray(self.rate_max_deg_s, dtype=float))
        start = mass_kg * gravity_m_s2 if self.thrust_lag_start == "hover" else 0.0
        return CommandLink(plant, self.period_s, self.thrust_max_n, rate_max, self.levels, self.thrust_pole_hz,
                           self.rate_pole_hz, start)


class GustConfig(GustProfileConfig):
    """A fan's gust as an acceleration b in the thesis frame T (z down), m/s^2 (world force m F b), with its time
    profile and turbulence (:class:`~vision_hover.scenarios.sections.GustProfileConfig`,
    :mod:`vision_hover.world.gust`)."""

    b: Vec3 = Field(..., description="mean gust acceleration in T once risen, m/s^2")

    def settings(self, mass_kg: float) -> GustSettings:
        return self.settings_for(disturbance_force_W(mass_kg, np.array(self.b, dtype=float)))


def with_link_and_gust(plant: Plant, surroundings: Surroundings, config: TruthFedScenario) -> Plant:
    """``plant`` (flying in ``surroundings``) in the gust of section ``gust`` and behind the link of section
    ``command_link``, where the kind of ``config`` has them and they are present; ``plant`` itself otherwise."""
    link: CommandLinkConfig | None = getattr(config, "command_link", None)
    gust: GustConfig | None = getattr(config, "gust", None)
    v, d = config.vehicle, config.disturbance
    if gust is not None:
        plant = GustPlant(plant, surroundings, gust.settings(v.mass_kg), np.asarray(d.force_W, dtype=float),
                          d.start_s, rng_for(config.seed, "gust"))
    if link is not None:
        plant = link.around(plant, v.mass_kg, v.gravity_m_s2)
    return plant
