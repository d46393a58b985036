"""Time-stamped signal log, saved as a plain ``.npz`` (no pickle), with declared channels.

Format (docs/log_format.md): for each signal ``name`` the archive holds ``name`` (shape (N, ...),
float64) and ``name.t`` (shape (N,), seconds on the simulation clock), and ``__channels__`` the
declarations of the signals as JSON text (name, per-sample shape, units, frame, clock,
description). Names are dotted by group: ``truth.p_W``, ``meas.gyro_B``, ``est.R_WB``,
``cmd.thrust`` ...

A block that records signals declares them once (:class:`Channel`); a log made with
declarations refuses a signal that was not declared, or a sample whose shape is not the
declared one, so the declarations, the files and docs/log_format.md (generated from them) cannot
drift apart.

A loop that records the same channels at every event asks for a :class:`LogTable`
(:meth:`SignalLog.table`): the declarations are checked once, when the table is made, and each
event writes one preallocated row in place (no per-sample check, array or list entry); the log
takes the rows whenever it is read, so the result is the log that ``record`` would have made.

A block whose signals are all parts of one flat vector it computes anyway (a compiled law's output) hands
them over as a :class:`SignalRow`: a mapping like the dict of arrays it stands for, made without a view per
signal; the loop stacks the rows of one :class:`RowLayout` and slices the channels out at once
(:func:`stack_rows`), the values those of the dict.
"""

from __future__ import annotations

import json
from collections import defaultdict
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import IO, Any

import numpy as np
from numpy.typing import ArrayLike

from vision_hover.errors import DataError

Array = np.ndarray


CHANNELS_KEY = "__channels__"


@dataclass(frozen=True)
class Channel:
    """One declared signal: dotted ``name``; per-sample ``shape`` (() for a scalar; -1 for a length
    fixed by the scenario, e.g. 2 x the landmark count); ``units`` (SI, 'px', '1' for a pure number,
    'flag' for 0/1); ``frame`` the vector's frame or rotation's frame pair (docs/conventions.md;
    '' where none applies); ``clock`` what times its samples (physics, gyro, camera, altimeter,
    controller, mocap, supervisor, or event); ``description`` one line, with equation numbers."""

    name: str
    shape: tuple[int, ...]
    units: str
    frame: str
    clock: str
    description: str

    def accepts(self, sample_shape: tuple[int, ...]) -> bool:
        """Whether a sample of ``sample_shape`` fits the declared shape."""
        return len(sample_shape) == len(self.shape) and all(
            want in (-1, got) for want, got in zip(self.shape, sample_shape, strict=True))


class SignalLog:
    """Append-only store of time-stamped samples, one stream per signal name.

    ``channels``: the declarations; when given (or added by :meth:`declare`), recording an
    undeclared name or a sample of another shape raises ``ValueError`` (a programming error in
    the recording block, found by the tests that fly each kind)."""

    def __init__(self, channels: Iterable[Channel] = ()) -> None:
        # per name: chunks of samples, times (n,) and values (n, ...), in order; a sample that ``record``
        # appends waits in ``_rows`` until the next read or bulk write makes a chunk of it and its neighbours
        self._t: dict[str, list[Array]] = defaultdict(list)
        self._v: dict[str, list[Array]] = defaultdict(list)
        self._rows: dict[str, tuple[list[float], list[Array]]] = {}
        self._frozen: dict[str, tuple[Array, Array]] | None = None
        self._channels: dict[str, Channel] = {}
        self._accepted: dict[str, tuple[int, ...]] = {}  # name -> the sample shape it last passed _check with
        self._tables: list[LogTable] = []
        self._table_names: dict[str, LogTable] = {}
        self.declare(*channels)

    def declare(self, *channels: Channel) -> None:
        """Add declarations (a name declared twice must be declared the same way)."""
        for ch in channels:
            known = self._channels.get(ch.name)
            if known is not None and known != ch:
                raise ValueError(f"signal '{ch.name}' declared twice, differently: {known} and {ch}")
            self._channels[ch.name] = ch
        self._accepted.clear()  # a first declaration makes an unchecked log checked

    @property
    def channels(self) -> dict[str, Channel]:
        """The declarations, by name (empty for an undeclared log, e.g. one loaded from an older file)."""
        return dict(self._channels)

    def _check(self, name: str, sample_shape: tuple[int, ...]) -> None:
        if name in self._table_names:
            raise ValueError(f"signal '{name}' is written through a LogTable (SignalLog.table), not record/extend")
        if not self._channels:
            return
        ch = self._channels.get(name)
        if ch is None:
            raise ValueError(f"signal '{name}' is not declared (declared: {', '.join(sorted(self._channels))})")
        if not ch.accepts(sample_shape):
            raise ValueError(f"signal '{name}': a sample of shape {sample_shape}, declared {ch.shape}")

    def record(self, name: str, t: float, value: ArrayLike) -> None:
        """Append one sample of signal ``name`` at time ``t``."""
        sample = np.array(value, dtype=float)
        if self._accepted.get(name) != sample.shape:  # each channel's shape is validated once, then appended
            self._check(name, sample.shape)
            self._accepted[name] = sample.shape
        rows = self._rows.get(name)
        if rows is None:
            rows = self._rows[name] = ([], [])
        rows[0].append(float(t))
        rows[1].append(sample)
        self._frozen = None

    def extend(self, name: str, t: Array, values: Array) -> None:
        """Append samples of signal ``name`` at once: times ``t`` (N,), values (N, ...) (copied, kept as one chunk)."""
        values = np.array(values, dtype=float)
        if values.shape[:1] != np.shape(t):
            raise ValueError(f"signal '{name}': {np.shape(t)} times for values of shape {values.shape}")
        self._check(name, values.shape[1:])
        self._append_chunk(name, np.array(t, dtype=float).reshape(-1), values)

    def _append_chunk(self, name: str, t: Array, values: Array) -> None:
        """Append the samples (t (n,), values (n, ...): arrays this log owns) after those recorded before."""
        if name in self._rows:
            self._flush_rows(name)
        times, chunks = self._t[name], self._v[name]  # the name is listed even when n = 0, as before
        if len(t):
            times.append(t)
            chunks.append(values)
        self._frozen = None

    def _flush_rows(self, name: str) -> None:
        """The samples ``record`` appended to ``name``, as one chunk."""
        ts, samples = self._rows.pop(name)
        self._t[name].append(np.array(ts, dtype=float))
        self._v[name].append(np.stack(samples))

    def table(self, names: Iterable[str], capacity: int = 1024,
              shapes: dict[str, tuple[int, ...]] | None = None) -> LogTable:
        """A :class:`LogTable` for the declared channels ``names`` sampled at the same instants: rows
        written in place, no per-sample check or allocation. ``shapes``: the per-sample shape of a channel
        declared with a scenario-dependent length (-1). The declarations are checked here, once;
        afterwards the names can be written only through the table."""
        names = list(names)
        shapes = dict(shapes or {})
        table_shapes = []
        for name in names:
            ch = self._channels.get(name)
            if ch is None:
                raise ValueError(f"signal '{name}' is not declared: a LogTable needs declared channels")
            shape = tuple(shapes.get(name, ch.shape))
            if -1 in shape or not ch.accepts(shape):
                raise ValueError(f"signal '{name}': a LogTable of sample shape {shape}, declared {ch.shape}")
            if name in self._table_names or self._t.get(name) or name in self._rows:
                raise ValueError(f"signal '{name}' already has samples or a table")
            table_shapes.append(shape)
        table = LogTable(self, names, table_shapes, capacity)
        self._tables.append(table)
        for name in names:
            self._table_names[name] = table
            self._accepted.pop(name, None)
        return table

    def _flush_tables(self) -> None:
        """Make chunks of every sample not yet in one: the tables' rows and the recorded samples."""
        for table in self._tables:
            if table.n:
                table._flush_into(self)
        for name in list(self._rows):
            self._flush_rows(name)

    def names(self) -> list[str]:
        """Signal names, sorted."""
        self._flush_tables()
        return sorted(self._t)

    def _arrays(self) -> dict[str, tuple[Array, Array]]:
        self._flush_tables()
        if self._frozen is None:
            self._frozen = {n: (_joined(self._t[n]), _joined(self._v[n])) for n in self._t if self._t[n]}
        return self._frozen

    def get(self, name: str) -> tuple[Array, Array]:
        """``(t, values)`` of signal ``name``."""
        arrays = self._arrays()
        if name not in arrays:
            raise KeyError(f"signal '{name}' not in log; signals: {', '.join(self.names())}")
        return arrays[name]

    def __contains__(self, name: str) -> bool:
        self._flush_tables()
        return name in self._t

    def save(self, path: Path | IO[bytes]) -> Path | IO[bytes]:
        """Write the log as ``.npz`` (arrays only; the declarations of its signals as JSON text)."""
        payload: dict[str, Any] = {}  # arrays (Any: numpy's stubs read a ** mapping as allow_pickle too)
        arrays = self._arrays()
        for name, (t, v) in arrays.items():
            payload[name] = v
            payload[f"{name}.t"] = t
        if self._channels:
            declared = [asdict(self._channels[n]) for n in sorted(arrays) if n in self._channels]
            payload[CHANNELS_KEY] = np.array(json.dumps(declared))
        np.savez_compressed(path, **payload)
        return path

    @classmethod
    def load(cls, path: Path | IO[bytes]) -> SignalLog:
        """Read a log written by :meth:`save`."""
        log = cls()
        try:
            with np.load(path, allow_pickle=False) as data:
                keys = set(data.files)
                if CHANNELS_KEY in keys:
                    log.declare(*_channels_from_json(str(data[CHANNELS_KEY][()]), path))
                    keys.discard(CHANNELS_KEY)
                for name in sorted(k for k in keys if not k.endswith(".t")):
                    if f"{name}.t" not in keys:
                        raise DataError(f"log '{path}': signal '{name}' has no '{name}.t' timestamps")
                    t, values = data[f"{name}.t"], data[name]
                    log._t[name], log._v[name] = ([t], [values]) if len(t) else ([], [])
        except (OSError, ValueError) as exc:
            raise DataError(f"log '{path}' is not a readable .npz signal log: {exc}") from exc
        return log


class RowLayout:
    """Where the signals of a :class:`SignalRow` lie in its row: ``(name, index, shape)`` per signal, the
    index an int (a scalar sample) or a slice, the shape the per-sample shape (a slice's length, or a matrix
    stored row-major)."""

    def __init__(self, entries: Iterable[tuple[str, int | slice, tuple[int, ...]]]) -> None:
        entries = list(entries)
        self.names = tuple(name for name, _, _ in entries)
        self.index = {name: ix for name, ix, _ in entries}
        self.shapes = {name: tuple(shape) for name, _, shape in entries}
        self._reshaped = {name for name, ix, shape in entries if isinstance(ix, slice) and len(shape) > 1}


class SignalRow(Mapping[str, Any]):
    """One update's signals as views of one flat float vector ``row`` (the owner does not change it
    afterwards): ``row[layout.index[name]]``, reshaped to the signal's shape."""

    __slots__ = ("layout", "row")

    def __init__(self, row: Array, layout: RowLayout) -> None:
        self.row, self.layout = row, layout

    def __getitem__(self, name: str) -> Any:
        value = self.row[self.layout.index[name]]
        return value.reshape(self.layout.shapes[name]) if name in self.layout._reshaped else value

    def __iter__(self) -> Iterator[str]:
        return iter(self.layout.names)

    def __len__(self) -> int:
        return len(self.layout.names)


def stack_rows(rows: Sequence[SignalRow]) -> dict[str, Array]:
    """The signals of rows of one layout, (N, *shape) per name: the arrays ``np.array([r[name] for r in
    rows])`` would make, from one stacked array."""
    layout = rows[0].layout
    data = np.array([r.row for r in rows], dtype=float)
    return {name: data[:, layout.index[name]].reshape((len(rows), *layout.shapes[name])) for name in layout.names}


class LogTable:
    """Preallocated rows for several channels of a :class:`SignalLog` sampled at the same instants (made
    by :meth:`SignalLog.table`): :meth:`append` returns the next row, a float64 vector holding the channels
    side by side, flattened row-major, at :attr:`columns`; the log takes the rows when it is read. A
    writer fills every column of every row it appends (a row starts as the previous contents)."""

    def __init__(self, log: SignalLog, names: list[str], shapes: list[tuple[int, ...]], capacity: int) -> None:
        self._log = log
        self.names = tuple(names)
        self.shapes = tuple(shapes)
        self.columns: dict[str, slice] = {}
        start = 0
        for name, shape in zip(names, shapes, strict=True):
            width = int(np.prod(shape, dtype=int))
            self.columns[name] = slice(start, start + width)
            start += width
        self.width = start
        self.data = np.zeros((max(int(capacity), 1), start))
        self.t = np.zeros(len(self.data))
        self.n = 0

    def append(self, t: float) -> Array:
        """The row (a view, width :attr:`width`) of a new sample at time ``t`` [s]."""
        n = self.n
        if n == len(self.data):
            self.data = np.concatenate([self.data, np.zeros_like(self.data)])
            self.t = np.concatenate([self.t, np.zeros_like(self.t)])
        self.t[n] = t
        self.n = n + 1
        return self.data[n]

    def _flush_into(self, log: SignalLog) -> None:
        """The rows written so far, one chunk per channel of ``log``; the table starts empty again."""
        n = self.n
        for name, shape in zip(self.names, self.shapes, strict=True):
            log._append_chunk(name, self.t[:n].copy(), self.data[:n, self.columns[name]].reshape((n, *shape)).copy())
        self.n = 0


def _joined(chunks: list[Array]) -> Array:
    """The chunks end to end, a new array (what a reader does to it leaves the log as it was)."""
    return np.concatenate(chunks)


def _channels_from_json(text: str, path: Path | IO[bytes]) -> list[Channel]:
    try:
        return [Channel(d["name"], tuple(d["shape"]), d["units"], d["frame"], d["clock"], d["description"])
                for d in json.loads(text)]
    except (ValueError, KeyError, TypeError) as exc:
        raise DataError(f"log '{path}': its channel declarations ({CHANNELS_KEY}) are damaged: {exc}") from exc
