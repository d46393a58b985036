"""Output folders and files, for every command that writes (run, record, process, evaluate, study).

:func:`ensure_empty_out_dir` refuses a folder that holds anything and creates the folder; inside
:func:`removed_on_failure` (the CLI wraps every command in it) a command that fails or is
interrupted removes the folders it created this way, with what it wrote into them, and only
those: nothing a user had before is touched. ``metrics.json`` (and every JSON summary) is written
to a temporary file and renamed, so it is never half-written. This module imports no stage of
the system (docs/architecture.md).
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import shutil
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from pydantic import BaseModel

from vision_hover.errors import ScenarioError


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


def write_resolved_scenario(path: Path, config: BaseModel) -> Path:
    """``scenario.yaml``: the fully resolved scenario (reproduces the run), atomically."""
    return write_text_atomic(path, yaml.safe_dump(config.model_dump(mode="json"), sort_keys=False))
