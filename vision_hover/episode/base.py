"""What every episode kind shares: the scenario header and the result type."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pydantic import Field

from vision_hover.config import ConfigModel
from vision_hover.episode.signal_log import SignalLog


class ScenarioBase(ConfigModel):
    """Keys every scenario has."""

    kind: str
    description: str = ""
    seed: int = Field(0, ge=0, description="root of every random draw of the episode")
    duration: float = Field(..., gt=0, description="simulated time, s")


@dataclass
class EpisodeResult:
    """What an episode returns: numbers, the signal log, and lines for the terminal."""

    metrics: dict[str, Any]
    log: SignalLog
    summary: list[str] = field(default_factory=list)
    figures: list[Path] = field(default_factory=list)
