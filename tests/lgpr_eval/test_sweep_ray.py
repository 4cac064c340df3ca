"""Sweeps on a local Ray instance: same numbers as local, and a killed task is retried."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

from lgpr_eval.commands.sweep import SweepConfig, evaluate_point, run_sweep, sweep_points

ray = pytest.importorskip("ray", reason="Ray is in the 'distributed' and 'test' extras")

TINY = SweepConfig(
    map_length_m=60.0,
    lanes=2,
    seeds=(0,),
    methods=("raw single",),
    axes={"lateral_offset": (0.0, 1.0), "speed_ratio": (0.7,)},
    heat_rain_mm=(),
    heat_offsets=(),
)


@pytest.fixture(scope="module")
def cluster():
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    # ship this module's functions by value (workers cannot import test modules)
    ray.cloudpickle.register_pickle_by_value(sys.modules[__name__])
    yield
    ray.shutdown()


class CrashOnce:
    """Kill the worker process (os._exit) on the first attempt at one point."""

    def __init__(self, marker: Path, victim: dict) -> None:
        self.marker, self.victim = str(marker), victim

    def __call__(self, point: dict) -> dict:
        if point == self.victim and not os.path.exists(self.marker):
            Path(self.marker).write_text("crashed once")
            os._exit(1)
        return evaluate_point(point)


def test_ray_sweep_equals_local_and_survives_a_killed_task(cluster, tmp_path) -> None:
    points = sweep_points(TINY)
    local = run_sweep(points, workers=1, progress=False)
    remote = run_sweep(points, ray=True, progress=False)
    assert remote == local
    marker = tmp_path / "crashed"
    again = run_sweep(
        points,
        ray=True,
        evaluate=CrashOnce(marker, points[1]),
        progress=False,
        cache=tmp_path / "cache",
    )
    assert marker.exists()  # the task really died once
    assert again == local
