"""Crash-safe CSV appending and tolerant, strict-where-it-matters CSV reading.

Writing: one row per ``write`` call, flushed at once, so a killed writer leaves whole rows and
at most one truncated last line. Reading: ``#`` lines are headers; a last line without its
newline is crash residue and ignored (noted); any other malformed line, a time stamp that is not
an integer in 0..2^63-1 ns, or one out of order (the fewest rows whose removal leaves the stamps
strictly increasing), is a bad item: one :class:`~vision_hover.errors.DataError` naming the file
and line, or -- with ``skip_bad`` -- skipped and reported. An empty (0-byte) file is a bad item.
"""

from __future__ import annotations

import bisect
import itertools
import os
import re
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


INT64_MAX = 2**63 - 1
"""The largest time stamp a dataset can hold [ns] (stamps are stored as int64)."""

_INTEGER = re.compile(r"[+-]?[0-9]+")


def _stamp_ns(text: str) -> int | str:
    """The time stamp [ns] if valid, else what is wrong and what is allowed."""
    if not _INTEGER.fullmatch(text):
        return f"time stamp '{text}' is not an integer number of nanoseconds"
    ns = int(text)
    if ns < 0:
        return f"time stamp {ns} ns is negative (allowed: 0 to {INT64_MAX} ns)"
    if ns > INT64_MAX:
        return f"time stamp {text} ns is beyond int64 (allowed: 0 to {INT64_MAX} ns)"
    return ns


def _increasing_subset(ns: list[int]) -> list[bool]:
    """Which stamps to keep so that they increase strictly while dropping as few as possible
    (a longest strictly increasing subsequence); among the equally long ones, the one that keeps
    earlier rows. One wild stamp is then the one row dropped, not the good rows after it."""
    if all(a < b for a, b in itertools.pairwise(ns)):
        return [True] * len(ns)
    longest_from = [0] * len(ns)  # the longest strictly increasing run of stamps starting at i
    tails: list[int] = []  # tails[k]: the largest -start of such runs of length k + 1 seen so far
    for i in range(len(ns) - 1, -1, -1):
        k = bisect.bisect_left(tails, -ns[i])
        if k == len(tails):
            tails.append(-ns[i])
        else:
            tails[k] = -ns[i]
        longest_from[i] = k + 1
    need, last, keep = max(longest_from), None, [False] * len(ns)
    for i, n in enumerate(ns):
        if need and (last is None or n > last) and longest_from[i] == need:
            keep[i], last, need = True, n, need - 1
    return keep


def _order_problems(rows: list[CsvRow], keep: list[bool]) -> list[tuple[int, str]]:
    """(line, why) of each row not kept: behind the previous kept row, or ahead of the next one."""
    prev: list[CsvRow | None] = []
    last = None
    for row, k in zip(rows, keep, strict=True):
        prev.append(last)
        last = row if k else last
    following: list[CsvRow | None] = [None] * len(rows)
    last = None
    for i in range(len(rows) - 1, -1, -1):
        following[i] = last
        last = rows[i] if keep[i] else last
    problems = []
    for i, row in enumerate(rows):
        if keep[i]:
            continue
        before, after = prev[i], following[i]
        if before is not None and row.ns <= before.ns:
            what = "repeats" if row.ns == before.ns else "goes backwards from"
            why = f"time stamp {row.ns} ns {what} the previous row's {before.ns} ns (line {before.line})"
        else:  # then a later kept row is not after it (else keeping it would make a longer run)
            where = "" if after is None else f" (line {after.line}: {after.ns} ns)"
            why = f"time stamp {row.ns} ns jumps ahead of the rows after it{where}; stamps must increase strictly"
        problems.append((row.line, why))
    return problems


def read_rows(path: Path, label: str, n_fields: int, issues: Issues, min_fields: int | None = None) -> list[CsvRow]:
    """Data rows of an EuRoC-style CSV (``#timestamp [ns],...``) with strictly increasing stamps.

    ``label``: how messages name the file (path relative to the dataset); ``n_fields``: fields per
    row including the time stamp (``min_fields``: fewer allowed, e.g. optional trailing columns).
    A stamp is an integer 0 <= ns <= 2^63 - 1. Rows whose stamps break the strict increase are
    the fewest that can be dropped to restore it (:func:`_increasing_subset`); every bad row is
    reported in line order. An empty file (0 bytes, not even the header) is a bad item.
    """
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise DataError(f"{label}: cannot be read ({exc.strerror or exc})") from exc
    if not data:
        issues.bad(label, "empty file (0 bytes): expected a '#timestamp [ns],...' header line and data rows")
        return []
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        at = data[: exc.start].count(b"\n") + 1
        raise DataError(f"{label}:{at}: not UTF-8 text") from exc
    lines = text.split("\n")
    if lines and lines[-1] != "":
        issues.note(f"{label}:{len(lines)}: truncated last line (no newline) ignored -- an interrupted recording")
    lines = lines[:-1]
    rows: list[CsvRow] = []
    problems: list[tuple[int, str]] = []
    lo = n_fields if min_fields is None else min_fields
    for number, raw in enumerate(lines, start=1):
        line = raw.rstrip("\r")
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        fields = tuple(f.strip() for f in line.split(","))
        if not lo <= len(fields) <= n_fields:
            want = n_fields if lo == n_fields else f"{lo} to {n_fields}"
            problems.append((number, f"expected {want} comma-separated fields, got {len(fields)} (truncated or "
                                     "malformed)"))
            continue
        ns = _stamp_ns(fields[0])
        if isinstance(ns, str):
            problems.append((number, ns))
            continue
        rows.append(CsvRow(number, ns, fields[1:]))
    keep = _increasing_subset([r.ns for r in rows])
    problems += _order_problems(rows, keep)
    for number, problem in sorted(problems):
        issues.bad(f"{label}:{number}", problem)
    return [r for r, k in zip(rows, keep, strict=True) if k]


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
