"""Real-time factor of the vision hover episode at both camera profiles, and the share of
wall time spent rendering.

    python benchmarks/bench_vision_episode.py [--duration 5] [--repeats 3]

Numbers are medians over repeats, all measured in one run on the same machine; the ratio
pelican / ci is the figure to compare across machines.
"""

from __future__ import annotations

import argparse
import json
import statistics

from vision_hover.episode.vision import run_vision_episode
from vision_hover.runner import prepare_scenario


def measure(profile: str, duration: float, repeats: int) -> dict[str, float]:
    prep = prepare_scenario("hover", [f"camera.profile={profile}", f"duration={duration}"])
    runs = [run_vision_episode(prep.config, progress=False)[1] for _ in range(repeats)]
    keys = ("real_time_factor", "render_ms_per_frame", "perception_ms_per_frame", "render_share_of_wall")
    return {k: statistics.median(r[k] for r in runs) for k in keys}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=5.0, help="simulated seconds per episode")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    results = {p: measure(p, args.duration, args.repeats) for p in ("ci", "pelican")}
    results["pelican_over_ci_real_time_factor"] = (
        results["pelican"]["real_time_factor"] / results["ci"]["real_time_factor"]
    )
    print(f"{'profile':<8} {'RTF':>6} {'render ms':>10} {'percep. ms':>11} {'render share':>13}")
    for p in ("ci", "pelican"):
        r = results[p]
        print(f"{p:<8} {r['real_time_factor']:6.2f} {r['render_ms_per_frame']:10.1f} "
              f"{r['perception_ms_per_frame']:11.2f} {100 * r['render_share_of_wall']:12.0f}%")
    print(f"pelican / ci real-time factor: {results['pelican_over_ci_real_time_factor']:.3f}")
    print(json.dumps(results))


if __name__ == "__main__":
    main()
