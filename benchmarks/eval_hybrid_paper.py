"""The hybrid's lane change at the paper protocol (every 20th scan, 3.2 m frames).

The benchmark's weakest cell for the hybrid (issue 23): its runs of world
``seed`` (:func:`lgpr_eval.core.benchmark.run_specs`, a 3 km straight road,
cached under ``--cache``), cut to the paper protocol's frames, the lane change
streamed from an unknown start (as the benchmark's Table A) under several
generator seeds. Prints one JSON line per run: Recall@1 within +-5 frames (the
paper's tolerance) beside its chance level, the median and p95 error [m] and
the confident frames more than 5 m off; then ``hybrid_paper_lane_change_r1``,
the mean over every run. ``--hybrid`` updates ``HybridConfig`` field by field
(as :mod:`eval_hybrid`'s does); ``--localizer particle_filter`` runs the plain
filter instead, for the comparison. Run from the repository root::

    python benchmarks/eval_hybrid_paper.py --seeds 104 105 106 108 110 111 112 113 --runs 3
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from lgpr_common.config import config_from_dict
from lgpr_eval.core.benchmark import BenchmarkConfig, PairTask, _runs
from lgpr_eval.core.protocols import PROTOCOLS, cut_frames
from localizers import HybridConfig, HybridLocalizer, ParticleFilterLocalizer
from localizers.metrics import chance_recall

TOLERANCE_FRAMES = 5  # the paper protocol's +-5 frames
FALSE_FIX_M = 5.0  # a confident estimate further off is a false fix [m]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[104])
    parser.add_argument("--runs", type=int, default=1, help="generator seeds per world")
    parser.add_argument("--localizer", default="hybrid", choices=["hybrid", "particle_filter"])
    parser.add_argument("--hybrid", default=None, help="JSON dict of HybridConfig fields")
    parser.add_argument("--cache", default="/tmp/lgpr_bench_cache", help="run cache folder")
    parser.add_argument("--challenge", default="lane_change")
    args = parser.parse_args()
    protocol = PROTOCOLS["paper"]
    r1s = []
    for seed in args.seeds:
        config = BenchmarkConfig(protocols=("paper",), world_seeds=(seed,))
        task = PairTask(config, seed, "paper", args.challenge, args.cache)
        runs = _runs(task, ("map", args.challenge))
        m = cut_frames(runs["map"], protocol.frame_indices(runs["map"]))
        q = cut_frames(runs[args.challenge], protocol.frame_indices(runs[args.challenge]))
        tol_m = TOLERANCE_FRAMES * m.spacing_m
        chance = chance_recall(len(m.s), 1, TOLERANCE_FRAMES)
        for r in range(args.runs):
            rng = np.random.default_rng([seed, r])
            if args.localizer == "hybrid":
                cfg = config_from_dict(HybridConfig, json.loads(args.hybrid or "{}"))
                loc = HybridLocalizer(m.scans, m.s, cfg, rng=rng)
            else:
                loc = ParticleFilterLocalizer(m.scans, m.s, rng=rng)
            est = loc.localize(q.scans, q.odometry)
            err = np.abs(np.array([e.position for e in est]) - q.s)
            conf = np.array([e.confident for e in est])
            r1 = float(np.mean(err <= tol_m))
            r1s.append(r1)
            row = {
                "seed": seed,
                "run": r,
                "localizer": args.localizer,
                "challenge": args.challenge,
                "protocol": "paper (every 20th scan, +-5 frames), unknown start",
                "frames": len(q.s),
                "r_at_1": round(r1, 4),
                "chance_r_at_1": round(chance, 4),
                "median_error_m": round(float(np.median(err)), 3),
                "p95_error_m": round(float(np.percentile(err, 95)), 2),
                "confident_wrong_frames": int(np.sum(conf & (err > FALSE_FIX_M))),
            }
            print(json.dumps(row), flush=True)
    print(
        json.dumps(
            {
                "name": f"{args.localizer}_paper_{args.challenge}_r1",
                "value": round(float(np.mean(r1s)), 4),
                "unit": "fraction of frames",
                "worst": round(float(np.min(r1s)), 4),
                "runs": len(r1s),
                "seeds": args.seeds,
            }
        )
    )


if __name__ == "__main__":
    main()
