"""Driving benchmark: 100 Hz highway-env steps per second and the standard suite build time.

Run from the repository root: ``python benchmarks/bench_driving.py``. Prints one
JSON object per figure.
"""

from __future__ import annotations

import json
import time

import numpy as np

from lgpr_sim.driving.drive import simulate_drive
from lgpr_sim.driving.plan import DrivePlan, LaneChange, constant_speed
from lgpr_sim.driving.recording import build_standard_suite
from lgpr_sim.radar import RadarConfig
from lgpr_sim.route import Route, curved_route, straight_route
from lgpr_sim.world import WorldConfig


def emit(name: str, value: float, unit: str, **context: object) -> None:
    print(json.dumps({"name": name, "value": round(value, 4), "unit": unit, **context}))


def steps_per_s(route_name: str, repeats: int = 3) -> float:
    cfg = straight_route(1000.0) if route_name == "straight" else curved_route(1000.0)
    geom = Route(cfg)
    plan = DrivePlan(start_lane=1, speed=constant_speed(20.0))
    best = 0.0
    for seed in range(repeats):
        t0 = time.perf_counter()
        traj = simulate_drive(cfg, 4, 4.0, plan, np.random.default_rng(seed), route_geometry=geom)
        best = max(best, len(traj.t) / (time.perf_counter() - t0))
    return best


def rate_error(rate_hz: float) -> float:
    """Largest distance [m] between a drive at ``rate_hz`` and at 1 kHz (same plan)."""
    cfg = straight_route(400.0)
    change = (LaneChange(at=100.0, to_lane=2),)
    runs = []
    for r in (rate_hz, 1000.0):
        plan = DrivePlan(
            start_lane=1,
            speed=constant_speed(25.0, variation=0.0),
            wander_std=0.0,
            lane_changes=change,
            sim_rate_hz=r,
        )
        runs.append(simulate_drive(cfg, 4, 4.0, plan, np.random.default_rng(0)))
    a, b = runs
    a_d = a.distance[a.distance <= b.distance[-1]]  # where both drives exist
    x = np.interp(a_d, b.distance, b.pose[:, 0])
    y = np.interp(a_d, b.distance, b.pose[:, 1])
    return float(np.max(np.hypot(x - a.pose[: len(a_d), 0], y - a.pose[: len(a_d), 1])))


def main() -> None:
    for route in ("straight", "curved"):
        emit(
            "drive_steps_per_s",
            steps_per_s(route),
            "steps/s",
            route=route,
            route_m=1000,
            lanes=4,
            sim_rate_hz=100,
            traffic=0,
            target=10_000,
        )
    emit("pose_error_100hz_vs_1khz", rate_error(100.0), "m", manoeuvre="lane change, 25 m/s")
    t0 = time.perf_counter()
    suite = build_standard_suite(WorldConfig(), np.random.default_rng(0), radar=RadarConfig())
    elapsed = time.perf_counter() - t0
    scans = sum(r.n_scans for r in suite.runs.values())
    emit(
        "suite_build_s",
        elapsed,
        "s",
        runs=len(suite.runs),
        scans=scans,
        route_m=1000,
        lanes=4,
        samples=RadarConfig().samples,
    )


if __name__ == "__main__":
    main()
