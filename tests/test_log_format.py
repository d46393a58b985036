"""The declared log: declarations refuse what they do not describe, travel in log.npz, and are
the source of docs/log_format.md."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
import pytest

from vision_hover.episode import log_format
from vision_hover.runner import prepare_scenario
from vision_hover.signal_log import CHANNELS_KEY, Channel, SignalLog

DOC = Path(__file__).resolve().parents[1] / "docs" / "log_format.md"
A = Channel("meas.a", (3,), "m", "W", "gyro", "a vector")
S = Channel("est.s", (), "1", "", "gyro", "a scalar")
N = Channel("truth.n", (-1,), "px", "", "camera", "a length the scenario fixes")


def test_docs_log_format_is_generated_from_the_declarations():
    assert DOC.read_text() == log_format.render(), (
        "docs/log_format.md is stale: python -m vision_hover.episode.log_format > docs/log_format.md")


def test_a_declared_log_refuses_an_undeclared_signal_or_a_wrong_shape():
    log = SignalLog((A, S, N))
    log.record("meas.a", 0.0, [1.0, 2.0, 3.0])
    log.record("est.s", 0.0, 1.0)
    log.record("truth.n", 0.0, np.zeros(8))
    with pytest.raises(ValueError, match=r"'meas\.b' is not declared"):
        log.record("meas.b", 0.0, 1.0)
    with pytest.raises(ValueError, match=r"shape \(2,\), declared \(3,\)"):
        log.record("meas.a", 0.1, [1.0, 2.0])
    with pytest.raises(ValueError, match="declared"):
        log.extend("est.s", np.array([0.1, 0.2]), np.zeros((2, 3)))
    with pytest.raises(ValueError, match="declared twice"):
        log.declare(Channel("meas.a", (3,), "m/s", "W", "gyro", "another meaning"))


def test_a_shape_validated_once_is_still_checked_on_every_change_and_after_a_declaration():
    log = SignalLog((A,))
    for k in range(3):
        log.record("meas.a", 0.1 * k, [1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match=r"shape \(2,\), declared \(3,\)"):
        log.record("meas.a", 0.3, [1.0, 2.0])
    log.record("meas.a", 0.4, [1.0, 2.0, 3.0])
    assert log.get("meas.a")[1].shape == (4, 3)  # the refused sample was not appended
    late = SignalLog()
    late.record("meas.a", 0.0, [1.0, 2.0])  # undeclared: anything goes
    late.declare(A)
    with pytest.raises(ValueError, match=r"shape \(2,\), declared \(3,\)"):
        late.record("meas.a", 0.1, [1.0, 2.0])


def test_an_undeclared_log_takes_anything_as_before():
    log = SignalLog()
    log.record("x", 0.0, [1.0, 2.0])
    assert log.channels == {}


def test_declarations_travel_in_the_file_and_come_back():
    log = SignalLog((A, S, N))
    log.record("meas.a", 0.0, [1.0, 2.0, 3.0])
    log.record("est.s", 0.5, 2.0)
    buffer = io.BytesIO()
    log.save(buffer)
    buffer.seek(0)
    with np.load(buffer, allow_pickle=False) as data:
        assert CHANNELS_KEY in data.files and "truth.n" not in data.files  # only what was recorded
    buffer.seek(0)
    back = SignalLog.load(buffer)
    assert back.names() == ["est.s", "meas.a"]
    assert back.channels == {"meas.a": A, "est.s": S}


def test_every_signal_of_a_flown_run_is_declared_and_documented(tmp_path):
    """A short run of two kinds: the saved log carries a declaration for each of its signals, and
    each declaration is one of the documented ones."""
    documented = {ch for _, _, chans in log_format.SECTIONS for ch in chans}
    for name, overrides in (("path-following", ["duration=0.5", "metrics.steady_state_start_s=0.2"]),
                            ("hover", ["camera.renderer=analytic", "duration=0.5"])):
        prepared = prepare_scenario(name, overrides, 0)
        (tmp_path / name).mkdir()
        result = prepared.kind.run(prepared.config, tmp_path / name, progress=False)
        path = result.log.save(tmp_path / f"{name}.npz")
        back = SignalLog.load(path)
        assert set(back.channels) == set(back.names()), name
        for signal, ch in back.channels.items():
            assert ch in documented, (name, signal)
