"""The controller contract: one Protocol family for every controller a loop drives.

A controller is a periodic block (:mod:`vision_hover.systems.runner`): it declares its update
rate and maps its inputs, a message of :mod:`vision_hover.messages`, to a command that the loop
holds until the next update (zero-order hold). The two members differ only in what goes in and
out:

- :class:`TruthFedController`: ``update(MocapSample) -> Actuation`` (Chapters 2-4, Appendix A);
- :class:`OnboardController`: ``update(OnboardEstimates) -> VisionCommand`` (Chapter 6: the
  estimator's outputs instead of mocap, and gimbal rates besides the actuation).

Optionally a controller logs internal signals: ``log_signals() -> Mapping[str, array]`` after every
update (a dict, or a :class:`vision_hover.signal_log.SignalRow`: views of one flat vector), recorded as
``ctrl.<name>`` and declared in ``signals`` (:class:`LogsSignals`; the log refuses an undeclared one).
The loop keeps the arrays it is given (no copy).

A registered truth-fed controller (:mod:`vision_hover.control.registry`) also comes with a
:class:`ControllerFactory`: the schema of its scenario section and how to build it from the
section and the vehicle.

Frames and units are the messages': simulator frames (W: z up; B: x forward, y left, z up); a
controller written in thesis frames converts at its own boundary (:mod:`vision_hover.geometry.frames`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Protocol, TypeVar, runtime_checkable

import numpy as np

from vision_hover.messages import Actuation, MocapSample, OnboardEstimates, VisionCommand
from vision_hover.signal_log import Channel

Array = np.ndarray
InputT = TypeVar("InputT", contravariant=True)
CommandT = TypeVar("CommandT", covariant=True)


@runtime_checkable
class Controller(Protocol[InputT, CommandT]):
    """A controller: its update rate [Hz] and one update per input; the command is held."""

    rate_hz: float

    def update(self, inputs: InputT, /) -> CommandT:
        """One control update; the command is held until the next one."""
        ...


@runtime_checkable
class TruthFedController(Controller[MocapSample, Actuation], Protocol):
    """Driven by the truth-fed loop: the latest mocap sample in, body force/torque (or body-rate) out."""


@runtime_checkable
class OnboardController(Controller[OnboardEstimates, VisionCommand], Protocol):
    """Driven by the vision loop at each gyro sample: the onboard estimates in, actuation and gimbal rates out."""


@runtime_checkable
class LogsSignals(Protocol):
    """The optional part of the contract: declared ``ctrl.*`` channels and their values after an update."""

    signals: tuple[Channel, ...]

    def log_signals(self) -> Mapping[str, Array]: ...


@dataclass(frozen=True)
class VehicleParams:
    """What a controller may know of the vehicle it flies: mass [kg], principal inertia diag(J)
    [kg m^2] and gravitational acceleration [m/s^2]."""

    mass_kg: float
    inertia_diag: tuple[float, float, float]
    gravity: float


class ControllerFactory(Protocol):
    """A registered truth-fed controller: ``Config`` is the schema of the scenario's ``controller``
    section (a :class:`vision_hover.config.ConfigModel` with ``rate_hz`` [Hz] and ``target_p_W``
    [m], the set point the registered kind scores against); ``build`` makes the controller."""

    Config: Any

    def build(self, section: Any, vehicle: VehicleParams) -> TruthFedController: ...
