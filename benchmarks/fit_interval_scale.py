"""Fit the hybrid's ``interval_scale``: how far the cloud's 95 % interval overstates the error.

Runs the hybrid (:class:`localizers.HybridLocalizer`, ``interval_scale`` 1: the
cloud's own quantiles) on the worlds of :mod:`pf_eval_data`, the four queries
under four of :mod:`eval_hybrid`'s protocols (``truth``, ``unknown``,
``kidnap_back60``, ``kidnap_half``), and pools, over the confident frames, the
ratio of the error to the distance from the estimate to the interval's end on
the side where the truth lies (> 1: outside). Its 95th percentile is the factor
that makes the pooled coverage 95 % (the recalibration of Kuleshov, Fenner and
Ermon 2018, "Accurate uncertainties for deep learning using calibrated
regression", ICML, reduced to one factor). Check a fitted value on other worlds
with ``eval_hybrid.py`` (``coverage_confident``).

Prints one JSON line per run (its coverage unscaled and at the fitted factor),
then ``interval_scale_fit`` (the 95th percentile) with the 90th and 99th beside
it. The shipped 0.29 came from::

    python benchmarks/fit_interval_scale.py --seeds 100 101 --length 1500

(about 18 minutes on one core); the default is a quick look (one 600 m world).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from eval_hybrid import protocol_run, run
from pf_eval_data import QUERIES, world_frames

from localizers import HybridConfig, HybridLocalizer

#: (index, name) of the protocols, the index as eval_hybrid's generator key.
PROTOCOLS = ((0, "truth"), (1, "unknown"), (2, "kidnap_back60"), (3, "kidnap_half"))


def side_ratio(res: dict[str, np.ndarray], true: np.ndarray) -> np.ndarray:
    """Per frame: the truth's offset from the estimate over the interval's end on that side."""
    off = true - res["pos"]
    hi = np.maximum(res["hi"] - res["pos"], 1e-9)
    lo = np.minimum(res["lo"] - res["pos"], -1e-9)
    return np.where(off >= 0, off / hi, off / lo)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[100])
    parser.add_argument("--length", type=float, default=600.0, help="road length [m]")
    parser.add_argument("--particles", type=int, default=2000)
    parser.add_argument("--cache", default="/tmp/pf_eval_cache")
    args = parser.parse_args()
    pooled, runs = [], []
    for seed in args.seeds:
        data = world_frames(seed, length_m=args.length, cache_dir=args.cache)
        m = data["map"]
        cfg = HybridConfig.from_dict(
            {"particle_filter": {"n_particles": args.particles}, "interval_scale": 1.0}
        )
        loc = HybridLocalizer(m.scans, m.s, cfg, rng=np.random.default_rng([seed, 23]))
        for qi, query in enumerate(QUERIES):
            q = data[query]
            for pi, protocol in PROTOCOLS:
                p = protocol_run(protocol, q, args.length)
                res = run(
                    loc, p.scans, p.odometry, p.start_m, np.random.default_rng([seed, qi, pi, 23])
                )
                ratio = side_ratio(res, p.true)[res["confident"]]
                pooled.append(ratio)
                runs.append({"seed": seed, "query": query, "protocol": protocol, "ratio": ratio})
    allr = np.concatenate(pooled)
    if len(allr) == 0:
        raise SystemExit("no confident frame in any run: nothing to fit")
    q90, q95, q99 = (float(x) for x in np.quantile(allr, [0.90, 0.95, 0.99]))
    for r in runs:
        ratio = r.pop("ratio")
        r["confident_frames"] = len(ratio)
        r["coverage_unscaled"] = float(np.mean(ratio <= 1.0)) if len(ratio) else None
        r["coverage_at_fit"] = float(np.mean(ratio <= q95)) if len(ratio) else None
        print(json.dumps(r), flush=True)
    print(
        json.dumps(
            {
                "name": "interval_scale_fit",
                "value": round(q95, 4),
                "unit": "ratio",
                "q90": round(q90, 4),
                "q99": round(q99, 4),
                "confident_frames": len(allr),
                "seeds": args.seeds,
                "length_m": args.length,
                "protocols": [p for _, p in PROTOCOLS],
            }
        )
    )


if __name__ == "__main__":
    main()
