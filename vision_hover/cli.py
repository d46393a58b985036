"""The ``vision-hover`` command line.

``vision-hover run SCENARIO [--set key=value ...] [--seed N] [--out DIR]``
``vision-hover scenarios``
``vision-hover record SCENARIO --out DIR [--set key=value ...] [--seed N]``
``vision-hover process DATASET --out DIR [--skip-bad]``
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
    options = check_run_options(prepared, video=args.video)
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
    from vision_hover.datasets.decode_process import start_decode_process

    start_decode_process()  # first, while this process is small (vision_hover.datasets.decode_process)
    from vision_hover.datasets.process import process_dataset
    from vision_hover.outputs import removed_on_failure

    with removed_on_failure():
        result = process_dataset(Path(args.dataset), Path(args.out), skip_bad=args.skip_bad,
                                 progress=not args.no_progress)
    for line in result.lines:
        print(line)
    print(f"outputs: {result.out_dir.resolve()}")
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

    p_proc = sub.add_parser("process", help="run perception + observer over a recorded dataset")
    p_proc.add_argument("dataset", help="dataset folder (holding mav0/)")
    p_proc.add_argument("--out", required=True, help="output folder (must be empty or absent)")
    p_proc.add_argument("--skip-bad", action="store_true", help="skip bad items (and report each) instead of stopping")
    p_proc.add_argument("--no-progress", action="store_true", help="no progress bar")
    p_proc.set_defaults(func=_cmd_process)

    p_ev = sub.add_parser("evaluate", help="score observer estimates against ground truth")
    p_ev.add_argument("path", help="a run folder (log.npz), a recorded dataset, or a process output folder")
    p_ev.add_argument("--out", help="output folder (default: PATH/evaluation)")
    p_ev.add_argument("--converged-deg", type=_attitude_threshold_deg, default=1.0, metavar="DEG",
                      help="convergence: attitude error stays below this angle [deg], 0 < DEG <= 180 (default 1)")
    p_ev.set_defaults(func=_cmd_evaluate)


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
