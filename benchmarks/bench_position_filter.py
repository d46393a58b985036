"""Benchmark: the compiled thrust-driven landmark MEKF (vision_hover/estimation/position_filter.py) against its
filterpy reference (``ThrustLandmarkMEKF``), in the same run, on the same stream.

The stream: a swaying hover at 5 m over the hover scenario's four landmarks (ci calibration), gyro samples at
100 Hz, frames of all four landmarks at 30 Hz between them, the thrust varying; each filter runs it from its
prior (the compiled one once before, untimed, so that the kernels are compiled and loaded). Timed per call with
``perf_counter_ns``: a gyro step (compiled: ``propagate(t, omega, f)``, and ``update_gyro`` which also builds the
estimate; reference: ``set_specific_thrust`` + ``update_gyro``), a 4-landmark frame (``update_landmarks``, which
first propagates to the frame's stamp), and the position-aware attitude (``attitude_from_position_into`` against
``attitude_from_position``). Each figure: the median over the calls of one pass, then the median over
``--repeats`` passes (robust to the preemptions of a shared machine); compare the ratio within one run.

    PYTHONPATH=. .venv/bin/python benchmarks/bench_position_filter.py [--seconds 20] [--repeats 5]

Speed is never asserted (no timed tests); the numbers go into docs/estimators.md.
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable

import numpy as np

from vision_hover.camera.gimbal import CAMERA_OFFSET_B, R_BC
from vision_hover.estimation.mekf import MEKFNoise, landmark_pixels
from vision_hover.estimation.position_aware import ThrustLandmarkMEKF, attitude_from_position
from vision_hover.estimation.position_filter import CompiledThrustMEKF, attitude_from_position_into
from vision_hover.geometry.rotations import exp_so3

K_CI = np.array([[86.025, 0.0, 91.775], [0.0, 86.025, 54.625], [0.0, 0.0, 1.0]])
X_W = np.array([[2.0, 1.2, 0.0], [-1.6, 1.6, 0.0], [-2.0, -1.4, 0.0], [1.6, -1.4, 0.0]])
NOISE = MEKFNoise(2e-4, 1e-5, 0.01, 0.3)
R0 = exp_so3(np.array([0.03, -0.02, 0.41]))


def stream(seconds: float, seed: int = 0) -> tuple[list[tuple[str, tuple]], np.ndarray]:
    """Events in time order: ("gyro", (t, omega, f)) at 100 Hz, ("frame", (t, uv, valid, R_BC)) at 30 Hz; and the
    position the vehicle hovers at."""
    rng = np.random.default_rng(seed)
    p = np.array([0.3, -0.2, 5.0])
    mount = R_BC(0.0, 0.0)
    valid = np.ones(4, dtype=bool)
    events: list[tuple[str, tuple]] = []
    n_gyro = round(seconds * 100)
    j = 0
    for k in range(n_gyro):
        t = k / 100.0
        while (j + 0.1) / 30.0 <= t:
            tj = (j + 0.1) / 30.0
            R = exp_so3(np.array([0.02 * np.sin(0.8 * tj), 0.015 * np.sin(0.6 * tj), 0.4]))
            uv = landmark_pixels(R, p, mount, CAMERA_OFFSET_B, K_CI, X_W) + 0.3 * rng.standard_normal((4, 2))
            events.append(("frame", (tj, uv, valid, mount)))
            j += 1
        omega = np.array([0.016 * np.cos(0.8 * t), 0.009 * np.cos(0.6 * t), 0.0]) + 0.002 * rng.standard_normal(3)
        events.append(("gyro", (t, omega + np.array([0.02, -0.015, 0.01]), 9.81 + 0.1 * np.sin(t))))
    return events, p


def _reference_gyro(f: ThrustLandmarkMEKF, t: float, omega: np.ndarray, thrust: float) -> None:
    f.set_specific_thrust(thrust)
    f.update_gyro(t, omega)


def _compiled_gyro(f: CompiledThrustMEKF, t: float, omega: np.ndarray, thrust: float) -> None:
    f.set_specific_thrust(thrust)
    f.update_gyro(t, omega)


def one_pass(events: list[tuple[str, tuple]], make: Callable[[], ThrustLandmarkMEKF | CompiledThrustMEKF],
             gyro: Callable[..., None]) -> tuple[float, float]:
    """Median [us] of the gyro step and of the frame update over one pass of the stream with a fresh filter."""
    filt = make()
    clock = time.perf_counter_ns
    gyro_ns: list[int] = []
    frame_ns: list[int] = []
    update = filt.update_landmarks
    for kind, args in events:
        if kind == "gyro":
            t0 = clock()
            gyro(filt, *args)
            gyro_ns.append(clock() - t0)
        else:
            t0 = clock()
            update(*args)
            frame_ns.append(clock() - t0)
    return statistics.median(gyro_ns) / 1e3, statistics.median(frame_ns[2:]) / 1e3  # frames 0, 1: the first fix


def attitude_pass(events: list[tuple[str, tuple]], p: np.ndarray) -> tuple[float, float]:
    """Median [us] of attitude_from_position and of its kernel over the stream's frames."""
    clock = time.perf_counter_ns
    ref_ns, com_ns = [], []
    out = np.empty((3, 3))
    R = exp_so3(np.array([0.0, 0.0, 0.4]))
    for kind, args in events:
        if kind != "frame":
            continue
        uv, mount = args[1], args[3]
        t0 = clock()
        attitude_from_position(uv, K_CI, mount, X_W, p, CAMERA_OFFSET_B, R)
        ref_ns.append(clock() - t0)
        t0 = clock()
        attitude_from_position_into(uv, K_CI, mount, X_W, p, CAMERA_OFFSET_B, R, out)
        com_ns.append(clock() - t0)
    return statistics.median(ref_ns) / 1e3, statistics.median(com_ns) / 1e3


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seconds", type=float, default=20.0, help="stream length [s] (default 20)")
    parser.add_argument("--repeats", type=int, default=5, help="passes per filter (default 5)")
    args = parser.parse_args(argv)
    events, p = stream(args.seconds)

    def reference() -> ThrustLandmarkMEKF:
        return ThrustLandmarkMEKF(K_CI, X_W, CAMERA_OFFSET_B, NOISE, R0)

    def compiled() -> CompiledThrustMEKF:
        return CompiledThrustMEKF(K_CI, X_W, CAMERA_OFFSET_B, NOISE, R0)

    def propagate(f: CompiledThrustMEKF, t: float, omega: np.ndarray, thrust: float) -> None:
        f.propagate(t, omega, thrust)

    warm = events[: min(len(events), 400)]  # compile and load the kernels, outside the timed passes
    one_pass(warm, compiled, propagate)
    one_pass(warm, compiled, _compiled_gyro)
    one_pass(warm, reference, _reference_gyro)
    attitude_pass(warm, p)
    rows: dict[str, list[tuple[float, float]]] = {"reference": [], "propagate": [], "update_gyro": []}
    att: list[tuple[float, float]] = []
    for _ in range(args.repeats):
        rows["reference"].append(one_pass(events, reference, _reference_gyro))
        rows["propagate"].append(one_pass(events, compiled, propagate))
        rows["update_gyro"].append(one_pass(events, compiled, _compiled_gyro))
        att.append(attitude_pass(events, p))
    med = {k: (statistics.median(g for g, _ in v), statistics.median(f for _, f in v)) for k, v in rows.items()}
    ref_g, ref_f = med["reference"]
    a_ref, a_com = statistics.median(a for a, _ in att), statistics.median(c for _, c in att)
    n_gyro = sum(kind == "gyro" for kind, _ in events)
    print(f"{n_gyro} gyro steps, {len(events) - n_gyro} frames of 4 landmarks per pass, {args.repeats} passes; "
          "median per call [us]")
    print(f"| {'call':<52} | {'reference':>9} | {'compiled':>9} | {'ratio':>6} |")
    print(f"|{'-' * 54}|{'-' * 11}|{'-' * 11}|{'-' * 8}|")
    print(f"| {'gyro step: propagate(t, omega, f)':<52} | {ref_g:9.2f} | {med['propagate'][0]:9.2f} | "
          f"{ref_g / med['propagate'][0]:5.1f}x |")
    print(f"| {'gyro step: set_specific_thrust + update_gyro':<52} | {ref_g:9.2f} | {med['update_gyro'][0]:9.2f} | "
          f"{ref_g / med['update_gyro'][0]:5.1f}x |")
    print(f"| {'frame: update_landmarks (4 landmarks)':<52} | {ref_f:9.2f} | {med['propagate'][1]:9.2f} | "
          f"{ref_f / med['propagate'][1]:5.1f}x |")
    print(f"| {'attitude_from_position (4 landmarks)':<52} | {a_ref:9.2f} | {a_com:9.2f} | {a_ref / a_com:5.1f}x |")


if __name__ == "__main__":
    main()
