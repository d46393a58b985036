"""The ``vision-hover`` command line.

``vision-hover run SCENARIO [--set key=value ...] [--seed N] [--out DIR]``
``vision-hover scenarios``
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


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``vision-hover``."""
    parser = argparse.ArgumentParser(prog="vision-hover", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)

    p_list = sub.add_parser("scenarios", help="list the built-in scenarios")
    p_list.set_defaults(func=_cmd_scenarios)

    p_run = sub.add_parser("run", help="run a scenario and write metrics, log and plots")
    p_run.add_argument("scenario", help="built-in scenario name or a YAML file")
    p_run.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a scenario key (YAML value)")
    p_run.add_argument("--seed", type=int, help="scenario seed (every random draw derives from it)")
    p_run.add_argument("--out", help="output folder (default runs/<scenario>-seed<N>)")
    p_run.add_argument("--video", action="store_true", help="also write camera.mp4 (vision scenarios)")
    p_run.add_argument("--no-progress", action="store_true", help="no progress bar")
    p_run.set_defaults(func=_cmd_run)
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
