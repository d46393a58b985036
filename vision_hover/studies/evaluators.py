"""Evaluations a study runs over each run's log after the run, in the run process (study key
``evaluate``): their scalars join the run's metrics as ``metric.NAME.…``, and each may add a section
to the report from the whole table.

One today: ``estimators`` (docs/estimators.md), every attitude estimator over the run's logged
measurements (:mod:`vision_hover.evaluation.estimator_comparison`), options ``grids`` (gain grids per
tunable method, default :data:`~vision_hover.evaluation.estimator_comparison.DEFAULT_GRIDS`) and
``train_fraction`` (the share of the ok runs, lowest run indices first, the gains are tuned on; the
others are the held-out runs the report scores).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class Evaluator:
    """``check(options)`` raises ValueError on bad options; ``run(log, config, options)`` gives the
    metrics of one run (nested mapping); ``report(ok_rows, options)`` the report's markdown lines."""

    check: Callable[[Mapping[str, Any]], None]
    run: Callable[[Any, Any, Mapping[str, Any]], dict]
    report: Callable[[list[dict], Mapping[str, Any]], list[str]]


ESTIMATOR_OPTIONS = ("grids", "train_fraction")


def _check_estimators(options: Mapping[str, Any]) -> None:
    from vision_hover.evaluation.estimator_comparison import check_grids

    for key in options:
        if key not in ESTIMATOR_OPTIONS:
            raise ValueError(f"estimators has no option '{key}'; its options: {', '.join(ESTIMATOR_OPTIONS)}")
    grids = options.get("grids", {})
    if not isinstance(grids, Mapping) or not all(isinstance(g, Mapping) for g in grids.values()):
        raise ValueError("estimators grids must map a method to {gain: [values]}")
    check_grids(grids)
    frac = options.get("train_fraction", 0.3)
    if isinstance(frac, bool) or not isinstance(frac, int | float) or not 0.0 < frac < 1.0:
        raise ValueError(f"estimators train_fraction must be in (0, 1) (got {frac!r})")


def _run_estimators(log: Any, config: Any, options: Mapping[str, Any]) -> dict:
    from vision_hover.evaluation.estimator_comparison import compare_log

    return compare_log(log, config, options.get("grids"))


def _report_estimators(ok_rows: list[dict], options: Mapping[str, Any]) -> list[str]:
    from vision_hover.evaluation.estimator_comparison import report_lines

    return report_lines(ok_rows, float(options.get("train_fraction", 0.3)))


EVALUATORS: dict[str, Evaluator] = {
    "estimators": Evaluator(_check_estimators, _run_estimators, _report_estimators),
}


def check_evaluate(evaluate: Mapping[str, Any]) -> None:
    """Raise ValueError naming the first unknown evaluation or bad option of a study's ``evaluate``."""
    for name, options in evaluate.items():
        if name not in EVALUATORS:
            raise ValueError(f"unknown evaluation '{name}'; known: {', '.join(sorted(EVALUATORS))}")
        if not isinstance(options, Mapping):
            raise ValueError(f"evaluation '{name}' takes a mapping of options (or {{}})")
        EVALUATORS[name].check(options)


def run_evaluations(evaluate: Mapping[str, Any], log: Any, config: Any) -> dict:
    """The metrics of every evaluation in ``evaluate`` over one run, keyed by evaluation name."""
    return {name: EVALUATORS[name].run(log, config, options) for name, options in evaluate.items()}


def report_sections(evaluate: Mapping[str, Any], ok_rows: list[dict]) -> list[str]:
    """The report sections of the study's evaluations."""
    lines: list[str] = []
    for name, options in evaluate.items():
        lines += EVALUATORS[name].report(ok_rows, options)
    return lines
