"""The ``study``, ``studies`` and ``study-report`` commands (registered into ``vision-hover``)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def _cmd_studies(_: argparse.Namespace) -> int:
    from vision_hover.studies.schema import builtin_study_names, load_study_file

    names = builtin_study_names()
    width = max(len(n) for n in names)
    for name in names:
        study = load_study_file(name)[3]
        print(f"{name:<{width}}  [{study.scenario}, {study.samples} runs] {study.description}")
    return 0


def _cmd_study(args: argparse.Namespace) -> int:
    from vision_hover.errors import ScenarioError
    from vision_hover.studies.engine import load_study, run_study
    from vision_hover.studies.report import write_report

    if args.workers is not None and args.workers < 1:
        raise ScenarioError(f"--workers {args.workers}: needs at least 1 worker")
    study = load_study(args.study, args.samples, args.set or [])
    out_dir = Path(args.out) if args.out else Path("studies") / study.name
    outcome = run_study(study, out_dir, workers=args.workers, scheduler=args.scheduler, resume=args.resume,
                        progress=not args.no_progress)
    c = outcome.counts
    print(f"{outcome.ran} runs in {outcome.wall_s:.1f} s: {c['ok']} ok, {c['failed']} failed, "
          f"{c['timed out']} timed out")
    report = write_report(out_dir, study)
    print(f"table: {(out_dir / 'results.parquet').resolve()}")
    print(f"report: {report.resolve()}")
    if outcome.interrupted:
        print(f"vision-hover: interrupted; finished rows are kept, continue with --resume --out {out_dir}",
              file=sys.stderr)
        return 130
    return 0


def _cmd_study_report(args: argparse.Namespace) -> int:
    from vision_hover.studies.report import write_report

    print(f"report: {write_report(Path(args.dir)).resolve()}")
    return 0


def register(sub) -> None:
    """Add the three commands to the ``vision-hover`` subparsers ``sub``."""
    p = sub.add_parser("study", help="run a study (Monte Carlo / sweep) on Dask into a Parquet table and a report")
    p.add_argument("study", help="built-in study name (vision-hover studies) or a study YAML file")
    p.add_argument("--samples", type=int, help="number of runs (overrides the study's samples)")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, help="LocalCluster worker processes (default: one per core)")
    where.add_argument("--scheduler", metavar="ADDRESS", help="run on an existing Dask cluster, e.g. tcp://host:8786")
    p.add_argument("--out", help="study folder (default studies/<name>); results.parquet, report.md, logs/")
    p.add_argument("--resume", action="store_true", help="run only the runs missing from --out")
    p.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a key of the base scenario")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_study)

    p_list = sub.add_parser("studies", help="list the built-in studies")
    p_list.set_defaults(func=_cmd_studies)

    p_rep = sub.add_parser("study-report", help="redraw a study's report.md and figures from its table")
    p_rep.add_argument("dir", help="a study folder (holding results.parquet and study.yaml)")
    p_rep.set_defaults(func=_cmd_study_report)
