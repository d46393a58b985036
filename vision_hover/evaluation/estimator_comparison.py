"""Every attitude estimator over the same logged measurements of a vision run (built-in study
``estimators``, docs/estimators.md).

A run's log holds what the onboard estimator read: gyro samples, the undistorted landmark pixels
with their validity and the gimbal encoders per frame (docs/outputs.md). Over that one stream,
offline (so no estimator changes the trajectory), we run

- ``observer``: :class:`~vision_hover.estimation.attitude_observer.AttitudeObserver` (6.3)-(6.8) fed
  as in the episode (with the run's own gains it reproduces ``est.R_WB`` bit for bit);
- ``mahony``: the passive complementary filter fed R_m of Section 6.2.1
  (:mod:`vision_hover.estimation.complementary`), ``mahony_vectors``: the explicit one fed the four
  Lemma 24 landmark directions;
- ``mekf``: the multiplicative EKF on the landmark pixels (:mod:`vision_hover.estimation.mekf`);
- ``observer_switched``: the observer with the run's gains until ``t_switch``, then other gains
  (a two-phase schedule: fast convergence first, less image noise after);
- ``mekf_thrust``: the landmark MEKF with the thrust-driven translational model (3.1), (3.2), (3.5) instead of
  the constant-velocity one (:class:`~vision_hover.estimation.position_aware.ThrustLandmarkMEKF`; needs the
  logged ``cmd.thrust``), and ``observer_position_aware``: the observer with the run's gains fed, instead of
  Lemma 24's R_m, the attitude of the bearings against that filter's position
  (:func:`~vision_hover.estimation.position_aware.attitude_from_position`); its gains are the filter's. Both are
  :class:`~vision_hover.estimation.position_measurement.PositionAwareMeasurement`, the code the onboard estimator runs
  with ``observer.measurement = position_aware`` (a run flown so is replayed with it: ``observer_default``);
- ``pnp`` (per frame, no gyro), ``image_only`` (R_m per frame) and ``gyro_only``
  (:mod:`vision_hover.evaluation.baselines`).

All gyro-fused estimators start from the observer's initial estimate R_hat(0) with zero bias (the thrust-driven
filter: from the first full-set frame's R_m, as onboard).
Score: the RMS of the geodesic attitude error over the second half of the run (t >= t_end / 2), as
``attitude_error_rms_deg`` of a vision run (episode/vision_metrics.py); the gyro-rate estimators
at the gyro samples, the per-frame ones at the frames.

The tunable methods are evaluated at every point of a gain grid (:data:`DEFAULT_GRIDS`, or a study's
``estimators:``), so one study over seeds gives each method's error at each gain and
:func:`tune_and_score` picks the gains on training runs and scores them on held-out runs:
``python -m vision_hover.evaluation.estimator_comparison STUDY_DIR [--train N]`` prints the table.
"""

from __future__ import annotations

import argparse
import itertools
import math
import sys
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, fields
from pathlib import Path
from types import SimpleNamespace
from typing import TYPE_CHECKING, Any

import numpy as np

from vision_hover.evaluation.inputs import LoggedMeasurements, logged_measurements, read_run

if TYPE_CHECKING:
    from vision_hover.estimation.position_measurement import PositionFilterSettings

Array = np.ndarray

GAINS: dict[str, tuple[str, ...]] = {
    "observer": ("k_omega", "k_b"),
    "mahony": ("k_P", "k_I"),
    "mahony_vectors": ("k_P", "k_I"),
    "mekf": ("pixel_sigma", "gyro_noise", "bias_walk", "accel_noise"),
    "observer_switched": ("t_switch", "k_omega", "k_b"),
    "mekf_thrust": ("pixel_sigma", "gyro_noise", "bias_walk", "accel_noise", "disturbance_walk"),
    "observer_position_aware": ("pixel_sigma", "gyro_noise", "bias_walk", "accel_noise", "disturbance_walk"),
}
"""The tunable methods and the names of their gains (the grid keys)."""

DEFAULT_GRIDS: dict[str, dict[str, list[float]]] = {
    "observer": {"k_omega": [0.1, 0.2, 0.4, 1.0], "k_b": [0.01, 0.03, 0.3]},
    "mahony": {"k_P": [0.2, 0.4, 0.8, 2.0], "k_I": [0.02, 0.06, 0.6]},
    "mahony_vectors": {"k_P": [0.4, 1.0, 2.0], "k_I": [0.06, 0.2, 0.6]},
    "mekf": {"pixel_sigma": [0.3, 1.0, 3.0], "gyro_noise": [2e-4], "bias_walk": [1e-5, 1e-4, 1e-3],
             "accel_noise": [1.0]},
    "observer_switched": {"t_switch": [10.0], "k_omega": [0.2, 0.3], "k_b": [0.03, 0.1]},
    "mekf_thrust": {"pixel_sigma": [0.1, 0.3], "gyro_noise": [2e-4], "bias_walk": [1e-5], "accel_noise": [0.01],
                    "disturbance_walk": [0.0, 3e-4]},
    "observer_position_aware": {"pixel_sigma": [0.1, 0.3], "gyro_noise": [2e-4], "bias_walk": [1e-5],
                                "accel_noise": [0.01], "disturbance_walk": [0.0, 3e-4]},
}
"""Gain grids when a study gives none: around each method's optimum on hand-checked ci runs, small
enough that the comparison costs about what the run does (docs/estimators.md)."""

FIXED = ("pnp", "image_only", "gyro_only")
"""Methods without gains."""

NEEDS_THRUST = ("mekf_thrust", "observer_position_aware")
"""Methods that read the commanded thrust (left out of a comparison over a stream without it)."""


def check_grids(grids: Mapping[str, Mapping[str, Sequence[float]]]) -> None:
    """Raise ValueError naming the first unknown method or gain, missing gain or bad value."""
    for method, grid in grids.items():
        if method not in GAINS:
            raise ValueError(f"unknown estimator '{method}'; tunable estimators: {', '.join(GAINS)}")
        names = GAINS[method]
        for key in grid:
            if key not in names:
                raise ValueError(f"estimator '{method}' has no gain '{key}'; its gains: {', '.join(names)}")
        for key in names:
            values = grid.get(key)
            if not values:
                raise ValueError(f"estimator '{method}': gain '{key}' needs a non-empty list of values")
            if any(not (isinstance(v, int | float) and math.isfinite(v) and v >= 0) for v in values):
                raise ValueError(f"estimator '{method}': gain '{key}' values must be finite numbers >= 0")


def grid_points(grid: Mapping[str, Sequence[float]], names: Sequence[str]) -> list[dict[str, float]]:
    """The cartesian product of a method's gain grid, first gain slowest."""
    return [dict(zip(names, (float(v) for v in combo), strict=True))
            for combo in itertools.product(*(grid[n] for n in names))]


# --- the measurement stream ------------------------------------------------------------------------

@dataclass(frozen=True)
class MeasurementStream(LoggedMeasurements):
    """What the onboard estimator of a run read (:class:`~vision_hover.evaluation.inputs.LoggedMeasurements`:
    gyro samples, landmark pixels, mounting, calibration, landmarks), and the truth to score against.

    Besides: the truth at the frames R_true_frames (M, 3, 3) as logged, the camera offset o_B (3,),
    the initial estimate R0 (3, 3), the run's observer settings and online estimate R_online
    (N, 3, 3); ``frame_arrival`` (M,) when each frame reached the estimator, where the camera link
    delayed frames (``faults.frames``; None: at exposure); ``observer_schedule``, the run's gain
    schedule (t_switch, k_omega, k_b) (None: constant gains); ``specific_thrust`` (N,) the commanded thrust
    over the mass, T / m [m/s^2], at the gyro samples (held until the next; None: not logged), and
    ``gravity`` [m/s^2]; ``position_filter``: the settings of the run's position-aware measurement where its
    observer read that (``observer.measurement = position_aware``; None: Lemma 24's R_m)."""

    R_true_frames: Array
    o_B: Array
    R0: Array
    observer_gains: tuple[float, float]
    max_measurement_age_s: float
    R_online: Array | None = None
    frame_arrival: Array | None = None
    observer_schedule: tuple[float, float, float] | None = None
    specific_thrust: Array | None = None
    gravity: float = 9.81
    position_filter: PositionFilterSettings | None = None

    @property
    def t_steady(self) -> float:
        """Start of the scoring window: half the run (t >= t_end / 2)."""
        return float(self.t[-1]) / 2.0

    def full_frames(self) -> Array:
        """Indices of the frames with all four landmarks identified."""
        return np.nonzero(self.valid.all(axis=1))[0]


def stream_from_log(log: Any, config: Any) -> MeasurementStream:
    """The stream of a vision run from its :class:`SignalLog` and validated scenario."""
    from vision_hover.camera.gimbal import CAMERA_OFFSET_B
    from vision_hover.scenarios.vision import initial_observer_attitude

    m = logged_measurements(log, config)
    _, R_true_f = log.get("truth.R_WB_frame")
    R_online = log.get("est.R_WB")[1].reshape(-1, 3, 3) if "est.R_WB" in log else None
    arrival = None
    if "fault.frame_latency_s" in log:  # logged per delivered frame under its exposure time
        t_lat, latency = log.get("fault.frame_latency_s")
        delay = dict(zip(np.asarray(t_lat, dtype=float).tolist(), np.asarray(latency, dtype=float).reshape(-1).tolist(),
                         strict=True))
        arrival = np.array([ti + delay.get(ti, 0.0) for ti in m.frame_t.tolist()])
    thrust = None
    if "cmd.thrust" in log:
        thrust = np.asarray(log.get("cmd.thrust")[1], dtype=float).reshape(-1) / config.vehicle.mass_kg
    o = config.observer
    return MeasurementStream(
        **{f.name: getattr(m, f.name) for f in fields(m)}, R_true_frames=R_true_f.reshape(-1, 3, 3),
        o_B=np.asarray(CAMERA_OFFSET_B, dtype=float), R0=initial_observer_attitude(config),
        observer_gains=(o.k_omega, o.k_b), max_measurement_age_s=o.max_measurement_age_s, R_online=R_online,
        frame_arrival=arrival,
        observer_schedule=None if o.t_switch is None else (o.t_switch, o.k_omega_after, o.k_b_after),
        specific_thrust=thrust, gravity=config.vehicle.gravity_m_s2,
        position_filter=o.position_filter.settings() if config.observer_measurement() == "position_aware" else None)


def stream_from_run(folder: Path) -> MeasurementStream:
    """The stream of a run folder (``log.npz`` + ``scenario.yaml``, read by
    :func:`~vision_hover.evaluation.inputs.read_run`)."""
    run = read_run(folder, ("truth.R_WB_frame",))
    return stream_from_log(run.log, run.config)


def image_attitudes(s: MeasurementStream) -> tuple[Array, Array]:
    """R_m = {}^I_C R {}^B_C R^T (Section 6.2.1) of the full-set frames: (frame indices, R (F, 3, 3)),
    computed as the onboard estimator does (:mod:`vision_hover.estimation.landmark_attitude`)."""
    from vision_hover.estimation.landmark_attitude import camera_attitude

    idx = s.full_frames()
    R = np.array([camera_attitude(s.uv[k], s.K, s.X_W) @ s.R_BC[k].T for k in idx]).reshape(-1, 3, 3)
    return idx, R


def landmark_directions(s: MeasurementStream) -> tuple[Array, Array]:
    """Lemma 24 readings of the full-set frames rotated into B, v_i = {}^B_C R {}^C x_bar_i: (frame
    indices, v (F, 4, 3)); their inertial directions are X_i / |X_i|."""
    from vision_hover.estimation.landmark_attitude import camera_landmark_directions

    idx = s.full_frames()
    v = np.array([(s.R_BC[k] @ camera_landmark_directions(s.uv[k], s.K, s.X_W)).T for k in idx])
    return idx, v.reshape(-1, len(s.X_W), 3)


def _events(s: MeasurementStream, frames: Array) -> Iterable[tuple[str, int]]:
    """Gyro samples and the given frames in the order the estimator met them: a frame at its arrival
    (its exposure time unless the link delayed it), before a gyro sample at the same stamp (the
    episode's order, estimation/onboard_pipeline.py EVENT_ORDER; a delayed frame is delivered at
    the first simulation step at or after its due time, within 1e-9 s, as episode/vision.py does)."""
    arrival = s.frame_t if s.frame_arrival is None else s.frame_arrival
    slack = 0.0 if s.frame_arrival is None else 1e-9
    j = 0
    for k in range(len(s.t)):
        while j < len(frames) and arrival[frames[j]] <= s.t[k] + slack:
            yield "frame", j
            j += 1
        yield "gyro", k


# --- the estimators over a stream --------------------------------------------------------------------

def _fused(s: MeasurementStream, frames: Array, on_frame: Callable[[int], object],
           on_gyro: Callable[[int], Any]) -> Array:
    """Feed a gyro-rate filter the stream in arrival order (:func:`_events`): ``on_frame(j)`` for the
    j-th given frame, ``on_gyro(k)`` returning the estimate (with ``R_WB``) at gyro sample k;
    R_hat (N, 3, 3) at the gyro samples."""
    out = np.empty((len(s.t), 3, 3))
    for kind, i in _events(s, frames):
        if kind == "frame":
            on_frame(i)
        else:
            out[i] = on_gyro(i).R_WB
    return out


def run_observer(s: MeasurementStream, k_omega: float, k_b: float, R_m: tuple[Array, Array] | None = None,
                 switch: tuple[float, float, float] | None = None) -> Array:
    """The observer (6.3)-(6.8) over the stream: R_hat (N, 3, 3) at the gyro samples. ``switch`` =
    (t_switch, k_omega', k_b'): from the first gyro sample at t >= t_switch on, the gains are
    (k_omega', k_b') (the observer's two-phase :class:`GainSchedule`; ``observer_switched``,
    docs/estimators.md)."""
    from vision_hover.estimation.attitude_observer import AttitudeObserver, GainSchedule

    idx, R = R_m if R_m is not None else image_attitudes(s)
    schedule = None if switch is None else GainSchedule(*(float(v) for v in switch))
    obs = AttitudeObserver(k_omega, k_b, s.R0, np.zeros(3), s.max_measurement_age_s, schedule)
    return _fused(s, idx, lambda j: obs.update_image(s.frame_t[idx[j]], R[j]),
                  lambda k: obs.update_gyro(s.t[k], s.omega_r[k]))


def run_mahony(s: MeasurementStream, k_P: float, k_I: float, R_m: tuple[Array, Array] | None = None) -> Array:
    """The passive complementary filter fed R_m: R_hat (N, 3, 3) at the gyro samples."""
    from vision_hover.estimation.complementary import ComplementaryFilter

    idx, R = R_m if R_m is not None else image_attitudes(s)
    f = ComplementaryFilter(k_P, k_I, s.R0, np.zeros(3), s.max_measurement_age_s)
    return _fused(s, idx, lambda j: f.update_attitude(s.frame_t[idx[j]], R[j]),
                  lambda k: f.update_gyro(s.t[k], s.omega_r[k]))


def run_mahony_vectors(s: MeasurementStream, k_P: float, k_I: float,
                       directions: tuple[Array, Array] | None = None) -> Array:
    """The explicit complementary filter fed the four Lemma 24 directions (equal weights)."""
    from vision_hover.estimation.complementary import ComplementaryFilter

    idx, v = directions if directions is not None else landmark_directions(s)
    v0 = s.X_W / np.linalg.norm(s.X_W, axis=1, keepdims=True)
    f = ComplementaryFilter(k_P, k_I, s.R0, np.zeros(3), s.max_measurement_age_s)
    return _fused(s, idx, lambda j: f.update_vectors(s.frame_t[idx[j]], v[j], v0),
                  lambda k: f.update_gyro(s.t[k], s.omega_r[k]))


def run_mekf(s: MeasurementStream, pixel_sigma: float, gyro_noise: float, bias_walk: float,
             accel_noise: float) -> Array:
    """The landmark MEKF over every frame with >= 2 landmarks: R_hat (N, 3, 3) at the gyro samples."""
    from vision_hover.estimation.mekf import LandmarkMEKF, MEKFNoise

    f = LandmarkMEKF(s.K, s.X_W, s.o_B, MEKFNoise(gyro_noise, bias_walk, accel_noise, pixel_sigma), s.R0)
    return _fused(s, np.arange(len(s.frame_t)), lambda j: f.update_landmarks(s.frame_t[j], s.uv[j], s.valid[j],
                                                                            s.R_BC[j]),
                  lambda k: f.update_gyro(s.t[k], s.omega_r[k]))


def run_position_aware(s: MeasurementStream, settings: PositionFilterSettings,
                       filter_class: Callable[..., Any] | None = None) -> tuple[Array, tuple[Array, Array]]:
    """The position-aware measurement over the stream, the code the onboard estimator runs
    (:class:`~vision_hover.estimation.position_measurement.PositionAwareMeasurement`: the thrust-driven landmark filter
    over every frame, told each gyro sample and the thrust then commanded, started at the first full-set frame
    from its R_m): (the filter's R_hat (N, 3, 3) at the gyro samples, ``s.R0`` before it starts; the measurement
    of the full-set frames, (frame indices, R (F, 3, 3)) as :func:`image_attitudes`). ``filter_class``: another
    filter than the compiled one (the filterpy reference, in tests)."""
    from vision_hover.estimation.position_measurement import PositionAwareMeasurement

    if s.specific_thrust is None:
        raise ValueError("the stream has no commanded thrust (cmd.thrust): the thrust-driven filter needs it")
    thrust = s.specific_thrust
    m = PositionAwareMeasurement(s.K, s.X_W, s.o_B, settings, s.gravity, filter_class)
    idx_m, R_m = image_attitudes(s)
    R_m_of = dict(zip(idx_m.tolist(), R_m, strict=True))
    fed: list[tuple[int, Array]] = []

    def on_frame(j: int) -> None:
        R = m.on_frame(float(s.frame_t[j]), s.uv[j], s.valid[j], s.R_BC[j], R_m_of.get(j))
        if R is not None:
            fed.append((j, R))

    def on_gyro(k: int) -> Any:
        m.on_gyro(float(s.t[k]), s.omega_r[k], float(thrust[k]))
        return SimpleNamespace(R_WB=s.R0 if m.filter is None else m.filter.R_hat)  # copied into the track at once

    out = _fused(s, np.arange(len(s.frame_t)), on_frame, on_gyro)
    idx = np.array([i for i, _ in fed], dtype=int)
    return out, (idx, np.array([R for _, R in fed]).reshape(-1, 3, 3))


def position_filter_settings(p: Mapping[str, float]) -> PositionFilterSettings:
    """The filter settings of a grid point of ``mekf_thrust`` / ``observer_position_aware`` (restart gate as
    shipped)."""
    from vision_hover.estimation.position_measurement import PositionFilterSettings

    return PositionFilterSettings(float(p["pixel_sigma"]), float(p["gyro_noise"]), float(p["bias_walk"]),
                                  float(p["accel_noise"]), float(p["disturbance_walk"]))


def observer_measurements(s: MeasurementStream) -> tuple[Array, Array]:
    """What the run's observer read per full-set frame: Lemma 24's R_m, or the position-aware measurement with
    the run's filter settings (``observer.measurement``)."""
    if s.position_filter is None:
        return image_attitudes(s)
    return run_position_aware(s, s.position_filter)[1]


# --- scoring -----------------------------------------------------------------------------------------

def steady_rms_deg(t: Array, R_est: Array, R_true: Array, t_from: float) -> float | None:
    """RMS [deg] of the geodesic error of R_est against R_true at the samples with t >= t_from
    (None: no sample there, or an estimate that is not finite)."""
    from vision_hover.geometry.rotations import angle_between

    mask = np.asarray(t) >= t_from
    if not mask.any() or not np.isfinite(R_est[mask]).all():
        return None
    err = np.rad2deg(angle_between(R_est[mask], R_true[mask]))
    return float(np.sqrt(np.mean(err**2)))


def compare(s: MeasurementStream, grids: Mapping[str, Mapping[str, Sequence[float]]] | None = None) -> dict[str, Any]:
    """Every estimator over ``s``; the tunable ones at each point of their grid (``grids`` replaces
    :data:`DEFAULT_GRIDS` per method given). Metrics (docs/estimators.md): ``window_start_s``,
    ``<fixed>.rms_deg`` (and ``frames``), ``observer_default`` and ``online`` (the run's own gains,
    offline and as flown), ``<method>`` a list of {gain: value, ..., ``rms_deg``}, and
    ``pnp_over_observer_default`` (the ratio of their RMS)."""
    from vision_hover.evaluation.baselines import gyro_only_track, pnp_track
    from vision_hover.geometry.rotations import project_to_so3

    g = {**DEFAULT_GRIDS, **(dict(grids) if grids else {})}
    check_grids(g)
    if s.specific_thrust is None:
        g = {m: grid for m, grid in g.items() if m not in NEEDS_THRUST}
    t0 = s.t_steady
    R_m = image_attitudes(s)
    out: dict[str, Any] = {"window_start_s": t0}
    pnp = pnp_track(s.frame_t, s.uv, s.valid, s.R_BC, s.K, s.X_W)
    out["pnp"] = {"rms_deg": steady_rms_deg(pnp.t, pnp.R_WB, s.R_true_frames[pnp.index], t0),
                  "frames": int((pnp.t >= t0).sum())}
    R_img = np.array([project_to_so3(R) for R in R_m[1]]).reshape(-1, 3, 3)
    out["image_only"] = {"rms_deg": steady_rms_deg(s.frame_t[R_m[0]], R_img, s.R_true_frames[R_m[0]], t0),
                         "frames": int((s.frame_t[R_m[0]] >= t0).sum())}
    gyro = gyro_only_track(s.t, s.omega_r, s.R0)
    out["gyro_only"] = {"rms_deg": steady_rms_deg(gyro.t, gyro.R_WB, s.R_true, t0)}
    k_omega, k_b = s.observer_gains
    R_obs = run_observer(s, k_omega, k_b, R_m if s.position_filter is None else observer_measurements(s),
                         s.observer_schedule)
    out["observer_default"] = {"k_omega": k_omega, "k_b": k_b, "rms_deg": steady_rms_deg(s.t, R_obs, s.R_true, t0)}
    if s.observer_schedule is not None:
        out["observer_default"].update(zip(("t_switch", "k_omega_after", "k_b_after"), s.observer_schedule,
                                           strict=True))
    if s.R_online is not None:
        out["online"] = {"rms_deg": steady_rms_deg(s.t, s.R_online, s.R_true, t0),
                         "replay_max_abs_diff": float(np.abs(R_obs - s.R_online).max())}
    directions = landmark_directions(s) if "mahony_vectors" in g else None
    thrust_runs: dict[tuple[float, ...], tuple[Array, tuple[Array, Array]]] = {}

    def thrust_filter(p: Mapping[str, float]) -> tuple[Array, tuple[Array, Array]]:
        key = tuple(p[k] for k in GAINS["mekf_thrust"])
        if key not in thrust_runs:  # one filter run serves both methods at equal gains
            thrust_runs[key] = run_position_aware(s, position_filter_settings(p))
        return thrust_runs[key]

    runners = {
        "observer": lambda p: run_observer(s, p["k_omega"], p["k_b"], R_m),
        "mahony": lambda p: run_mahony(s, p["k_P"], p["k_I"], R_m),
        "mahony_vectors": lambda p: run_mahony_vectors(s, p["k_P"], p["k_I"], directions),
        "mekf": lambda p: run_mekf(s, **p),
        "observer_switched": lambda p: run_observer(s, k_omega, k_b, R_m, (p["t_switch"], p["k_omega"], p["k_b"])),
        "mekf_thrust": lambda p: thrust_filter(p)[0],
        "observer_position_aware": lambda p: run_observer(
            s, k_omega, k_b, thrust_filter(p)[1], s.observer_schedule),
    }
    for method, grid in g.items():
        rows = []
        for point in grid_points(grid, GAINS[method]):
            with np.errstate(all="ignore"):
                R = runners[method](point)
            rows.append({**point, "rms_deg": steady_rms_deg(s.t, R, s.R_true, t0)})
        out[method] = rows
    p, o = out["pnp"]["rms_deg"], out["observer_default"]["rms_deg"]
    out["pnp_over_observer_default"] = None if p is None or not o else p / o
    return out


def compare_log(log: Any, config: Any, grids: Mapping[str, Mapping[str, Sequence[float]]] | None = None) -> dict:
    """:func:`compare` over a run's log (the study seam, studies/execute.py)."""
    return compare(stream_from_log(log, config), grids)


# --- tuning on training runs, scoring on held-out runs ----------------------------------------------

@dataclass(frozen=True)
class MethodScore:
    """One method on the held-out runs: its gains (chosen on the training runs), the mean RMS [deg]
    with a 95 % bootstrap interval over runs, the median, the paired mean ratio PnP / method with its
    interval, and whether the chosen gains lie on the edge of the grid."""

    name: str
    gains: dict[str, float]
    n: int
    mean: float
    ci: tuple[float, float]
    median: float
    ratio_pnp: float | None
    ratio_ci: tuple[float, float] | None
    train_mean: float | None = None
    on_grid_edge: tuple[str, ...] = ()


BOOTSTRAP_DRAWS = 2000


def _bootstrap(values: Array, stat: Any, seed: int) -> tuple[float, float]:
    """95 % percentile bootstrap interval of ``stat`` (vectorized over the draws: it gets the
    resampled values with the draws along a new first axis)."""
    rng = np.random.default_rng(seed)
    n = len(values)
    draws = stat(values[rng.integers(0, n, (BOOTSTRAP_DRAWS, n))])
    return float(np.percentile(draws, 2.5)), float(np.percentile(draws, 97.5))


def _score(name: str, gains: dict[str, float], rms: Array, pnp: Array, train_mean: float | None = None,
           edge: tuple[str, ...] = ()) -> MethodScore:
    ok = np.isfinite(rms)
    r = np.where(ok, rms, np.inf)
    mean = float(np.mean(r))
    ci = _bootstrap(r, lambda d: d.mean(axis=1), 1) if ok.all() else (mean, mean)
    ratio = ratio_ci = None
    both = np.isfinite(pnp)
    if both.any() and ok.all():
        pair = np.column_stack([pnp[both], r[both]])
        ratio = float(pair[:, 0].mean() / pair[:, 1].mean())
        ratio_ci = _bootstrap(pair, lambda d: d[..., 0].mean(axis=1) / d[..., 1].mean(axis=1), 2)
    return MethodScore(name, gains, len(rms), mean, ci, float(np.median(r)), ratio, ratio_ci, train_mean, edge)


def _column(rows: list[dict[str, Any]], key: str) -> Array:
    return np.array([np.nan if r.get(key) is None else float(r[key]) for r in rows])


def tune_and_score(rows: list[dict[str, Any]], n_train: int, prefix: str = "metric.estimators.") -> list[MethodScore]:
    """Pick each tunable method's gains on the first ``n_train`` rows (by run index; the lowest mean
    steady-state RMS, a run without a value counting as infinitely bad) and score every method on the
    other rows. ``rows``: study table rows (status ok) with the columns of :func:`compare` under
    ``prefix``."""
    rows = sorted(rows, key=lambda r: r["run"])
    if not 0 < n_train < len(rows):
        raise ValueError(f"need 0 < n_train < {len(rows)} runs (got {n_train})")
    train, test = rows[:n_train], rows[n_train:]
    pnp = _column(test, prefix + "pnp.rms_deg")
    scores = []
    for name in ("observer_default", "online"):
        if prefix + name + ".rms_deg" in test[0]:
            keys = ("k_omega", "k_b", "t_switch", "k_omega_after", "k_b_after")
            gains = {k: test[0][prefix + f"{name}.{k}"] for k in keys if prefix + f"{name}.{k}" in test[0]}
            scores.append(_score(name, gains, _column(test, prefix + name + ".rms_deg"), pnp))
    for method in GAINS:
        n_points = 0
        while prefix + f"{method}.{n_points}.rms_deg" in train[0]:
            n_points += 1
        if n_points == 0:
            continue
        means = [float(np.mean(np.nan_to_num(_column(train, prefix + f"{method}.{i}.rms_deg"), nan=np.inf)))
                 for i in range(n_points)]
        best = int(np.argmin(means))
        gains = {k: float(train[0][prefix + f"{method}.{best}.{k}"]) for k in GAINS[method]}
        edge = []
        for k in GAINS[method]:
            values = sorted({float(train[0][prefix + f"{method}.{i}.{k}"]) for i in range(n_points)})
            if len(values) > 1 and gains[k] in (values[0], values[-1]):
                edge.append(k)
        scores.append(_score(method + " (tuned)", gains, _column(test, prefix + f"{method}.{best}.rms_deg"), pnp,
                             means[best], tuple(edge)))
    for name in FIXED:
        scores.append(_score(name, {}, _column(test, prefix + name + ".rms_deg"), pnp))
    return scores


def markdown_table(scores: list[MethodScore], title: str = "") -> list[str]:
    """The held-out table as markdown lines."""
    def gains(s: MethodScore) -> str:
        text = ", ".join(f"{k} = {v:g}" for k, v in s.gains.items()) or "—"
        return text + (f" (grid edge: {', '.join(s.on_grid_edge)})" if s.on_grid_edge else "")

    lines = [title, ""] if title else []
    lines += ["| estimator | gains | held-out runs | RMS mean ° (95 % CI) | median ° | PnP / estimator (95 % CI) |",
              "|---|---|---|---|---|---|"]
    for s in scores:
        ratio = ("n/a" if s.ratio_pnp is None or s.ratio_ci is None
                 else f"{s.ratio_pnp:.2f} ({s.ratio_ci[0]:.2f}–{s.ratio_ci[1]:.2f})")
        lines.append(f"| {s.name} | {gains(s)} | {s.n} | {s.mean:.4f} ({s.ci[0]:.4f}–{s.ci[1]:.4f}) | "
                     f"{s.median:.4f} | {ratio} |")
    return lines


def paired_rates(rows: list[dict[str, Any]], scores: list[MethodScore],
                 prefix: str = "metric.estimators.") -> list[str]:
    """Markdown lines: per method, the share of held-out runs in which the observer with its shipped
    gains is at least as accurate (RMS <=), and in which PnP / method >= 2, with Wilson 95 % intervals."""
    from vision_hover.evaluation.stats import wilson

    def column(score: MethodScore, rs: list[dict[str, Any]]) -> Array:
        if score.name.endswith(" (tuned)"):
            method = score.name[: -len(" (tuned)")]
            n_points = 0
            while prefix + f"{method}.{n_points}.rms_deg" in rs[0]:
                n_points += 1
            for i in range(n_points):
                if all(float(rs[0][prefix + f"{method}.{i}.{k}"]) == v for k, v in score.gains.items()):
                    return _column(rs, prefix + f"{method}.{i}.rms_deg")
            raise ValueError(f"gains of {score.name} not in the table")
        return _column(rs, prefix + score.name + ".rms_deg")

    def rate(k: int, n: int) -> str:
        p, lo, hi = wilson(k, n)
        if p is None or lo is None or hi is None:
            return "n/a"
        return f"{k}/{n} = {100 * p:.0f} % ({100 * lo:.0f}–{100 * hi:.0f} %)"

    rs = sorted(rows, key=lambda r: r["run"])[-scores[0].n:] if scores else []
    obs = _column(rs, prefix + "observer_default.rms_deg")
    pnp = _column(rs, prefix + "pnp.rms_deg")
    lines = ["| estimator | observer (shipped gains) at least as accurate | PnP / estimator >= 2 |", "|---|---|---|"]
    for sc in scores:
        x = column(sc, rs)
        ok = np.isfinite(x) & np.isfinite(obs)
        both = np.isfinite(x) & np.isfinite(pnp)
        beats = "—" if sc.name == "observer_default" else rate(int(np.sum(obs[ok] <= x[ok])), int(ok.sum()))
        twice = "—" if sc.name == "pnp" else rate(int(np.sum(pnp[both] >= 2.0 * x[both])), int(both.sum()))
        lines.append(f"| {sc.name} | {beats} | {twice} |")
    return lines


def grid_table(rows: list[dict[str, Any]], method: str, prefix: str = "metric.estimators.") -> list[str]:
    """Markdown lines: ``method``'s median and mean RMS [deg] at each point of its grid over ``rows``
    (the gain sensitivity; the shipped observer gains are one point of the default grid)."""
    if not rows or prefix + f"{method}.0.rms_deg" not in rows[0]:
        return []
    names = GAINS[method]
    lines = [f"| {' | '.join(names)} | runs | median RMS ° | mean RMS ° |", "|" + "---|" * (len(names) + 3)]
    i = 0
    while prefix + f"{method}.{i}.rms_deg" in rows[0]:
        x = np.nan_to_num(_column(rows, prefix + f"{method}.{i}.rms_deg"), nan=np.inf)
        gains = " | ".join(f"{float(rows[0][prefix + f'{method}.{i}.{k}']):g}" for k in names)
        lines.append(f"| {gains} | {len(x)} | {np.median(x):.4f} | {np.mean(x):.4f} |")
        i += 1
    return lines


def report_lines(ok_rows: list[dict[str, Any]], train_fraction: float = 0.3) -> list[str]:
    """The study report's section: gains tuned on the first ``train_fraction`` of the ok runs, the
    held-out table (:func:`markdown_table`) and the paired rates (:func:`paired_rates`)."""
    rows = [r for r in ok_rows if r.get("metric.estimators.observer_default.rms_deg") is not None]
    head = ["## Estimators (docs/estimators.md)", ""]
    if len(rows) < 2:
        return [*head, f"{len(rows)} ok run(s) with estimator metrics: at least 2 are needed to tune and score.", ""]
    n_train = min(max(1, round(train_fraction * len(rows))), len(rows) - 1)
    scores = tune_and_score(rows, n_train)
    runs = sorted(r["run"] for r in rows)
    title = (f"Gains tuned on the {n_train} runs with the lowest indices (runs {runs[0]}–{runs[n_train - 1]}), "
             f"scored on the {len(rows) - n_train} held-out runs (runs {runs[n_train]}–{runs[-1]}); steady "
             "state: the second half of each run. RMS intervals: 95 % bootstrap over runs; rates: Wilson 95 %.")
    held_out = sorted(rows, key=lambda r: r["run"])[n_train:]
    return [*head, *markdown_table(scores, title), "", *paired_rates(rows, scores), "",
            "The observer over its gain grid, on the held-out runs:", "", *grid_table(held_out, "observer"), ""]


def read_study_rows(folder: Path) -> list[dict[str, Any]]:
    """The ok rows of a study folder's table (``results.parquet``, or the unmerged ``rows/``)."""
    import pyarrow.parquet as pq

    from vision_hover.errors import DataError

    folder = Path(folder)
    table = folder / "results.parquet"
    parts = [table] if table.is_file() else sorted((folder / "rows").glob("run-*.parquet"))
    if not parts:
        raise DataError(f"'{folder}' holds no study table (results.parquet or rows/)")
    rows = [r for p in parts for r in pq.read_table(p).to_pylist()]
    return [r for r in rows if r.get("status") == "ok"]


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m vision_hover.evaluation.estimator_comparison STUDY_DIR [--train N]``: the table on
    stdout; or ``--run RUN_DIR``: one run's comparison (JSON)."""
    import json

    from vision_hover.errors import VisionHoverError

    parser = argparse.ArgumentParser(prog="python -m vision_hover.evaluation.estimator_comparison")
    parser.add_argument("folder", type=Path, help="a study folder (evaluate: estimators), or a run folder with --run")
    parser.add_argument("--train", type=int, default=None, help="training runs: the first N by index "
                        "(default: 30 %% of the ok runs)")
    parser.add_argument("--run", action="store_true", help="compare the estimators over one run folder")
    args = parser.parse_args(argv)
    try:
        if args.run:
            print(json.dumps(compare(stream_from_run(args.folder)), indent=1))
            return 0
        rows = read_study_rows(args.folder)
        n_train = args.train if args.train is not None else max(1, round(0.3 * len(rows)))
        scores = tune_and_score(rows, n_train)
    except (VisionHoverError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print("\n".join(markdown_table(scores, f"{args.folder}: gains tuned on {n_train} runs, scored on "
                                           f"{len(rows) - n_train} held-out runs")))
    print()
    print("\n".join(paired_rates(rows, scores)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
