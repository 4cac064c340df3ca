"""The main job's scoring on a small suite: figures exist, lie in range, say what they should."""

from __future__ import annotations

import json

import numpy as np
import pytest

from lgpr_eval.commands.evaluate import (
    EvaluationConfig,
    evaluate_suite,
    frames,
    single_scan_descriptors,
    write_evaluation,
)
from lgpr_sim import RadarConfig, WorldConfig, straight_route
from lgpr_sim.driving import build_standard_suite


@pytest.fixture(scope="module")
def suite():
    config = WorldConfig(route=straight_route(220.0), lanes=2)
    return build_standard_suite(config, np.random.default_rng(3), speed=12.0, curved=False)


@pytest.fixture(scope="module")
def evaluation(suite):
    config = EvaluationConfig(frame_step=5, tolerance_m=2.0, kidnap_query="sunny_slow")
    return evaluate_suite(suite.runs, suite.map_of, config, np.random.default_rng(0))


def test_frames_sum_odometry_between_frames(suite) -> None:
    run = suite.runs["map"]
    f = frames(run, 5)
    assert f.scans.shape[1:] == (11, 369) and len(f.s) == len(f.scans) == len(f.odometry)
    total = float(np.sum(run.odometry[1 : 5 * (len(f.s) - 1) + 1, 0]))
    assert float(np.sum(f.odometry[:, 0])) == pytest.approx(total)
    assert f.period_s == pytest.approx(5 / RadarConfig().sweep_rate_hz, rel=1e-6)


def test_every_query_is_scored_by_every_default_localizer(suite, evaluation) -> None:
    queries = evaluation["table"]["queries"]
    assert set(queries) == set(suite.map_of) | {"sunny_slow_kidnapped"}
    for entry in queries.values():
        assert set(entry["localizers"]) == {"particle_filter", "sequence", "hybrid"}
        for row in entry["localizers"].values():
            assert 0.0 <= row["recall_at_1"] <= 1.0
            assert row["median_error_m"] >= 0 and row["latency_median_ms"] > 0
    kidnapped = queries["sunny_slow_kidnapped"]["localizers"]["particle_filter"]
    assert kidnapped["recovery_scans"] is not None


def test_the_simulator_is_hard_where_the_field_is_hard(evaluation) -> None:
    q = evaluation["table"]["queries"]
    raw = {
        name: q[name]["paper_single_scan_recall_at_1"]["raw"] for name in q if "kidnap" not in name
    }
    assert raw["sunny_slow"] > 0.5 and raw["sunny_fast"] > 0.5
    assert raw["other_lane"] < 0.3  # the 1.52 m array does not reach the other lane
    assert raw["rainy"] < raw["sunny_slow"] and raw["snowy"] < raw["sunny_slow"]
    pf = q["sunny_slow"]["localizers"]["particle_filter"]
    assert pf["recall_at_1"] > 0.8  # same road, same lane, other speed: found


def test_a_query_scores_the_same_alone_as_in_the_suite(suite, evaluation) -> None:
    """Each query draws from its own generator (the seed and its name): dropping the other
    queries, whose localizers draw data-dependently, changes none of its numbers."""
    config = EvaluationConfig(frame_step=5, tolerance_m=2.0, kidnap_query="sunny_slow")
    alone = evaluate_suite(
        suite.runs, {"rainy": suite.map_of["rainy"]}, config, np.random.default_rng(0)
    )
    full = evaluation["table"]["queries"]["rainy"]["localizers"]
    mine = alone["table"]["queries"]["rainy"]["localizers"]
    for name, row in full.items():
        assert {k: v for k, v in row.items() if not k.startswith("latency")} == {
            k: v for k, v in mine[name].items() if not k.startswith("latency")
        }


def test_report_files(evaluation, tmp_path) -> None:
    paths = write_evaluation(evaluation, tmp_path)
    summary = json.loads(paths["summary"].read_text())
    assert "sunny_slow" in summary["queries"]
    table = paths["single_scan"].read_text()
    assert all(d in table for d in single_scan_descriptors()) and "| rainy |" in table
    assert paths["markdown"].exists() and any(k.startswith("figure:") for k in paths)


def test_bad_evaluation_config() -> None:
    with pytest.raises(ValueError, match="frame_step"):
        EvaluationConfig(frame_step=0)
    with pytest.raises(ValueError, match="unknown key 'tolerance'"):
        EvaluationConfig.from_dict({"tolerance": 1.0})
