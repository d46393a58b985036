"""Bad input through the real command line: one line on stderr (``vision-hover: error: ...``),
exit status 2, no traceback, and no output folder left behind (docs/outputs.md)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import cast

import numpy as np
import pytest

from vision_hover.cli import main
from vision_hover.outputs import ensure_empty_out_dir, removed_on_failure, write_metrics
from vision_hover.runner import prepare_scenario
from vision_hover.scenarios.vision import VisionScenario

QUICK_VISION = ["--set", "camera.profile=ci", "--set", "camera.renderer=analytic", "--set", "duration=0.1"]


def _refused(capsys, argv: list[str], *fragments: str) -> str:
    """``main(argv)`` exits 2 with one stderr line holding every fragment; returns the line."""
    code = main([*argv, "--no-progress"] if argv[0] in ("run", "record", "process") else argv)
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2, err
    assert len(err) == 1 and err[0].startswith("vision-hover: error: "), err
    for fragment in fragments:
        assert fragment in err[0], err[0]
    return err[0]


# --------------------------------------------------------------------------- non-finite numbers


@pytest.mark.parametrize(
    "scenario,override,key",
    [
        ("hover", "initial.p_W=[.nan, 0, 5]", "initial.p_W[0]"),
        ("hover", "sensors.gyro.bias_B=[0, .inf, 0]", "sensors.gyro.bias_B[1]"),
        ("hover", "initial.rpy_deg=[0, 0, -.inf]", "initial.rpy_deg[2]"),
        ("hover", "vehicle.inertia_diag_kg_m2=[.nan, 1, 1]", "vehicle.inertia_diag_kg_m2[0]"),
        ("hover", "duration=.inf", "duration"),
        ("hover", "camera.rate_hz=.nan", "camera.rate_hz"),
        ("hover", "world.landmarks=[[2, 1.2], [-1.6, .nan], [-2, -1.4], [1.6, -1.4]]", "world.landmarks[1][1]"),
        ("tracking-rate", "controller.sigma.M=.nan", "controller.sigma.M"),
        ("tracking-rate", "thesis_figures.position_error_rms_m=.inf", "thesis_figures.position_error_rms_m"),
        ("se3-landmark", "landmarks_W=[[5, 0, 0], [0, 2, 0], [0, 0, .nan], [-5, 0, 0]]", "landmarks_W[2][2]"),
        ("double-integrator", "initial.p_W=[nan, 0, 0]", "initial.p_W[0]"),
        ("path-following", "controller.timing.M=-.inf", "controller.timing.M"),
        ("takeoff-slope", "vehicle.m=.inf", "vehicle.m"),  # hybrid-slope: its schema inherits the check
        ("landing-slope", "landing.x0=.nan", "landing.x0"),
        ("takeoff-heuristic", "obstacle.z_max=.inf", "obstacle.z_max"),
    ],
)
def test_non_finite_numbers_are_refused_for_every_kind(tmp_path, capsys, scenario, override, key):
    out = tmp_path / "out"
    _refused(capsys, ["run", scenario, "--set", override, "--out", str(out)], f"'{key}'", "finite number")
    assert not out.exists()


def test_every_kind_refuses_nan_duration(capsys):
    from vision_hover.resources import builtin_scenario_names

    for name in builtin_scenario_names():
        _refused(capsys, ["run", name, "--set", "duration=.nan"], "'duration'", "finite")


# --------------------------------------------------------------------------- semantic limits


@pytest.mark.parametrize("position,what", [("[0, 0, -5]", "camera"), ("[3, 1, 0.05]", "camera"),
                                           ("[0, 0, 0.08]", "camera")])
def test_vision_start_below_the_landmark_plane_is_refused(tmp_path, capsys, position, what):
    line = _refused(capsys, ["run", "hover", *QUICK_VISION, "--set", f"initial.p_W={position}",
                             "--out", str(tmp_path / "o")], "initial.p_W", f"vehicle's {what}",
                    "above the landmark plane z = 0")
    assert "(6.21)" in line
    assert not (tmp_path / "o").exists()


def test_a_tilted_start_counts_the_body_box(capsys):
    # level at 0.2 m the camera (8 cm below the centre of mass) and the body clear the plane; rolled by
    # 90 deg the 0.5 m wide body reaches 5 cm below it
    assert cast(VisionScenario, prepare_scenario("hover", ["initial.p_W=[1, 1, 0.2]"]).config).initial.p_W[2] == 0.2
    _refused(capsys, ["run", "hover", *QUICK_VISION, "--set", "initial.p_W=[1, 1, 0.2]",
                      "--set", "initial.rpy_deg=[90, 0, 0]"], "vehicle's body at z = -0.050 m")


@pytest.mark.parametrize(
    "scenario,override,fragments",
    [
        ("hover", "physics_hz=1e12", ["'physics_hz'", "at most 10000 Hz"]),
        ("tracking-rate", "plant.physics_hz=2.0e4", ["'plant.physics_hz'", "at most 10000 Hz"]),
        ("hover", "camera.rate_hz=500", ["'camera.rate_hz' = 500 Hz", "at most physics_hz = 240 Hz"]),
        ("hover", "sensors.gyro.rate_hz=241", ["'sensors.gyro.rate_hz'", "at most physics_hz"]),
        ("se3-landmark", "controller.rate_hz=1000", ["'controller.rate_hz'", "at most plant.physics_hz = 480 Hz"]),
        ("takeoff-heuristic", "dt=1.0e-9", ["'dt' = 1e-09 s", "at most 1,000,000", "dt >= 3e-06 s"]),
        ("hover", "duration=1.0e9", ["'duration'", "at most 1,000,000", "duration <= 4166.67 s"]),
        ("tracking-torque", "duration=2000", ["'duration'", "plant.physics_hz = 1000 Hz"]),
    ],
)
def test_clock_limits(capsys, scenario, override, fragments):
    _refused(capsys, ["run", scenario, "--set", override], *fragments)


def test_camera_profile_rate_counts_when_camera_rate_is_unset(capsys, tmp_path):
    profile = tmp_path / "fast.yaml"
    text = (Path(__file__).resolve().parents[1] / "camera" / "ci.yaml").read_text()
    profile.write_text(text.replace("rate_hz: 30.0", "rate_hz: 1000.0"))
    _refused(capsys, ["run", "hover", "--set", f"camera.profile={profile}"], "'camera.rate_hz' = 1000 Hz")


def test_video_is_refused_where_it_cannot_be_made(tmp_path, capsys):
    _refused(capsys, ["run", "tracking-rate", "--video", "--out", str(tmp_path / "a")], "--video",
             "kind 'tracking'")
    _refused(capsys, ["run", "hover", *QUICK_VISION, "--video", "--out", str(tmp_path / "b")], "--video",
             "analytic")
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()


@pytest.mark.parametrize("value", ["nan", "inf", "0", "-1", "181", "one"])
def test_converged_deg_must_be_an_angle(capsys, value):
    _refused(capsys, ["evaluate", "datasets/sample", f"--converged-deg={value}"], "--converged-deg",
             "0 < deg <= 180")


def test_argument_errors_are_one_line(capsys):
    _refused(capsys, ["run", "hover", "--seed", "x"], "--seed", "vision-hover run --help")
    _refused(capsys, ["nonsense"], "invalid choice")


# --------------------------------------------------------------------------- the file system


def _unwritable_dir(tmp_path: Path) -> Path:
    """A folder in which nobody, root included, can create anything: a read-only folder for a
    normal user; for root (who ignores permission bits) sysfs, which refuses new folders."""
    if os.geteuid() != 0:
        ro = tmp_path / "ro"
        ro.mkdir()
        ro.chmod(0o555)
        return ro
    return Path("/sys/kernel")


def test_read_only_out_in_every_command(tmp_path, capsys):
    out = _unwritable_dir(tmp_path) / "vision-hover-out"
    sample = Path(__file__).resolve().parents[1] / "datasets" / "sample"
    for argv in (["run", "hover", *QUICK_VISION], ["record", "hover", *QUICK_VISION], ["process", str(sample)],
                 ["evaluate", str(sample)]):
        _refused(capsys, [*argv, "--out", str(out)], f"output folder '{out}' cannot be written")
        assert not out.exists()


def test_out_under_a_regular_file_and_out_a_file(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("mine")
    _refused(capsys, ["run", "hover", *QUICK_VISION, "--out", str(blocker / "sub" / "run")],
             f"'{blocker}' is a file, not a folder")
    _refused(capsys, ["record", "hover", *QUICK_VISION, "--out", str(blocker)], "is a file")
    assert blocker.read_text() == "mine"


def test_scenario_path_that_is_a_folder_or_not_utf8(tmp_path, capsys):
    _refused(capsys, ["run", str(tmp_path)], f"scenario file '{tmp_path}' is a folder")
    bad = tmp_path / "latin1.yaml"
    bad.write_bytes("kind: vision\ndescription: caf\xe9\n".encode("latin-1"))
    _refused(capsys, ["run", str(bad)], "is not UTF-8 text")
    _refused(capsys, ["record", str(bad), "--out", str(tmp_path / "r")], "is not UTF-8 text")
    odd = tmp_path / "odd.yaml"
    odd.write_text("kind: vision\nwhen: 2001-13-45\n")
    _refused(capsys, ["run", str(odd)], "is not valid YAML")


@pytest.fixture(scope="module")
def vision_run(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("runs") / "hover"
    assert main(["run", "hover", "--set", "camera.profile=ci", "--set", "camera.renderer=analytic",
                 "--set", "duration=0.3", "--out", str(out), "--no-progress"]) == 0
    return out


@pytest.mark.parametrize("keep", [0, 100, 0.5])
def test_evaluate_of_a_truncated_log(vision_run, tmp_path, capsys, keep):
    run = tmp_path / "run"
    run.mkdir()
    (run / "scenario.yaml").write_bytes((vision_run / "scenario.yaml").read_bytes())
    data = (vision_run / "log.npz").read_bytes()
    (run / "log.npz").write_bytes(data[: int(len(data) * keep) if isinstance(keep, float) else keep])
    _refused(capsys, ["evaluate", str(run)], f"{run / 'log.npz'}", "not a readable .npz signal log")
    assert not (run / "evaluation").exists()


def test_evaluate_and_the_estimator_comparison_refuse_what_is_not_a_vision_run(vision_run, tmp_path, capsys):
    """One reader of a run folder (evaluation/inputs.py read_run) for both, with its one-line errors."""
    from vision_hover.evaluation.estimator_comparison import main as compare_main

    run = tmp_path / "run"
    run.mkdir()
    (run / "log.npz").write_bytes((vision_run / "log.npz").read_bytes())
    _refused(capsys, ["evaluate", str(run)], f"'{run}' is not a run folder (log.npz and scenario.yaml)")
    from vision_hover.resources import builtin_scenario_path

    (run / "scenario.yaml").write_bytes(builtin_scenario_path("double-integrator").read_bytes())
    _refused(capsys, ["evaluate", str(run)], f"{run}: not a vision run (scenario kind 'double-integrator')")
    assert compare_main([str(run), "--run"]) == 2
    assert "not a vision run (scenario kind 'double-integrator')" in capsys.readouterr().err
    assert not (run / "evaluation").exists()


def test_evaluate_of_a_run_writes_and_second_time_is_refused(vision_run, capsys):
    assert main(["evaluate", str(vision_run)]) == 0
    capsys.readouterr()
    _refused(capsys, ["evaluate", str(vision_run)], "is not empty")


def test_evaluate_of_a_damaged_process_summary(tmp_path, capsys):
    (tmp_path / "process.json").write_text("{not json")
    (tmp_path / "estimates.csv").write_text("")
    _refused(capsys, ["evaluate", str(tmp_path)], "process.json", "not a readable process summary")


# --------------------------------------------------------------------------- run folders


def test_a_run_that_fails_numerically_is_one_line_and_leaves_its_folder_as_it_was(tmp_path, capsys):
    """An altimeter with 1e9 m of noise puts the estimated height below the plane at the first sample:
    the vertical law (6.21) is undefined there. The user's empty --out stays, empty."""
    out = tmp_path / "mine"
    out.mkdir()
    _refused(capsys, ["run", "hover", *QUICK_VISION, "--set", "sensors.altimeter.noise_sigma_m=1.0e9",
                      "--out", str(out)], "the episode failed", "(6.21) needs z > 0",
             "--set sensors.altimeter.noise_sigma_m=1.0e9")
    assert out.is_dir() and not any(out.iterdir())


def test_failure_inside_the_guard_removes_only_what_it_created(tmp_path):
    keep = tmp_path / "theirs.txt"
    keep.write_text("precious")
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(KeyboardInterrupt), removed_on_failure():
        for out in (tmp_path / "a" / "b" / "c", empty):
            ensure_empty_out_dir(out)
            (out / "metrics.json").write_text("{}")
        raise KeyboardInterrupt
    assert not (tmp_path / "a").exists()
    assert empty.is_dir() and not any(empty.iterdir())
    assert keep.read_text() == "precious"


def test_metrics_are_written_whole_or_not_at_all(tmp_path):
    path = write_metrics(tmp_path / "metrics.json", {"x": np.float64(1.5), "y": float("nan")})
    assert path.read_text() == '{\n  "x": 1.5,\n  "y": null\n}\n'
    (tmp_path / "blocked.json").mkdir()  # the rename onto a folder fails
    with pytest.raises(OSError):
        write_metrics(tmp_path / "blocked.json", {"x": 1})
    assert sorted(p.name for p in tmp_path.iterdir()) == ["blocked.json", "metrics.json"]


def _default_sigint() -> None:
    """In the child before it starts: Ctrl-C as a terminal delivers it (a test runner started with SIGINT
    ignored, as a background job of a non-interactive shell is, would pass that on to the CLI)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _cli(*argv: str, text: bool = True) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "vision_hover.cli", *argv], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=text, preexec_fn=_default_sigint)


def _interrupt_when_flying(proc: subprocess.Popen, sig: int, timeout: float = 180.0) -> str:
    """Send ``sig`` once the episode loop runs (its progress bar on stderr shows 'sim s'); the
    stderr of the whole command."""
    err = b""
    assert proc.stderr is not None  # _cli pipes stderr
    fd = proc.stderr.fileno()
    os.set_blocking(fd, False)
    t0 = time.monotonic()
    while b"sim s" not in err:
        assert proc.poll() is None, err.decode()
        assert time.monotonic() - t0 < timeout, "the episode did not start"
        try:
            err += os.read(fd, 65536)
        except BlockingIOError:
            time.sleep(0.05)
    proc.send_signal(sig)
    os.set_blocking(fd, True)
    rest = proc.stderr.read()
    proc.wait(timeout=120)
    return (err + rest).decode()


@pytest.mark.parametrize("sig,existing", [(signal.SIGTERM, False), (signal.SIGINT, True)])
def test_interrupted_run_leaves_no_folder_and_a_rerun_can_use_it(tmp_path, sig, existing):
    out = tmp_path / "runs" / "hover"
    if existing:
        out.mkdir(parents=True)
    proc = _cli("run", "hover", "--set", "camera.profile=ci", "--set", "camera.renderer=analytic",
                "--set", "duration=600", "--out", str(out), text=False)
    err = _interrupt_when_flying(proc, sig)
    assert proc.returncode == 130 and err.strip().splitlines()[-1] == "vision-hover: interrupted", err
    assert "Traceback" not in err
    if existing:  # the user's empty folder stays, empty
        assert out.is_dir() and not any(out.iterdir())
    else:
        assert not (tmp_path / "runs").exists()
    assert main(["run", "hover", *QUICK_VISION, "--out", str(out), "--no-progress"]) == 0
    assert (out / "metrics.json").is_file()


def test_output_into_a_closed_pipe_is_quiet():
    proc = _cli("scenarios")
    assert proc.stdout is not None and proc.stderr is not None  # _cli pipes both
    proc.stdout.close()  # before the child writes anything: its first write meets a closed pipe
    err = proc.stderr.read()
    proc.wait(timeout=60)
    assert proc.returncode == 141 and err == "", err


def test_run_help_reads_well(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["run", "--help"])
    out = capsys.readouterr().out
    assert exc.value.code == 0
    for words in ("--set KEY=VALUE", "--video", "finite", "above the landmark plane", "at most the",
                  "leaves no folder behind"):
        assert words in out, out


def test_a_refusal_in_a_fresh_process_is_exactly_one_stderr_line():
    """Nothing else reaches stderr (PyBullet prints a banner when the vision kind loads it)."""
    proc = _cli("run", "hover", "--set", "initial.p_W=[0, 0, -5]", "--no-progress")
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 2 and out == "", out
    assert err.count("\n") == 1 and err.startswith("vision-hover: error: scenario key 'initial.p_W'"), err
