"""Single-scan Recall@1/5/15 of raw, gprHOG and HOVPS per condition, against the paper's Table II.

For every world seed: a straight three-lane road (the benchmark's), a sunny map
run in lane 1 and four query runs (same speed, new wander and a new day for the
sensor): ``sunny`` (lane 1), ``rainy`` and ``snowy`` (lane 1, those presets) and
``other_lane`` (sunny, lane 2). Every figure uses the paper protocol (every 20th
scan a frame, a query frame found when one of its top K candidates lies within
+-5 frames of its true frame, METHOD.md 2), single scan: the top K of the NCC row
between descriptors (``localizers`` API, descriptors as published).

Chance level of a Recall@1 under +-5 frames is about ``11 / n_map_frames``
(printed as ``chance``).

Prints one JSON line per seed, query, descriptor and K, then one summary line
per query, descriptor and K with mean, min and max over the seeds, split into
tuning and held-out seeds, beside the field's figure. Run from the repo root::

    python benchmarks/calibrate_descriptors.py --seeds 0 1 2 3 4 5 --tuning 0 1 2 --length 3000
"""

from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np
from tqdm.auto import tqdm

from lgpr_eval.commands.evaluate import frames
from lgpr_sim import RadarConfig, WorldConfig, generate_world, get_weather, straight_route
from lgpr_sim.driving import DrivePlan, constant_speed, make_run
from localizers.descriptors.catalog import get_descriptor
from localizers.metrics import paper_recall_at_k
from localizers.sequence.matching import SequenceMatchConfig, match_sequences
from localizers.sequence.rerank import RerankConfig, rerank_matches
from localizers.sequence.similarity import ncc_matrix

QUERIES = {"sunny": ("sunny", 1), "rainy": ("rainy", 1), "snowy": ("snowy", 1)}
QUERIES["other_lane"] = ("sunny", 2)
DESCRIPTORS = ("raw", "gprHOG", "HOVPS")
KS = (1, 5, 15)
PROTOCOL = "paper (every 20th scan a frame, +-5 frames), single scan"
#: The paper's Table II (GROUNDED, map on a sunny day): R@1, R@5, R@15.
FIELD = {
    "raw": {
        "sunny": (0.78, 0.90, 0.96),
        "snowy": (0.15, 0.31, 0.47),
        "rainy": (0.17, 0.43, 0.69),
        "other_lane": (0.08, 0.28, 0.58),
    },
    "gprHOG": {
        "sunny": (0.76, 0.88, 0.96),
        "snowy": (0.09, 0.23, 0.43),
        "rainy": (0.16, 0.41, 0.72),
        "other_lane": (0.08, 0.29, 0.57),
    },
    "HOVPS": {
        "sunny": (0.75, 0.88, 0.94),
        "snowy": (0.06, 0.18, 0.35),
        "rainy": (0.17, 0.40, 0.56),
        "other_lane": (0.07, 0.30, 0.59),
    },
}


def recall_figures(
    map_run, query_run, descriptors, step: int = 20, seq: tuple[int, ...] = ()
) -> dict[str, list[float]]:
    """Single-scan Recall@K (``KS``) per descriptor, paper protocol.

    With sequence lengths ``seq``, also ``<descriptor>+seq<L>`` (sequence matching,
    ``dl = L``, Table I speeds, plain top-15; ``localizers.sequence.match_sequences``)
    and ``<descriptor>+seq<L>+rerank`` (the same top-15 after the default motion
    reranker, ``localizers.sequence.rerank_matches``).
    """
    m, q = frames(map_run, step), frames(query_run, step)
    out = {}
    for name in descriptors:
        desc = get_descriptor(name)
        sim = ncc_matrix(desc.extract(q.scans), desc.extract(m.scans))
        top = np.argsort(-sim, axis=1, kind="stable")[:, : max(KS)]
        out[name] = [float(x) for x in paper_recall_at_k(top, q.s, m.s, ks=KS)]
        for length in seq:
            matched = match_sequences(sim, SequenceMatchConfig(dl=length))
            got = paper_recall_at_k(matched.indices[:, : max(KS)], q.s, m.s, ks=KS)
            out[f"{name}+seq{length}"] = [float(x) for x in got]
            reranked, _ = rerank_matches(
                matched.indices,
                matched.scores,
                RerankConfig(),
                speeds=matched.speeds,
                distinctness=matched.distinctness,
            )
            got = paper_recall_at_k(reranked[:, : max(KS)], q.s, m.s, ks=KS)
            out[f"{name}+seq{length}+rerank"] = [float(x) for x in got]
    out["chance"] = [min(1.0, 11.0 * k / len(m.s)) for k in KS]
    return out


def seed_figures(
    seed: int,
    length: float,
    speed: float,
    queries: list[str],
    descriptors: list[str],
    changes: dict[str, dict],
    radar_changes: dict[str, float] | None = None,
    seq: tuple[int, ...] = (),
) -> dict[str, dict[str, list[float]]]:
    """Figures of every query on the world of ``seed``."""
    world_rng, run_rng = np.random.default_rng(seed).spawn(2)
    world = generate_world(WorldConfig(route=straight_route(length), lanes=3), world_rng)
    radar = RadarConfig(**(radar_changes or {}))
    streams = run_rng.spawn(len(QUERIES) + 1)
    plan = DrivePlan(start_lane=1, speed=constant_speed(speed), wander_std=0.05)
    map_run = make_run(world, get_weather("sunny"), plan, radar, streams[0])
    out = {}
    for (name, (weather, lane)), stream in zip(QUERIES.items(), streams[1:], strict=True):
        if name not in queries:
            continue
        qplan = DrivePlan(start_lane=lane, speed=constant_speed(speed), wander_std=0.1)
        run = make_run(world, get_weather(weather, **changes.get(name, {})), qplan, radar, stream)
        out[name] = recall_figures(map_run, run, descriptors, seq=seq)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4, 5])
    parser.add_argument("--tuning", type=int, nargs="*", default=[0, 1, 2])
    parser.add_argument("--length", type=float, default=3000.0, help="road length [m]")
    parser.add_argument("--speed", type=float, default=20.0, help="driving speed [m/s]")
    parser.add_argument("--queries", nargs="+", default=list(QUERIES), choices=list(QUERIES))
    parser.add_argument("--descriptors", nargs="+", default=list(DESCRIPTORS))
    parser.add_argument(
        "--set",
        nargs="*",
        default=[],
        metavar="QUERY.FIELD=VALUE",
        help="change a weather field of one query (exploration only; presets are the result)",
    )
    parser.add_argument(
        "--radar",
        nargs="*",
        default=[],
        metavar="FIELD=VALUE",
        help="change a RadarConfig field for every run (exploration only)",
    )
    parser.add_argument(
        "--seq",
        type=int,
        nargs="*",
        default=None,
        metavar="L",
        help="also sequence matching at these lengths, with and without reranking "
        "(not calibrated on; bare --seq: 5 10 15 25)",
    )
    args = parser.parse_args()
    seq_lengths = () if args.seq is None else tuple(args.seq or (5, 10, 15, 25))
    radar_changes = {k: float(v) for k, v in (item.split("=", 1) for item in args.radar)}
    changes: dict[str, dict] = {}
    for item in args.set:
        target, value = item.split("=", 1)
        query, field = target.split(".", 1)
        changes.setdefault(query, {})[field] = float(value)
    context = {
        "protocol": PROTOCOL,
        "length_m": args.length,
        "cores": os.cpu_count(),
        "radar": radar_changes,
        "set": changes,
    }
    table: dict[tuple[str, str], list[tuple[int, list[float]]]] = {}
    t0 = time.perf_counter()
    for seed in tqdm(args.seeds, desc="seeds"):
        figs = seed_figures(
            seed,
            args.length,
            args.speed,
            args.queries,
            args.descriptors,
            changes,
            radar_changes,
            seq_lengths,
        )
        for query, per in figs.items():
            for desc, values in per.items():
                table.setdefault((query, desc), []).append((seed, values))
                for k, v in zip(KS, values, strict=True):
                    print(
                        json.dumps(
                            {
                                "name": f"{query}_{desc}_R@{k}",
                                "seed": seed,
                                "value": round(v, 3),
                                "unit": f"Recall@{k}",
                                "tuning_seed": seed in args.tuning,
                                **context,
                            }
                        )
                    )
    for (query, desc), vals in table.items():
        for i, k in enumerate(KS):
            for split, keep in (("tuning", True), ("held_out", False), ("all", None)):
                v = [x[i] for s, x in vals if keep is None or (s in args.tuning) == keep]
                if not v:
                    continue
                field = FIELD.get(desc, {}).get(query)
                print(
                    json.dumps(
                        {
                            "name": f"{query}_{desc}_R@{k}_{split}",
                            "value": round(float(np.mean(v)), 3),
                            "min": round(min(v), 3),
                            "max": round(max(v), 3),
                            "n_seeds": len(v),
                            "seeds": [
                                s for s, _ in vals if keep is None or (s in args.tuning) == keep
                            ],
                            "unit": f"Recall@{k}",
                            "field": field[i] if field else None,
                            **context,
                        }
                    )
                )
    print(
        json.dumps(
            {"name": "wall_s", "value": round(time.perf_counter() - t0, 1), "unit": "s", **context}
        )
    )


if __name__ == "__main__":
    main()
