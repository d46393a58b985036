"""Scenario loading, --set overrides and one-line refusals of bad keys and values."""

from __future__ import annotations

from typing import cast

import pytest

from vision_hover.cli import main
from vision_hover.errors import ScenarioError
from vision_hover.runner import prepare_scenario
from vision_hover.scenarios.vision import VisionScenario


def test_overrides_reach_the_validated_scenario():
    prep = prepare_scenario(
        "hover",
        ["camera.profile=ci", "initial.p_W=[1, 2, 3]", "sensors.gyro.bias_B=[0.1, 0, 0]", "duration=2.5",
         "world.landmarks=[[1, 1], [-1, 1], [-1.5, -1], [1.5, -1]]"],
        seed=7,
    )
    c = cast(VisionScenario, prep.config)
    assert c.camera.profile == "ci" and c.initial.p_W == (1.0, 2.0, 3.0)
    assert c.sensors.gyro.bias_B == (0.1, 0.0, 0.0) and c.duration == 2.5 and c.seed == 7
    assert c.world.landmarks[2] == (-1.5, -1.0)


@pytest.mark.parametrize(
    "override,fragments",
    [
        ("camera.profil=ci", ["camera.profil", "allowed under camera", "profile"]),
        ("duration=-1", ["duration", "greater than 0"]),
        ("sensors.gyro.bias_B=[1, 2]", ["sensors.gyro.bias_B"]),
        ("world.landmarks=[[1, 1], [-1, 1], [-1, -1], [2, -1]]", ["centroid"]),
        ("world.landmarks=[[0, 0], [1, 0], [2, 0], [-3, 0]]", ["collinear"]),
        ("camera.renderer=vulkan", ["camera.renderer", "tiny", "egl"]),
        ("observer.k_omega", ["dotted.key=value"]),
    ],
)
def test_bad_keys_and_values_are_refused_with_one_line(override, fragments):
    with pytest.raises(ScenarioError) as info:
        prepare_scenario("hover", [override])
    message = str(info.value)
    assert "\n" not in message
    for fragment in fragments:
        assert fragment in message


def test_unknown_scenario_names_the_built_ins():
    with pytest.raises(ScenarioError, match=r"built-in scenarios: .*hover"):
        prepare_scenario("hoover")


def test_unknown_camera_profile_is_refused_before_running(tmp_path, capsys):
    code = main(["run", "hover", "--set", "camera.profile=gopro", "--out", str(tmp_path / "r"), "--no-progress"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1
    assert "camera.profile" in err[0] and "gopro" in err[0] and "ci" in err[0] and "pelican" in err[0]
    assert not (tmp_path / "r").exists()


def test_cli_refuses_bad_key_with_one_line_and_no_traceback(capsys):
    code = main(["run", "hover", "--set", "gimbal.max_rat=1"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "gimbal.max_rat" in err[0] and "max_rate" in err[0]


def test_non_empty_output_folder_is_not_overwritten(tmp_path, capsys):
    (tmp_path / "keep.txt").write_text("precious")
    code = main(["run", "hover", "--set", "duration=0.1", "--out", str(tmp_path), "--no-progress"])
    assert code == 2 and "not empty" in capsys.readouterr().err
    assert (tmp_path / "keep.txt").read_text() == "precious"


def test_scenarios_command_lists_built_ins(capsys):
    assert main(["scenarios"]) == 0
    assert any(line.startswith("hover ") for line in capsys.readouterr().out.splitlines())


def test_every_scenario_section_refuses_nan_and_infinity():
    """One check for all kinds: every section derives from ConfigModel and keeps allow_inf_nan off
    (the hybrid-slope schema included, which this check does not edit)."""
    import importlib

    from vision_hover.config import ConfigModel
    from vision_hover.kinds import KINDS

    for target in KINDS.values():
        importlib.import_module(target.partition(":")[0])

    def subclasses(cls):
        for sub in cls.__subclasses__():
            yield sub
            yield from subclasses(sub)

    sections = list(subclasses(ConfigModel))
    assert any(c.__module__ == "vision_hover.hybrid.config" for c in sections)
    for cls in sections:
        assert cls.model_config.get("allow_inf_nan") is False, cls


def test_vehicle_geometry_of_the_start_check_is_the_urdf():
    """The start-above-the-plane check uses the URDF's collision box and camera mount."""
    import xml.etree.ElementTree as ET

    import numpy as np

    from vision_hover.camera.gimbal import CAMERA_OFFSET_B
    from vision_hover.resources import data_dir
    from vision_hover.scenarios.vision_limits import BODY_HALF_EXTENTS_M

    robot = ET.parse(data_dir("rendering") / "quadrotor.urdf").getroot()
    boxes = [b.get("size") for b in robot.findall("./link[@name='base']/collision/geometry/box")]
    assert len(boxes) == 1 and boxes[0] is not None
    assert np.allclose([float(x) / 2 for x in boxes[0].split()], BODY_HALF_EXTENTS_M)
    origin = robot.find("./joint[@name='pan_joint']/origin")
    assert origin is not None
    pan = origin.get("xyz")
    assert pan is not None
    assert np.allclose([float(x) for x in pan.split()], CAMERA_OFFSET_B)


def test_a_record_whose_episode_fails_leaves_no_folder(tmp_path, capsys):
    out = tmp_path / "ds"
    code = main(["record", "hover", "--set", "camera.profile=ci", "--set", "duration=0.2",
                 "--set", "sensors.altimeter.noise_sigma_m=1.0e9", "--out", str(out), "--no-progress"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "the episode failed" in err[0] and "(6.21)" in err[0], err
    assert not out.exists()


def test_the_schema_registry_names_each_kinds_config():
    """Loading a scenario goes through scenarios.loader.SCHEMAS (no episode imported for a vision
    scenario); the class it names is the kind's own ``Config``, for every kind."""
    from vision_hover.kinds import KINDS, get_kind
    from vision_hover.scenarios.loader import SCHEMAS, schema_for

    assert set(SCHEMAS) == set(KINDS)
    for kind in KINDS:
        assert schema_for(kind) is get_kind(kind).Config, kind


def test_loading_a_scenario_imports_no_episode():
    """Every built-in scenario but the hybrid kind's (whose schema lives in hybrid/) loads without
    importing an episode, the runner or PyBullet."""
    import subprocess
    import sys

    probe = ("import sys\nfrom vision_hover.scenarios.loader import load_scenario\n"
             "for n in ['hover', 'tracking-torque', 'path-following', 'se3-landmark', 'double-integrator']:\n"
             "    load_scenario(n)\n"
             "print(sorted(m for m in sys.modules if m.split('.')[:2] in "
             "[['vision_hover', l] for l in ('episode', 'runner', 'kinds', 'datasets', 'evaluation')] "
             "or m == 'pybullet'))\n")
    proc = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "[]", proc.stdout


@pytest.mark.parametrize(("scenario", "old", "new"), [
    ("hover", "initial.position=[1, 2, 6]", "initial.p_W"),
    ("hover", "initial.attitude_rpy_deg=[0, 0, 10]", "initial.rpy_deg"),
    ("hover", "vehicle.mass=2", "vehicle.mass_kg"),
    ("hover", "sensors.gyro.bias=[0, 0, 0]", "sensors.gyro.bias_B"),
    ("hover", "sensors.altimeter.noise_sigma=0.1", "sensors.altimeter.noise_sigma_m"),
    ("se3-landmark", "plant.mass_kg=2", "vehicle.mass_kg"),
    ("double-integrator", "plant.initial.p_W=[1, 0, 0]", "initial"),
    ("tracking-rate", "mocap.gyro.bias_rad_s=[0, 0, 0]", "mocap.gyro.bias_B"),
])
def test_an_old_key_is_refused_with_its_new_name(scenario, old, new):
    """Issue 13 renamed the vehicle, initial-state and gyro keys: the old one is an unknown key,
    refused in one line that lists what is allowed and names the new key."""
    with pytest.raises(ScenarioError) as err:
        prepare_scenario(scenario, [old])
    msg = str(err.value)
    key = old.split("=")[0]
    if key.startswith("plant.initial"):
        key = "plant.initial"
    assert "\n" not in msg and f"unknown scenario key '{key}'" in msg and f"it is '{new}' now" in msg, msg
