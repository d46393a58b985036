"""The results table: one row per run, written as runs finish, read back with pyarrow.

Each finished run is written at once as its own small Parquet file ``DIR/rows/run-NNNNNNNN.parquet``
(a study's batch: its rows in one file, named by its first run)
(written beside and renamed into place, so a crash or a SIGKILL leaves every finished row and no
half file). :meth:`RowStore.consolidate` merges them into ``DIR/results.parquet`` (same atomic
rename) and then removes the merged files; a row in ``rows/`` wins over the same run in
``results.parquet``, so a crash between the two steps loses nothing and duplicates nothing.

Columns (docs/studies.md): the fixed :data:`FIXED_COLUMNS`, then ``param.KEY`` (the sampled values),
``derived.NAME`` and ``metric.NAME`` (every scalar metric), each sorted by name. A column's type is
bool, int64, float64, list<float64> or string, by its values (ints and floats together: float64);
n/a is null.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq

RESULTS = "results.parquet"
ROWS = "rows"
STUDY_METADATA_KEY = b"vision_hover.study"

FIXED_COLUMNS: dict[str, pa.DataType] = {
    "run": pa.int64(),
    "cell": pa.int64(),
    "replicate": pa.int64(),
    "seed": pa.int64(),
    "status": pa.string(),
    "error": pa.string(),
    "success": pa.bool_(),
    "wall_s": pa.float64(),
    "command": pa.string(),
}
"""Column -> type of the columns every table has, in this order."""

STATUSES = ("ok", "failed", "timed out")
PREFIXES = ("param.", "derived.", "metric.")


def _is_number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


def column_type(values: list[Any]) -> pa.DataType:
    """The type of a non-fixed column from its values (None is n/a)."""
    present = [v for v in values if v is not None]
    if not present:
        return pa.float64()
    if all(isinstance(v, bool) for v in present):
        return pa.bool_()
    if all(isinstance(v, int) and not isinstance(v, bool) for v in present):
        return pa.int64()
    if all(_is_number(v) for v in present):
        return pa.float64()
    if all(isinstance(v, list) and all(_is_number(x) for x in v) for v in present):
        return pa.list_(pa.float64())
    return pa.string()


def _convert(value: Any, kind: pa.DataType) -> Any:
    if value is None:
        return None
    if kind == pa.float64():
        return float(value)
    if kind == pa.list_(pa.float64()):
        return [float(x) for x in value]
    if kind == pa.string() and not isinstance(value, str):
        from vision_hover.studies.values import yaml_text

        return yaml_text(value)
    return value


def column_order(names: set[str]) -> list[str]:
    """Fixed columns first, then each prefix's columns sorted."""
    rest = sorted(n for n in names if n not in FIXED_COLUMNS)
    ordered = [n for p in PREFIXES for n in rest if n.startswith(p)]
    return list(FIXED_COLUMNS) + ordered + [n for n in rest if n not in ordered]


def build_table(rows: list[dict[str, Any]], metadata: dict[bytes, bytes] | None = None) -> pa.Table:
    """Rows (dicts) as a typed table, sorted by run."""
    rows = sorted(rows, key=lambda r: r["run"])
    names: set[str] = set(FIXED_COLUMNS)
    for r in rows:
        names.update(r)
    arrays, fields = [], []
    for name in column_order(names):
        values = [r.get(name) for r in rows]
        kind = FIXED_COLUMNS[name] if name in FIXED_COLUMNS else column_type(values)
        values = [_convert(v, kind) for v in values]
        if kind == pa.float64():
            values = [None if v is not None and math.isnan(v) else v for v in values]
        arrays.append(pa.array(values, type=kind))
        fields.append(pa.field(name, kind))
    return pa.Table.from_arrays(arrays, schema=pa.schema(fields, metadata=metadata))


def _write_atomic(table: pa.Table, path: Path) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    pq.write_table(table, tmp)
    os.replace(tmp, path)


class RowStore:
    """The rows of one study folder."""

    def __init__(self, out_dir: Path):
        self.out_dir = Path(out_dir)
        self.rows_dir = self.out_dir / ROWS
        self.results = self.out_dir / RESULTS

    def write(self, row: dict[str, Any]) -> Path:
        """Write one finished run's row (durable once this returns)."""
        return self.write_rows([row])

    def write_rows(self, rows: list[dict[str, Any]]) -> Path:
        """Write the rows of finished runs (a study's batch) as one file, named by the first run (durable
        together once this returns)."""
        self.rows_dir.mkdir(parents=True, exist_ok=True)
        path = self.rows_dir / f"run-{min(r['run'] for r in rows):08d}.parquet"
        _write_atomic(build_table(rows), path)
        return path

    def _part_files(self) -> list[Path]:
        return sorted(self.rows_dir.glob("run-*.parquet")) if self.rows_dir.is_dir() else []

    def rows(self) -> list[dict[str, Any]]:
        """Every finished row, one per run, sorted by run."""
        by_run: dict[int, dict[str, Any]] = {}
        if self.results.exists():
            for r in pq.read_table(self.results).to_pylist():
                by_run[r["run"]] = r
        for part in self._part_files():
            for r in pq.read_table(part).to_pylist():
                by_run[r["run"]] = r
        return [by_run[k] for k in sorted(by_run)]

    def finished(self) -> set[int]:
        """The run indices that have a row."""
        return {r["run"] for r in self.rows()}

    def consolidate(self, metadata: dict[bytes, bytes] | None = None) -> Path:
        """Merge every row into ``results.parquet``; remove the merged row files."""
        parts = self._part_files()
        _write_atomic(build_table(self.rows(), metadata), self.results)
        for part in parts:
            part.unlink()
        if self.rows_dir.is_dir() and not any(self.rows_dir.iterdir()):
            self.rows_dir.rmdir()
        return self.results


def read_results(out_dir: Path) -> pa.Table:
    """``DIR/results.parquet`` with any rows not yet merged (without changing the folder)."""
    store = RowStore(out_dir)
    metadata = pq.read_schema(store.results).metadata if store.results.exists() else None
    return build_table(store.rows(), metadata)
