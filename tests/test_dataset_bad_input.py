"""Bad input: one DataError naming file and line; with --skip-bad the item is skipped and
reported, and processing goes on. Safe YAML only."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from vision_hover.cli import main
from vision_hover.datasets import layout
from vision_hover.datasets.process import process_dataset
from vision_hover.datasets.reader import read_dataset
from vision_hover.errors import DataError

SAMPLE = Path(__file__).resolve().parents[1] / "datasets" / "sample"


@pytest.fixture
def ds(tmp_path) -> Path:
    copy = tmp_path / "ds"
    shutil.copytree(SAMPLE, copy, ignore=shutil.ignore_patterns("estimates"))
    return copy


def _lines(path: Path) -> list[str]:
    return path.read_text().splitlines(keepends=True)


def _edit_line(path: Path, number: int, text: str) -> None:
    """Replace 1-based line ``number`` of ``path``."""
    lines = _lines(path)
    lines[number - 1] = text + "\n"
    path.write_text("".join(lines))


def _image_of_line(ds: Path, number: int) -> Path:
    return ds / layout.CAM_IMAGES / _lines(ds / layout.CAM_CSV)[number - 1].strip().split(",")[1]


def _expect(ds: Path, tmp_path: Path, where: str, words: str) -> dict:
    """Fails naming ``where``; with skip_bad processes and reports exactly that item."""
    with pytest.raises(DataError) as exc:
        process_dataset(ds, tmp_path / "strict", progress=False)
    message = str(exc.value)
    assert message.startswith(where + ":") and words in message and "\n" not in message, message
    result = process_dataset(ds, tmp_path / "skipping", skip_bad=True, progress=False, evaluate=False)
    skipped = json.loads((tmp_path / "skipping" / "process.json").read_text())["skipped"]
    assert len(skipped) == 1 and skipped[0].startswith(where + ":") and words in skipped[0], skipped
    assert any(line.startswith("skipped: " + where) for line in result.lines)
    return result.summary


def test_corrupt_image(ds, tmp_path):
    img = _image_of_line(ds, 11)
    img.write_bytes(img.read_bytes()[:200])  # cut short
    s = _expect(ds, tmp_path, f"{layout.CAM_CSV}:11", f"image '{img.name}' is corrupt")
    assert s["frames"] == 90


def test_missing_image(ds, tmp_path):
    img = _image_of_line(ds, 21)
    img.unlink()
    s = _expect(ds, tmp_path, f"{layout.CAM_CSV}:21", "is missing")
    assert s["frames"] == 90


def test_missing_image_of_the_last_row_is_crash_residue(ds):
    last = len(_lines(ds / layout.CAM_CSV))
    _image_of_line(ds, last).unlink()
    d = read_dataset(ds)
    assert len(d.frames) == 90 and not d.issues.skipped
    assert any("interrupted recording" in n for n in d.issues.notes)


def test_colour_image(ds, tmp_path):
    import cv2

    img = _image_of_line(ds, 5)
    grey = cv2.imread(str(img), cv2.IMREAD_GRAYSCALE)
    assert grey is not None
    cv2.imwrite(str(img), cv2.cvtColor(grey, cv2.COLOR_GRAY2BGR))
    _expect(ds, tmp_path, f"{layout.CAM_CSV}:5", "must be 8-bit grayscale")


def test_truncated_csv_line_in_the_middle(ds, tmp_path):
    line = _lines(ds / layout.IMU_CSV)[40].strip()
    _edit_line(ds / layout.IMU_CSV, 41, line[: line.index(",") + 5])
    s = _expect(ds, tmp_path, f"{layout.IMU_CSV}:41", "comma-separated fields")
    assert s["gyro_samples"] == 300


def test_malformed_number(ds, tmp_path):
    fields = _lines(ds / layout.GIMBAL_CSV)[9].strip().split(",")
    _edit_line(ds / layout.GIMBAL_CSV, 10, ",".join([fields[0], "0.1x", fields[2]]))
    _expect(ds, tmp_path, f"{layout.GIMBAL_CSV}:10", "'0.1x' is not a number")


def test_timestamps_going_backwards(ds, tmp_path):
    lines = _lines(ds / layout.CAM_CSV)
    lines[30], lines[31] = lines[31], lines[30]
    (ds / layout.CAM_CSV).write_text("".join(lines))
    s = _expect(ds, tmp_path, f"{layout.CAM_CSV}:32", "goes backwards")
    assert s["frames"] == 90


def test_unknown_landmark_id(ds, tmp_path):
    path = ds / layout.LANDMARKS_YAML
    n = len(_lines(path))
    path.write_text(path.read_text() + "  - {id: 7, position_W: [0.0, 0.0, 0.0], radius: 0.4}\n")
    _expect(ds, tmp_path, f"{layout.LANDMARKS_YAML}:{n + 1}", "unknown landmark id 7")


@pytest.mark.parametrize("name", ["../../../../outside.png", "../../../scenario.yaml", "/etc/passwd"])
def test_path_outside_the_dataset(ds, tmp_path, name):
    ns = _lines(ds / layout.CAM_CSV)[14].split(",")[0]
    _edit_line(ds / layout.CAM_CSV, 15, f"{ns},{name}")
    _expect(ds, tmp_path, f"{layout.CAM_CSV}:15", "points outside the dataset")


def test_unsafe_yaml_is_refused(ds):
    (ds / layout.LANDMARKS_YAML).write_text("landmarks: !!python/object/apply:os.system ['true']\n")
    with pytest.raises(DataError, match=f"{layout.LANDMARKS_YAML}:1: not valid YAML"):
        read_dataset(ds)


def test_cli_one_line_then_skip_bad_reports_every_item(ds, tmp_path, capsys):
    _image_of_line(ds, 8).unlink()
    _edit_line(ds / layout.ALTIMETER_CSV, 12, "garbage")
    assert main(["process", str(ds), "--out", str(tmp_path / "a"), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "--skip-bad" in err
    assert f"{layout.ALTIMETER_CSV}:12" in err or f"{layout.CAM_CSV}:8" in err
    assert main(["process", str(ds), "--out", str(tmp_path / "b"), "--skip-bad", "--no-progress"]) == 0
    out = capsys.readouterr().out
    assert f"skipped: {layout.CAM_CSV}:8" in out and f"skipped: {layout.ALTIMETER_CSV}:12" in out
    assert (tmp_path / "b" / "metrics.json").is_file()


# --------------------------------------------------------------------------- time stamps


def _set_stamp(ds: Path, rel: str, number: int, stamp: str) -> None:
    fields = _lines(ds / rel)[number - 1].strip().split(",")
    _edit_line(ds / rel, number, ",".join([stamp, *fields[1:]]))


def test_stamp_beyond_int64_is_one_bad_row(ds, tmp_path):
    _set_stamp(ds, layout.CAM_CSV, 31, str(2**63))
    s = _expect(ds, tmp_path, f"{layout.CAM_CSV}:31", "beyond int64")
    assert s["frames"] == 90


def test_stamp_beyond_int64_in_a_value_file(ds, tmp_path):
    _set_stamp(ds, layout.IMU_CSV, 41, "9" * 30)
    s = _expect(ds, tmp_path, f"{layout.IMU_CSV}:41", "beyond int64")
    assert s["gyro_samples"] == 300


def test_one_wild_stamp_is_the_row_skipped_not_the_good_rows_after_it(ds, tmp_path):
    """A stamp far ahead (still an int64) breaks the order of every later row; the reader drops
    the one row whose removal restores it, and keeps the 61 frames after it."""
    n_after = len(_lines(ds / layout.CAM_CSV)) - 31
    _set_stamp(ds, layout.CAM_CSV, 31, str(10**18))
    s = _expect(ds, tmp_path, f"{layout.CAM_CSV}:31", "jumps ahead of the rows after it")
    assert s["frames"] == 90 and n_after == 61
    d = read_dataset(ds, skip_bad=True)
    assert [f.where for f in d.frames][29:] == [f"{layout.CAM_CSV}:{n}" for n in range(32, 93)]


def test_negative_stamp(ds, tmp_path):
    _set_stamp(ds, layout.CAM_CSV, 2, "-1")
    s = _expect(ds, tmp_path, f"{layout.CAM_CSV}:2", "negative")
    assert s["frames"] == 90


@pytest.mark.parametrize("stamp", ["1e9", "0x10", "1_000", "12.0", "", "٣"])
def test_stamp_that_is_not_a_plain_integer(ds, stamp):
    _set_stamp(ds, layout.ALTIMETER_CSV, 7, stamp)
    with pytest.raises(DataError, match=f"^{layout.ALTIMETER_CSV}:7: time stamp .* is not an integer"):
        read_dataset(ds)


# --------------------------------------------------------------------------- empty files


def test_zero_byte_required_csv_is_refused_even_when_skipping(ds):
    (ds / layout.CAM_CSV).write_bytes(b"")
    with pytest.raises(DataError, match=rf"^{layout.CAM_CSV}: empty file \(0 bytes\)"):
        read_dataset(ds)
    with pytest.raises(DataError, match=rf"^{layout.CAM_CSV}: no frames"):
        read_dataset(ds, skip_bad=True)


def test_header_only_imu_is_refused(ds):
    (ds / layout.IMU_CSV).write_text(_lines(ds / layout.IMU_CSV)[0])
    with pytest.raises(DataError, match=rf"^{layout.IMU_CSV}: no gyro rows"):
        read_dataset(ds, skip_bad=True)


def test_zero_byte_optional_csv_is_a_bad_item(ds, tmp_path):
    (ds / layout.ALTIMETER_CSV).write_bytes(b"")
    s = _expect(ds, tmp_path, layout.ALTIMETER_CSV, "empty file (0 bytes)")
    assert s["altimeter_samples"] == 0 and s["frames"] == 91


# --------------------------------------------------------------------------- sensor.yaml, landmarks.yaml


def _sensor_line(ds: Path, key: str) -> int:
    return next(i for i, line in enumerate(_lines(ds / layout.CAM_YAML), start=1) if line.startswith(key + ":"))


@pytest.mark.parametrize(
    "key,value,words",
    [
        ("distortion_coefficients", "[.nan, 0.09, 0.00019, 0.000018]", "4 or 5 finite numbers"),
        ("distortion_coefficients", "[-0.3, 0.09, .inf, 0.000018, 0.0]", "4 or 5 finite numbers"),
        ("rate_hz", "-30", "a finite number > 0"),
        ("rate_hz", ".nan", "a finite number > 0"),
        ("resolution", "[0, 120]", "two positive integers"),
        ("resolution", "[188.5, 120]", "two positive integers"),
        ("intrinsics", "[86.025, .nan, 91.775, 54.625]", "four finite numbers"),
        ("intrinsics", "[86.025, -86.025, 91.775, 54.625]", "fu, fv > 0"),
    ],
)
def test_sensor_yaml_bad_value_names_its_own_line(ds, key, value, words):
    line = _sensor_line(ds, key)
    _edit_line(ds / layout.CAM_YAML, line, f"{key}: {value}")
    with pytest.raises(DataError) as exc:
        read_dataset(ds, skip_bad=True)
    message = str(exc.value)
    assert message.startswith(f"{layout.CAM_YAML}:{line}: {key}: ") and words in message, message


def test_sensor_yaml_nan_in_T_BS(ds):
    text = (ds / layout.CAM_YAML).read_text().replace("data: [1.0,", "data: [.nan,")
    (ds / layout.CAM_YAML).write_text(text)
    with pytest.raises(DataError, match=f"^{layout.CAM_YAML}:3: T_BS: .*finite"):
        read_dataset(ds)


@pytest.mark.parametrize("radius,words", [(".nan", "radius = nan"), ("-0.4", "radius = -0.4"), ("0", "radius = 0")])
def test_landmark_radius_must_be_positive_and_finite(ds, tmp_path, radius, words):
    path = ds / layout.LANDMARKS_YAML
    lines = _lines(path)
    n = next(i for i, line in enumerate(lines, start=1) if "id: 2" in line)
    _edit_line(path, n, "  - {id: 2, position_W: [-2.0, -1.4, 0.0], radius: " + radius + "}")
    with pytest.raises(DataError, match=f"^{layout.LANDMARKS_YAML}:{n}: landmark 2: {words}"):
        read_dataset(ds)


def test_cli_stamp_beyond_int64_one_line_and_skip_bad(ds, tmp_path, capsys):
    _set_stamp(ds, layout.CAM_CSV, 31, str(2**64))
    assert main(["process", str(ds), "--out", str(tmp_path / "a"), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"vision-hover: error: {layout.CAM_CSV}:31: ") and "int64" in err[0]
    assert not (tmp_path / "a").exists()
    assert main(["process", str(ds), "--out", str(tmp_path / "b"), "--skip-bad", "--no-progress"]) == 0
    out = capsys.readouterr().out
    assert f"skipped: {layout.CAM_CSV}:31" in out and "processed 90 frames" in out


def test_cli_failure_during_the_replay_leaves_no_folder(ds, tmp_path, capsys):
    img = _image_of_line(ds, 40)
    img.write_bytes(img.read_bytes()[:100])  # found when the replay decodes it, after --out was made
    assert main(["process", str(ds), "--out", str(tmp_path / "a"), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"{layout.CAM_CSV}:40" in err[0] and "corrupt" in err[0]
    assert not (tmp_path / "a").exists()
