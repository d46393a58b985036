"""Fly the Chapter 6 hover from Python over a few seeds and tabulate what the observer achieved.

    .venv/bin/python examples/hover_over_seeds.py --seeds 5 --duration 20

Each seed draws new gyro noise, camera noise and initial conditions' random parts (the scenario's
seed is the root of every random draw). The analytic camera (exact projections plus pixel noise)
keeps it fast; drop ``camera.renderer=analytic`` to fly the rendered camera and real perception.
"""

from __future__ import annotations

import argparse

from vision_hover import api


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--duration", type=float, default=20.0)
    args = ap.parse_args()
    print("seed  attitude RMS (2nd half) [deg]  position error final [m]  bias error final [rad/s]")
    for seed in range(args.seeds):
        scenario = api.load_scenario("hover", ["camera.renderer=analytic", f"duration={args.duration}"], seed)
        simulation = api.simulate(scenario)
        m = api.score(scenario, simulation)
        print(f"{seed:4d}  {m['attitude_error_rms_deg']:29.4f}  {m['position_error_final_m']:24.4f}  "
              f"{m['bias_error_final_rad_s']:24.5f}")


if __name__ == "__main__":
    main()
