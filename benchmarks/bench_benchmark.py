"""Wall time of ``lgpr-sim benchmark``; prints one JSON object per line per figure.

Run from the repository root: ``.venv/bin/python benchmarks/bench_benchmark.py``
(``--lengths 150 300`` by default; ``--full`` runs the default benchmark itself,
3 km, world seeds 0 1 2, both protocols: hours before issue 24, so not by default).

Figures
-------
- ``benchmark_seed_s``: one world seed (seed 0) of the default benchmark
  (every method, descriptor and protocol, the kidnapped table) on a map of
  ``--lengths`` metres, measured, split into ``simulate_s`` (the seven runs) and
  ``pairs_s`` (the (protocol, challenge) pairs and the kidnapped table, in
  ``--workers`` processes), with ``cpu_s`` (this process and its workers).
- ``benchmark_full_s_extrapolated``: AN EXTRAPOLATION, not a measurement, of the
  full default benchmark (3 km, 3 seeds) from the one-seed runs: the simulation
  is linear in the map length; the pairs' time is fitted as ``a L + b L^2``
  through the two lengths (descriptor extraction and the particle filters are
  linear in the frames, the similarity matrices, the sequence matches and SeqSLAM
  quadratic), then times 3 seeds. ``benchmark_full_cpu_s_extrapolated``: the same
  for the CPU time (less sensitive to a shared machine's load; divided by the cores
  it is an idle machine's wall time if the pairs kept every core busy).
  ``--full`` prints ``benchmark_full_s`` measured (``--no-extrapolation`` skips the
  one-seed runs, ``--out DIR`` keeps its tables), with ``target_scaled_s``: the
  issue's 1,800 s scaled by this machine's add rate.
- ``numpy_add_gelem_per_s`` (and ``seq_match_10000_floor_s``): the floor of this
  machine (``bench_localizers.bench_floor``); issue 24's target is 30 minutes on 2
  cores where numpy adds 8.6 Gelem/s, scaled by this figure on another machine.

Every figure carries the CPU model, SIMD level, cores and load (``benchlib.machine``).
The machine these run on is shared: read ``loadavg_1min`` beside each figure.
"""

from __future__ import annotations

import argparse
import os
import resource
import tempfile
import time

import numpy as np
from bench_localizers import bench_floor, emit
from benchlib.machine import machine_context

from lgpr_eval.core.benchmark import BenchmarkConfig, run_benchmark, run_specs
from lgpr_eval.core.runcache import RunCache

FULL = BenchmarkConfig()


def cpu_s() -> float:
    """CPU seconds of this process and its finished children (the pool's workers)."""
    who = (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN)
    return sum(r.ru_utime + r.ru_stime for r in map(resource.getrusage, who))


def one_seed(length_m: float, workers: int | None) -> dict[str, float]:
    """Simulation and pair wall and CPU times [s] of seed 0 of the default benchmark."""
    config = BenchmarkConfig(map_length_m=length_m, world_seeds=(0,))
    with tempfile.TemporaryDirectory() as tmp:
        cache = RunCache(tmp, keep_in_memory=False)
        t0, c0 = time.perf_counter(), cpu_s()
        for spec in run_specs(config, 0).values():
            cache.run(spec)
        t1, c1 = time.perf_counter(), cpu_s()
        run_benchmark(config, cache, progress=False, workers=workers)
        t2, c2 = time.perf_counter(), cpu_s()
    return {
        "simulate_s": t1 - t0,
        "pairs_s": t2 - t1,
        "simulate_cpu_s": c1 - c0,
        "pairs_cpu_s": c2 - c1,
    }


def extrapolate(
    runs: dict[float, dict[str, float]], lengths: list[float], full_l: float, kind: str
) -> tuple[float, float, float]:
    """Simulation and pair time of one seed at ``full_l`` [s], and the pairs' quadratic share.

    ``a L + b L^2`` through the two lengths (``b >= 0``: nothing grows slower than linearly).
    """
    l1, l2 = lengths
    p1, p2 = runs[l1][f"pairs_{kind}s"], runs[l2][f"pairs_{kind}s"]
    b = max(0.0, (p2 / l2 - p1 / l1) / (l2 - l1))
    a = (p2 - b * l2**2) / l2
    sim = runs[l2][f"simulate_{kind}s"] / l2 * full_l
    pairs = a * full_l + b * full_l**2
    return sim, pairs, b * full_l**2 / max(pairs, 1e-9)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--lengths",
        type=float,
        nargs=2,
        default=[150.0, 300.0],
        help="two map lengths for the extrapolation [m]",
    )
    parser.add_argument("--workers", type=int, default=None, help="processes (default: cores)")
    parser.add_argument("--full", action="store_true", help="also run the full benchmark")
    parser.add_argument(
        "--no-extrapolation", action="store_true", help="with --full: skip the one-seed runs"
    )
    parser.add_argument("--out", default=None, help="with --full: keep its tables here")
    args = parser.parse_args()
    add_rate = bench_floor(np.random.default_rng(0))
    ctx = {**machine_context(), "workers": args.workers or os.cpu_count()}
    ctx["threads"] = os.environ.get("OMP_NUM_THREADS", "default")
    # Issue 24's target: 30 minutes on 2 cores where numpy adds 8.6 Gelem/s, scaled here.
    target = {"target_s": 1800, "target_scaled_s": round(1800 * 8.6e9 / add_rate)}
    target["numpy_add_gelem_per_s"] = round(add_rate / 1e9, 3)
    if not args.no_extrapolation:
        extrapolated(args, ctx, target)
    if args.full:
        full(args, ctx, target)


def extrapolated(args: argparse.Namespace, ctx: dict, target: dict) -> None:
    """The one-seed runs at two lengths and the extrapolation to the full benchmark."""
    runs = {}
    for length in args.lengths:
        runs[length] = one_seed(length, args.workers)
        t = runs[length]
        emit(
            "benchmark_seed_s",
            t["simulate_s"] + t["pairs_s"],
            "s",
            length_m=length,
            seed=0,
            simulate_s=round(t["simulate_s"], 2),
            pairs_s=round(t["pairs_s"], 2),
            cpu_s=round(t["simulate_cpu_s"] + t["pairs_cpu_s"], 2),
            **ctx,
        )
    full_l, n_seeds = FULL.map_length_m, len(FULL.world_seeds)
    for kind, unit in (("", "wall"), ("cpu_", "CPU")):
        sim, pairs, share = extrapolate(runs, args.lengths, full_l, kind)
        emit(
            f"benchmark_full_{kind}s_extrapolated",
            n_seeds * (sim + pairs),
            "s",
            note=f"EXTRAPOLATION of the {unit} time from one seed at two lengths, "
            "not a measurement",
            model="simulate ~ L, pairs ~ a L + b L^2, times the seeds",
            lengths_m=args.lengths,
            full_length_m=full_l,
            seeds=n_seeds,
            simulate_s_per_seed=round(sim, 1),
            pairs_s_per_seed=round(pairs, 1),
            quadratic_share=round(share, 3),
            target_note="wall, 2 cores at numpy add 8.6 Gelem/s; CPU time / cores is the wall "
            "time of an idle machine if the pairs kept every core busy",
            **target,
            **ctx,
        )


def full(args: argparse.Namespace, ctx: dict, target: dict) -> None:
    """The full default benchmark, measured (simulation and pairs), tables kept in ``--out``."""
    from lgpr_eval.report.tables import write_benchmark

    with tempfile.TemporaryDirectory() as tmp:
        t0, c0 = time.perf_counter(), cpu_s()
        results = run_benchmark(
            FULL, RunCache(tmp, keep_in_memory=False), progress=True, workers=args.workers
        )
        wall, cpu = time.perf_counter() - t0, cpu_s() - c0
    if args.out is not None:
        write_benchmark(results, args.out)
    peak = {  # largest resident set of this process and of any worker [GB] (Linux: kB)
        f"peak_rss_gb_{who}": round(resource.getrusage(r).ru_maxrss / 2**20, 2)
        for who, r in (("main", resource.RUSAGE_SELF), ("worker", resource.RUSAGE_CHILDREN))
    }
    emit(
        "benchmark_full_s",
        wall,
        "s",
        cpu_s=round(cpu, 1),
        map_length_m=FULL.map_length_m,
        **peak,
        seeds=list(FULL.world_seeds),
        note="measured: simulation and every pair, 3 km x 3 seeds",
        **target,
        **ctx,
    )


if __name__ == "__main__":
    main()
