"""From a study and a run index to that run's scenario, overrides, seed and sampled parameters.

Every run is a pure function of (study, run index), whatever runs it, in whatever order:

- the grid axes span cells (their cartesian product, first axis slowest); run ``i`` is in cell
  ``i mod cells``, replicate ``i // cells``, so any prefix of the runs covers the grid evenly;
- the scenario seed of run ``i`` is the first 32-bit word of ``SeedSequence(study seed, spawn_key=(i,))``
  (the ``i``-th child of ``SeedSequence(study seed).spawn``); each random axis draws from its own
  generator, ``SeedSequence(study seed, spawn_key=(i, crc32(axis key)))``, so adding an axis leaves
  the other axes' draws unchanged;
- every sampled value reaches the run as ``--set key=value`` text (:mod:`.values`) and the table
  records the value read back from that text, so the reproduce line repeats the run bit for bit.
"""

from __future__ import annotations

import math
import shlex
import zlib
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from vision_hover.config import read_yaml_mapping
from vision_hover.resources import builtin_scenario_names
from vision_hover.studies.schema import Axis, Scalar, StudyConfig
from vision_hover.studies.values import as_override, plain

_SPHERE_DRAWS = 3


@dataclass(frozen=True)
class Dimension:
    """One grid dimension: its column name (``param.``-less) and its values."""

    name: str
    values: tuple[Any, ...]


@dataclass(frozen=True)
class RunSpec:
    """Everything that defines run ``index`` of a study."""

    index: int
    cell: int
    replicate: int
    seed: int
    scenario: str
    overrides: tuple[str, ...]
    params: dict[str, Any]

    def command(self) -> str:
        """The ``vision-hover run`` line that repeats this run bit for bit."""
        parts = ["vision-hover", "run", shlex.quote(self.scenario)]
        for o in self.overrides:
            parts += ["--set", shlex.quote(o)]
        parts += ["--seed", str(self.seed)]
        return " ".join(parts)


def grid_values(spec: Scalar) -> list[Any]:
    """The values of a grid spec, in order."""
    form = spec.form
    given = getattr(spec, form)  # the one form given (Scalar.form)
    if form == "values":
        return [plain(v) for v in given]
    if form == "linspace":
        return [float(v) for v in np.linspace(given[0], given[1], given[2])]
    if form == "logspace":
        return [float(v) for v in np.geomspace(given[0], given[1], given[2])]
    start, stop, step = given
    count = math.floor((stop - start) / step + 1e-9) + 1
    return [float(start + k * step) for k in range(count)]


def draw(spec: Scalar, rng: np.random.Generator) -> float:
    """One random draw of a random spec."""
    form = spec.form
    given = getattr(spec, form)  # the one form given (Scalar.form)
    if form == "uniform":
        return float(rng.uniform(*given))
    if form == "normal":
        return float(rng.normal(*given))
    if form == "log_uniform":
        low, high = given
        return float(math.exp(rng.uniform(math.log(low), math.log(high))))
    return float(given * rng.random() ** (1.0 / 3.0))  # uniform_ball


def unit_vector(rng: np.random.Generator) -> np.ndarray:
    """A direction uniform on the unit sphere (normalized Gaussian)."""
    while True:
        d = rng.normal(size=_SPHERE_DRAWS)
        n = float(np.linalg.norm(d))
        if n > 1e-12:
            return d / n


def rotation_angle_deg(value: list[float], form: str) -> float:
    """The angle [deg] of a rotation written in ``form`` (see :class:`~.schema.Rotation`)."""
    if form == "rpy_deg":
        rot = Rotation.from_euler("xyz", value, degrees=True)
    elif form == "rotvec_deg":
        rot = Rotation.from_rotvec(value, degrees=True)
    else:
        rot = Rotation.from_quat(value)
    return float(np.degrees(rot.magnitude()))


class _AxisSampler:
    """Samples one axis: its grid dimensions, and per run its value and extra columns."""

    def __init__(self, key: str, axis: Axis):
        self.key, self.axis, self.form = key, axis, axis.form
        self.dims: list[Dimension] = []
        self.crc = zlib.crc32(key.encode())
        self._given: Any = getattr(axis, self.form)  # the one form given (Axis.form)
        if self.form == "direction":
            self._parts = [("magnitude", self._given.magnitude)]
        elif self.form == "components":
            self._parts = [(str(i), c) for i, c in enumerate(self._given)]
        elif self.form == "so3":
            self._parts = []
        else:
            self._parts = [("", axis)]
        for suffix, part in self._parts:
            if isinstance(part, Scalar) and part.is_grid:
                self.dims.append(Dimension(f"{key}.{suffix}" if suffix else key, tuple(grid_values(part))))

    def _part_values(self, coords: list[int], rng: np.random.Generator) -> dict[str, Any]:
        out: dict[str, Any] = {}
        grid = iter(zip(self.dims, coords, strict=True))
        for suffix, part in self._parts:
            if not isinstance(part, Scalar):
                out[suffix] = float(part)
            elif part.is_grid:
                dim, c = next(grid)
                out[suffix] = dim.values[c]
            else:
                out[suffix] = draw(part, rng)
        return out

    def sample(self, coords: list[int], rng: np.random.Generator) -> tuple[str, dict[str, Any]]:
        """(override text, columns) for the grid coordinates ``coords`` of this axis's dimensions."""
        parts = self._part_values(coords, rng)
        extra: dict[str, Any] = {}
        if self.form == "so3":
            rot = Rotation.random(random_state=rng)
            form = self._given.as_
            value = {"rpy_deg": lambda: rot.as_euler("xyz", degrees=True),
                     "rotvec_deg": lambda: rot.as_rotvec(degrees=True),
                     "quat_xyzw": rot.as_quat}[form]()
            override, back = as_override(self.key, [float(v) for v in value])
            extra[f"{self.key}.angle_deg"] = rotation_angle_deg(back, form)
        elif self.form == "direction":
            d = unit_vector(rng)
            value = np.asarray(self._given.center, dtype=float) + parts["magnitude"] * d
            override, back = as_override(self.key, [float(v) for v in value])
            extra[f"{self.key}.magnitude"] = parts["magnitude"]
        elif self.form == "components":
            override, back = as_override(self.key, [parts[str(i)] for i in range(len(self._parts))])
            for i, (_, part) in enumerate(self._parts):
                if isinstance(part, Scalar):
                    extra[f"{self.key}.{i}"] = back[i]
        else:
            override, back = as_override(self.key, parts[""])
        return override, {self.key: back, **extra}


def _coords(cell: int, sizes: list[int]) -> list[int]:
    out = []
    for size in reversed(sizes):
        cell, r = divmod(cell, size)
        out.append(r)
    return out[::-1]


def run_seed(study_seed: int, index: int) -> int:
    """The scenario seed of run ``index``: the first 32-bit word of the ``index``-th spawned child."""
    return int(np.random.SeedSequence(study_seed, spawn_key=(index,)).generate_state(1, np.uint32)[0])


class Plan:
    """The runs of a study: ``spec(i)`` for run ``i``.

    ``scenario``: the study's scenario as a user names it (a built-in name or a path, relative to the
    working directory); ``cli_overrides``: ``--set`` texts of the study command, applied after the
    study's own ``set`` and before the axes.
    """

    def __init__(self, study: StudyConfig, scenario: str, cli_overrides: Sequence[str] = ()):
        self.study, self.scenario = study, scenario
        self.base = tuple(as_override(k, v)[0] for k, v in study.set.items()) + tuple(cli_overrides)
        self.scenario_values: tuple[str, ...] | None = None
        axes = dict(study.axes)
        self.dims: list[Dimension] = []
        scenario_axis = axes.pop("scenario", None)
        if scenario_axis is not None:
            assert scenario_axis.values is not None  # StudyConfig allows the scenario axis a values list only
            self.scenario_values = tuple(str(v) for v in scenario_axis.values)
            self.dims.append(Dimension("scenario", self.scenario_values))
        self.samplers = [_AxisSampler(k, a) for k, a in axes.items()]
        for s in self.samplers:
            self.dims.extend(s.dims)
        self.sizes = [len(d.values) for d in self.dims]
        self.n_cells = math.prod(self.sizes)

    def cell_values(self, cell: int) -> dict[str, Any]:
        """The grid values of cell ``cell``, by dimension name."""
        return {d.name: d.values[c] for d, c in zip(self.dims, _coords(cell, self.sizes), strict=True)}

    def spec(self, index: int) -> RunSpec:
        """Run ``index``."""
        cell, replicate = index % self.n_cells, index // self.n_cells
        coords = _coords(cell, self.sizes)
        params: dict[str, Any] = {}
        scenario = self.scenario
        pos = 0
        if self.scenario_values is not None:
            scenario = self.scenario_values[coords[0]]
            params["scenario"] = scenario
            pos = 1
        overrides = list(self.base)
        for s in self.samplers:
            n = len(s.dims)
            rng = np.random.default_rng(np.random.SeedSequence(self.study.seed, spawn_key=(index, s.crc)))
            override, columns = s.sample(coords[pos:pos + n], rng)
            pos += n
            overrides.append(override)
            params.update(columns)
        return RunSpec(index, cell, replicate, run_seed(self.study.seed, index), scenario, tuple(overrides), params)


def scenario_payload(scenario: str) -> str | dict[str, Any]:
    """What travels to a worker: a built-in scenario's name, or a scenario file's mapping (workers
    need no files)."""
    if scenario in builtin_scenario_names():
        return scenario
    return read_yaml_mapping(Path(scenario))


def resolve_scenario(scenario: str, study_file: Path | None) -> str:
    """A built-in name as is; a file relative to the study file, written relative to the working
    directory when it lies below it."""
    if scenario in builtin_scenario_names() or study_file is None:
        return scenario
    path = Path(scenario)
    if not path.is_absolute():
        path = (study_file.parent / path).resolve()
    try:
        return str(path.relative_to(Path.cwd()))
    except ValueError:
        return str(path)
