"""The scenario schema of a registered truth-fed controller (:mod:`vision_hover.control.registry`).

A scenario whose ``kind`` names a registry entry has the truth-fed sections
(:class:`~vision_hover.scenarios.truth_fed.TruthFedScenario`: vehicle, initial, plant, mocap,
actuators, disturbance, drag, log), the controller's own section (``Factory.Config``) and the
set-point metrics below; :mod:`vision_hover.episode.registered` flies it.
"""

from __future__ import annotations

import functools

from pydantic import Field, create_model

from vision_hover.config import ConfigModel
from vision_hover.control.contract import VehicleParams
from vision_hover.control.registry import get_factory
from vision_hover.scenarios.truth_fed import TruthFedScenario


class SetPointMetricsConfig(ConfigModel):
    """How the figures in metrics.json are computed."""

    steady_state_start_s: float = Field(5.0, ge=0, description="start of the steady-state window, s")
    converged_position_m: float = Field(0.05, gt=0, description="position error that counts as converged, m")


@functools.cache
def registered_schema(name: str) -> type[TruthFedScenario]:
    """The scenario schema of registry entry ``name``."""
    factory = get_factory(name)
    schema: type[TruthFedScenario] = create_model(
        f"{factory.__name__}Scenario", __base__=TruthFedScenario, __doc__=f"Scenario of kind ``{name}``.",
        controller=(factory.Config, ...), metrics=(SetPointMetricsConfig, SetPointMetricsConfig()),
    )
    return schema


def vehicle(config: TruthFedScenario) -> VehicleParams:
    """What the controller may know of the vehicle, from the vehicle section (the one place it is read)."""
    v = config.vehicle
    return VehicleParams(v.mass_kg, tuple(float(x) for x in v.inertia_diag_kg_m2), v.gravity_m_s2)  # type: ignore[arg-type]
