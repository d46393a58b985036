"""Run a scenario: load, validate, execute its episode kind, write the outputs.

Outputs in the run folder (docs/outputs.md): ``metrics.json``, ``log.npz``,
``scenario.yaml`` (the fully resolved scenario, enough to reproduce the run) and
the kind's plots (``*.png``).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from vision_hover.config import apply_override, load_raw_scenario, validate
from vision_hover.episode.base import EpisodeResult, ScenarioBase
from vision_hover.errors import ScenarioError
from vision_hover.kinds import get_kind


@dataclass(frozen=True)
class PreparedScenario:
    """A validated scenario and the kind that runs it."""

    name: str
    kind: Any
    config: ScenarioBase


def prepare_scenario(name_or_path: str, overrides: list[str] = (), seed: int | None = None) -> PreparedScenario:
    """Load ``name_or_path``, apply ``--set`` overrides and ``--seed``, validate."""
    raw = load_raw_scenario(name_or_path)
    for assignment in overrides:
        apply_override(raw, assignment)
    if seed is not None:
        raw["seed"] = seed
    kind = get_kind(raw.get("kind"))
    config = validate(kind.Config, raw)
    return PreparedScenario(Path(name_or_path).stem, kind, config)


def default_out_dir(name: str, seed: int, root: Path = Path("runs")) -> Path:
    """``runs/<name>-seed<N>``, numbered further if it already exists (nothing is overwritten)."""
    base = root / f"{name}-seed{seed}"
    candidate, n = base, 2
    while candidate.exists():
        candidate = base.with_name(f"{base.name}-{n}")
        n += 1
    return candidate


def ensure_empty_out_dir(out_dir: Path) -> Path:
    """Create ``out_dir``; refuse a folder that already holds files."""
    if out_dir.exists() and any(out_dir.iterdir()):
        raise ScenarioError(f"output folder '{out_dir}' is not empty; choose another --out (nothing was overwritten)")
    out_dir.mkdir(parents=True, exist_ok=True)
    return out_dir


def _jsonable(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return _jsonable(value.tolist())
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def write_metrics(path: Path, metrics: dict[str, Any]) -> Path:
    """Write ``metrics`` as pretty JSON (NaN/inf become null)."""
    path.write_text(json.dumps(_jsonable(metrics), indent=2, sort_keys=True) + "\n", encoding="utf-8")
    return path


def run_prepared(prepared: PreparedScenario, out_dir: Path, progress: bool = True, **options: Any) -> EpisodeResult:
    """Run a prepared scenario into ``out_dir`` (must be empty or absent)."""
    ensure_empty_out_dir(out_dir)
    resolved = prepared.config.model_dump(mode="json")
    (out_dir / "scenario.yaml").write_text(yaml.safe_dump(resolved, sort_keys=False), encoding="utf-8")
    result: EpisodeResult = prepared.kind.run(prepared.config, out_dir, progress=progress, **options)
    metrics = {"scenario": prepared.name, "kind": prepared.config.kind, "seed": prepared.config.seed}
    metrics.update(result.metrics)
    result.metrics = metrics
    write_metrics(out_dir / "metrics.json", metrics)
    result.log.save(out_dir / "log.npz")
    return result
