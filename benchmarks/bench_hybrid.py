"""Latency of one streaming update of the hybrid localizer beside one NCC row; JSON lines.

10,000-frame map of 400-value raw descriptors (``(4, 100)`` scans, 0.1 m apart),
2,000 particles, the map of ``bench_localizers.py``'s ``stream_update_ms``.
One hybrid update is: the filter's prediction and exact measurement of the
map frames its particles touch, the matcher's similarity row of the centred
query descriptor against the whole map (in the map's top ``row_dim`` principal
directions, the default 256 of these 400 dimensions), the streaming sequence
matcher's line sums and top-K, the filter's weights, estimate and resampling,
and the proposal. It includes ``update``'s input
checks and the (trivial) raw descriptor. Prints:

- ``cpu``: CPU model, the SIMD extensions numpy dispatches to, cores;
- ``numpy_add_gelem_per_s`` / ``seq_match_10000_floor_s`` (the floor, from
  ``bench_localizers.py``), ``stream_ncc_row_ms`` and ``stream_update_ms``
  (the sequence localizer, same helpers, same run);
- ``hybrid_update_ms``: median of 500 updates after 100 warm-up ones, phase
  ``tracking`` (started at the truth) and ``lost`` (unknown start: the first
  60 updates, particles spread), with the p95 and the ratio to
  ``stream_ncc_row_ms`` (issue 23's target: at most 2.3); also the 10th
  percentiles and their ratio (on a loaded machine the longer hybrid update
  is pre-empted more often than the short row; read both with the load);
- ``pf_update_ms``: the plain particle filter on the same map and query.

Run from the repository root: ``python benchmarks/bench_hybrid.py``. BLAS is
single-threaded unless ``OPENBLAS_NUM_THREADS`` etc. are set before the run.
The machine is shared: compare the figures of one run as ratios.
"""

from __future__ import annotations

import json
import os
import platform
import sys
import time
from pathlib import Path

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")  # before numpy loads its BLAS

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_localizers import bench_floor, emit  # noqa: E402

from localizers import (  # noqa: E402
    HybridConfig,
    HybridLocalizer,
    ParticleFilterConfig,
    ParticleFilterLocalizer,
    SequenceLocalizer,
    hybrid_filter,
)

N_MAP, SHAPE, FRAME_M = 10_000, (4, 100), 0.1
N_PARTICLES = 2_000
WARM, TIMED, LOST = 100, 500, 60


def cpu_context() -> dict[str, object]:
    """CPU model, the SIMD extensions numpy was built for and found, core count."""
    model = platform.processor() or "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    try:
        from numpy._core._multiarray_umath import __cpu_features__ as features
    except ImportError:  # numpy < 2
        from numpy.core._multiarray_umath import __cpu_features__ as features
    names = ("SSE42", "AVX2", "FMA3", "AVX512F", "AVX512_SKX", "ASIMD")
    simd = [k for k in names if features.get(k)]
    return {"cpu_model": model, "simd": simd, "cpus": os.cpu_count()}


def timed_updates(loc, scans: np.ndarray, odo: np.ndarray) -> np.ndarray:
    """Wall time of each update [ms]."""
    out = np.empty(len(scans))
    for i in range(len(scans)):
        t = time.perf_counter()
        loc.update(scans[i], odo[i])
        out[i] = (time.perf_counter() - t) * 1e3
    return out


def ncc_row_ms(loc: SequenceLocalizer, desc: np.ndarray) -> np.ndarray:
    """Times of the sequence localizer's NCC row over the map, one per descriptor [ms]."""
    times = []
    for d in desc:
        t = time.perf_counter()
        loc.descriptor_row(d)
        times.append(time.perf_counter() - t)
    return np.array(times) * 1e3


def main() -> None:
    print(json.dumps({"name": "cpu", **cpu_context()}), flush=True)
    rng = np.random.default_rng(0)
    bench_floor(rng)
    map_scans = rng.normal(size=(N_MAP, *SHAPE)).astype(np.float32)
    positions = np.arange(N_MAP) * FRAME_M
    truth = 2000 + np.arange(WARM + TIMED)
    query = map_scans[truth] + rng.normal(size=(len(truth), *SHAPE)).astype(np.float32)
    odo = np.zeros((len(truth), 2))
    odo[1:, 0] = FRAME_M
    seq = SequenceLocalizer(map_scans, positions, "raw")
    rows = ncc_row_ms(seq, seq.descriptor.extract(query[WARM:]))
    row_ms, row_p10 = float(np.median(rows)), float(np.percentile(rows, 10))
    emit(
        "stream_ncc_row_ms",
        row_ms,
        "ms",
        n_map=N_MAP,
        descriptor_dim=400,
        p10_ms=round(row_p10, 4),
        map_mb=round(seq._map_std.nbytes / 2**20, 1),
    )
    seq.reset()
    for d in seq.descriptor.extract(query[:WARM]):
        seq.update_descriptor(d)
    seq_ms = timed_updates_seq(seq, seq.descriptor.extract(query[WARM:]))
    emit("stream_update_ms", float(np.median(seq_ms)), "ms", n_map=N_MAP, descriptor_dim=400)
    context = {
        "n_map": N_MAP,
        "descriptor_dim": 400,
        "n_particles": N_PARTICLES,
        "blas_threads": os.environ["OPENBLAS_NUM_THREADS"],
    }
    pf_cfg = ParticleFilterConfig(n_particles=N_PARTICLES)
    hybrid_cfg = HybridConfig(particle_filter=hybrid_filter(n_particles=N_PARTICLES))
    hybrid = HybridLocalizer(map_scans, positions, hybrid_cfg, rng=np.random.default_rng(1))
    pf = ParticleFilterLocalizer(map_scans, positions, pf_cfg, rng=np.random.default_rng(1))
    for name, loc in (("hybrid_update_ms", hybrid), ("pf_update_ms", pf)):
        loc.set_start(np.random.default_rng(2), None, None)
        loc.reset()
        lost = timed_updates(loc, query[:LOST], odo[:LOST])
        loc.set_start(np.random.default_rng(2), float(positions[truth[0]]), 1.0)
        loc.reset()
        ms = timed_updates(loc, query, odo)[WARM:]
        for phase, t in (("tracking", ms), ("lost", lost)):
            median = float(np.median(t))
            p95 = round(float(np.percentile(t, 95)), 4)
            p10 = float(np.percentile(t, 10))
            ratio, ratio_p10 = round(median / row_ms, 3), round(p10 / row_p10, 3)
            emit(
                name,
                median,
                "ms",
                phase=phase,
                p95_ms=p95,
                p10_ms=round(p10, 4),
                ratio_to_ncc_row=ratio,
                p10_ratio_to_ncc_row=ratio_p10,
                target_ratio=2.3,
                **context,
            )


def timed_updates_seq(loc: SequenceLocalizer, desc: np.ndarray) -> np.ndarray:
    """Wall time of each streaming update of the sequence localizer from descriptors [ms]."""
    out = np.empty(len(desc))
    for i, d in enumerate(desc):
        t = time.perf_counter()
        loc.update_descriptor(d)
        out[i] = (time.perf_counter() - t) * 1e3
    return out


if __name__ == "__main__":
    main()
