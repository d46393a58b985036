"""The ``vision-hover`` command line.

``vision-hover run SCENARIO [--set key=value ...] [--seed N] [--out DIR]``
``vision-hover scenarios``
``vision-hover record SCENARIO --out DIR [--set key=value ...] [--seed N]``
``vision-hover process DATASET --out DIR [--skip-bad]``
``vision-hover evaluate RUN_OR_DATASET [--out DIR]``
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from vision_hover.errors import VisionHoverError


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
    from vision_hover.runner import default_out_dir, prepare_scenario, run_prepared

    prepared = prepare_scenario(args.scenario, args.set or [], args.seed)
    out_dir = Path(args.out) if args.out else default_out_dir(prepared.name, prepared.config.seed)
    options = {"video": True} if args.video else {}
    result = run_prepared(prepared, out_dir, progress=not args.no_progress, **options)
    for line in result.summary:
        print(line)
    print(f"outputs: {out_dir.resolve()}")
    return 0


def _cmd_record(args: argparse.Namespace) -> int:
    from vision_hover.datasets.record import record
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

    result = process_dataset(Path(args.dataset), Path(args.out), skip_bad=args.skip_bad,
                             progress=not args.no_progress)
    for line in result.lines:
        print(line)
    print(f"outputs: {result.out_dir.resolve()}")
    return 0


def _cmd_evaluate(args: argparse.Namespace) -> int:
    from vision_hover.evaluation.evaluate import evaluate_path

    result = evaluate_path(Path(args.path), Path(args.out) if args.out else None, args.converged_deg)
    for line in result.lines:
        print(line)
    print(f"outputs: {result.out_dir.resolve()}")
    return 0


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
    p_ev.add_argument("--converged-deg", type=float, default=1.0,
                      help="convergence: attitude error stays below this angle [deg] (default 1)")
    p_ev.set_defaults(func=_cmd_evaluate)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``vision-hover``."""
    parser = argparse.ArgumentParser(prog="vision-hover", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)

    p_list = sub.add_parser("scenarios", help="list the built-in scenarios")
    p_list.set_defaults(func=_cmd_scenarios)

    from vision_hover.episode.vision_config import faults_help

    p_run = sub.add_parser("run", help="run a scenario and write metrics, log and plots", epilog=faults_help(),
                           formatter_class=argparse.RawDescriptionHelpFormatter)
    p_run.add_argument("scenario", help="built-in scenario name or a YAML file")
    p_run.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a scenario key (YAML value)")
    p_run.add_argument("--seed", type=int, help="scenario seed (every random draw derives from it)")
    p_run.add_argument("--out", help="output folder (default runs/<scenario>-seed<N>)")
    p_run.add_argument("--video", action="store_true", help="also write camera.mp4 (vision scenarios)")
    p_run.add_argument("--no-progress", action="store_true", help="no progress bar")
    p_run.set_defaults(func=_cmd_run)
    _add_dataset_commands(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point; user errors print one line and exit with status 2."""
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except VisionHoverError as exc:
        print(f"vision-hover: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("vision-hover: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
