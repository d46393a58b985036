"""The vision hover (ci profile, camera.renderer=analytic) on the two plant engines, and where its time goes.

    python benchmarks/bench_vision_plant.py [--duration 5] [--repeats 3] [--profile-duration 3]

Part 1: the real-time factor on plant.engine=pybullet and =numpy, median of ``--repeats`` episodes each, in
one run (compiled kernels loaded and one throwaway episode per engine before anything is timed). Part 2:
one numpy-engine episode under cProfile, its wall time split per gyro update (the controller's rate) into
the loop's parts: controller, observer (gyro step), frame fusion, camera (analytic observation with the
vehicle-occlusion test and the evaluation's true pixels), signal logging, plant, sensors, and the rest of
the loop. cProfile inflates Python-heavy parts; the shares are what to read, next to the unprofiled
ms per gyro update of part 1. Part 3: the CPU time of each block of the loop per gyro update, unprofiled
(:func:`block_split`). The 200x target of issue 15 leaves 1e3 / (200 gyro_hz) ms per update.
"""

from __future__ import annotations

import argparse
import cProfile
import json
import pstats
import statistics
import time

from vision_hover.episode.vision import run_vision_episode
from vision_hover.runner import prepare_scenario

ENGINES = ("pybullet", "numpy")
PARTS: dict[str, tuple[tuple[str, str], ...]] = {
    "controller": (("control/vision_controller.py", "update"), ("control/vision_controller.py", "update_flat")),
    "observer (gyro)": (("estimation/onboard_pipeline.py", "on_gyro"),),
    "gyro event (compiled)": (("systems/vision_rows.py", "gyro_event"),),
    "frame fusion": (("estimation/onboard_pipeline.py", "on_observation"),),
    "camera + truth pixels": (("episode/vision.py", "capture"),),
    "logging": (("signal_log.py", "record"), ("signal_log.py", "append"), ("episode/vision.py", "record")),
    "plant": tuple((f, m) for f in ("world/vision_plant.py", "world/pybullet_plant.py")
                   for m in ("state", "step", "advance", "gimbal_angles", "set_gimbal_rates")),
    "sensors": (("world/sensors.py", "sample"),),
}
"""Part -> (file suffix, function) whose cumulative time it is (the camera part includes its encoder sample;
logging: ``SignalLog.record``, ``LogTable.append`` and the frame log; the gyro event: the observer's step, the
controller kernel and the gyro row in one compiled call, where the loop flies without sinks or gyro faults --
then the controller and observer parts read zero)."""


def _config(engine: str, duration: float):
    sets = ["camera.profile=ci", "camera.renderer=analytic", f"duration={duration}", f"plant.engine={engine}"]
    return prepare_scenario("hover", sets).config


def real_time_factors(duration: float, repeats: int) -> dict[str, dict[str, float]]:
    """Median real-time factor and wall ms per gyro update per engine."""
    for engine in ENGINES:  # warm-up, outside the timing: kernels, the first PyBullet client
        run_vision_episode(_config(engine, 0.2), progress=False)
    out = {}
    for engine in ENGINES:
        config = _config(engine, duration)
        rtf = statistics.median(run_vision_episode(config, progress=False)[1]["real_time_factor"]
                                for _ in range(repeats))
        out[engine] = {"real_time_factor": rtf, "ms_per_gyro_update": 1e3 / (rtf * config.sensors.gyro.rate_hz)}
    return out


def profile(duration: float, engine: str = "numpy") -> dict[str, float]:
    """ms per gyro update of each part of :data:`PARTS` (and ``total``, ``other``), under cProfile."""
    config = _config(engine, duration)
    run_vision_episode(_config(engine, 0.2), progress=False)
    prof = cProfile.Profile()
    prof.enable()
    log, timing = run_vision_episode(config, progress=False)
    prof.disable()
    n_gyro = len(log.get("meas.gyro_B")[0])
    stats = pstats.Stats(prof).stats  # type: ignore[attr-defined]
    ms = {}
    for part, functions in PARTS.items():
        seconds = sum(ct for (file, _, name), (_, _, _, ct, _) in stats.items()
                      if any(file.endswith(f) and name == m for f, m in functions))
        ms[part] = 1e3 * seconds / n_gyro
    ms["total"] = 1e3 * timing["wall_s"] / n_gyro
    ms["other (loop)"] = ms["total"] - sum(ms[p] for p in PARTS)
    return ms


def block_split(duration: float, repeats: int, engine: str = "numpy") -> dict[str, float]:
    """CPU ms (``time.process_time``, so other jobs on the machine count less) per gyro update of each block of
    the loop (altimeter, camera, frames, gyro: :func:`run_vision_episode`'s blocks, each with what it calls),
    the plant's advance between events, and the runner itself, over ``repeats`` episodes, unprofiled (the
    timer's own cost, ~1 us per block call, included)."""
    from vision_hover.episode import vision

    spent: dict[str, float] = {}
    clock = time.process_time
    block, run = vision.Block, vision.run_blocks

    def timed_block(name, rate, fire):
        def f(k: int) -> None:
            t0 = clock()
            fire(k)
            spent[name] = spent.get(name, 0.0) + clock() - t0
        return block(name, rate, f)

    def timed_run(blocks, n_steps, dt, advance, **kw):
        def adv(i: int, j: int) -> None:
            t0 = clock()
            advance(i, j)
            spent["advance"] = spent.get("advance", 0.0) + clock() - t0
        t0 = clock()
        run(blocks, n_steps, dt, adv, **kw)
        spent["total"] = spent.get("total", 0.0) + clock() - t0

    config = _config(engine, duration)
    run_vision_episode(_config(engine, 0.2), progress=False)
    vars(vision).update(Block=timed_block, run_blocks=timed_run)  # the module's names, swapped for the timing
    try:
        n_gyro = 0
        for _ in range(repeats):
            log, _ = run_vision_episode(config, progress=False)
            n_gyro += len(log.get("meas.gyro_B")[0])
    finally:
        vars(vision).update(Block=block, run_blocks=run)
    ms = {k: 1e3 * v / n_gyro for k, v in spent.items()}
    ms["runner"] = ms["total"] - sum(v for k, v in ms.items() if k != "total")
    return ms


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=5.0, help="simulated seconds per timed episode")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--profile-duration", type=float, default=3.0, help="simulated seconds profiled")
    args = parser.parse_args()
    rtf = real_time_factors(args.duration, args.repeats)
    for engine, r in rtf.items():
        print(f"{engine:<9} real-time factor {r['real_time_factor']:7.2f}   {r['ms_per_gyro_update']:6.2f} ms per "
              "gyro update", flush=True)
    print(f"numpy / pybullet: {rtf['numpy']['real_time_factor'] / rtf['pybullet']['real_time_factor']:.2f}x; "
          f"200x real time needs {1e3 / (200 * _config('numpy', 1.0).sensors.gyro.rate_hz):.3f} ms per gyro update")
    parts = profile(args.profile_duration)
    print("numpy engine under cProfile, ms per gyro update:")
    for part, value in parts.items():
        print(f"  {part:<22} {value:7.3f}  {100 * value / parts['total']:5.1f}%")
    split = block_split(args.duration, args.repeats)
    print("numpy engine, CPU ms per gyro update by block (unprofiled):")
    for part, value in sorted(split.items(), key=lambda kv: -kv[1]):
        print(f"  {part:<22} {value:7.3f}")
    print(json.dumps({"real_time": rtf, "profile_ms_per_gyro_update": parts, "cpu_ms_per_gyro_update": split}))


if __name__ == "__main__":
    main()
