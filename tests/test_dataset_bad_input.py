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
    cv2.imwrite(str(img), cv2.cvtColor(cv2.imread(str(img), cv2.IMREAD_GRAYSCALE), cv2.COLOR_GRAY2BGR))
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
