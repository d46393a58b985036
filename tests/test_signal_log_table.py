"""SignalLog.table: preallocated rows for channels sampled together, checked once against the
declarations, giving the same log (arrays, times, saved file) as record() sample by sample."""

from __future__ import annotations

import numpy as np
import pytest

from vision_hover.signal_log import Channel, SignalLog

CHANNELS = (
    Channel("a.scalar", (), "1", "", "gyro", "a scalar"),
    Channel("a.vec", (3,), "m", "W", "gyro", "a vector"),
    Channel("a.mat", (9,), "1", "W<-B", "gyro", "a flattened matrix"),
    Channel("a.var", (-1,), "px", "", "camera", "a scenario-dependent length"),
)


def _fill(log: SignalLog, rows: int, via_table: bool, rng: np.random.Generator) -> None:
    table = log.table(("a.scalar", "a.vec", "a.mat", "a.var"), capacity=3, shapes={"a.var": (4,)}) if via_table \
        else None
    for k in range(rows):
        t, s, v, m, w = 0.01 * k, rng.normal(), rng.normal(size=3), rng.normal(size=9), rng.normal(size=4)
        if table is None:
            log.record("a.scalar", t, s)
            log.record("a.vec", t, v)
            log.record("a.mat", t, m)
            log.record("a.var", t, w)
        else:
            row = table.append(t)
            c = table.columns
            row[c["a.scalar"]], row[c["a.vec"]], row[c["a.mat"]], row[c["a.var"]] = s, v, m, w
        if k == 4 and table is not None:
            assert "a.vec" in log  # reading the log mid-way takes the rows so far, the rest follow


def test_table_gives_the_log_record_gives(tmp_path):
    by_record, by_table = SignalLog(CHANNELS), SignalLog(CHANNELS)
    _fill(by_record, 11, False, np.random.default_rng(0))  # 11 rows: the table grows past its capacity 3
    _fill(by_table, 11, True, np.random.default_rng(0))
    assert by_table.names() == by_record.names()
    for name in by_record.names():
        (t0, v0), (t1, v1) = by_record.get(name), by_table.get(name)
        assert v0.shape == v1.shape and np.array_equal(t0, t1) and np.array_equal(v0, v1)
    by_record.save(tmp_path / "r.npz")
    by_table.save(tmp_path / "t.npz")
    a, b = np.load(tmp_path / "r.npz"), np.load(tmp_path / "t.npz")
    assert sorted(a.files) == sorted(b.files) and all(np.array_equal(a[k], b[k]) for k in a.files)


def test_table_checks_the_declarations_once():
    log = SignalLog(CHANNELS)
    with pytest.raises(ValueError, match="not declared"):
        log.table(("a.nope",))
    with pytest.raises(ValueError, match="sample shape"):
        log.table(("a.var",))  # a -1 length needs its shape
    with pytest.raises(ValueError, match="sample shape"):
        log.table(("a.vec",), shapes={"a.vec": (4,)})
    log.table(("a.vec",))
    with pytest.raises(ValueError, match="LogTable"):
        log.record("a.vec", 0.0, np.zeros(3))  # a table's channel is written through it only
    with pytest.raises(ValueError, match="already"):
        log.table(("a.vec",))
    log.record("a.scalar", 0.0, 1.0)
    with pytest.raises(ValueError, match="already"):
        log.table(("a.scalar",))


def test_an_empty_table_leaves_no_channel():
    log = SignalLog(CHANNELS)
    log.table(("a.vec",))
    assert "a.vec" not in log and log.names() == []
