"""Sweeps: points, the result cache (resume, damaged entries) and figures."""

from __future__ import annotations

import json

import pytest

from lgpr_eval.commands import sweep
from lgpr_eval.commands.sweep import SweepConfig, aggregate, point_key, run_sweep, sweep_points

TINY = SweepConfig(
    map_length_m=70.0,
    lanes=2,
    seeds=(0,),
    methods=("raw single", "raw seq 10"),
    axes={"lateral_offset": (0.0, 1.5), "rain_mm": (0.0, 80.0)},
    heat_rain_mm=(0.0,),
    heat_offsets=(0.0,),
)


@pytest.fixture(scope="module")
def local(tmp_path_factory):
    folder = tmp_path_factory.mktemp("sweep")
    return folder, run_sweep(sweep_points(TINY), cache=folder, workers=1, progress=False)


def test_points_and_results_make_sense(local) -> None:
    _, results = local
    assert len(results) == 5 and len({point_key(r["point"]) for r in results}) == 5
    by = {(r["point"]["axis"], json.dumps(r["point"]["set"])): r["methods"] for r in results}
    centre = by[("lateral_offset", '{"lateral_offset": 0.0}')]["raw seq 10"]["recall_at_1"]
    off = by[("lateral_offset", '{"lateral_offset": 1.5}')]["raw seq 10"]["recall_at_1"]
    assert centre > 0.8 and off < centre  # 1.5 m off the mapped lane is harder


def test_cache_resumes_and_recomputes_a_damaged_entry(local, monkeypatch) -> None:
    folder, results = local
    calls = []

    def counting(point):
        calls.append(point)
        return sweep.evaluate_point(point)

    # every point cached: nothing is computed again
    again = run_sweep(
        sweep_points(TINY), cache=folder, workers=1, evaluate=counting, progress=False
    )
    assert calls == [] and again == results
    # damage one entry (a changed number, checksum kept): it is detected and recomputed
    path = folder / f"{point_key(results[0]['point'])}.json"
    entry = json.loads(path.read_text())
    entry["result"]["methods"]["raw single"]["recall_at_1"] = 0.123
    path.write_text(json.dumps(entry))
    (folder / f"{point_key(results[1]['point'])}.json").write_text("{trunc")
    again = run_sweep(
        sweep_points(TINY), cache=folder, workers=1, evaluate=counting, progress=False
    )
    assert calls == [results[0]["point"], results[1]["point"]] and again == results


def test_figures_are_written(local, tmp_path) -> None:
    from lgpr_eval.report.sweep_plots import plot_heat_map, plot_sweep_curves

    agg = aggregate(local[1])
    for p in (plot_sweep_curves(agg, tmp_path / "c.png"), plot_heat_map(agg, tmp_path / "h.png")):
        assert p.stat().st_size > 10_000


def test_chance_level_is_that_of_a_random_map_frame(local) -> None:
    """Every point carries its chance Recall@1 (a random frame within the tolerance)."""
    from localizers.metrics import chance_recall

    for r in local[1]:
        tol_frames = round(TINY.tolerance_m / 0.25)  # distance protocol: a frame per 0.25 m
        expected = chance_recall(r["map_frames"], 1, tol_frames)
        assert r["chance_recall_at_1"] == pytest.approx(expected, rel=0.05)
        assert r["chance_recall_at_1"] < 0.1  # 9 of ~280 frames on the 70 m map
    assert len(aggregate(local[1])["chance_recall_at_1"]) == len(local[1])
