"""Offline processing: replay a dataset's events through the onboard pipeline
(:class:`~vision_hover.estimation.onboard_pipeline.OnboardPipeline`, built by
:func:`~vision_hover.scenarios.vision_assembly.build_onboard_pipeline` exactly as the episode builds it).

Events are fed in time order, equal stamps in :data:`EVENT_ORDER` (altimeter, frame, gyro), with
the exact float seconds of the clock file, so a recorded episode replays bit for bit. Images are
decoded ahead of the (sequential) filter by a pool of threads (:mod:`vision_hover.datasets.decode`).

Fixed camera (no gimbal file): the pipeline models the pan-tilt mounting R_BC(alpha, beta) of
(6.1). A camera fixed at R_BS is the gimbal at zero in a body frame B' = B R_BB' rigidly attached
to B, R_BB' = R_BS R_BC(0, 0)^T; the observer (6.3)-(6.8) is equivariant under this constant
change of body frame, so gyros go in as R_BB'^T omega_B and estimates come out as
R_WB = R_WB' R_BB'^T, b_B = R_BB' b_B'.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import cast

import numpy as np
from tqdm import tqdm

from vision_hover.camera.gimbal import R_BC
from vision_hover.datasets.decode import make_decoder
from vision_hover.datasets.estimates import EstimatesWriter
from vision_hover.datasets.reader import Dataset
from vision_hover.errors import DataError, ScenarioError
from vision_hover.estimation.onboard_pipeline import EVENT_ORDER
from vision_hover.messages import AltimeterSample, AttitudeEstimate, CameraFrame, EncoderSample, GyroSample
from vision_hover.scenarios.vision import VisionScenario, initial_observer_attitude
from vision_hover.scenarios.vision_assembly import (  # noqa: F401  (warm_up: the name tests and benchmarks use)
    build_onboard_pipeline,
    warm_up,
    warm_up_once,
)

Array = np.ndarray


@dataclass(frozen=True)
class ReplaySummary:
    """Counts of processed events and of processed frames without the full landmark set, the
    wall time of the replay [s] (decoder start-up, every event, the estimates written and closed)
    and of its set-up before that [s] (the pipeline built, its compiled kernels loaded once per
    process: :func:`~vision_hover.scenarios.vision_assembly.warm_up_once`)."""

    frames: int
    gyro_samples: int
    altimeter_samples: int
    wall_s: float
    setup_s: float
    frames_without_full_set: int = 0


def estimator_settings(dataset: Dataset) -> VisionScenario:
    """The scenario the estimator is configured from: the dataset's ``scenario.yaml`` (a recorded
    episode) or the defaults (another recording); with ``observer.measurement = lemma24`` where the dataset
    has no commanded thrust (``command0``)."""
    from vision_hover.config import validate

    raw = dict(dataset.scenario) if dataset.scenario is not None else {"kind": "vision"}
    if raw.get("kind") != "vision":
        raise DataError(f"{dataset.root / 'scenario.yaml'}: kind '{raw.get('kind')}' is not a vision scenario")
    if dataset.commands is None:  # no commanded thrust: the observer reads Lemma 24's R_m (the position-aware
        observer = raw.get("observer") or {}  # measurement's filter needs the thrust: datasets/README.md)
        if isinstance(observer, dict):  # else validation names the bad section
            raw["observer"] = {**observer, "measurement": "lemma24"}
    try:
        return cast(VisionScenario, validate(VisionScenario, raw))
    except ScenarioError as exc:
        raise DataError(f"{dataset.root / 'scenario.yaml'}: {exc}") from exc


def body_offset(dataset: Dataset) -> Array | None:
    """R_BB' for a fixed camera (module docstring); None on the gimbal (B' = B)."""
    return dataset.camera.R_BS @ R_BC(0.0, 0.0).T if dataset.fixed_camera else None


class _Angles:
    """Encoder angles at a stamp: the gimbal row of that stamp, else linear interpolation."""

    def __init__(self, dataset: Dataset) -> None:
        g = dataset.gimbal
        self._ns = g.ns if g is not None else None
        self._v = g.values if g is not None else None
        rows = zip(g.ns.tolist(), g.values[:, :2].tolist(), strict=True) if g is not None else ()
        self._at = {n: (a, b) for n, (a, b) in rows}

    def at(self, ns: int) -> tuple[float, float]:
        if self._ns is None or self._v is None:
            return 0.0, 0.0
        angles = self._at.get(ns)
        if angles is not None:
            return angles
        return (float(np.interp(ns, self._ns, self._v[:, 0])), float(np.interp(ns, self._ns, self._v[:, 1])))


def _events(dataset: Dataset) -> list[tuple[int, int, int]]:
    """(ns, order, index) of every event, sorted by time then :data:`EVENT_ORDER`."""
    alt, frame, gyro = (EVENT_ORDER.index(k) for k in ("altimeter", "frame", "gyro"))
    events = [(int(n), gyro, i) for i, n in enumerate(dataset.imu.ns)]
    events += [(f.ns, frame, i) for i, f in enumerate(dataset.frames)]
    if dataset.altimeter is not None:
        events += [(int(n), alt, i) for i, n in enumerate(dataset.altimeter.ns)]
    events.sort()
    return events


def _to_body(e: AttitudeEstimate, R_BBp: Array | None) -> AttitudeEstimate:
    if R_BBp is None:
        return e
    return AttitudeEstimate(e.t, e.R_WB @ R_BBp.T, R_BBp @ e.bias_B, R_BBp @ e.omega_B, e.corrected)


def replay(dataset: Dataset, out_dir: Path, progress: bool = True, parallel: bool = True,
           images=None) -> ReplaySummary:
    """Run perception + observer over ``dataset`` and write the estimates format into ``out_dir``.
    Bad images are bad items of ``dataset.issues`` (raise, or skipped with ``--skip-bad``);
    ``parallel``: decode images on threads ahead of the filter
    (:func:`~vision_hover.datasets.decode.make_decoder`); ``images``: another decoder of the
    frames (``next() -> (image, None) | (None, reason)``, ``close()``: a bag's,
    :class:`~vision_hover.datasets.bag_read.BagImages`)."""
    setup0 = time.perf_counter()
    config = estimator_settings(dataset)
    R_BBp = body_offset(dataset)
    R0 = initial_observer_attitude(config) if dataset.scenario is not None else np.eye(3)
    pipeline = build_onboard_pipeline(config, dataset.camera.profile, dataset.board,
                                      R0 if R_BBp is None else R0 @ R_BBp)
    angles = _Angles(dataset)
    c = dataset.commands
    commands = {} if c is None else dict(zip(c.ns.tolist(), c.values[:, 0].tolist(), strict=True))
    mass = float(config.vehicle.mass_kg)
    profile = dataset.camera.profile
    warm_up_once(config, profile, dataset.board)
    wall0 = time.perf_counter()  # from the decoders' start-up to the last row written
    decoder = make_decoder(dataset.frames, (profile.height, profile.width), parallel) if images is None else images
    writer = EstimatesWriter(out_dir, flush=False)
    order_frame, order_gyro = EVENT_ORDER.index("frame"), EVENT_ORDER.index("gyro")
    gyro_values = dataset.imu.values
    alt_values = dataset.altimeter.values if dataset.altimeter is not None else np.zeros((0, 1))  # no events then
    counts = [0, 0, 0]
    without_full_set = 0
    bar = tqdm(total=len(dataset.frames), unit="frame", desc="process", disable=not progress)
    try:
        for ns, order, i in _events(dataset):
            t = dataset.seconds(ns)
            if order == order_frame:
                bar.update(1)
                image, reason = decoder.next()
                if image is None:
                    dataset.issues.bad(dataset.frames[i].where, reason)
                    continue
                a, b = angles.at(ns)
                out = pipeline.on_frame(CameraFrame(t, i, image), EncoderSample(t, a, b))
                without_full_set += not out.observation.full_set
                R_meas = out.result.R_meas_WB
                if R_BBp is not None and R_meas is not None:
                    R_meas = R_meas @ R_BBp.T
                writer.frame(ns, t, i, None if R_BBp is not None else (a, b), out, R_meas)
            elif order == order_gyro:
                omega = gyro_values[i]
                if R_BBp is not None:
                    omega = R_BBp.T @ omega
                a, b = angles.at(ns)
                sample = GyroSample(t, omega)
                est = pipeline.on_gyro(sample, EncoderSample(t, a, b))
                writer.gyro(ns, _to_body(est, R_BBp))
                thrust = commands.get(ns)
                if thrust is not None:
                    pipeline.on_command(sample, thrust, mass)
            else:
                pipeline.on_altimeter(AltimeterSample(t, float(alt_values[i, 0])))
            counts[order] += 1
    finally:
        bar.close()
        decoder.close()
        writer.close()
    wall = time.perf_counter() - wall0
    alt, frame, gyro = (counts[EVENT_ORDER.index(k)] for k in ("altimeter", "frame", "gyro"))
    return ReplaySummary(frame, gyro, alt, wall, wall0 - setup0, without_full_set)
