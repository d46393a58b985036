"""The ``vision-hover`` command line.

``vision-hover run SCENARIO [--set key=value ...] [--seed N] [--out DIR]``
``vision-hover scenarios``
``vision-hover record SCENARIO --out DIR [--set key=value ...] [--seed N]``
``vision-hover process DATASET_OR_BAG --out DIR [--skip-bad] [--image-topic T ...]``
``vision-hover export RUN --format mcap|ros2|ros1|rerun [--out PATH]``
``vision-hover evaluate RUN_OR_DATASET [--out DIR]``

Bad input of any kind (a scenario key or value, a command-line argument, a file, a dataset, the
file system) ends the command with one line on stderr, ``vision-hover: error: ...``, and exit
status 2; Ctrl-C and SIGTERM with ``vision-hover: interrupted`` and status 130. A command that
fails or is interrupted leaves no output folder behind (:func:`vision_hover.outputs.removed_on_failure`
around the work of each command; ``record`` keeps a recording that has data, datasets/README.md).
Output into a closed pipe (``vision-hover scenarios | head -1``) ends quietly with status 141.
"""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import signal
import sys
from collections.abc import Iterator
from pathlib import Path

from vision_hover.errors import ScenarioError, VisionHoverError

EXIT_USAGE = 2
EXIT_INTERRUPTED = 130
EXIT_BROKEN_PIPE = 128 + signal.SIGPIPE


def _cmd_scenarios(_: argparse.Namespace) -> int:
    from vision_hover.config import load_raw_scenario
    from vision_hover.resources import builtin_scenario_names

    names = builtin_scenario_names()
    width = max(len(n) for n in names)
    for name in names:
        raw = load_raw_scenario(name)
        print(f"{name:<{width}}  [{raw.get('kind')}] {raw.get('description', '')}")
    return 0


def _cmd_run(args: argparse.Namespace) -> int:
    from vision_hover.outputs import default_out_dir
    from vision_hover.runner import check_run_options, prepare_scenario, run_prepared

    prepared = prepare_scenario(args.scenario, args.set or [], args.seed)
    exports = tuple(f for f, on in (("mcap", args.mcap), ("ros2", args.ros2), ("rerun", args.rerun)) if on)
    options = check_run_options(prepared, video=args.video, exports=exports)
    out_dir = Path(args.out) if args.out else default_out_dir(prepared.name, prepared.config.seed)
    result = run_prepared(prepared, out_dir, progress=not args.no_progress, **options)
    for line in result.summary:
        print(line)
    print(f"outputs: {out_dir.resolve()}")
    return 0


def _cmd_record(args: argparse.Namespace) -> int:
    from vision_hover.record import record
    from vision_hover.runner import prepare_scenario

    prepared = prepare_scenario(args.scenario, args.set or [], args.seed)
    result = record(prepared, Path(args.out), progress=not args.no_progress)
    print(f"recorded {result.frames} frames ({result.duration_s:g} s simulated)")
    print(f"dataset: {result.root.resolve()}")
    return 0


def _cmd_process(args: argparse.Namespace) -> int:
    source = Path(args.dataset)
    bag = source.suffix in (".bag", ".mcap") or (source / "metadata.yaml").is_file()  # bag_read.is_bag
    bag_flags = (("--image-topic", args.image_topic), ("--imu-topic", args.imu_topic),
                 ("--gimbal-topic", args.gimbal_topic), ("--altimeter-topic", args.altimeter_topic),
                 ("--calibration", args.calibration), ("--landmarks", args.landmarks))
    given = [flag for flag, value in bag_flags if value is not None]
    if given and not bag:
        raise ScenarioError(f"{', '.join(given)}: for a bag only (a ROS 1 .bag, a ROS 2 bag folder or an .mcap file); "
                            f"'{source}' is read as a dataset folder")
    from vision_hover.datasets.bag_read import BagTopics
    from vision_hover.datasets.process import process_bag, process_dataset
    from vision_hover.outputs import removed_on_failure

    exports = tuple(f for f, on in (("mcap", args.mcap), ("ros2", args.ros2), ("rerun", args.rerun)) if on)
    with removed_on_failure():
        if bag:
            topics = BagTopics(**{k: v for k, v in (("image", args.image_topic), ("imu", args.imu_topic),
                                                    ("gimbal", args.gimbal_topic), ("altimeter", args.altimeter_topic))
                                  if v is not None})
            result = process_bag(source, Path(args.out), topics, args.calibration, args.landmarks,
                                 skip_bad=args.skip_bad, progress=not args.no_progress, exports=exports)
        else:
            result = process_dataset(source, Path(args.out), skip_bad=args.skip_bad, progress=not args.no_progress,
                                     exports=exports)
    for line in result.lines:
        print(line)
    print(f"outputs: {result.out_dir.resolve()}")
    return 0


def _cmd_export(args: argparse.Namespace) -> int:
    from vision_hover.datasets.run_export import export_run_folder
    from vision_hover.errors import DataError
    from vision_hover.outputs import removed_on_failure
    from vision_hover.runner import prepare_scenario

    run_dir = Path(args.run)
    if not (run_dir / "scenario.yaml").is_file():
        raise DataError(f"'{run_dir}' is not a run folder: no scenario.yaml "
                        "(vision-hover run ... --out DIR writes one)")
    config = prepare_scenario(str(run_dir / "scenario.yaml")).config
    with removed_on_failure():
        path = export_run_folder(run_dir, args.format, config, Path(args.out) if args.out else None)
    print(f"{args.format}: {path.resolve()}")
    return 0


def _cmd_evaluate(args: argparse.Namespace) -> int:
    from vision_hover.evaluation.evaluate import evaluate_path
    from vision_hover.outputs import removed_on_failure

    with removed_on_failure():
        result = evaluate_path(Path(args.path), Path(args.out) if args.out else None, args.converged_deg)
    for line in result.lines:
        print(line)
    print(f"outputs: {result.out_dir.resolve()}")
    return 0


def _attitude_threshold_deg(text: str) -> float:
    """``--converged-deg``: an angle in (0, 180] degrees."""
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and 0.0 < value <= 180.0):
        raise argparse.ArgumentTypeError(
            f"'{text}' is not allowed: an attitude error threshold in degrees, 0 < deg <= 180"
        )
    return value


def _add_dataset_commands(sub) -> None:
    p_rec = sub.add_parser("record", help="run a vision scenario and record it as a dataset (EuRoC layout)")
    p_rec.add_argument("scenario", help="built-in scenario name or a YAML file (kind: vision)")
    p_rec.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a scenario key (YAML value)")
    p_rec.add_argument("--seed", type=int, help="scenario seed (every random draw derives from it)")
    p_rec.add_argument("--out", required=True, help="dataset folder (must be empty or absent)")
    p_rec.add_argument("--no-progress", action="store_true", help="no progress bar")
    p_rec.set_defaults(func=_cmd_record)

    p_proc = sub.add_parser("process", help="run perception + observer over a recorded dataset or a bag",
                            epilog=PROCESS_EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p_proc.add_argument("dataset", help="dataset folder (holding mav0/), ROS 1 .bag, ROS 2 bag folder or .mcap file")
    p_proc.add_argument("--image-topic", help="bag: sensor_msgs/Image or CompressedImage (default /camera/image_raw)")
    p_proc.add_argument("--imu-topic", help="bag: sensor_msgs/Imu, the gyro (default /imu)")
    p_proc.add_argument("--gimbal-topic", help="bag: sensor_msgs/JointState pan, tilt [rad] (default "
                        "/gimbal/joint_states; absent: camera fixed at T_BS)")
    p_proc.add_argument("--altimeter-topic", help="bag: geometry_msgs/PointStamped (z) or std_msgs/Float64 "
                        "(default /altimeter)")
    p_proc.add_argument("--calibration", type=Path, metavar="FILE",
                        help="bag: camera sensor.yaml (default: the bag's /camera/camera_info)")
    p_proc.add_argument("--landmarks", type=Path, metavar="FILE",
                        help="bag: landmarks.yaml (default: the bag's /landmarks MarkerArray)")
    p_proc.add_argument("--out", required=True, help="output folder (must be empty or absent)")
    p_proc.add_argument("--skip-bad", action="store_true", help="skip bad items (and report each) instead of stopping")
    p_proc.add_argument("--mcap", action="store_true", help="also write process.mcap (estimates, gyro, truth; "
                        "docs/outputs.md)")
    p_proc.add_argument("--ros2", action="store_true", help="also write process_ros2/, the same as a ROS 2 bag")
    p_proc.add_argument("--rerun", action="store_true", help="also write process.rrd, a Rerun recording")
    p_proc.add_argument("--no-progress", action="store_true", help="no progress bar")
    p_proc.set_defaults(func=_cmd_process)

    p_ex = sub.add_parser("export", help="write a run folder as MCAP, a ROS 2/ROS 1 bag or a Rerun recording")
    p_ex.add_argument("run", help="a run folder (log.npz, scenario.yaml)")
    p_ex.add_argument("--format", required=True, choices=("mcap", "ros2", "ros1", "rerun"),
                      help="mcap: RUN/run.mcap; ros2: RUN/run_ros2/ (sqlite3); ros1: RUN/run.bag; rerun: RUN/run.rrd")
    p_ex.add_argument("--out", help="the file or folder to write instead (must not exist)")
    p_ex.set_defaults(func=_cmd_export)

    p_ev = sub.add_parser("evaluate", help="score observer estimates against ground truth")
    p_ev.add_argument("path", help="a run folder (log.npz), a recorded dataset, or a process output folder")
    p_ev.add_argument("--out", help="output folder (default: PATH/evaluation)")
    p_ev.add_argument("--converged-deg", type=_attitude_threshold_deg, default=1.0, metavar="DEG",
                      help="convergence: attitude error stays below this angle [deg], 0 < DEG <= 180 (default 1)")
    p_ev.set_defaults(func=_cmd_evaluate)


PROCESS_EPILOG = """\
A bag (ROS 1 .bag, ROS 2 bag folder, .mcap file) is read through rosbags: images, gyro, and optionally
gimbal encoders, altimeter, ground truth (/truth/pose) and the estimator settings (/vision_hover/scenario);
the camera calibration and the landmark board come from the bag (/camera/camera_info, /landmarks) or
from --calibration / --landmarks. A bag written by 'vision-hover run --mcap' (or --ros2) processes back
to the online estimates bit for bit. datasets/README.md lists the topics."""


class _Parser(argparse.ArgumentParser):
    """argparse with the one-line error of every other refusal (``vision-hover: error: ...``)."""

    def error(self, message: str):
        raise ScenarioError(f"{message} (see '{self.prog} --help')")


RUN_EPILOG = """\
SCENARIO is a built-in name (vision-hover scenarios) or a YAML file. --set takes a dotted key and a
YAML value, e.g. --set camera.profile=ci --set 'initial.p_W=[1, 2, 6]'. A bad key or value is
refused with one line naming the key and what is allowed; every number must be finite, a vision
vehicle must start above the landmark plane z = 0, every sensor and controller rate is at most the
physics rate (at most 10 kHz), and duration x physics rate at most 1,000,000 steps.
--out must be empty or absent; a run that fails or is interrupted leaves no folder behind."""


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``vision-hover``."""
    parser = _Parser(prog="vision-hover", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    p_list = sub.add_parser("scenarios", help="list the built-in scenarios")
    p_list.set_defaults(func=_cmd_scenarios)

    from vision_hover.scenarios.vision import faults_help

    p_run = sub.add_parser("run", help="run a scenario and write metrics, log and plots",
                           epilog=RUN_EPILOG + "\n\n" + faults_help(),
                           formatter_class=argparse.RawDescriptionHelpFormatter)
    p_run.add_argument("scenario", help="built-in scenario name or a YAML file")
    p_run.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a scenario key (YAML value)")
    p_run.add_argument("--seed", type=int, help="scenario seed (every random draw derives from it)")
    p_run.add_argument("--out", help="output folder (default runs/<scenario>-seed<N>)")
    p_run.add_argument("--video", action="store_true", help="also write camera.mp4 (vision scenarios with images)")
    p_run.add_argument("--mcap", action="store_true", help="also write run.mcap (ROS 2 schemas; with the camera "
                       "images when the renderer draws them)")
    p_run.add_argument("--ros2", action="store_true", help="also write run_ros2/, a ROS 2 bag (sqlite3)")
    p_run.add_argument("--rerun", action="store_true", help="also write run.rrd, a Rerun recording")
    p_run.add_argument("--no-progress", action="store_true", help="no progress bar")
    p_run.set_defaults(func=_cmd_run)
    _add_dataset_commands(sub)
    from vision_hover.studies.cli import register as register_study_commands

    register_study_commands(sub)
    return parser


def _raise_interrupt(signum, frame) -> None:
    raise KeyboardInterrupt(f"signal {signum}")


@contextlib.contextmanager
def _sigterm_as_interrupt() -> Iterator[None]:
    """SIGTERM ends a command as Ctrl-C does (outputs cleaned up or closed); main thread only."""
    try:
        previous = signal.signal(signal.SIGTERM, _raise_interrupt)
    except ValueError:  # not the main thread
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def _error_line(exc: BaseException) -> str:
    return " ".join(str(exc).split())


def _quiet_stdout() -> None:
    """After a broken pipe: point stdout at /dev/null so the interpreter's final flush is quiet."""
    with contextlib.suppress(OSError, ValueError, AttributeError):
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())


def main(argv: list[str] | None = None) -> int:
    """Entry point; user errors print one line and exit with status 2."""
    try:
        args = build_parser().parse_args(argv)
        with _sigterm_as_interrupt():
            code = args.func(args)
        sys.stdout.flush()
        return code
    except VisionHoverError as exc:
        print(f"vision-hover: error: {_error_line(exc)}", file=sys.stderr)
        return EXIT_USAGE
    except BrokenPipeError:
        _quiet_stdout()
        return EXIT_BROKEN_PIPE
    except OSError as exc:  # the file system, outside the places that say more
        where = f"'{exc.filename}': " if exc.filename else ""
        print(f"vision-hover: error: {where}{exc.strerror or _error_line(exc)}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("vision-hover: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except ImportError as exc:  # Ctrl-C while a lazily imported extension module initialises
        if not isinstance(exc.__cause__ or exc.__context__, KeyboardInterrupt):
            raise
        print("vision-hover: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


if __name__ == "__main__":
    sys.exit(main())
