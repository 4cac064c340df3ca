"""Speed of the sequence-localizer stack; prints one JSON object per line per figure.

Run from the repository root: ``.venv/bin/python benchmarks/bench_localizers.py``
(``--quick`` runs the reference loop on a tenth of the queries and scales it).

Figures
-------
- ``ncc_vs_gemm_ratio``: NCC similarity (standardise + blocked float32 product)
  over a bare float32 matrix product of the same shape, 10,000 x 10,000 frames
  of 400 values; median over 9 interleaved pairs of the per-pair ratio.
  Target: <= 1.1.
- ``l1_matrix_speedup``: SeqSLAM's L1 difference matrix, 800 x 12,000 frames of 512
  values (a 3 km map's block of queries): the broadcast and ``mean`` it replaced
  over :func:`~localizers.sequence.similarity.l1_distance_matrix`, which adds the
  same terms in numpy's pairwise order as contiguous vector steps; median of 3
  interleaved pairs, with ``same_bits`` (the two results compared).
- ``seq_match_10000_s``: batch (all-query) sequence matching, 10,000 x 10,000,
  dl 10, V 0.6-1.4 (step 0.1), plain top-15, with distinctness; median of 3
  passes, one thread (``seq_match_10000_s_2threads``: two). Target: < 1 s.
  Float32 line sums (the default, bit-identical to the streaming matcher).
- ``seq_match_10000_fixed16_s``: the same with ``precision="fixed16"``
  (16-bit fixed-point line sums, :mod:`localizers.sequence.fixed_point`), one thread
  (``..._2threads``: two). Beside it, on the same matrix:
  ``fixed16_top1_agreement`` (queries whose best frame is float32's) and
  ``fixed16_max_score_error_steps`` (largest top-1 score difference where
  they agree, in grid steps; at most 0.5 by construction). The benchmark
  matrix is uniform noise, the worst case for near-ties.
- ``seq_match_5000_s``: the same at 5,000 x 5,000 (median of 3).
- ``seq_match_10000_floor_s``: the element operations of the line sums
  (:mod:`localizers.sequence.line_sums`, per query row) at this machine's measured
  numpy add speed (``numpy_add_gelem_per_s``): the floor of this numpy
  implementation on one thread (its Python and candidate work come on top).
- ``seq_speedup_vs_loop_1000``: reference per-query, per-start Python loop over
  the vectorised matcher at 1,000 x 1,000.
- ``stream_update_ms``: one streaming update (NCC row against the map, ring
  buffer, line search, top-15, reranking) on a 10,000-frame map of 400-value
  descriptors, excluding descriptor extraction; mean and median of 500
  updates. Target: < 1 ms. ``stream_ncc_row_ms``: the NCC row alone (one
  pass over the 16 MB standardised map: the memory-bound floor of an update).
- ``gprhog_extract_ms_per_scan``: gprHOG of 11 x 369 scans (vectorised).

The machine these run on is shared: compare figures from one run, and read
the ``min_s``/``max_s`` context beside each median.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from collections.abc import Callable

import numpy as np
from benchlib.machine import machine_context
from numpy.typing import NDArray

from localizers.descriptors.catalog import get_descriptor
from localizers.sequence.fixed_point import FixedPoint, value_range
from localizers.sequence.localizer import SequenceLocalizer
from localizers.sequence.matching import SequenceMatchConfig, match_sequences, match_sequences_loop
from localizers.sequence.rerank import RerankConfig
from localizers.sequence.similarity import (
    DEFAULT_MAX_BYTES,
    _l1_broadcast,
    l1_distance_matrix,
    ncc_matrix,
)


def emit(name: str, value: float, unit: str, **context: object) -> None:
    """Print one figure as a JSON line, with the machine it was measured on."""
    record = {
        "name": name,
        "value": round(float(value), 4),
        "unit": unit,
        **machine_context(),  # CPU model, SIMD level, cores, load (the caller's win)
        **context,
    }
    record.update(cpus=os.cpu_count(), numpy=np.__version__)
    print(json.dumps(record))
    sys.stdout.flush()


def times_of(fn: Callable[[], object], repeats: int) -> list[float]:
    """Wall times of ``repeats`` calls [s]."""
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return times


def best_time(fn: Callable[[], object], repeats: int) -> float:
    """Smallest wall time of ``repeats`` calls [s]."""
    return min(times_of(fn, repeats))


def interleaved(
    first: Callable[[], object], second: Callable[[], object], pairs: int
) -> tuple[NDArray, NDArray]:
    """Wall times [s] of ``pairs`` alternating calls of ``first`` and ``second``, so that
    both see the same machine load."""
    times = np.array([[best_time(first, 1), best_time(second, 1)] for _ in range(pairs)])
    return times[:, 0], times[:, 1]


def ratio_context(ratios: NDArray) -> dict[str, float]:
    """The spread printed beside a median ratio."""
    return {"min_ratio": round(float(ratios.min()), 4), "max_ratio": round(float(ratios.max()), 4)}


def bench_ncc(rng: np.random.Generator) -> None:
    n, dim = 10_000, 400
    q = rng.normal(size=(n, dim)).astype(np.float32)
    m = rng.normal(size=(n, dim)).astype(np.float32)
    out = np.empty((n, n), np.float32)
    gemm, ncc = interleaved(
        lambda: np.matmul(q, m.T, out=out), lambda: ncc_matrix(q, m, out=out), 9
    )
    ratios = ncc / gemm
    emit(
        "ncc_vs_gemm_ratio",
        float(np.median(ratios)),
        "ratio",
        ncc_s=round(float(np.median(ncc)), 4),
        gemm_s=round(float(np.median(gemm)), 4),
        **ratio_context(ratios),
        shape=[n, n, dim],
        target="<= 1.1",
    )


def bench_l1(rng: np.random.Generator) -> None:
    """SeqSLAM's L1 matrix: the pairwise-order vector sum against the broadcast + mean it
    reproduces bit for bit (``_l1_broadcast`` over every query row, the code before)."""
    n_q, n_map, dim = 800, 12_000, 512
    q = rng.normal(size=(n_q, dim)).astype(np.float32)
    m = rng.normal(size=(n_map, dim)).astype(np.float32)
    out = np.empty((n_q, n_map), np.float32)
    old, new = interleaved(
        lambda: _l1_broadcast(q, m, DEFAULT_MAX_BYTES, out), lambda: l1_distance_matrix(q, m), 3
    )
    same = bool(np.array_equal(l1_distance_matrix(q, m), _l1_broadcast(q, m, 2**28, out)))
    ratios = old / new
    emit(
        "l1_matrix_speedup",
        float(np.median(ratios)),
        "ratio",
        new_s=round(float(np.median(new)), 4),
        broadcast_mean_s=round(float(np.median(old)), 4),
        new_gelem_per_s=round(n_q * n_map * dim / float(np.median(new)) / 1e9, 3),
        **ratio_context(ratios),
        same_bits=same,
        shape=[n_q, n_map, dim],
    )


def bench_sequence(rng: np.random.Generator, quick: bool) -> None:
    cfg = SequenceMatchConfig(dl=10, v_min=0.6, v_max=1.4, v_step=0.1, top_k=15)
    runs = (
        (10_000, 1, "float32"),
        (10_000, 2, "float32"),
        (10_000, 1, "fixed16"),
        (10_000, 2, "fixed16"),
        (5000, 1, "float32"),
    )
    big = rng.uniform(-1, 1, size=(10_000, 10_000)).astype(np.float32)
    found: dict[str, object] = {}
    for n, threads, precision in runs:
        s = big if n == len(big) else np.ascontiguousarray(big[:n, :n])
        c = cfg.replace(threads=threads, precision=precision)
        t = times_of(lambda s=s, c=c, p=precision: found.__setitem__(p, match_sequences(s, c)), 3)
        name = f"seq_match_{n}" + ("_fixed16" if precision == "fixed16" else "") + "_s"
        emit(
            name + ("" if threads == 1 else f"_{threads}threads"),
            float(np.median(t)),
            "s",
            min_s=round(min(t), 4),
            max_s=round(max(t), 4),
            shape=[n, n],
            dl=cfg.dl,
            n_speeds=len(cfg.speeds),
            top_k=cfg.top_k,
            nms_radius=cfg.nms_radius,
            threads=threads,
            precision=precision,
            block_rows=c.rows_per_block,
            target="< 1" if n == 10_000 else "-",
        )
        if n == 10_000 and threads == 1 and precision == "fixed16":
            exact = match_sequences(big, cfg)
            fixed = found["fixed16"]
            same = exact.indices[:, 0] == fixed.indices[:, 0]
            step = FixedPoint.for_range(*value_range(big), cfg.dl).step
            err = np.abs(exact.scores[same, 0] - fixed.scores[same, 0]).max(initial=0.0) / step
            emit(
                "fixed16_top1_agreement",
                float(same.mean()),
                "fraction",
                queries=int(n),
                matrix="uniform [-1, 1] noise",
            )
            emit("fixed16_max_score_error_steps", float(err), "steps", step=step)
    s = big[:1000, :1000].copy()
    fast = best_time(lambda: match_sequences(s, cfg), 3)
    rows = 100 if quick else 1000
    t = time.perf_counter()
    match_sequences_loop(s[:rows], cfg, progress=True)
    loop = (time.perf_counter() - t) * (1000 / rows)
    emit(
        "seq_speedup_vs_loop_1000",
        loop / fast,
        "x",
        loop_s=round(loop, 3),
        vectorised_s=round(fast, 4),
        loop_extrapolated=quick,
    )


def bench_floor(rng: np.random.Generator) -> float:
    """What the batch matcher's element operations cost at numpy's add speed here;
    returns the add rate [elements/s]."""
    from localizers.sequence.line_sums import TILE, _aligned, _program

    cfg = SequenceMatchConfig()
    n, rows = 10_000, cfg.rows_per_block
    key = tuple(tuple(int(x) for x in r) for r in cfg.offsets())
    prog = _program(key, cfg.position_in_window, rows, TILE, -1)
    per_tile = sum(op[3].size for op in prog.ops) + prog.leaf.size + prog.best.size
    per_row = per_tile * (n / TILE) / rows  # element operations per query row
    size = prog.leaf_rows.size  # one tile's leaf: an L2-sized array, aligned like the program's
    a, b, c = (_aligned(size, 1.0, np.dtype(np.float32)) for _ in range(3))
    t = np.median(times_of(lambda: [np.add(a, b, out=c) for _ in range(500)], 5)) / 500
    rate = a.size / t
    emit("numpy_add_gelem_per_s", rate / 1e9, "Gelem/s", elements=int(a.size))
    emit(
        "seq_match_10000_floor_s",
        n * per_row / rate,
        "s",
        element_ops_per_query_row=round(per_row),
        tile=TILE,
        note="element operations of the line sums alone at that add speed, one thread",
    )
    return float(rate)


def bench_stream(rng: np.random.Generator) -> None:
    n_map, shape = 10_000, (4, 100)  # raw descriptor of 400 values
    map_scans = rng.normal(size=(n_map, *shape)).astype(np.float32)
    loc = SequenceLocalizer(
        map_scans, np.arange(n_map) * 0.1, "raw", SequenceMatchConfig(), RerankConfig()
    )
    truth = 2000 + np.arange(600)
    query = map_scans[truth] + rng.normal(size=(600, *shape)).astype(np.float32)
    # (600 updates: 100 warm-up, 500 timed)
    desc = loc.descriptor.extract(query)
    for d in desc[:100]:  # warm-up, fills the ring buffer and the reranker history
        loc.update_descriptor(d)
    times = []
    for d in desc[100:600]:
        t = time.perf_counter()
        loc.update_descriptor(d)
        times.append(time.perf_counter() - t)
    ms = np.array(times) * 1e3
    row = []
    for d in desc[100:600]:
        t = time.perf_counter()
        loc.descriptor_row(d)
        row.append(time.perf_counter() - t)
    emit(
        "stream_ncc_row_ms",
        float(np.median(row) * 1e3),
        "ms",
        map_mb=round(loc.map_descriptors.astype(np.float32).nbytes / 2**20, 1),
        n_map=n_map,
        descriptor_dim=400,
    )
    emit(
        "stream_update_ms",
        float(np.median(ms)),
        "ms",
        mean_ms=round(float(np.mean(ms)), 4),
        p95_ms=round(float(np.percentile(ms, 95)), 4),
        n_map=n_map,
        descriptor_dim=400,
        target="< 1",
    )


def bench_gprhog(rng: np.random.Generator) -> None:
    scans = rng.normal(size=(1000, 11, 369)).astype(np.float32)
    desc = get_descriptor("gprHOG")
    t = times_of(lambda: desc.extract(scans), 3)
    emit(
        "gprhog_extract_ms_per_scan",
        float(np.median(t)) / len(scans) * 1e3,
        "ms",
        n_scans=len(scans),
        min_s=round(min(t), 4),
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="extrapolate the reference loop")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    bench_ncc(rng)
    bench_l1(rng)
    bench_sequence(rng, args.quick)
    bench_floor(rng)
    bench_stream(rng)
    bench_gprhog(rng)


if __name__ == "__main__":
    main()
