"""The study file: a base scenario with overrides, axes, samples, metrics, success, timeout.

Validated like scenarios: an unknown key or a bad value is refused with one line naming the
dotted key (:class:`vision_hover.errors.ScenarioError`). Keys (docs/studies.md):

- ``scenario``: a built-in scenario name or a YAML file (relative to the study file);
- ``set``: base overrides, ``dotted.key: value`` as for ``vision-hover run --set``;
- ``axes``: ``dotted.key: spec`` (:class:`Axis`), grids and random draws;
- ``samples``: number of runs; run ``i`` takes grid cell ``i mod cells``;
- ``seed``: the study seed; each run's draws and scenario seed derive from (seed, run index);
- ``metrics``: the metrics the report summarizes (the table keeps every scalar metric);
- ``success``: conditions on metrics, all of which a successful run meets;
- ``derived``: named quantities computed from each run's scenario (:mod:`.derived`);
- ``evaluate``: evaluations over each run's log, their scalars joining its metrics (:mod:`.evaluators`);
- ``batch``: runs per task flown in lockstep where the kind can (:mod:`vision_hover.episode.truth_fed_batch`;
  the rows are those of the runs alone);
- ``timeout_s``, ``keep_logs``, ``report``.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, ClassVar, Literal

from pydantic import Field, FiniteFloat, ValidationError, field_validator, model_validator

from vision_hover.config import ConfigModel, format_validation_error, read_yaml_mapping
from vision_hover.errors import ScenarioError

MAX_SAMPLES = 10_000_000
MAX_GRID = 100_000
MAX_BATCH = 256
GRID_KINDS = ("values", "linspace", "logspace", "range")
RANDOM_KINDS = ("uniform", "normal", "log_uniform", "uniform_ball")
ROTATION_FORMS = ("rpy_deg", "rotvec_deg", "quat_xyzw")
RESERVED_AXES = ("kind", "seed")


def _exactly_one(model: ConfigModel, names: tuple[str, ...], what: str) -> str:
    given = [n for n in names if getattr(model, n) is not None]
    if len(given) != 1:
        raise ValueError(f"{what} needs exactly one of {', '.join(names)} (got {', '.join(given) or 'none'})")
    return given[0]


class Scalar(ConfigModel):
    """One number per run: a grid (``values``, ``linspace: [start, stop, num]``, ``logspace: [start, stop,
    num]`` geometric, ``range: [start, stop, step]`` stop included) or a random draw (``uniform: [low,
    high]``, ``normal: [mean, std]``, ``log_uniform: [low, high]``, ``uniform_ball: R``: the distance from
    the centre of a point uniform in a 3-ball of radius R)."""

    FORMS: ClassVar[tuple[str, ...]] = GRID_KINDS + RANDOM_KINDS

    values: list[Any] | None = Field(None, min_length=1, max_length=MAX_GRID)
    linspace: tuple[FiniteFloat, FiniteFloat, int] | None = None
    logspace: tuple[FiniteFloat, FiniteFloat, int] | None = None
    range: tuple[FiniteFloat, FiniteFloat, FiniteFloat] | None = None
    uniform: tuple[FiniteFloat, FiniteFloat] | None = None
    normal: tuple[FiniteFloat, FiniteFloat] | None = None
    log_uniform: tuple[FiniteFloat, FiniteFloat] | None = None
    uniform_ball: FiniteFloat | None = None

    @property
    def form(self) -> str:
        return _exactly_one(self, self.FORMS, "an axis")

    @property
    def is_grid(self) -> bool:
        return self.form in GRID_KINDS

    @model_validator(mode="after")
    def _check(self) -> Scalar:
        form = self.form
        if form in ("linspace", "logspace"):
            start, stop, num = getattr(self, form)
            if not 1 <= num <= MAX_GRID:
                raise ValueError(f"{form} num = {num} must be in 1..{MAX_GRID}")
            if form == "logspace" and (start <= 0 or stop <= 0):
                raise ValueError("logspace start and stop must be positive")
        elif form == "range":
            start, stop, step = getattr(self, form)
            count = (stop - start) / step if step != 0 else -1
            if step == 0 or not 0 <= count < MAX_GRID:
                raise ValueError(f"range [start, stop, step] needs a step towards stop and at most {MAX_GRID} values")
        elif form in ("uniform", "log_uniform"):
            low, high = getattr(self, form)
            if not low < high or (form == "log_uniform" and low <= 0):
                raise ValueError(f"{form} [low, high] needs {'0 < ' if form == 'log_uniform' else ''}low < high")
            if not math.isfinite(high - low):
                raise ValueError(f"{form} [low, high] must have a finite width")
        elif form == "normal" and not getattr(self, form)[1] > 0:
            raise ValueError("normal [mean, std] needs std > 0")
        elif form == "uniform_ball" and not getattr(self, form) > 0:
            raise ValueError("uniform_ball needs a positive radius")
        return self


class Rotation(ConfigModel):
    """A rotation uniform on SO(3) (Haar measure), written as ``as``: ``rpy_deg`` (roll, pitch, yaw of
    R = Rz Ry Rx, the scenarios' convention), ``rotvec_deg`` or ``quat_xyzw`` (scalar last)."""

    as_: Literal["rpy_deg", "rotvec_deg", "quat_xyzw"] = Field("rpy_deg", alias="as")


class Direction(ConfigModel):
    """``center + magnitude * d`` with d uniform on the unit sphere; ``magnitude``: a number or a
    :class:`Scalar` (grid or random)."""

    magnitude: FiniteFloat | Scalar
    center: tuple[FiniteFloat, FiniteFloat, FiniteFloat] = (0.0, 0.0, 0.0)


class Axis(Scalar):
    """What one scenario key takes per run: a :class:`Scalar` spec, or ``so3`` (:class:`Rotation`),
    ``direction`` (:class:`Direction`) or ``components`` (a list, each a number or a :class:`Scalar`)."""

    FORMS: ClassVar[tuple[str, ...]] = (*GRID_KINDS, *RANDOM_KINDS, "so3", "direction", "components")

    so3: Rotation | None = None
    direction: Direction | None = None
    components: list[FiniteFloat | Scalar] | None = Field(None, min_length=1, max_length=64)


class Condition(ConfigModel):
    """One condition on a metric: exactly one of ``lt``, ``le``, ``gt``, ``ge``, ``eq``, ``ne``,
    ``present`` (true: the metric has a value; false: it is n/a). A metric that is n/a meets no
    comparison."""

    metric: str = Field(..., min_length=1)
    lt: FiniteFloat | None = None
    le: FiniteFloat | None = None
    gt: FiniteFloat | None = None
    ge: FiniteFloat | None = None
    eq: bool | FiniteFloat | str | None = None
    ne: bool | FiniteFloat | str | None = None
    present: bool | None = None

    @property
    def op(self) -> str:
        return _exactly_one(self, ("lt", "le", "gt", "ge", "eq", "ne", "present"), "a success condition")

    @model_validator(mode="after")
    def _check(self) -> Condition:
        _ = self.op
        return self

    def holds(self, value: Any) -> bool:
        """Whether ``value`` (a metric, None when n/a) meets the condition; a NaN is n/a too (a
        kind that writes NaN for 'never converged' must not count as having a value)."""
        op = self.op
        ref = getattr(self, op)
        missing = value is None or (isinstance(value, float) and math.isnan(value))
        if op == "present":
            return (not missing) == ref
        if missing:
            return False
        if op in ("eq", "ne"):
            equal = (value == ref) and (isinstance(ref, bool) == isinstance(value, bool))
            return equal if op == "eq" else not equal
        if isinstance(value, bool | str):
            return False
        return {"lt": value < ref, "le": value <= ref, "gt": value > ref, "ge": value >= ref}[op]

    def text(self) -> str:
        op = self.op
        sym = {"lt": "<", "le": "<=", "gt": ">", "ge": ">=", "eq": "==", "ne": "!="}
        if op == "present":
            return f"{self.metric} {'has a value' if self.present else 'is n/a'}"
        ref = getattr(self, op)
        shown = f"{ref:g}" if isinstance(ref, float) else str(ref).lower() if isinstance(ref, bool) else repr(ref)
        return f"{self.metric} {sym[op]} {shown}"


class Worst(ConfigModel):
    """Which runs the report lists as worst: the ``n`` largest (``order: max``) or smallest ``metric``."""

    metric: str | None = None
    order: Literal["max", "min"] = "max"
    n: int = Field(5, ge=1, le=100)


class Report(ConfigModel):
    """Report options: ``heatmap`` (two grid dimensions; default the first two), ``scatter`` (pairs of
    columns: ``param.KEY``, ``metric.NAME`` or ``derived.NAME``), ``worst``."""

    heatmap: tuple[str, str] | None = None
    scatter: list[tuple[str, str]] = Field([], max_length=20)
    worst: Worst = Worst()


class StudyConfig(ConfigModel):
    """A study file."""

    description: str = ""
    claim: str = Field("", description="what the thesis guarantees, quoted beside the measured rate")
    needs: str = Field("", description="what makes the study cheap or slow today (docs/studies.md)")
    scenario: str = Field(..., min_length=1)
    set: dict[str, Any] = Field({})
    seed: int = Field(0, ge=0, lt=2**63)
    samples: int = Field(..., ge=1, le=MAX_SAMPLES)
    axes: dict[str, Axis] = Field({})
    metrics: list[str] = Field([], max_length=100)
    success: list[Condition] = Field([], max_length=50)
    derived: list[str] = Field([], max_length=20)
    evaluate: dict[str, Any] = Field({}, description="evaluations over each run's log (.evaluators)")
    timeout_s: float = Field(600.0, gt=0, le=7 * 24 * 3600)
    batch: int = Field(1, ge=1, le=MAX_BATCH, description="runs flown in lockstep per task (truth-fed kinds)")
    keep_logs: int = Field(0, ge=0, le=10_000)
    report: Report = Report()

    @field_validator("axes", "set")
    @classmethod
    def _dotted_keys(cls, v: dict[str, Any]) -> dict[str, Any]:
        for key in v:
            if not key or any(not part.strip() for part in key.split(".")) or key != key.strip():
                raise ValueError(f"'{key}' is not a dotted scenario key")
            if key in RESERVED_AXES:
                raise ValueError(f"'{key}' cannot be set by a study (the scenario seed derives from the study seed)")
        return v

    @field_validator("derived")
    @classmethod
    def _known_derived(cls, v: list[str]) -> list[str]:
        from vision_hover.studies.derived import DERIVED

        for name in v:
            if name not in DERIVED:
                raise ValueError(f"unknown derived quantity '{name}'; known: {', '.join(sorted(DERIVED))}")
        return v

    @field_validator("evaluate")
    @classmethod
    def _known_evaluate(cls, v: dict[str, Any]) -> dict[str, Any]:
        from vision_hover.studies.evaluators import check_evaluate

        check_evaluate(v)
        return v

    @model_validator(mode="after")
    def _check(self) -> StudyConfig:
        both = sorted(set(self.set) & set(self.axes))
        if both:
            raise ValueError(f"'{both[0]}' is both in set and in axes")
        scenario_axis = self.axes.get("scenario")
        if scenario_axis is not None and scenario_axis.form != "values":
            raise ValueError("the 'scenario' axis takes a values list of scenario names or files")
        if "scenario" in self.set:
            raise ValueError("'scenario' is the study's scenario key, not an override")
        return self


def builtin_studies_dir() -> Path:
    """The folder of built-in study files."""
    return Path(__file__).resolve().parent / "builtin"


def builtin_study_names() -> list[str]:
    """Names of the built-in studies, sorted."""
    return sorted(p.stem for p in builtin_studies_dir().glob("*.yaml"))


def study_source(name_or_path: str) -> tuple[str, Path]:
    """(study name, file) of a built-in study name or a YAML file path."""
    if name_or_path in builtin_study_names():
        return name_or_path, builtin_studies_dir() / f"{name_or_path}.yaml"
    path = Path(name_or_path)
    if path.suffix in (".yaml", ".yml") or path.exists():
        return path.stem, path
    allowed = ", ".join(builtin_study_names())
    raise ScenarioError(f"unknown study '{name_or_path}'; built-in studies: {allowed} (or a .yaml file)")


def parse_study(raw: dict[str, Any], name: str) -> StudyConfig:
    """Validate a raw study mapping; one line naming the first bad key."""
    try:
        return StudyConfig.model_validate(raw)
    except ValidationError as exc:
        line = format_validation_error(exc, StudyConfig).replace("scenario key", "study key", 1)
        raise ScenarioError(f"study '{name}': {line}") from None


def load_study_file(name_or_path: str) -> tuple[str, Path, dict[str, Any], StudyConfig]:
    """(name, file, raw mapping, validated study) of a built-in study or a file."""
    name, path = study_source(name_or_path)
    try:
        raw = read_yaml_mapping(path)
    except ScenarioError as exc:
        raise ScenarioError(str(exc).replace("scenario file", "study file", 1)) from None
    return name, path, raw, parse_study(raw, name)
