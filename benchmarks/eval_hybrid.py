"""Evaluate the hybrid localizer beside the sequence localizer and the particle filter.

Issue 23's protocols on simulated worlds (a straight 4-lane road per world
seed, :mod:`pf_eval_data`; map sunny; queries ``sunny_slow``, ``rainy``,
``snowy``, ``lane_change``; every 5th scan with the summed odometry, as
``lgpr-sim compare`` feeds the localizers):

``truth``
    started at the truth (prior ``N(s0, 2 m)``; the sequence localizer has no
    prior and runs as from an unknown start): R@1 within 2 m (fraction of
    frames), median and p95 error [m], ``p95_bound_ratio`` (p95 of error over
    ``2 m + 2 %`` of the distance driven; at most 1 passes).
``unknown``
    uniform start: frame of the first confident estimate, whether it was
    within 2 m, and the false confident frames (confident, > 5 m off) of the run.
``kidnap_back60`` / ``kidnap_half`` / ``kidnap_far``
    at half the run the vehicle jumps 60 m back / back to 1/8 of the run
    (``lgpr-sim compare``'s kidnapping) / at 3/4 of the run back by ``min(1000
    m, 0.6 x road length)`` (1 km on maps of 1.7 km or more); the odometry
    does not see it. Recovery: frames (and metres) from the jump to the first
    confident estimate within 2 m; the longest run of confident frames more
    than 5 m off after the jump.

Every protocol also scores honesty: ``coverage_confident`` (truth inside the
reported 95 % interval, over confident frames; localizers with an interval),
``false_conf_rate`` (confident and > 5 m off, over all frames) and
``unconfident_when_wrong`` (not confident, over frames > 5 m off; the issue
asks >= 0.95).

Localizers: ``hybrid`` (:class:`localizers.HybridLocalizer`), ``sequence``
(raw descriptor, default reranker), ``pf1d``, ``pf2d`` (the particle filter).
Prints one JSON line per run, then one summary line per localizer, query and
protocol (mean and worst over seeds). ``--table`` also prints Markdown
tables. Run from the repository root::

    python benchmarks/eval_hybrid.py --seeds 200 201 --length 600

Frames are cached like :mod:`eval_particle_filter`'s (``--cache``).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path
from typing import NamedTuple

import numpy as np
from tqdm import tqdm

sys.path.insert(0, str(Path(__file__).resolve().parent))

from benchlib.pf_metrics import distance_bound_m, first_confident_fix, recovery
from pf_eval_data import QUERIES, world_frames

from lgpr_common.config import config_from_dict
from lgpr_eval.commands.compare import make_kidnapped_query
from localizers import (
    HybridConfig,
    HybridLocalizer,
    Localizer,
    ParticleFilterConfig,
    ParticleFilterLocalizer,
    SequenceLocalizer,
)

TOLERANCE_M = 2.0  # a fix within this is correct [m]
FALSE_FIX_M = 5.0  # a confident estimate further off is a false fix [m]
LOCALIZERS = ("hybrid", "sequence", "pf1d", "pf2d")
PROTOCOLS = ("truth", "unknown", "kidnap_back60", "kidnap_half", "kidnap_far")
#: Summary direction: for these a larger value is better (worst = min), else worst = max.
HIGHER_IS_BETTER = {"r_at_1", "coverage_confident", "unconfident_when_wrong", "first_fix_correct"}


def build(name: str, m, args: argparse.Namespace, seed: int) -> Localizer:
    """Localizer ``name`` on map frames ``m``."""
    rng = np.random.default_rng([seed, 23])
    pf = ParticleFilterConfig(n_particles=args.particles)
    if name == "hybrid":
        # The user's dict updates the config nested field by nested field (a dict's ``|``
        # would replace the whole "particle_filter" entry and drop --particles).
        base = HybridConfig.from_dict({"particle_filter": {"n_particles": args.particles}})
        cfg = config_from_dict(HybridConfig, json.loads(args.hybrid or "{}"), base=base)
        return HybridLocalizer(m.scans, m.s, cfg, rng=rng)
    if name == "sequence":
        return SequenceLocalizer(m.scans, m.s, "raw")
    mode = "2d" if name == "pf2d" else "1d"
    return ParticleFilterLocalizer(m.scans, m.s, dataclasses.replace(pf, mode=mode), rng=rng)


def run(loc: Localizer, scans, odometry, start_m: float | None, rng) -> dict[str, np.ndarray]:
    """Positions, 95 % intervals (NaN without one) and confidence per frame."""
    loc.set_start(rng, start_m, None if start_m is None else 2.0)
    if isinstance(loc, SequenceLocalizer):
        est = loc.localize(scans)  # equals the streaming face (tests/localizers)
    else:
        loc.reset()
        est = [loc.update(scans[i], odometry[i]) for i in range(len(scans))]
    pos = np.array([e.position for e in est])
    lo = np.array([getattr(e, "interval_m", (np.nan, np.nan))[0] for e in est])
    hi = np.array([getattr(e, "interval_m", (np.nan, np.nan))[1] for e in est])
    return {"pos": pos, "lo": lo, "hi": hi, "confident": np.array([e.confident for e in est])}


def longest_run(mask: np.ndarray) -> int:
    """Longest run of consecutive True values."""
    if not mask.any():
        return 0
    edges = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return int((np.flatnonzero(edges == -1) - np.flatnonzero(edges == 1)).max())


def honesty(res: dict, true: np.ndarray) -> dict:
    err = np.abs(res["pos"] - true)
    conf, wrong = res["confident"], err > FALSE_FIX_M
    inside = (true >= res["lo"]) & (true <= res["hi"])
    has_interval = bool(np.isfinite(res["lo"]).all())
    return {
        "coverage_confident": float(inside[conf].mean()) if has_interval and conf.any() else None,
        "false_conf_rate": float(np.mean(conf & wrong)),
        "unconfident_when_wrong": float(np.mean(~conf[wrong])) if wrong.any() else None,
        "confident_fraction": float(conf.mean()),
    }


def score(protocol: str, res: dict, true: np.ndarray, odo: np.ndarray, at: int) -> dict:
    err = np.abs(res["pos"] - true)
    d = np.cumsum(np.abs(odo[:, 0]))
    out = honesty(res, true)
    if protocol == "truth":
        out |= {
            "r_at_1": float(np.mean(err <= TOLERANCE_M)),
            "median_error_m": float(np.median(err)),
            "p95_error_m": float(np.percentile(err, 95)),
            "p95_bound_ratio": float(np.percentile(err / distance_bound_m(d), 95)),
        }
    elif protocol == "unknown":
        i, correct = first_confident_fix(res["pos"], res["confident"], true, TOLERANCE_M)
        out |= {
            "first_fix_frames": i,
            "first_fix_m": None if i is None else float(d[i]),
            "first_fix_correct": correct,
            "false_fixes": int(np.sum(res["confident"] & (err > FALSE_FIX_M))),
        }
    else:
        i, false_before = recovery(res["pos"], res["confident"], true, at, TOLERANCE_M, FALSE_FIX_M)
        wrong_conf = res["confident"][at:] & (err[at:] > FALSE_FIX_M)
        out |= {
            "recovery_frames": None if i is None else i - at,
            "recovery_m": None if i is None else float(d[i] - d[at]),
            "false_fixes_before_recovery": false_before,
            "longest_wrong_confident": longest_run(wrong_conf),
        }
    return out


def kidnap_plan(protocol: str, s: np.ndarray, length_m: float) -> tuple[int, int]:
    """``(kidnap_at, kidnap_to)`` frame indices of a kidnapping protocol."""
    n = len(s)
    if protocol == "kidnap_half":
        return n // 2, n // 8
    if protocol == "kidnap_back60":
        at = n // 2
        return at, int(np.searchsorted(s, s[at] - 60.0))
    at = 3 * n // 4
    return at, int(np.searchsorted(s, s[at] - min(1000.0, 0.6 * length_m)))


class ProtocolRun(NamedTuple):
    """A query as a protocol feeds it: scans, odometry and true positions [m] (after the
    jump, if any), the jump's frame and size [m], and the start prior's centre [m]
    (``None``: unknown start)."""

    scans: np.ndarray
    odometry: np.ndarray
    true: np.ndarray
    at: int
    jump_m: float
    start_m: float | None


def protocol_run(protocol: str, q, length_m: float) -> ProtocolRun:
    """Query frames ``q`` under ``protocol`` (:data:`PROTOCOLS`) on a road of ``length_m``."""
    start = float(q.s[0]) if protocol != "unknown" else None
    if not protocol.startswith("kidnap"):
        return ProtocolRun(q.scans, q.odometry, q.s, 0, 0.0, start)
    at, to = kidnap_plan(protocol, q.s, length_m)
    k = make_kidnapped_query(q.scans, q.odometry, q.s, at, to)
    return ProtocolRun(k.scans, k.odometry, k.true_positions, at, k.jump_m, start)


def evaluate_world(seed: int, args: argparse.Namespace) -> list[dict]:
    data = world_frames(seed, length_m=args.length, cache_dir=args.cache)
    rows = []
    for name in args.localizers:
        loc = build(name, data["map"], args, seed)
        for qi, query in enumerate(QUERIES):
            if query not in args.queries:
                continue
            q = data[query]
            for pi, protocol in enumerate(args.protocols):
                rng = np.random.default_rng([seed, qi, pi, 23])
                scans, odo, true, at, jump, start = protocol_run(protocol, q, args.length)
                t0 = time.perf_counter()
                res = run(loc, scans, odo, start, rng)
                row = {
                    "localizer": name,
                    "seed": seed,
                    "query": query,
                    "protocol": protocol,
                    "frames": len(true),
                    "jump_m": round(jump, 1),
                    "seconds": round(time.perf_counter() - t0, 2),
                }
                row |= score(protocol, res, true, odo, at)
                print(json.dumps(row), flush=True)
                rows.append(row)
    return rows


def summarise(rows: list[dict]) -> list[dict]:
    """Mean and worst over seeds per localizer, query and protocol (None: never happened)."""
    out = []
    keys = sorted({(r["localizer"], r["query"], r["protocol"]) for r in rows})
    for key3 in keys:
        name, query, protocol = key3
        sel = [r for r in rows if (r["localizer"], r["query"], r["protocol"]) == key3]
        line = {
            "name": "hybrid_eval",
            "localizer": name,
            "query": query,
            "protocol": protocol,
            "seeds": [r["seed"] for r in sel],
        }
        for key in sel[0]:
            if key in ("localizer", "seed", "query", "protocol", "frames", "jump_m", "seconds"):
                continue
            vals = [r[key] for r in sel]
            nums = [float(v) for v in vals if v is not None]
            worst = min if key in HIGHER_IS_BETTER else max
            line[key] = {
                "mean": float(np.mean(nums)) if nums else None,
                "worst": worst(nums) if nums else None,
                "missing": sum(v is None for v in vals),
            }
        out.append(line)
    return out


def _fmt(x: float | None) -> str:
    return "-" if x is None else f"{x:.3g}"


def table(summary: list[dict], protocol: str, keys: list[str]) -> str:
    """A Markdown table of ``keys`` (mean / worst) per localizer and query."""
    head = "| localizer | query | " + " | ".join(keys) + " |"
    lines = [head, "|" + "---|" * (len(keys) + 2)]
    for s in summary:
        if s["protocol"] != protocol:
            continue
        cells = []
        for k in keys:
            v = s.get(k)
            if v is None:
                cells.append("-")
                continue
            miss = f" ({v['missing']} none)" if v["missing"] else ""
            cells.append(f"{_fmt(v['mean'])} / {_fmt(v['worst'])}{miss}")
        lines.append(f"| {s['localizer']} | {s['query']} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


TABLE_KEYS = {
    "truth": [
        "r_at_1",
        "median_error_m",
        "p95_error_m",
        "p95_bound_ratio",
        "coverage_confident",
        "false_conf_rate",
        "unconfident_when_wrong",
    ],
    "unknown": [
        "first_fix_frames",
        "first_fix_correct",
        "false_fixes",
        "coverage_confident",
        "false_conf_rate",
        "unconfident_when_wrong",
    ],
    "kidnap": [
        "recovery_frames",
        "recovery_m",
        "longest_wrong_confident",
        "false_conf_rate",
        "unconfident_when_wrong",
    ],
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[200, 201])
    parser.add_argument("--length", type=float, default=600.0, help="road length [m]")
    parser.add_argument("--particles", type=int, default=2000)
    parser.add_argument("--localizers", nargs="+", default=list(LOCALIZERS), choices=LOCALIZERS)
    parser.add_argument("--protocols", nargs="+", default=list(PROTOCOLS), choices=PROTOCOLS)
    parser.add_argument("--queries", nargs="+", default=list(QUERIES), choices=QUERIES)
    parser.add_argument("--hybrid", default=None, help="JSON dict of HybridConfig fields")
    parser.add_argument("--cache", default="/tmp/pf_eval_cache")
    parser.add_argument("--out", default=None, help="also write all rows to this JSON file")
    parser.add_argument("--table", action="store_true", help="print Markdown tables at the end")
    args = parser.parse_args()
    rows = []
    for seed in tqdm(args.seeds, desc="worlds"):
        rows += evaluate_world(seed, args)
    summary = summarise(rows)
    for line in summary:
        print(json.dumps(line), flush=True)
    if args.out:
        Path(args.out).write_text(json.dumps({"rows": rows, "summary": summary}, indent=1))
    if args.table:
        for protocol in args.protocols:
            kind = "kidnap" if protocol.startswith("kidnap") else protocol
            print(f"\n{protocol} (mean / worst over seeds {args.seeds}, {args.length:g} m roads)")
            print(table(summary, protocol, TABLE_KEYS[kind]))


if __name__ == "__main__":
    main()
