"""A tiny but complete benchmark: every table, figure and number is written and sane."""

from __future__ import annotations

import json

import pytest

from lgpr_eval.commands.benchmark import CHALLENGES, BenchmarkConfig, run_benchmark, seed_key
from lgpr_eval.core.runcache import RunCache
from lgpr_eval.report.tables import write_benchmark

TINY = BenchmarkConfig(
    map_length_m=70.0,
    lanes=2,
    map_speed=15.0,
    world_seeds=(0,),
    descriptors=("raw",),
    lengths=(5, 10),
    methods=("raw single", "raw seq 10", "PF 1D", "PF 2D"),
)


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    return run_benchmark(TINY, RunCache(), progress=False)


def test_every_method_challenge_and_protocol_is_scored(results) -> None:
    for protocol in ("paper", "distance"):
        entry = results["seeds"]["0"][protocol]
        assert set(entry["challenges"]) == set(CHALLENGES)
        for row in entry["challenges"].values():
            assert set(row["methods"]) == set(TINY.methods)
            for res in row["methods"].values():
                r = res["recall_frames"]
                assert all(0.0 <= x <= 1.0 for x in r) and r == sorted(r)  # Recall@K rises
        chance = entry["chance"]["frames"]
        assert 0 < chance[0] < chance[-1] <= 1
    paper, dist = results["seeds"]["0"]["paper"], results["seeds"]["0"]["distance"]
    # The paper protocol's frames are far coarser in metres than the distance protocol's.
    assert paper["map_frame_spacing_m"] > 5 * dist["map_frame_spacing_m"]
    assert dist["map_frame_spacing_m"] == pytest.approx(0.25, rel=0.1)
    # Only the 2D filter estimates the lateral offset.
    methods = dist["challenges"]["sunny_slow"]["methods"]
    assert methods["PF 2D"]["estimates_lateral"] and not methods["PF 1D"]["estimates_lateral"]
    # On the sunny query the sequence matcher beats chance by far.
    assert methods["raw seq 10"]["recall_frames"][0] > 5 * dist["chance"]["frames"][0]


def test_outputs_are_written(results, tmp_path) -> None:
    paths = write_benchmark(results, tmp_path)
    for name in (
        "table_a_paper.md",
        "table_a_distance.csv",
        "table_b_paper.md",
        "errors_distance.md",
        "kidnapped.md",
        "recall_at_k_paper.png",
    ):
        assert (tmp_path / name).stat().st_size > 100, name
    md = (tmp_path / "table_a_distance.md").read_text()
    assert "chance" in md and "frame spacing" in md and "tolerance is +-" in md
    data = json.loads(paths["json"].read_text())
    assert data["config"]["world_seeds"] == [0]
    assert data["runs"]["0/map"]["run_seed"] != data["runs"]["0/rainy"]["run_seed"]
    kid = data["seeds"]["0"]["kidnapped"]["localizers"]
    assert set(kid) == {"sequence", "SeqSLAM", "PF 1D", "PF 2D", "hybrid"}  # every registered one


def test_each_seed_is_stored_and_a_rerun_resumes_from_it(tmp_path) -> None:
    """A finished seed is written at once; a rerun reads it instead of running it again."""
    from dataclasses import replace

    small = replace(TINY, protocols=("paper",), methods=("raw single",), lengths=(5,))
    seen: list[int] = []
    first = run_benchmark(
        small,
        RunCache(),
        progress=False,
        seed_store=tmp_path,
        on_seed=lambda r: seen.append(len(r["seeds"])),
    )
    stored = list(tmp_path.glob("seed_0_*.json"))
    assert len(stored) == 1 and seen == [1]

    class NoRuns(RunCache):
        def run(self, spec: object, **kwargs: object) -> None:
            raise AssertionError("a stored seed was simulated again")

    again = run_benchmark(small, NoRuns(), progress=False, seed_store=tmp_path)
    assert json.dumps(again, sort_keys=True, default=float) == json.dumps(
        first, sort_keys=True, default=float
    )
    # Another config or seed has another key; a damaged file is run again.
    assert seed_key(small, 0) != seed_key(replace(small, dl=5), 0) != seed_key(small, 1)
    stored[0].write_text("{ truncated")
    with pytest.raises(AssertionError, match="simulated again"):
        run_benchmark(small, NoRuns(), progress=False, seed_store=tmp_path)
