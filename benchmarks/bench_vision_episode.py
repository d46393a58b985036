"""Real-time factor of the vision hover episode at both camera profiles and for every render
mode, with the per-frame render and perception times and the share of wall time spent rendering.

    python benchmarks/bench_vision_episode.py [--duration 5] [--repeats 3]

Numbers are medians over repeats, all measured in one run on the same machine; the ratios to
the full-frame TinyRenderer at the same profile are the figures to compare across machines.
"""

from __future__ import annotations

import argparse
import json
import statistics
from typing import cast

from vision_hover.episode.vision import run_vision_episode
from vision_hover.runner import prepare_scenario
from vision_hover.scenarios.vision import VisionScenario

RENDERERS = ("tiny", "roi", "opencv", "analytic")


def measure(profile: str, renderer: str, duration: float, repeats: int) -> dict[str, float]:
    prep = prepare_scenario(
        "hover", [f"camera.profile={profile}", f"camera.renderer={renderer}", f"duration={duration}"]
    )
    config = cast(VisionScenario, prep.config)
    runs = [run_vision_episode(config, progress=False)[1] for _ in range(repeats)]
    keys = ("real_time_factor", "render_ms_per_frame", "perception_ms_per_frame", "render_share_of_wall")
    return {k: statistics.median(r[k] for r in runs) for k in keys}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=5.0, help="simulated seconds per episode")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    results: dict[str, dict[str, float]] = {}
    print(f"{'profile':<8} {'renderer':<9} {'RTF':>7} {'x tiny':>7} {'render ms':>10} {'percep. ms':>11} "
          f"{'render share':>13}")
    for p in ("ci", "pelican"):
        for r in RENDERERS:
            res = results[f"{p}/{r}"] = measure(p, r, args.duration, args.repeats)
            res["rtf_over_tiny"] = res["real_time_factor"] / results[f"{p}/tiny"]["real_time_factor"]
            print(f"{p:<8} {r:<9} {res['real_time_factor']:7.2f} {res['rtf_over_tiny']:7.1f} "
                  f"{res['render_ms_per_frame']:10.1f} {res['perception_ms_per_frame']:11.2f} "
                  f"{100 * res['render_share_of_wall']:12.0f}%", flush=True)
    print(json.dumps(results))


if __name__ == "__main__":
    main()
