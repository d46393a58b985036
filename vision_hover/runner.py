"""Run a scenario: load, validate, execute its episode kind, write the outputs.

Outputs in the run folder (docs/outputs.md): ``metrics.json``, ``log.npz``,
``scenario.yaml`` (the fully resolved scenario, enough to reproduce the run) and
the kind's plots (``*.png``).

Output folders (all four commands): :func:`ensure_empty_out_dir` refuses a folder that holds
anything and creates the folder; inside :func:`removed_on_failure` (the CLI wraps every command
in it, and :func:`run_prepared` its run) a command that fails or is interrupted removes the
folders it created this way, with what it wrote into them, and only those: nothing a user had
before is touched. ``metrics.json`` (and every JSON summary) is written to a temporary file and
renamed, so it is never half-written.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import shutil
import sys
import tempfile
import threading
import warnings
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from vision_hover.config import apply_override, load_raw_scenario, validate
from vision_hover.episode.base import EpisodeResult, ScenarioBase
from vision_hover.errors import EpisodeError, ScenarioError
from vision_hover.kinds import get_kind


@contextlib.contextmanager
def _native_stderr_silenced() -> Iterator[None]:
    """File descriptor 2 goes to /dev/null inside (what C extensions print while they load), so
    that a refusal is the one line the CLI prints. Python exceptions are unaffected. The
    descriptor is the process's: only the main thread silences it, and only before PyBullet
    (whose banner this is) has been loaded."""
    if "pybullet" in sys.modules or threading.current_thread() is not threading.main_thread():
        yield
        return
    sys.stderr.flush()
    try:
        saved = os.dup(2)
    except OSError:
        yield
        return
    try:
        with open(os.devnull, "wb") as devnull:
            os.dup2(devnull.fileno(), 2)
        yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)


@dataclass(frozen=True)
class PreparedScenario:
    """A validated scenario and the kind that runs it."""

    name: str
    kind: Any
    config: ScenarioBase
    overrides: tuple[str, ...] = ()


def prepare_scenario(name_or_path: str, overrides: list[str] = (), seed: int | None = None) -> PreparedScenario:
    """Load ``name_or_path``, apply ``--set`` overrides and ``--seed``, validate."""
    raw = load_raw_scenario(name_or_path)
    for assignment in overrides:
        apply_override(raw, assignment)
    if seed is not None:
        raw["seed"] = seed
    with _native_stderr_silenced():  # PyBullet prints a build-time banner on import
        kind = get_kind(raw.get("kind"))
    config = validate(kind.Config, raw)
    return PreparedScenario(Path(name_or_path).stem, kind, config, tuple(overrides))


def check_run_options(prepared: PreparedScenario, video: bool = False) -> dict[str, Any]:
    """The kind's run options, refused with one line where the scenario cannot honour them."""
    if not video:
        return {}
    config = prepared.config
    if config.kind != "vision":
        raise ScenarioError(f"--video needs a vision scenario (kind: vision); '{prepared.name}' is kind "
                            f"'{config.kind}', which has no camera")
    if config.camera.renderer == "analytic":
        raise ScenarioError("--video needs images: camera.renderer = 'analytic' renders none "
                            "(choose tiny, egl, roi or opencv)")
    return {"video": True}


def default_out_dir(name: str, seed: int, root: Path = Path("runs")) -> Path:
    """``runs/<name>-seed<N>``, numbered further if it already exists (nothing is overwritten)."""
    base = root / f"{name}-seed{seed}"
    candidate, n = base, 2
    while candidate.exists():
        candidate = base.with_name(f"{base.name}-{n}")
        n += 1
    return candidate


# --------------------------------------------------------------------------- output folders


@dataclass
class _Claim:
    """An output folder this process claimed: the topmost folder it created for it (None: the
    folder existed, empty), so that a failure can put things back as they were."""

    path: Path
    created_top: Path | None


_CLAIMS: list[list[_Claim]] = []
"""One list per active :func:`removed_on_failure`, innermost last."""


def _describe_os_error(exc: OSError) -> str:
    return exc.strerror or exc.__class__.__name__


def ensure_empty_out_dir(out_dir: Path) -> Path:
    """Create ``out_dir``; refuse a folder that already holds files, a file, or a place that
    cannot be written, with one line. Inside :func:`removed_on_failure` the folder is removed
    again if the command fails."""
    out_dir = Path(out_dir)
    try:
        if out_dir.is_dir() and any(out_dir.iterdir()):
            raise ScenarioError(f"output folder '{out_dir}' is not empty; choose another --out (nothing was "
                                "overwritten)")
        if out_dir.exists() and not out_dir.is_dir():
            raise ScenarioError(f"output folder '{out_dir}' is a file; choose another --out")
    except OSError as exc:
        raise ScenarioError(f"output folder '{out_dir}' cannot be read: {_describe_os_error(exc)}") from exc
    top = next((p for p in [*reversed(out_dir.parents), out_dir] if not p.exists()), None)
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
        probe = tempfile.NamedTemporaryFile(dir=out_dir, prefix=".write-test-")  # noqa: SIM115
        probe.close()
    except (FileExistsError, NotADirectoryError) as exc:
        _remove_created(top)
        blocker = next((p for p in out_dir.parents if p.exists() and not p.is_dir()), out_dir)
        raise ScenarioError(f"output folder '{out_dir}' cannot be created: '{blocker}' is a file, not a "
                            "folder; choose another --out") from exc
    except OSError as exc:
        _remove_created(top)
        raise ScenarioError(f"output folder '{out_dir}' cannot be written: {_describe_os_error(exc)}; choose "
                            "another --out") from exc
    if _CLAIMS:
        _CLAIMS[-1].append(_Claim(out_dir, top))
    return out_dir


def _remove_created(top: Path | None) -> None:
    if top is not None:
        shutil.rmtree(top, ignore_errors=True)


def _undo(claim: _Claim) -> None:
    """Put ``claim``'s place back as it was: remove what this process created (the folder, or the
    files in a folder that existed empty)."""
    if claim.created_top is not None:
        _remove_created(claim.created_top)
        return
    with contextlib.suppress(OSError):
        for child in claim.path.iterdir():
            if child.is_dir() and not child.is_symlink():
                shutil.rmtree(child, ignore_errors=True)
            else:
                child.unlink(missing_ok=True)


def keep_out_dir(out_dir: Path) -> None:
    """Keep ``out_dir`` even if the command fails from now on (a recording that has data)."""
    for claims in _CLAIMS:
        claims[:] = [c for c in claims if c.path != Path(out_dir)]


@contextlib.contextmanager
def removed_on_failure() -> Iterator[None]:
    """Output folders claimed inside (:func:`ensure_empty_out_dir`) are removed if the block
    raises, interrupts included (Ctrl-C, or SIGTERM turned into one by the CLI)."""
    claims: list[_Claim] = []
    _CLAIMS.append(claims)
    try:
        yield
    except BaseException:
        for claim in reversed(claims):
            _undo(claim)
        raise
    finally:
        _CLAIMS.remove(claims)


# --------------------------------------------------------------------------- writing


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


def write_text_atomic(path: Path, text: str) -> Path:
    """Write ``text`` to ``path`` through a temporary file in the same folder and a rename: the
    file is either absent or whole, whatever happens to the process."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".part")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    return path


def write_metrics(path: Path, metrics: dict[str, Any]) -> Path:
    """Write ``metrics`` as pretty JSON (NaN/inf become null), atomically."""
    return write_text_atomic(path, json.dumps(_jsonable(metrics), indent=2, sort_keys=True) + "\n")


def write_resolved_scenario(path: Path, config: ScenarioBase) -> Path:
    """``scenario.yaml``: the fully resolved scenario (reproduces the run), atomically."""
    return write_text_atomic(path, yaml.safe_dump(config.model_dump(mode="json"), sort_keys=False))


NUMERICAL_FAILURES = (ArithmeticError, np.linalg.LinAlgError, ValueError)
"""What an episode raises when the scenario's values take its numbers outside the model's domain:
overflow, a singular or non-finite matrix, a law's precondition (e.g. (6.21) needs z > 0), a math
domain error or a NaN where an integer is needed. The CLI reports it as one line (EpisodeError)."""

STATE_SIGNALS = ("truth.p_W", "truth.v_W", "truth.R_WB", "truth.omega_B", "truth.q")
"""The logged true state of every kind (hybrid-slope: ``truth.q``)."""


def first_non_finite_state(log: Any) -> tuple[str, float] | None:
    """(signal, t) of the earliest non-finite sample of the true state in ``log``, or None."""
    first: tuple[str, float] | None = None
    for name in STATE_SIGNALS:
        if name not in log:
            continue
        t, values = log.get(name)
        bad = ~np.isfinite(np.asarray(values, dtype=float).reshape(len(t), -1)).all(axis=1)
        if bad.any() and (first is None or t[bad][0] < first[1]):
            first = (name, float(t[bad][0]))
    return first


def _values_hint(prepared: PreparedScenario) -> str:
    where = f"with --set {' --set '.join(prepared.overrides)}" if prepared.overrides else "with its file's values"
    return (f"scenario '{prepared.name}' {where} takes the model outside its domain (a diverging or crashing "
            "vehicle, an overflow); choose values nearer the built-in scenario's")


@contextlib.contextmanager
def episode_failures_as_errors(prepared: PreparedScenario) -> Iterator[list[warnings.WarningMessage]]:
    """Inside, :data:`NUMERICAL_FAILURES` become one EpisodeError line; the warnings raised inside
    are collected in the list yielded (the caller shows them after a run; a failure drops them,
    its one line says what happened)."""
    with warnings.catch_warnings(record=True) as caught:
        try:
            yield caught
        except NUMERICAL_FAILURES as exc:
            raise EpisodeError(f"the episode failed: {exc.__class__.__name__}: {' '.join(str(exc).split())}; "
                               f"{_values_hint(prepared)}") from exc


def run_prepared(prepared: PreparedScenario, out_dir: Path, progress: bool = True, **options: Any) -> EpisodeResult:
    """Run a prepared scenario into ``out_dir`` (must be empty or absent); a run that fails or is
    interrupted leaves no folder behind (:func:`removed_on_failure`)."""
    with removed_on_failure():
        ensure_empty_out_dir(out_dir)
        write_resolved_scenario(out_dir / "scenario.yaml", prepared.config)
        with episode_failures_as_errors(prepared) as caught:
            result: EpisodeResult = prepared.kind.run(prepared.config, out_dir, progress=progress, **options)
        diverged = first_non_finite_state(result.log)
        if diverged is not None:
            raise EpisodeError(f"the episode diverged: {diverged[0]} is not finite from t = {diverged[1]:g} s on; "
                               f"{_values_hint(prepared)}")
        for w in caught:
            warnings.showwarning(w.message, w.category, w.filename, w.lineno)
        metrics = {"scenario": prepared.name, "kind": prepared.config.kind, "seed": prepared.config.seed}
        metrics.update(result.metrics)
        result.metrics = metrics
        result.log.save(out_dir / "log.npz")
        write_metrics(out_dir / "metrics.json", metrics)
    return result
