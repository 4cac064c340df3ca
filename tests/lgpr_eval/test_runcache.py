"""The run cache: one key per spec, runs reused from disk, damaged entries simulated again."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from lgpr_eval.core.runcache import RunCache, RunSpec
from lgpr_sim.driving import DrivePlan, constant_speed
from lgpr_sim.route import straight_route
from lgpr_sim.weather import get_weather
from lgpr_sim.world import WorldConfig

SPEC = RunSpec(
    world=WorldConfig(route=straight_route(40.0), lanes=2),
    world_seed=0,
    weather=get_weather("sunny"),
    plan=DrivePlan(start_lane=1, speed=constant_speed(15.0)),
    run_seed=0,
)


def test_keys_follow_every_input() -> None:
    assert SPEC.key() == replace(SPEC).key()
    assert SPEC.key() != replace(SPEC, run_seed=1).key()
    assert SPEC.key() != replace(SPEC, weather=get_weather("rainy")).key()


def test_two_run_seeds_over_one_world_are_independent_drives() -> None:
    cache = RunCache()
    a, b = cache.run(SPEC), cache.run(replace(SPEC, run_seed=1))
    assert a.meta["world"] == b.meta["world"]  # the same world
    n = min(len(a.odometry), len(b.odometry))
    assert not np.allclose(a.odometry[:n], b.odometry[:n])  # odometry errors differ
    assert not np.allclose(a.gnss[:n], b.gnss[:n])
    assert a.meta["seeds"] == {"world": 0, "run": 0} and b.meta["seeds"]["run"] == 1


def test_disk_cache_reuses_runs_and_recomputes_a_damaged_one(tmp_path) -> None:
    first = RunCache(tmp_path)
    run = first.run(SPEC)
    second = RunCache(tmp_path)
    assert np.array_equal(second.run(SPEC).scans, run.scans) and second.simulated == 0
    scans = tmp_path / SPEC.key() / "scans.npy"
    data = bytearray(scans.read_bytes())
    data[-5] ^= 0xFF  # flip bits in the last scan: the checksum no longer matches
    scans.chmod(0o644)
    scans.write_bytes(bytes(data))
    third = RunCache(tmp_path)
    again = third.run(SPEC)
    assert third.simulated == 1 and np.array_equal(again.scans, run.scans)
