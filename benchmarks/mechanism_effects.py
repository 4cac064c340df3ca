"""Each drive-to-drive mechanism's effect on each descriptor: single-scan Recall@1 and @5.

One mechanism at a time is switched on (or off) against a base, on the same
worlds and run seeds (common random numbers), and the single-scan recall of
raw, gprHOG and HOVPS is measured under the paper protocol (every 20th scan a
frame, +-5 frames; ``calibrate_descriptors.recall_figures``). Rows:

- weather units on the query only (``--base-weather`` with one field changed);
- sensor settings on every run (map and query: a day-to-day difference).

Prints one JSON line per row, descriptor and K (mean over ``--seeds``) with the
base's figure and the chance level beside it. Run from the repo root::

    python benchmarks/mechanism_effects.py --seeds 0 1 --length 600
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from calibrate_descriptors import DESCRIPTORS, KS, PROTOCOL, recall_figures

from lgpr_sim import RadarConfig, WorldConfig, generate_world, get_weather, straight_route
from lgpr_sim.driving import DrivePlan, constant_speed, make_run

#: (row name, weather changes of the query, radar changes of every run).
ROWS: tuple[tuple[str, dict, dict], ...] = (
    ("base", {}, {}),
    ("no spray ringing", {"spray_ringing": 0.0}, {}),
    ("road salt 1 S/m in top 0.3 m", {"salt_conductivity": 1.0}, {}),
    ("salted slush 5 mm, 2 S/m", {"slush_mm": 5.0, "slush_conductivity": 2.0}, {}),
    ("no frost", {"frozen_depth": 0.0}, {}),
    ("no snow", {"snow_depth": 0.0}, {}),
    ("input noise 3e-4", {}, {"input_noise_std": 3e-4}),
    ("run time zero 0.3 ns", {}, {"run_time_zero_std_ns": 0.3}),
    ("run gain 2 dB", {}, {"run_gain_std_db": 2.0}),
    ("sensor ringing 0.01", {}, {"ringing_std": 0.01}),
)


def row_figures(seed: int, length: float, base: str, weather: dict, radar: dict) -> dict:
    """Recall@K per descriptor for one row on the world of ``seed`` (lane 1, 20 m/s)."""
    world_rng, run_rng = np.random.default_rng(seed).spawn(2)
    world = generate_world(WorldConfig(route=straight_route(length), lanes=3), world_rng)
    map_stream, query_stream = run_rng.spawn(2)
    radar_cfg = RadarConfig(**radar)
    plan = DrivePlan(start_lane=1, speed=constant_speed(20.0), wander_std=0.05)
    map_run = make_run(world, get_weather("sunny"), plan, radar_cfg, map_stream)
    qplan = DrivePlan(start_lane=1, speed=constant_speed(20.0), wander_std=0.1)
    query = make_run(world, get_weather(base, **weather), qplan, radar_cfg, query_stream)
    return recall_figures(map_run, query, DESCRIPTORS)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    parser.add_argument("--length", type=float, default=600.0, help="road length [m]")
    parser.add_argument("--base-weather", default="snowy", help="the query's preset")
    args = parser.parse_args()
    base_figs = None
    for name, weather, radar in ROWS:
        figs = [row_figures(s, args.length, args.base_weather, weather, radar) for s in args.seeds]
        mean = {d: np.mean([f[d] for f in figs], axis=0) for d in (*DESCRIPTORS, "chance")}
        if base_figs is None:
            base_figs = mean
        for d in DESCRIPTORS:
            for i, k in enumerate(KS[:2]):
                print(
                    json.dumps(
                        {
                            "name": f"{args.base_weather}: {name}: {d} R@{k}",
                            "value": round(float(mean[d][i]), 3),
                            "unit": f"Recall@{k}",
                            "base": round(float(base_figs[d][i]), 3),
                            "chance": round(float(mean["chance"][i]), 3),
                            "seeds": args.seeds,
                            "length_m": args.length,
                            "protocol": PROTOCOL,
                            "weather_changes": weather,
                            "radar_changes": radar,
                        }
                    ),
                    flush=True,
                )


if __name__ == "__main__":
    main()
