"""Weather calibration and validation: raw-scan recall per weather over world seeds.

For every world seed: a straight two-lane road, a sunny map run in lane 1 and
query runs (same speed, new wander) in sunny, rainy and snowy weather and, sunny,
in the other lane. Every figure uses the paper protocol (every 20th scan a frame,
a query frame found when its candidate lies within +-5 frames of its true frame,
METHOD.md 2) and the raw descriptor compared by NCC (``localizers`` API):

- ``single``: single-scan Recall@1 (argmax of the NCC row);
- ``seq``: sequence matching, dl 10, Table I speeds, top-1 (``match_sequences``);
- ``seq_rerank``: the same candidates after motion reranking (``rerank_matches``,
  default ``RerankConfig``).

Chance level of a Recall@1 under +-5 frames is about ``11 / n_map_frames``.

Prints one JSON line per seed, query and figure, then one summary line per query
and figure with mean and range over the seeds, split into tuning and validation
seeds. Run from the repo root::

    python benchmarks/calibrate_weather.py --seeds 0 1 2 3 4 5 --tuning 0 1 2
"""

from __future__ import annotations

import argparse
import json

import numpy as np
from tqdm.auto import tqdm

from lgpr_eval.commands.evaluate import PAPER_RAW_RECALL, frames
from lgpr_sim import RadarConfig, WorldConfig, generate_world, get_weather, straight_route
from lgpr_sim.driving import DrivePlan, constant_speed, make_run
from localizers.descriptors.catalog import get_descriptor
from localizers.metrics import paper_recall_at_k
from localizers.sequence.matching import SequenceMatchConfig, match_sequences
from localizers.sequence.rerank import rerank_matches
from localizers.sequence.similarity import ncc_matrix

QUERIES = {"sunny": ("sunny", 1), "rainy": ("rainy", 1), "snowy": ("snowy", 1)}
QUERIES["other_lane"] = ("sunny", 0)
PROTOCOL = "paper (every 20th scan a frame, +-5 frames)"


def recall_figures(map_run, query_run, step: int = 20) -> dict[str, float]:
    """Single-scan, sequence and reranked-sequence Recall@1 (paper protocol)."""
    m, q = frames(map_run, step), frames(query_run, step)
    desc = get_descriptor("raw")
    sim = ncc_matrix(desc.extract(q.scans), desc.extract(m.scans))
    single = np.argmax(sim, axis=1)[:, None]
    seq = match_sequences(sim, SequenceMatchConfig(dl=10))
    reranked, _ = rerank_matches(seq.indices, seq.scores)
    rec = {
        "single": single,
        "seq": seq.indices[:, :1],
        "seq_rerank": reranked[:, :1],
    }
    out = {k: float(paper_recall_at_k(v, q.s, m.s, ks=(1,))[0]) for k, v in rec.items()}
    out["chance"] = min(1.0, 11.0 / len(m.s))
    return out


def seed_figures(
    seed: int, length: float, speed: float, queries: list[str], changes: dict[str, dict]
) -> dict[str, dict[str, float]]:
    """Figures of every query on the world of ``seed``."""
    world_rng, run_rng = np.random.default_rng(seed).spawn(2)
    config = WorldConfig(route=straight_route(length), lanes=2)
    world = generate_world(config, world_rng)
    radar = RadarConfig()
    streams = run_rng.spawn(len(QUERIES) + 1)
    plan = DrivePlan(start_lane=1, speed=constant_speed(speed), wander_std=0.05)
    map_run = make_run(world, get_weather("sunny"), plan, radar, streams[0])
    out = {}
    for (name, (weather, lane)), stream in zip(QUERIES.items(), streams[1:], strict=True):
        if name not in queries:
            continue
        qplan = DrivePlan(start_lane=lane, speed=constant_speed(speed), wander_std=0.1)
        run = make_run(world, get_weather(weather, **changes.get(name, {})), qplan, radar, stream)
        out[name] = recall_figures(map_run, run)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4, 5])
    parser.add_argument("--tuning", type=int, nargs="*", default=[0, 1, 2])
    parser.add_argument("--length", type=float, default=800.0, help="road length [m]")
    parser.add_argument("--speed", type=float, default=20.0, help="driving speed [m/s]")
    parser.add_argument("--queries", nargs="+", default=list(QUERIES), choices=list(QUERIES))
    parser.add_argument(
        "--set",
        nargs="*",
        default=[],
        metavar="QUERY.FIELD=VALUE",
        help="change a weather field of one query (exploration only; presets are the result)",
    )
    args = parser.parse_args()
    changes: dict[str, dict] = {}
    for item in args.set:
        target, value = item.split("=", 1)
        query, field = target.split(".", 1)
        changes.setdefault(query, {})[field] = float(value)
    table: dict[str, dict[str, list[tuple[int, float]]]] = {}
    for seed in tqdm(args.seeds, desc="seeds"):
        for query, figs in seed_figures(
            seed, args.length, args.speed, args.queries, changes
        ).items():
            for fig, value in figs.items():
                table.setdefault(query, {}).setdefault(fig, []).append((seed, value))
                print(
                    json.dumps(
                        {
                            "name": f"{query}_{fig}",
                            "seed": seed,
                            "value": round(value, 3),
                            "unit": "Recall@1",
                            "protocol": PROTOCOL,
                            "tuning_seed": seed in args.tuning,
                        }
                    )
                )
    for query, figs in table.items():
        for fig, vals in figs.items():
            for split, keep in (("tuning", True), ("validation", False), ("all", None)):
                v = [x for s, x in vals if keep is None or (s in args.tuning) == keep]
                if not v:
                    continue
                print(
                    json.dumps(
                        {
                            "name": f"{query}_{fig}_{split}",
                            "value": round(float(np.mean(v)), 3),
                            "min": round(min(v), 3),
                            "max": round(max(v), 3),
                            "n_seeds": len(v),
                            "unit": "Recall@1",
                            "protocol": PROTOCOL,
                            "field": PAPER_RAW_RECALL.get(query) if fig == "single" else None,
                        }
                    )
                )


if __name__ == "__main__":
    main()
