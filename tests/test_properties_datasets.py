"""Property-based: hostile camera profiles, calibration files and CSV files, written as real files,
never give a traceback: the readers return finite, ordered data or refuse with one DataError line
that names the file (and, for a row, its line). Draws are derandomized (tests/conftest.py)."""

from __future__ import annotations

import math
import shutil
import tempfile
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from vision_hover.camera.profile import load_profile
from vision_hover.datasets import layout
from vision_hover.datasets.calibration import read_camera_yaml
from vision_hover.datasets.csvio import INT64_MAX, Issues, read_rows
from vision_hover.datasets.reader import read_dataset
from vision_hover.errors import DataError, VisionHoverError

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "datasets" / "sample"

NUMBER = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(min_value=-(2**70), max_value=2**70),
    st.sampled_from([math.nan, math.inf, -math.inf, 0, -1, 1e308, 1e-308, 2**63, 752.5]),
)
YAML_VALUE = st.one_of(
    NUMBER,
    st.none(),
    st.booleans(),
    st.text(max_size=8),
    st.lists(NUMBER, max_size=6),
    st.lists(st.one_of(NUMBER, st.text(max_size=3), st.none()), max_size=17),
    st.dictionaries(st.sampled_from(["data", "rows", "cols", "x"]), st.lists(NUMBER, max_size=17), max_size=3),
)


def _one_line(exc: VisionHoverError, *starts: str) -> None:
    message = str(exc)
    assert "\n" not in message, message
    assert any(s in message for s in starts), message


# --------------------------------------------------------------------------- camera profiles

PROFILE = yaml.safe_load((ROOT / "camera" / "ci.yaml").read_text())


@given(edits=st.dictionaries(st.sampled_from([*PROFILE, "extra"]), st.one_of(YAML_VALUE, st.just("<missing>")),
                             min_size=1, max_size=3))
@settings(max_examples=120)
def test_profile_loader(edits):
    data = {**PROFILE, **edits}
    data = {k: v for k, v in data.items() if v != "<missing>"}
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "hostile.yaml"
        path.write_text(yaml.safe_dump(data))
        try:
            p = load_profile(str(path))
        except VisionHoverError as exc:
            _one_line(exc, str(path))
            return
    assert p.width > 0 and p.height > 0 and isinstance(p.width, int) and isinstance(p.height, int)
    assert p.fx > 0 and p.fy > 0 and p.rate_hz > 0 and len(p.distortion) <= 5
    assert all(math.isfinite(x) for x in (p.fx, p.fy, p.cx, p.cy, p.rate_hz, *p.distortion))


@given(text=st.one_of(st.text(max_size=80), st.binary(max_size=80).map(lambda b: b.decode("latin-1"))))
@settings(max_examples=60)
def test_profile_loader_on_arbitrary_text(text):
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "garbage.yaml"
        path.write_bytes(text.encode("utf-8", "surrogatepass") if text else b"")
        with pytest.raises(VisionHoverError) as exc:
            load_profile(str(path))
        _one_line(exc.value, str(path))


# --------------------------------------------------------------------------- cam0/sensor.yaml

SENSOR = yaml.safe_load((SAMPLE / layout.CAM_YAML).read_text())


@given(edits=st.dictionaries(st.sampled_from([*SENSOR, "camera_model", "distortion_model"]), YAML_VALUE,
                             min_size=1, max_size=3))
@settings(max_examples=120)
def test_camera_yaml_reader(edits):
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "sensor.yaml"
        path.write_text(yaml.safe_dump({**SENSOR, **edits}))
        try:
            cal = read_camera_yaml(path, layout.CAM_YAML)
        except DataError as exc:
            _one_line(exc, layout.CAM_YAML)
            return
    p = cal.profile
    assert p.width > 0 and p.height > 0 and p.fx > 0 and p.fy > 0 and p.rate_hz > 0
    assert np.isfinite([p.fx, p.fy, p.cx, p.cy, p.rate_hz, *p.distortion]).all() and np.isfinite(cal.T_BS).all()


# --------------------------------------------------------------------------- CSV files

STAMP = st.one_of(
    st.integers(min_value=-(2**70), max_value=2**70).map(str),
    st.integers(min_value=0, max_value=10**10).map(str),
    st.sampled_from(["", "-0", "+5", "1e9", "0x1f", "\u0663", "9" * 25, str(2**63 - 1), str(2**63), " 7 "]),
    st.text(max_size=5),
)
FIELD = st.one_of(st.floats().map(repr), st.sampled_from(["nan", "inf", "-inf", "1e999", "", "0.1x", "1_0"]),
                  st.text(max_size=4))
ROW = st.tuples(STAMP, st.lists(FIELD, min_size=0, max_size=8)).map(lambda t: ",".join([t[0], *t[1]]))
LINES = st.lists(st.one_of(ROW, ROW, ROW, st.sampled_from(["", "# header", "  ", "\r"])), max_size=25)
CSV_TEXT = st.tuples(LINES, st.booleans()).map(lambda t: "\n".join(t[0]) + ("\n" if t[1] else ""))


def _data_lines(text: str) -> list[int]:
    """Line numbers of the data lines read_rows must account for (blank, '#' and a last line
    without its newline excluded)."""
    lines = text.split("\n")[:-1]
    return [n for n, raw in enumerate(lines, start=1)
            if raw.rstrip("\r").strip() and not raw.rstrip("\r").lstrip().startswith("#")]


@given(text=CSV_TEXT, skip_bad=st.booleans())
@settings(max_examples=200)
def test_csv_reader_rows_are_ordered_int64_or_each_bad_line_is_named(text, skip_bad):
    label = layout.IMU_CSV
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "data.csv"
        path.write_bytes(text.encode("utf-8", "surrogatepass"))
        issues = Issues(skip_bad=skip_bad)
        try:
            rows = read_rows(path, label, 7, issues, min_fields=4)
        except DataError as exc:
            assert not skip_bad or "not UTF-8" in str(exc), exc
            _one_line(exc, label)
            return
    stamps = [r.ns for r in rows]
    assert all(0 <= n <= INT64_MAX for n in stamps) and stamps == sorted(set(stamps))
    np.array(stamps, dtype=np.int64)  # fits
    if text:  # (an empty file is one bad item, the file)
        skipped_lines = [int(m.split(":", 2)[1]) for m in issues.skipped]
        assert sorted([r.line for r in rows] + skipped_lines) == _data_lines(text)
    for message in issues.skipped:
        assert message.startswith(label) and "\n" not in message


@given(text=CSV_TEXT, which=st.sampled_from([layout.IMU_CSV, layout.CAM_CSV, layout.GIMBAL_CSV, layout.ALTIMETER_CSV,
                                             layout.CLOCK_CSV, layout.TRUTH_CSV]),
       keep_good_rows=st.booleans())
@settings(max_examples=25)
def test_dataset_reader_with_a_hostile_csv(text, which, keep_good_rows):
    with tempfile.TemporaryDirectory() as tmp:
        ds = Path(tmp) / "ds"
        shutil.copytree(SAMPLE, ds, ignore=shutil.ignore_patterns("estimates", "*.png"))
        for name in (SAMPLE / layout.CAM_IMAGES).iterdir():
            (ds / layout.CAM_IMAGES / name.name).write_bytes(b"")  # listed images exist (not decoded here)
        original = (ds / which).read_text()
        (ds / which).write_text(original + text if keep_good_rows else text)
        try:
            d = read_dataset(ds, skip_bad=True)
        except VisionHoverError as exc:
            _one_line(exc, which, layout.IMU_CSV, layout.CAM_CSV)
            return
    for series in (d.imu, d.gimbal, d.altimeter, d.truth):
        if series is not None:
            assert series.ns.dtype == np.int64 and (np.diff(series.ns) > 0).all()
            assert np.isfinite(series.values).all()
    assert d.frames and all(a.ns < b.ns for a, b in zip(d.frames, d.frames[1:], strict=False))
    assert all(math.isfinite(t) for t in d.clock.values())
