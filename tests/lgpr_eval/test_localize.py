"""``lgpr-sim localize``: simulator runs and their GROUNDED exports give the same result."""

from __future__ import annotations

import json

import numpy as np
import pytest

from lgpr_eval.cli import main
from lgpr_eval.commands.localize import load_any_run, localize_run
from lgpr_eval.core.runcache import RunCache, RunSpec
from lgpr_sim.driving import DrivePlan, constant_speed
from lgpr_sim.grounded import export_grounded
from lgpr_sim.route import straight_route
from lgpr_sim.weather import get_weather
from lgpr_sim.world import WorldConfig


@pytest.fixture(scope="module")
def folders(tmp_path_factory):
    root = tmp_path_factory.mktemp("loc")
    world = WorldConfig(route=straight_route(90.0), lanes=2)
    plan = DrivePlan(start_lane=1, speed=constant_speed(15.0))
    cache = RunCache()
    runs = {
        "map": cache.run(RunSpec(world, 0, get_weather("sunny"), plan, run_seed=0)),
        "query": cache.run(
            RunSpec(
                world,
                0,
                get_weather("sunny"),
                DrivePlan(start_lane=1, speed=constant_speed(11.0)),
                1,
            )
        ),
    }
    out = {}
    for name, run in runs.items():
        out[name] = run.save(root / name)
        out[f"{name}_grounded"] = export_grounded(run, root / f"{name}_grounded")
    return out


def test_cli_writes_estimates_summary_and_figure(folders, tmp_path) -> None:
    out = tmp_path / "out"
    args = ["localize", str(folders["query"]), "--map", str(folders["map"]), "--out", str(out)]
    assert main(args) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["frame_step"] == 5 and summary["recall_at_1"] > 0.5
    assert summary["recall_at_1"] > 10 * summary["chance_recall_at_1"]
    assert (out / "error_along_run.png").stat().st_size > 10_000
    assert (out / "estimates.csv").read_text().count("\n") == summary["frames"] + 1


def test_grounded_runs_localize_like_simulator_runs(folders) -> None:
    sim = localize_run(load_any_run(folders["query"]), load_any_run(folders["map"]))
    real = localize_run(
        load_any_run(folders["query_grounded"]), load_any_run(folders["map_grounded"])
    )
    assert real.summary["truth"].startswith("query positions projected")
    assert "no odometry" in real.summary["odometry"]
    # Truth by projection onto the map's track equals the route truth up to the
    # map track's own start (its s starts at 0, the route's at the start offset).
    offset = load_any_run(folders["map"]).array_su[0, 0]
    assert np.allclose(real.true_s + offset, sim.true_s, atol=0.2)
    assert abs(real.summary["recall_at_1"] - sim.summary["recall_at_1"]) < 0.15


def test_particle_filter_2d_reports_a_lateral_error(folders) -> None:
    res = localize_run(
        load_any_run(folders["query"]),
        load_any_run(folders["map"]),
        localizer="particle_filter",
        pf_mode="2d",
    )
    assert res.lateral is not None and res.summary["median_abs_lateral_error_m"] is not None
