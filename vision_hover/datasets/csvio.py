"""Crash-safe CSV appending and tolerant, strict-where-it-matters CSV reading.

Writing: one row per ``write`` call, flushed at once, so a killed writer leaves whole rows and
at most one truncated last line. Reading: ``#`` lines are headers; a last line without its
newline is crash residue and ignored (noted); any other malformed line, or a time stamp that
does not increase, is a bad item: one :class:`~vision_hover.errors.DataError` naming the file
and line, or -- with ``skip_bad`` -- skipped and reported.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import TextIO

from vision_hover.datasets.layout import fmt_row
from vision_hover.errors import DataError


@dataclass
class Issues:
    """Collects bad items (raising at once unless ``skip_bad``) and notes about a dataset."""

    skip_bad: bool = False
    skipped: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)

    def bad(self, where: str, reason: str) -> None:
        """A bad item at ``where`` ('file:line' or 'file'): raise, or record it when skipping."""
        message = f"{where}: {reason}"
        if not self.skip_bad:
            raise DataError(message + " (use --skip-bad to skip bad items and go on)")
        self.skipped.append(message)

    def note(self, message: str) -> None:
        self.notes.append(message)


class CsvAppender:
    """Appends rows to ``path`` (header first if the file is new), each row flushed at once and
    the file synced to disk on close (``flush``; False: buffered and not synced, for outputs that
    can be made again, such as ``process`` estimates)."""

    def __init__(self, path: Path, header: tuple[str, ...], flush: bool = True) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        new = not path.exists() or path.stat().st_size == 0
        self._f: TextIO = open(path, "a", encoding="utf-8", newline="\n")  # noqa: SIM115 (closed by close())
        self._flush = flush
        if new:
            self._write(",".join(header))

    def _write(self, line: str) -> None:
        self._f.write(line + "\n")
        if self._flush:
            self._f.flush()

    def row(self, values) -> None:
        """Append one row of ints and floats (floats in round-trip form)."""
        self._write(fmt_row(values))

    def text_row(self, fields: list[str]) -> None:
        self._write(",".join(fields))

    def text_line(self, line: str) -> None:
        """Append one line given as text (no newline)."""
        self._write(line)

    def close(self) -> None:
        if not self._f.closed:
            self._f.flush()
            if self._flush:
                os.fsync(self._f.fileno())
            self._f.close()


@dataclass(frozen=True)
class CsvRow:
    """One data line: its 1-based line number, the integer time stamp [ns] and the other fields."""

    line: int
    ns: int
    fields: tuple[str, ...]


def read_rows(path: Path, label: str, n_fields: int, issues: Issues, min_fields: int | None = None) -> list[CsvRow]:
    """Data rows of an EuRoC-style CSV (``#timestamp [ns],...``) with strictly increasing stamps.

    ``label``: how messages name the file (path relative to the dataset); ``n_fields``: fields per
    row including the time stamp (``min_fields``: fewer allowed, e.g. optional trailing columns).
    """
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise DataError(f"{label}: cannot be read ({exc.strerror or exc})") from exc
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        raise DataError(f"{label}:{line}: not UTF-8 text") from exc
    lines = text.split("\n")
    if lines and lines[-1] != "":
        issues.note(f"{label}:{len(lines)}: truncated last line (no newline) ignored -- an interrupted recording")
    lines = lines[:-1]
    rows: list[CsvRow] = []
    last_ns: int | None = None
    lo = n_fields if min_fields is None else min_fields
    for number, raw in enumerate(lines, start=1):
        line = raw.rstrip("\r")
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        fields = tuple(f.strip() for f in line.split(","))
        where = f"{label}:{number}"
        if not lo <= len(fields) <= n_fields:
            want = n_fields if lo == n_fields else f"{lo} to {n_fields}"
            issues.bad(where, f"expected {want} comma-separated fields, got {len(fields)} (truncated or malformed)")
            continue
        try:
            ns = int(fields[0])
        except ValueError:
            issues.bad(where, f"time stamp '{fields[0]}' is not an integer number of nanoseconds")
            continue
        if last_ns is not None and ns <= last_ns:
            what = "repeats" if ns == last_ns else "goes backwards from"
            issues.bad(where, f"time stamp {ns} ns {what} the previous row's {last_ns} ns")
            continue
        rows.append(CsvRow(number, ns, fields[1:]))
        last_ns = ns
    return rows


def parse_floats(row: CsvRow, label: str, issues: Issues) -> list[float] | None:
    """The row's fields as floats, or None (a bad item) if any is not a finite number."""
    try:
        values = [float(f) for f in row.fields]
    except ValueError:
        bad = next(f for f in row.fields if not _is_float(f))
        issues.bad(f"{label}:{row.line}", f"'{bad}' is not a number")
        return None
    if any(v != v or v in (float("inf"), float("-inf")) for v in values):
        issues.bad(f"{label}:{row.line}", "NaN or infinite value")
        return None
    return values


def _is_float(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True
