"""Simulator speed and memory: JSON lines ``{"name", "value", "unit", ...}``.

- ``scans_per_s``: default radar, default 1 km world, one straight pass at 10 m/s
  (sweeps every 7.9 cm), all cores; median of five passes (min and max given).
- ``realtime_ratio``: ``scans_per_s`` over the 126 Hz sweep rate.
- ``peak_mem_10km_mb``: peak resident memory of a separate process that drives
  and records a 10 km run at 10 m/s, streaming its ~2 GB of scans to disk.
- ``mechanism_cost``: scans per second of 2,000 scans (one core) in the snowy and
  rainy presets, with their drive-to-drive mechanisms off, each alone and all on,
  as a ratio to the same weather with them off (what each mechanism costs).
- ``numpy_add_gelem_per_s``: numpy's float32 add rate here (1M elements), the floor
  to scale speeds by on another machine.

Run from the repository root: ``python benchmarks/bench_simulator.py``.
"""

from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
import tempfile
import time

import numpy as np

from lgpr_sim import RadarConfig, WorldConfig, generate_world, get_weather
from lgpr_sim.forward import simulate_scans

SPEED = 10.0  # [m/s]
REPEATS = 5  # the figure is the median; this machine's speed varies by about 20 %

TEN_KM = """
import sys, numpy as np
from lgpr_sim import RadarConfig, WorldConfig, generate_world, get_weather, straight_route
from lgpr_sim.driving import DrivePlan, constant_speed, write_run
world_rng, run_rng = np.random.default_rng(0).spawn(2)
world = generate_world(WorldConfig(route=straight_route(10_000.0)), world_rng)
plan = DrivePlan(start_lane=1, speed=constant_speed(10.0))
write_run(sys.argv[1], world, get_weather("sunny"), plan, RadarConfig(), run_rng)
"""


def emit(name: str, value: float, unit: str, **context: object) -> None:
    print(json.dumps({"name": name, "value": round(float(value), 3), "unit": unit, **context}))


def throughput() -> float:
    radar = RadarConfig()
    world = generate_world(WorldConfig(), np.random.default_rng(0))
    spacing = SPEED / radar.sweep_rate_hz
    s = np.arange(5.0, world.length - 5.0, spacing)
    poses = np.stack([s, np.full_like(s, -4.0), np.zeros_like(s)], axis=1)
    simulate_scans(world, get_weather("sunny"), poses[:512], radar, np.random.default_rng(0))
    rates = []
    for repeat in range(REPEATS):
        t0 = time.perf_counter()
        simulate_scans(world, get_weather("sunny"), poses, radar, np.random.default_rng(repeat))
        rates.append(len(poses) / (time.perf_counter() - t0))
    rate = float(np.median(rates))
    context = {
        "scans": len(poses),
        "repeats": REPEATS,
        "min": round(min(rates), 1),
        "max": round(max(rates), 1),
        "cores": os.cpu_count(),
    }
    emit("scans_per_s", rate, "scans/s", **context)
    emit("realtime_ratio", rate / radar.sweep_rate_hz, "x", sweep_rate_hz=radar.sweep_rate_hz)
    return rate


def peak_memory_10km() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "run10km")
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-c", TEN_KM, out], check=True)
        elapsed = time.perf_counter() - t0
        peak_kb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
        size = sum(os.path.getsize(os.path.join(out, f)) for f in os.listdir(out))
        emit(
            "peak_mem_10km_mb",
            peak_kb / 1024,
            "MB",
            run_bytes_on_disk=size,
            seconds=round(elapsed, 1),
            limit_mb=2048,
        )


def numpy_add_rate() -> float:
    a, b = np.ones(1 << 20, np.float32), np.ones(1 << 20, np.float32)
    c = np.empty_like(a)
    best = min(_timed(lambda: [np.add(a, b, out=c) for _ in range(200)]) for _ in range(5))
    rate = a.size * 200 / best / 1e9
    emit("numpy_add_gelem_per_s", rate, "Gelem/s", elements=int(a.size))
    return rate


def _timed(fn) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


SLUSH = {"slush_mm": 3.0, "slush_conductivity": 2.0}
NEW_FIELDS = {"slush_mm": 0.0, "spray_ringing": 0.0}
#: Per preset: the runs timed against the preset with the new mechanisms off.
MECHANISMS = {
    "snowy": {
        "preset (spray ringing)": {},
        "salted slush 3 mm alone": {**NEW_FIELDS, **SLUSH},
        "spray ringing + slush": SLUSH,
    },
    "rainy": {"preset (spray ringing)": {}},
}


def mechanism_costs() -> None:
    """CPU seconds per scan (one process, one core) with and without each mechanism."""
    radar = RadarConfig()
    world = generate_world(WorldConfig(), np.random.default_rng(0))
    s = np.arange(5.0, 5.0 + 2000 * SPEED / radar.sweep_rate_hz, SPEED / radar.sweep_rate_hz)
    poses = np.stack([s, np.full_like(s, -4.0), np.zeros_like(s)], axis=1)

    def rate(weather) -> float:
        run = lambda: simulate_scans(world, weather, poses, radar, rng(0), workers=1)  # noqa: E731
        run()
        return len(poses) / float(np.median([_cpu_timed(run) for _ in range(3)]))

    for base, cases in MECHANISMS.items():
        off = rate(get_weather(base, **NEW_FIELDS))
        emit(f"scans_per_cpu_s [{base}, new mechanisms off]", off, "scans/CPU-s", cores_used=1)
        for name, changes in cases.items():
            emit(
                f"mechanism_cost [{base}, {name}]",
                rate(get_weather(base, **changes)) / off,
                "x (CPU speed vs off)",
                cores_used=1,
            )


def _cpu_timed(fn) -> float:
    t0 = time.process_time()
    fn()
    return time.process_time() - t0


def rng(seed: int) -> np.random.Generator:
    return np.random.default_rng(seed)


if __name__ == "__main__":
    numpy_add_rate()
    throughput()
    mechanism_costs()
    peak_memory_10km()
