"""Generate docs/fidelity.md: every headline result of the thesis beside ours, over seeds.

    .venv/bin/python benchmarks/fidelity.py                    # seeds 0-4, a LocalCluster (one worker per core)
    .venv/bin/python benchmarks/fidelity.py --seeds 3 --workers 1 --out /tmp/fidelity.md
    .venv/bin/python benchmarks/fidelity.py --only ch6       # rows whose id starts with ch6 (a dry look)

Each row names a thesis result, where it is printed, the printed value, the scenario (and ``--set``
overrides) that reproduces it, and whether it compares a simulation with the thesis's simulation or
our model of an experiment with the experiment. Every distinct (scenario, overrides) runs once per
seed through ``api.simulate``/``api.score`` on Dask workers; a row's measure reads that run's
metrics (and, where the thesis figure needs a signal, its log). The verdict of a numeric row is
"within 25 %" when the median over the seeds is within 25 % of the printed value, else the
relative difference with the found cause (docs/deviations.md) or "cause not found"; a claim row
(a convergence, a mode sequence) says in how many seeds it holds. A run that fails is counted as
failing its row, with its one-line error. Rows for experiments that have no scenario yet say so.

The file is generated: change the rows here, never the table by hand.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

Measure = Callable[[dict[str, Any], Any], "float | bool | None"]
"""(metrics, simulation) -> the row's figure for one run (None: n/a in that run)."""

TOLERANCE = 0.25
"""A numeric row matches when |median - thesis| <= TOLERANCE * |thesis| (issue 16)."""


@dataclass(frozen=True)
class Row:
    id: str
    result: str
    where: str
    thesis: float | str
    unit: str
    scenario: str | None
    sets: tuple[str, ...] = ()
    compares: str = "simulation vs thesis simulation"
    measure: Measure | None = None
    claim: bool = False
    """True: ``measure`` returns whether the claim holds in a run; the verdict counts the seeds."""
    cause: str = ""
    """Where the cause of a difference is found (docs/deviations.md, docs/chapterN.md), if it is."""
    scale: float = 1.0
    """Display factor (100: m shown as cm)."""
    notes: str = ""


def metric(key: str) -> Measure:
    """The metrics.json value under ``key`` (dots descend into sections)."""
    def get(m: dict[str, Any], _sim: Any) -> Any:
        value: Any = m
        for part in key.split("."):
            value = value.get(part) if isinstance(value, dict) else None
        return value
    get.__qualname__ = f"metric({key!r})"
    return get


def all_of(*tests: Callable[[dict[str, Any]], bool]) -> Measure:
    return lambda m, _sim: all(bool(test(m)) for test in tests)


def hover_error_after(t0: float) -> Callable[[dict[str, Any], Any], float]:
    """max over t >= t0 of the true position error from the hover point (Fig. 6.3's claim)."""
    def get(m: dict[str, Any], sim: Any) -> float:
        t, p = sim.log.get("truth.p_W")
        height = m["_config"]["hover_height"]
        error = np.linalg.norm(p - np.array([0.0, 0.0, height]), axis=1)
        return float(np.max(error[t >= t0]))
    return get


def transition_time(index: int) -> Measure:
    """The time of mode transition ``index`` (s); None when the run has fewer transitions."""
    def get(m: dict[str, Any], _sim: Any) -> float | None:
        times = m.get("transition_times_s") or []
        return float(times[index]) if index < len(times) else None
    return get


def initial_value(signal: str, index: int) -> Measure:
    """Component ``index`` of a logged signal's first sample."""
    def get(_m: dict[str, Any], sim: Any) -> float:
        return float(sim.log.get(signal)[1][0, index])
    return get


def rms_error_ratio(before: tuple[float, float], after: tuple[float, float], below: float) -> Measure:
    """Whether the RMS of |z1| over ``after`` is below ``below`` times its RMS over ``before`` (windows in s)."""
    def get(_m: dict[str, Any], sim: Any) -> bool:
        t, z1 = sim.log.get("ctrl.z1")
        error = np.linalg.norm(z1, axis=1)

        def rms(window: tuple[float, float]) -> float:
            return float(np.sqrt(np.mean(error[(t >= window[0]) & (t <= window[1])] ** 2)))
        return rms(after) < below * rms(before)
    return get


_CH4_UPSIDE = "docs/chapter4.md, \"The upside-down start\""


def transition_duration(first: int, second: int) -> Measure:
    """Time between mode transitions ``first`` and ``second`` (s); None when the run has fewer."""
    def get(m: dict[str, Any], _sim: Any) -> float | None:
        times = m.get("transition_times_s") or []
        return float(times[second] - times[first]) if second < len(times) else None
    return get


CH5_EPS = ("eps: the scenario's tolerance per component, 0.1 m, 0.2 m/s, 0.1 rad, 0.3 rad/s, 0.5 N, each maneuver "
           "scored until its designed transition; the transitions rest on the planner's per-guard margins "
           "(docs/chapter5.md, \"The ε of the tube\")")
CH5_PROP22_GAINS = ("gains.ff_K1=0.0007", "gains.ff_lam2=0.07")
CH5_PROP22_CAUSE = ("the shipped gains (K1 = 0.5, K2 = 0.3, lambda1 = 1, lambda2 = 0.3) fail all three; meeting them "
                    "needs K1 < K2 u_L / (144 u_U), a lateral time constant of over 1000 s with K2 held below the "
                    "attitude loop; the next row flies gains that meet them (docs/chapter5.md, \"Proposition 22\")")
CH5_LEVEL_CAUSE = ("at our chosen J = 0.5 kg m^2 (Sec. 5.5 gives none) even motors off take 0.75 s to level; "
                   "the thesis's 0.5 s needs J <= 0.2 kg m^2; the blended reference takes 1.2 s, (5.18) as "
                   "printed at 55 deg/s 1.0 s with a 0.37 rad lag (docs/deviations.md, Chapter 5)")
EXPERIMENT = "our model of the experiment vs the experiment"
NO_SCENARIO = "no scenario models this experiment yet (issue 16)"

ROWS: tuple[Row, ...] = (
    Row("ch2-bounds", "landmark-based SE(3) stabilization: both errors converge with ‖u_f‖ < 25 N, ‖u_τ‖ < 5 N m",
        "Sec. 2.7, Prop. 6", "converges, bounds hold", "", "se3-landmark-noisy",
        measure=all_of(lambda m: m["convergence_time_s"] is not None, lambda m: m["bound_violations"] == 0),
        claim=True),
    Row("appA-di", "bounded double-integrator law (3.8) flies to the point with each u within its bound",
        "App. A, Prop. 13", "converges, bound holds", "", "double-integrator",
        measure=all_of(lambda m: m["convergence_time_s"] is not None, lambda m: m["bound_violations"] == 0),
        claim=True),
    Row("ch3-torque-rms", "torque-actuated tracking (3.23), 1.5 Hz motors (thrust and torque lagged): steady-state RMS",
        "Sec. 3.6.1", 0.034, "cm", "tracking-torque", measure=metric("position_error_rms_m"), scale=100.0,
        cause="the torque lag (docs/chapter3.md, D7)"),
    Row("ch3-torque-max", "the same, steady-state max error",
        "Sec. 3.6.1", 0.070, "cm", "tracking-torque", measure=metric("position_error_max_m"), scale=100.0,
        cause="the torque lag (docs/chapter3.md, D7)"),
    Row("ch3-torque-rms-force", "the same with the lag on the thrust only (the reading the thesis's figures fit)",
        "Sec. 3.6.1", 0.034, "cm", "tracking-torque", ("actuators.channels=force",),
        measure=metric("position_error_rms_m"), scale=100.0),
    Row("ch3-torque-max-force", "the same with the lag on the thrust only, max error",
        "Sec. 3.6.1", 0.070, "cm", "tracking-torque", ("actuators.channels=force",),
        measure=metric("position_error_max_m"), scale=100.0),
    Row("ch3-rate-exp-rms", "rate-actuated tracking (3.19), Blade mQX experiment: RMS error",
        "Sec. 3.6, Fig. 3.7", 0.085, "cm", None, compares=EXPERIMENT, scale=100.0, notes=NO_SCENARIO),
    Row("ch4-lemniscate-sim", "path following (4.12) of the lemniscate in simulation: converges, bounds hold",
        "Sec. 4.4.1", "converges", "", "path-following",
        measure=all_of(lambda m: m["convergence_time_s"] is not None, lambda m: m["bound_violations"] == 0),
        claim=True),
    Row("ch4-gust-peak", "rate-actuated hover in a fan's slipstream: the gust moves the vehicle about 15 cm",
        "Sec. 4.4.2", 0.15, "cm", "path-following-gust", compares=EXPERIMENT,
        measure=metric("position_error_peak_after_disturbance_m"), scale=100.0,
        cause="with ideal rate actuation at 125 Hz the attitude error takes the gust (docs/chapter4.md, \"The "
              "experiments\", cause (b))",
        notes="an ideal simulation with a constant force; the modelled experiment: path-following-fan-experiment"),
    Row("ch4-upside-down", "from rest upside down: close to path following, all errors negligible, after about 15 s",
        "Sec. 4.4.3, Fig. 4.9", 15.0, "s", "path-following-upside-down", measure=metric("errors_settled_s"),
        notes="our reading: every error z1..z4 of Fig. 4.9 below 5 % of its own peak (the 5 % settling time, "
              "metrics.settled_fraction); the 2 % settling time is 28 s (z3, z4: they carry b2_hat's slowly "
              "excited vertical component, the next rows), the position alone is within 5 cm at 7.5 s; the thesis "
              "reads its time off a plot"),
    Row("ch4-upside-down-z33", "from rest upside down: r3 inverts, z33 from -2 (r3 = -r3d) to 0",
        "Sec. 4.4.3, Fig. 4.9", -2.0, "", "path-following-upside-down", measure=initial_value("ctrl.z3", 2),
        cause="z33(0) = -1 - r3d_3(0), and from the printed start r3d(0) is not vertical (the horizontal errors "
              "saturate sigma, the vehicle is 4 m above the path): -2 needs r3d(0) = e3, the idealisation of Lemma "
              "17's -2 e3; no start on the path reaches below -1.25 (" + _CH4_UPSIDE + ")"),
    Row("ch4-upside-down-decay", "from rest upside down: the remaining error, due to the estimators, is gradually "
        "reduced to zero", "Sec. 4.4.3, Fig. 4.9", "gradually reduced to zero", "", "path-following-upside-down",
        ("duration=60",), measure=rms_error_ratio((20.0, 30.0), (50.0, 60.0), 0.5), claim=True,
        notes="our reading: the RMS position error over 50-60 s below half that over 20-30 s (b2_hat's vertical "
              "component decays with a time constant of about 20 s: " + _CH4_UPSIDE + ")"),
    Row("ch5-takeoff", "robust take-off on the slope: LL -> TL -> TLs -> FF, no collision",
        "Sec. 5.4, Figs. 5.6-5.9", "sequence as designed", "", "takeoff-slope",
        measure=lambda m, _s: bool(m.get("sequence_as_designed")) and not m.get("collided"), claim=True),
    Row("ch5-takeoff-tube", "robust take-off: every tracking error inside its tube (max error / eps < 1)",
        "Sec. 5.4, Prop. 22", "inside the tube", "", "takeoff-slope",
        measure=lambda m, _s: m["max_tracking_error_over_eps"] < 1.0, claim=True,
        notes=CH5_EPS),
    Row("ch5-prop22", "the free-flight gains meet Prop. 22's three gain inequalities", "Sec. 5.3.3, Prop. 22",
        "conditions hold", "", "takeoff-slope", measure=metric("prop22.met"), claim=True,
        cause=CH5_PROP22_CAUSE),
    Row("ch5-prop22-tube", "robust take-off with free-flight gains that meet Prop. 22 (K1 = 7e-4, lambda2 = 0.07): "
        "inside the tube, sequence as designed", "Sec. 5.4, Prop. 22", "inside the tube", "", "takeoff-slope",
        CH5_PROP22_GAINS, measure=all_of(lambda m: m["prop22"]["met"], lambda m: m["sequence_as_designed"],
                                         lambda m: m["max_tracking_error_over_eps"] < 1.0), claim=True,
        notes="the conditions leave a lateral time constant of ~1400 s, the 1.85 s FF maneuver rests on the "
              "feedforward and the velocity loop (docs/chapter5.md, \"Proposition 22\")"),
    Row("ch5-heuristic", "heuristic open-loop take-off slides into the obstacle",
        "Sec. 5.4, Figs. 5.1, 5.5", "collision", "", "takeoff-heuristic",
        measure=lambda m, _s: bool(m.get("collided")), claim=True),
    Row("ch5-landing", "landing on the 20 deg slope: FF -> TLs -> TL -> LL",
        "Sec. 5.5", "sequence as designed", "", "landing-slope", compares=EXPERIMENT,
        measure=lambda m, _s: bool(m.get("sequence_as_designed")), claim=True),
    Row("ch5-landing-tube", "landing: every tracking error inside its tube (max error / eps < 1)",
        "Sec. 5.5", "inside the tube", "", "landing-slope", compares=EXPERIMENT,
        measure=lambda m, _s: m["max_tracking_error_over_eps"] < 1.0, claim=True,
        notes=CH5_EPS + "; the levelling reference blends its rate in: (5.18) as printed, a rate step at the halt, "
              "lags by 0.37 rad through the printed TL gains (docs/deviations.md, Chapter 5)"),
    Row("ch5-landing-tls", "landing: time of the FF -> TLs transition", "Sec. 5.5", 8.0, "s", "landing-slope",
        compares=EXPERIMENT,
        measure=transition_time(0)),
    Row("ch5-landing-tl", "landing: time of the TLs -> TL transition", "Sec. 5.5", 11.5, "s", "landing-slope",
        compares=EXPERIMENT,
        measure=transition_time(1),
        notes="the halt of the slide moves by up to 0.6 s between seeds: the weak alpha loop (K_Palpha = 0.2) "
              "against the noise (docs/chapter5.md)"),
    Row("ch5-landing-ll", "landing: time of the TL -> LL transition", "Sec. 5.5", 12.0, "s", "landing-slope",
        compares=EXPERIMENT,
        measure=transition_time(2), notes="later than the thesis by the levelling time (next row)"),
    Row("ch5-landing-level", "landing: the levelling in TL (TL -> LL minus TLs -> TL)", "Sec. 5.5, Fig. 5.14", 0.5,
        "s", "landing-slope", compares=EXPERIMENT, measure=transition_duration(1, 2), cause=CH5_LEVEL_CAUSE),
    Row("ch6-negligible", "vision hover at the printed gains: the error is negligible after about 20 s",
        "Sec. 6.5, Fig. 6.3", "negligible after 20 s", "", "hover-thesis", ("duration=25",),
        measure=lambda m, s: hover_error_after(20.0)(m, s) < 0.2, claim=True,
        notes="negligible: within the scenario's 0.2 m convergence radius at every t >= 20 s"),
    Row("ch6-error-at-20", "vision hover at the printed gains: largest error after 20 s",
        "Sec. 6.5, Fig. 6.3", "about 0", "cm", "hover-thesis", ("duration=25",),
        measure=hover_error_after(20.0), scale=100.0),
    Row("ch6-pelican-exp", "Asctec Pelican experiment: attitude error at most about 0.05 rad, hover error below 20 cm",
        "Sec. 6.6, Figs. 6.13, 6.15", 0.20, "cm", None, compares=EXPERIMENT, scale=100.0, notes=NO_SCENARIO),
)


# ---- Sec. 3.5-3.6: our model of the Blade mQX experiment (scenario tracking-blade-mqx; docs/chapter3.md,
# "The Blade mQX experiment"). They take the place of the placeholder row ch3-rate-exp-rms.
BLADE = "tracking-blade-mqx"
BLADE_CAUSE = "the 1.5 Hz response lag makes the printed gains' loop unstable; the projection bound holds the " \
              "oscillation (docs/chapter3.md, \"The Blade mQX experiment\")"
BLADE_ROWS: tuple[Row, ...] = (
    Row("ch3-blade-rms", "rate-actuated tracking (3.19), Blade mQX experiment: steady-state RMS error",
        "Sec. 3.6, Fig. 3.7", 0.085, "cm", BLADE, compares=EXPERIMENT, measure=metric("position_error_rms_m"),
        scale=100.0, cause=BLADE_CAUSE,
        notes="on a limit cycle held by the projection bound, not the thesis's converged flight (next rows)"),
    Row("ch3-blade-max", "the same, steady-state max error", "Sec. 3.6, Fig. 3.7", 0.168, "cm", BLADE,
        compares=EXPERIMENT, measure=metric("position_error_max_m"), scale=100.0, cause=BLADE_CAUSE),
    Row("ch3-blade-converges", "the same: converges in about 5 s, only small corrections after",
        "Sec. 3.6", "below 10 cm for good by 6.25 s", "", BLADE, compares=EXPERIMENT, claim=True,
        measure=lambda m, _s: m["convergence_time_s"] is not None and m["convergence_time_s"] <= 6.25,
        notes=f"6.25 s: 5 s + 25 %; cause: {BLADE_CAUSE}"),
    Row("ch3-blade-thrust", "the same: thrust always well above zero, Assumption 14 holds",
        "Sec. 3.6, Fig. 3.9", "well above zero", "", BLADE, compares=EXPERIMENT, claim=True,
        measure=lambda m, _s: m["min_thrust_n"] > 0.5 * 0.080 * 9.81 and not m["assumption_14_violated"],
        notes="well above zero: the thrust state above half of hover (0.39 N) throughout"),
    Row("ch3-blade-limits", "the same: actuation commands kept within their performance limits",
        "Sec. 3.6, Fig. 3.9", "within limits", "", BLADE, compares=EXPERIMENT, claim=True,
        measure=lambda m, _s: m["command_link"].get("rate_clipped_fraction", 0.0) == 0.0
        and m["command_link"].get("thrust_clipped_fraction", 0.0) == 0.0,
        notes=f"limits: thrust [0, 1.37 N], rates 200/200/300 deg/s (Sec. 3.5); cause: {BLADE_CAUSE}"),
    Row("ch3-blade-rms-thrust-lag", "the same, RMS, with the lag on the thrust only (rates followed at once)",
        "Sec. 3.6, Fig. 3.7", 0.085, "cm", BLADE, ("command_link.rate_pole_hz=null",), compares=EXPERIMENT,
        measure=metric("position_error_rms_m"), scale=100.0, cause=BLADE_CAUSE,
        notes="a vertical limit cycle at 0.85 Hz held by the projection bound, thrust state down to T_min"),
    Row("ch3-blade-max-thrust-lag", "the same, max, with the lag on the thrust only",
        "Sec. 3.6, Fig. 3.7", 0.168, "cm", BLADE, ("command_link.rate_pole_hz=null",), compares=EXPERIMENT,
        measure=metric("position_error_max_m"), scale=100.0, cause=BLADE_CAUSE),
)
_ids = [row.id for row in ROWS]
if "ch3-rate-exp-rms" in _ids:  # the placeholder row: these take its place
    _at = _ids.index("ch3-rate-exp-rms")
    ROWS = (*ROWS[:_at], *BLADE_ROWS, *ROWS[_at + 1:])
else:  # after the last Chapter 3 row
    _at = max((k for k, i in enumerate(_ids) if i.startswith("ch3")), default=len(ROWS) - 1) + 1
    ROWS = (*ROWS[:_at], *BLADE_ROWS, *ROWS[_at:])

# ---- Sec. 4.4.1-4.4.2: our model of the Blade mQX experiments (the same command link as BLADE_ROWS; docs/chapter4.md,
# "The experiments")
_CH4_LINK = "docs/chapter4.md, \"The experiments\""
CH4_EXPERIMENT_ROWS: tuple[Row, ...] = (
    Row("ch4-exp-lemniscate-max", "path following of the lemniscate, experiment (rate law, 50 Hz VICON, 22.5 ms "
        "radio, 1.5 Hz thrust lag, k_a = 0.5): max error", "Sec. 4.4.1", 0.08, "cm",
        "path-following-lemniscate-experiment", compares=EXPERIMENT, measure=metric("experiment.position_error_max_m"),
        scale=100.0, cause="the thesis puts its error on dynamics our model leaves out (Sec. 4.4.1: cross-couplings, "
        "commands not followed, non-constant wind); " + _CH4_LINK),
    Row("ch4-exp-lemniscate-mean", "the same, mean error", "Sec. 4.4.1", 0.04, "cm",
        "path-following-lemniscate-experiment", compares=EXPERIMENT,
        measure=metric("experiment.position_error_mean_m"), scale=100.0,
        cause="the thesis puts its error on dynamics our model leaves out (Sec. 4.4.1); " + _CH4_LINK),
    Row("ch4-exp-lemniscate-printed-ka", "the same with the printed k_a = 20: mean error", "Sec. 4.4.1", 0.04, "cm",
        "path-following-lemniscate-experiment", ("controller.ka=20",), compares=EXPERIMENT,
        measure=metric("experiment.position_error_mean_m"), scale=100.0,
        cause="the printed k_a's attitude-position mode (g sqrt(k_a) = 44 rad/s) is not stable at the experiment's "
        "50 Hz hold and 22.5 ms radio; the link saturates (" + _CH4_LINK + ")"),
    Row("ch4-exp-fan-peak", "hover in a fan's slipstream, experiment modelled (gust m g (tan 7 deg - tan(-1.5 deg)), "
        "0.5 s rise, 20 % turbulence): the gust moves the vehicle about 15 cm", "Sec. 4.4.2, Fig. 4.7", 0.15, "cm",
        "path-following-fan-experiment", compares=EXPERIMENT, measure=metric("experiment.gust_peak_m"), scale=100.0,
        cause="the attitude error takes part of the gust, more the larger k_a: the peak scales as 1/k_a (cause (b), "
        + _CH4_LINK + "; k_a = 0.25: the next rows)"),
    Row("ch4-exp-fan-ka-peak", "the same at k_a = 0.25 (sensitivity, not a fit we adopt): gust peak",
        "Sec. 4.4.2, Fig. 4.7", 0.15, "cm", "path-following-fan-experiment", ("controller.ka=0.25",),
        compares=EXPERIMENT, measure=metric("experiment.gust_peak_m"), scale=100.0,
        cause="k_a sets the peak (cause (b), " + _CH4_LINK + ")"),
    Row("ch4-exp-fan-ka-return", "the same at k_a = 0.25: below half its peak within 5 s of the onset",
        "Sec. 4.4.2, Fig. 4.7", "quickly back to zero", "", "path-following-fan-experiment", ("controller.ka=0.25",),
        compares=EXPERIMENT, measure=lambda m, _s: (m["experiment"]["gust_half_return_s"] or float("inf")) < 5.0,
        claim=True, notes="5 s is our reading of \"quickly\"; a smaller k_a quickens the return, k3 more: the "
        "integrator fed through k3 (cause (b), " + _CH4_LINK + "; study ch4-fan-experiment)"),
    Row("ch4-exp-fan-tilt-before", "the same: tilt towards the fan's axis without the fan", "Sec. 4.4.2, Fig. 4.8",
        -1.5, "deg", "path-following-fan-experiment", compares=EXPERIMENT,
        measure=metric("experiment.tilt_before_gust_deg"),
        notes="the windless force is chosen to give this tilt: a check of the model, not a prediction"),
    Row("ch4-exp-fan-tilt-with", "the same: tilt towards the fan's axis with the fan", "Sec. 4.4.2, Fig. 4.8", 7.0,
        "deg", "path-following-fan-experiment", compares=EXPERIMENT, measure=metric("experiment.tilt_with_gust_deg"),
        notes="the gust's mean force is chosen to give this tilt: a check of the model, not a prediction"),
    Row("ch4-exp-fan-return", "the same: the error quickly returns (below half its peak within 5 s of the onset)",
        "Sec. 4.4.2, Fig. 4.7", "quickly back to zero", "", "path-following-fan-experiment", compares=EXPERIMENT,
        measure=lambda m, _s: (m["experiment"]["gust_half_return_s"] or float("inf")) < 5.0, claim=True,
        notes="5 s is our reading of \"quickly\"; the slow return is the integrator fed through k3 (cause (b), "
        + _CH4_LINK + ")"),
)
ROWS = ROWS + CH4_EXPERIMENT_ROWS


# ---- Sec. 6.6: our model of the Asctec Pelican experiment (scenario hover-pelican-experiment; its sources and
# our choices: the scenario file and docs/deviations.md, "The Asctec Pelican experiment"). They take the place of the
# placeholder row ch6-pelican-exp.
PELICAN = "hover-pelican-experiment"
PELICAN_TRANSIENT_S = 5.0
"""Our reading of "after the initial transient" (Fig. 6.13)."""
PELICAN_HOVERING_S = 10.0
"""Our reading of "once hovering" for the largest error (Fig. 6.15)."""
_PELICAN_DOC = "docs/deviations.md, \"The Asctec Pelican experiment\""


def pelican_attitude_error_after(t0: float) -> Measure:
    """max over t >= t0 of the attitude estimation error (geodesic angle, rad; Fig. 6.13)."""
    def get(_m: dict[str, Any], sim: Any) -> float:
        from vision_hover.episode.vision_metrics import attitude_errors_deg

        t, R_est = sim.log.get("est.R_WB")
        _, R_true = sim.log.get("truth.R_WB")
        return float(np.deg2rad(attitude_errors_deg(R_est, R_true))[t >= t0].max())
    return get


def stays_inside_once_entered(radius: float) -> Measure:
    """The position error falls below ``radius`` and never leaves it again (Fig. 6.15's "once hovering")."""
    def get(m: dict[str, Any], sim: Any) -> bool:
        _t, p = sim.log.get("truth.p_W")
        error = np.linalg.norm(p - np.array([0.0, 0.0, m["_config"]["hover_height"]]), axis=1)
        inside = np.flatnonzero(error < radius)
        return bool(inside.size) and bool(error[inside[0]:].max() < radius)
    return get


PELICAN_ROWS: tuple[Row, ...] = (
    Row("ch6-pelican-attitude", "Asctec Pelican experiment modelled (autopilot on q* of (6.31), 50 ms latency, "
        "0.3 rad/s servos, encoder and installation errors <= 0.05 rad): attitude estimation error after the "
        "transient, max", "Sec. 6.6, Fig. 6.13", 0.05, "rad", PELICAN, compares=EXPERIMENT,
        measure=pelican_attitude_error_after(PELICAN_TRANSIENT_S),
        cause="the error is the measured attitude's offset from our chosen encoder and installation errors "
        "(the thesis prints only their order, 0.05 rad); without them 0.005 rad (next row, " + _PELICAN_DOC + ")",
        notes=f"after the transient: t >= {PELICAN_TRANSIENT_S:g} s (our reading)"),
    Row("ch6-pelican-attitude-no-errors", "the same without encoder and installation errors (sensitivity)",
        "Sec. 6.6, Fig. 6.13", 0.05, "rad", PELICAN,
        ("gimbal.encoder_offset_rad=[0,0]", "gimbal.camera_mount_error_rad=[0,0,0]"), compares=EXPERIMENT,
        measure=pelican_attitude_error_after(PELICAN_TRANSIENT_S),
        cause="the thesis puts its error on those errors (\"the same order of magnitude of the camera "
        "installation errors\"); " + _PELICAN_DOC),
    Row("ch6-pelican-hover", "the same: once hovering, the position error is always below 20 cm",
        "Sec. 6.6, Fig. 6.15", "always below 20 cm", "", PELICAN, compares=EXPERIMENT,
        measure=stays_inside_once_entered(0.2), claim=True,
        notes="once hovering: from the first instant under 20 cm on"),
    Row("ch6-pelican-hover-max", "the same: largest position error once hovering",
        "Sec. 6.6, Fig. 6.15", "below 20 cm", "cm", PELICAN, compares=EXPERIMENT,
        measure=hover_error_after(PELICAN_HOVERING_S), scale=100.0,
        notes=f"once hovering: t >= {PELICAN_HOVERING_S:g} s (our reading)"),
)
_ids = [row.id for row in ROWS]
if "ch6-pelican-exp" in _ids:  # the placeholder row: these take its place
    _at = _ids.index("ch6-pelican-exp")
    ROWS = (*ROWS[:_at], *PELICAN_ROWS, *ROWS[_at + 1:])
else:
    ROWS = ROWS + PELICAN_ROWS


@dataclass
class RunResult:
    values: dict[str, Any] = field(default_factory=dict)
    error: str | None = None


def run_one(scenario: str, sets: tuple[str, ...], seed: int, row_ids: tuple[str, ...]) -> RunResult:
    """One run (in a worker): simulate, score, and each listed row's measure."""
    from vision_hover import api
    from vision_hover.studies.child import one_line

    by_id = {row.id: row for row in ROWS}
    try:
        prepared = api.load_scenario(scenario, list(sets), seed=seed)
        simulation = api.simulate(prepared)
        metrics = api.score(prepared, simulation)
        hover = getattr(prepared.config, "hover", None)
        metrics["_config"] = {"hover_height": getattr(hover, "height", None)}
        values = {}
        for row_id in row_ids:
            measure = by_id[row_id].measure
            assert measure is not None
            value = measure(metrics, simulation)
            values[row_id] = None if value is None else (bool(value) if by_id[row_id].claim else float(value))
        return RunResult(values)
    except Exception as exc:  # a failed run fails its rows; the table says why
        return RunResult({}, one_line(exc))


def _format(value: float, scale: float) -> str:
    v = value * scale
    return f"{v:.3g}" if abs(v) < 1000 else f"{v:.0f}"


def verdict(row: Row, results: list[RunResult]) -> tuple[str, str]:
    """(ours, verdict) cells of a row from its runs."""
    n = len(results)
    failed = [r.error for r in results if r.error is not None]
    values = [r.values.get(row.id) for r in results if r.error is None]
    present = [v for v in values if v is not None]
    fail_note = f"; {len(failed)} of {n} runs failed: {failed[0]}" if failed else ""
    if row.claim:
        k = sum(1 for v in present if v)
        word = "reproduced" if k == n else f"not reproduced ({n - k} of {n} seeds)"
        if k < n and row.cause:
            word += f": {row.cause}"
        return f"holds in {k}/{n} seeds{fail_note}", word
    if not present:
        return f"n/a in every run{fail_note}", "no figure"
    arr = np.array(present, dtype=float)
    med = float(np.median(arr))
    low, high = _format(arr.min(), row.scale), _format(arr.max(), row.scale)
    spread = "same in every seed" if np.ptp(arr) == 0 else f"range {low}-{high}"
    ours = f"median {_format(med, row.scale)} {row.unit} ({spread}, {len(present)}/{n} seeds){fail_note}"
    if not isinstance(row.thesis, float):
        return ours, "compare by eye (the thesis prints no number)"
    if row.thesis == 0 or not math.isfinite(med):
        return ours, "no relative comparison"
    rel = (med - row.thesis) / abs(row.thesis)
    if abs(rel) <= TOLERANCE:
        return ours, f"within 25 % ({rel:+.0%})"
    cause = row.cause or "cause not found (issue 16)"
    return ours, f"off by {rel:+.0%}: {cause}"


def _command(row: Row, seeds: Sequence[int]) -> str:
    sets = "".join(f" --set {s}" for s in row.sets)
    return f"`vision-hover run {row.scenario}{sets} --seed S`, S = {seeds[0]}-{seeds[-1]}"


def _table_args(argv: list[str]) -> str:
    """The arguments that change the table (--seeds, --only), as the header quotes them."""
    keep, it = [], iter(argv)
    for arg in it:
        flag, eq, _ = arg.partition("=")
        if flag in ("--seeds", "--only"):
            keep.append(arg if eq else f"{arg} {next(it, '')}")
        elif flag in ("--workers", "--out") and not eq:
            next(it, None)
    return "".join(f" {a}" for a in keep)


def render(results: dict[tuple[str, tuple[str, ...]], list[RunResult]], seeds: Sequence[int], argv: list[str]) -> str:
    lines = [
        "# Fidelity: the thesis's results beside ours",
        "",
        "Generated by `.venv/bin/python benchmarks/fidelity.py" + _table_args(argv)
        + "` (do not edit by hand: change the rows in the",
        "script and run it again). Numeric rows give the median over the seeds and its range; a row",
        f"matches when the median is within {TOLERANCE:.0%} of the printed value. \"Compares\" says whether",
        "the row sets a simulation beside the thesis's simulation or our model of an experiment beside",
        "the experiment.",
        "",
        "| result | where | thesis | ours (command, seeds) | verdict | compares |",
        "|---|---|---|---|---|---|",
    ]
    for row in ROWS:
        thesis = f"{_format(row.thesis, row.scale)} {row.unit}" if isinstance(row.thesis, float) else row.thesis
        if row.scenario is None:
            ours, word, command = "—", row.notes, ""
        else:
            ours, word = verdict(row, results[(row.scenario, row.sets)])
            command = "<br>" + _command(row, seeds)
            if row.notes:
                word += f" — {row.notes}"
        lines.append(f"| {row.result} | {row.where} | {thesis} | {ours}{command} | {word} | {row.compares} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=5, help="seeds 0..N-1 per row (default 5)")
    parser.add_argument("--workers", type=int, default=None, help="LocalCluster workers (default: one per core)")
    parser.add_argument("--only", default="", help="only rows whose id starts with this")
    parser.add_argument("--out", type=Path, default=Path(__file__).resolve().parents[1] / "docs" / "fidelity.md")
    args = parser.parse_args(argv)
    global ROWS
    if args.only:
        ROWS = tuple(r for r in ROWS if r.id.startswith(args.only))
    seeds = list(range(args.seeds))
    groups: dict[tuple[str, tuple[str, ...]], tuple[str, ...]] = {}
    for row in ROWS:
        if row.scenario is not None:
            key = (row.scenario, row.sets)
            groups[key] = (*groups.get(key, ()), row.id)
    from vision_hover.studies.engine import dask_client

    with dask_client(args.workers) as client:
        futures = {key: [client.submit(run_one, key[0], key[1], seed, ids, pure=False) for seed in seeds]
                   for key, ids in groups.items()}
        results = {key: [f.result() for f in fs] for key, fs in futures.items()}
    text = render(results, seeds, argv)
    args.out.write_text(text, encoding="utf-8")
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
