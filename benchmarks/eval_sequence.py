"""Accuracy of the sequence localizer per weather, under the paper protocol.

Run from the repository root::

    .venv/bin/python benchmarks/eval_sequence.py --seeds 3 4 5

For every seed it builds the standard suite (600 m straight road, 4 lanes, map
at 15 m/s; no curved world), cuts each run to every 20th scan (the paper's
frames), and scores queries ``sunny`` (``sunny_slow``), ``rainy``, ``snowy``
and ``other_lane`` against the sunny map. Recall@1/5/15 use plain top-K
candidates and a +-5 frame tolerance (paper protocol); every figure is printed
beside its chance level (:func:`localizers.metrics.chance_recall`).

Each result is one JSON line ``{"name", "value", "unit", ...context}``; the
per-seed frames are cached under ``out/eval_sequence/`` (``--rebuild`` to
rebuild after a simulator change). Sections (``--sections``): ``single``
(single-scan recall per descriptor), ``rerank`` (no reranking / default /
paper / reference variant at L = 5, 10, 15, 25, with gate firings),
``adaptive`` (adaptive L against fixed L), ``shift`` (shift-tolerant NCC),
``descriptors`` (sequence recall of each descriptor at L = 10),
``confidence`` (fraction of confident estimates and their precision),
``precision`` (float32 against 16-bit fixed-point line sums at each L, without
and with the default reranking, and how often their best frames agree).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from benchlib.adaptive import AdaptiveConfig, adaptive_match
from benchlib.reference import ReferenceRerankConfig, reference_localize
from numpy.typing import NDArray

from localizers.descriptors.catalog import get_descriptor
from localizers.metrics import PAPER_TOLERANCE_FRAMES, chance_recall, paper_recall_at_k
from localizers.sequence.matching import SequenceMatchConfig, match_sequences
from localizers.sequence.rerank import RerankConfig, rerank_matches
from localizers.sequence.similarity import ncc_matrix, shifted_ncc_matrix

QUERIES = {"sunny": "sunny_slow", "rainy": "rainy", "snowy": "snowy", "other_lane": "other_lane"}
KS = (1, 5, 15)
LENGTHS = (5, 10, 15, 25)
CACHE = Path("out/eval_sequence")


@dataclass
class Frames:
    """One run at the paper's frame step: scans ``(n, C, S)``, positions ``(n,)`` [m]."""

    scans: NDArray[np.float32]
    s: NDArray[np.float64]


def build_frames(seed: int, rebuild: bool, step: int = 20) -> dict[str, Frames]:
    """The map and the four queries of seed ``seed``, every ``step``-th scan (cached)."""
    path = CACHE / f"seed{seed}_step{step}.npz"
    names = ["map", *QUERIES.values()]
    if path.exists() and not rebuild:
        data = np.load(path)
        return {n: Frames(data[f"{n}_scans"], data[f"{n}_s"]) for n in names}
    from lgpr_eval.commands.evaluate import frames
    from lgpr_sim.driving import build_standard_suite
    from lgpr_sim.route import straight_route
    from lgpr_sim.world import WorldConfig

    suite = build_standard_suite(
        WorldConfig(route=straight_route(600.0), lanes=4),
        np.random.default_rng(seed),
        speed=15.0,
        curved=False,
        progress=True,
    )
    out = {}
    for n in names:
        f = frames(suite.runs[n], step)
        out[n] = Frames(f.scans.astype(np.float32), f.s)
    CACHE.mkdir(parents=True, exist_ok=True)
    arrays = {f"{n}_{k}": getattr(f, k) for n, f in out.items() for k in ("scans", "s")}
    np.savez(path, **arrays)
    return out


def emit(name: str, value: float | None, unit: str = "recall", **context: Any) -> None:
    """Print one figure as a JSON line."""
    value = None if value is None else round(float(value), 4)  # None: undefined (no frames)
    print(json.dumps({"name": name, "value": value, "unit": unit, **context}))
    sys.stdout.flush()


def truth_frames(query: Frames, map_: Frames) -> NDArray[np.int64]:
    """Map frame nearest each query frame's true position."""
    from localizers.metrics import nearest_map_indices

    return nearest_map_indices(query.s, map_.s)


def report(
    section: str,
    variant: str,
    weather: str,
    seed: int,
    candidates: NDArray,
    query: Frames,
    map_: Frames,
    **extra: Any,
) -> NDArray[np.float64]:
    """Emit R@1/5/15 of ``candidates`` ``(n, >=15)`` with chance levels; return the recalls."""
    ks = tuple(k for k in KS if k <= candidates.shape[1])
    rec = paper_recall_at_k(candidates, query.s, map_.s, ks=ks)
    for k, r in zip(ks, rec, strict=True):
        emit(
            f"{section}_R@{k}",
            r,
            chance=round(chance_recall(len(map_.s), k, PAPER_TOLERANCE_FRAMES), 4),
            chance_contiguous=round(
                chance_recall(len(map_.s), k, PAPER_TOLERANCE_FRAMES, contiguous=True), 4
            ),
            variant=variant,
            weather=weather,
            seed=seed,
            protocol="paper (every 20th scan, +-5 frames, plain top-K)",
            **extra,
        )
    return rec


_DESCRIPTORS: dict[tuple[int, str], NDArray[np.float32]] = {}


def describe(frames: Frames, descriptor: str) -> NDArray[np.float32]:
    """Descriptors of a run's frames, memoised for the run of the script."""
    key = (id(frames), descriptor)
    if key not in _DESCRIPTORS:
        _DESCRIPTORS[key] = get_descriptor(descriptor).extract(frames.scans)
    return _DESCRIPTORS[key]


def sim_of(query: Frames, map_: Frames, descriptor: str = "raw", shift: int = 0) -> NDArray:
    """Similarity matrix of a query against the map for a descriptor (optionally shifted NCC)."""
    if shift:
        return shifted_ncc_matrix(query.scans, map_.scans, max_shift=shift)
    return ncc_matrix(describe(query, descriptor), describe(map_, descriptor))


def section_single(seed: int, data: dict[str, Frames]) -> None:
    for descriptor in ("raw", "gprHOG", "HOVPS"):
        for weather, qname in QUERIES.items():
            sim = sim_of(data[qname], data["map"], descriptor)
            cands = np.argsort(-sim, axis=1, kind="stable")[:, :15]
            report("single", descriptor, weather, seed, cands, data[qname], data["map"])


def rerank_variants(sim: NDArray, length: int) -> Iterable[tuple[str, NDArray, dict[str, Any]]]:
    """``(name, candidates (n, 15), extra)`` for each reranking variant at one L."""
    cfg = SequenceMatchConfig(dl=length)
    m = match_sequences(sim, cfg)
    yield "none", m.indices, {}
    for name, rcfg in (("default", RerankConfig()), ("paper", RerankConfig.paper())):
        idx, _, diag = rerank_matches(
            m.indices,
            m.scores,
            rcfg,
            speeds=m.speeds,
            distinctness=m.distinctness,
            diagnostics=True,
        )
        yield name, idx, {"gate_firings": diag.gate_firings}
    ref = reference_localize(sim, length, rerank=ReferenceRerankConfig())
    yield "reference", ref.indices, {}
    ref = reference_localize(sim, length, rerank=None)
    yield "reference_norerank", ref.indices, {}


def section_rerank(seed: int, data: dict[str, Frames]) -> None:
    for weather, qname in QUERIES.items():
        sim = sim_of(data[qname], data["map"])
        for length in LENGTHS:
            for name, cands, extra in rerank_variants(sim, length):
                report(
                    "rerank",
                    name,
                    weather,
                    seed,
                    cands,
                    data[qname],
                    data["map"],
                    L=length,
                    **extra,
                )


def section_adaptive(seed: int, data: dict[str, Frames]) -> None:
    for weather, qname in QUERIES.items():
        sim = sim_of(data[qname], data["map"])
        res = adaptive_match(sim, AdaptiveConfig())
        idx, _, diag = rerank_matches(
            res.indices,
            res.scores,
            RerankConfig(),
            speeds=res.speeds,
            distinctness=res.distinctness,
            diagnostics=True,
        )
        mean_l = round(float(res.lengths.mean()), 2)
        report(
            "adaptive",
            "adaptive_L",
            weather,
            seed,
            idx,
            data[qname],
            data["map"],
            mean_L=mean_l,
            gate_firings=diag.gate_firings,
        )


def section_shift(seed: int, data: dict[str, Frames]) -> None:
    for weather, qname in QUERIES.items():
        for shift in (0, 2, 4):
            sim = sim_of(data[qname], data["map"], shift=shift)
            cands = np.argsort(-sim, axis=1, kind="stable")[:, :15]
            report("shift_single", f"shift{shift}", weather, seed, cands, data[qname], data["map"])
            m = match_sequences(sim, SequenceMatchConfig(dl=10))
            idx, _ = rerank_matches(
                m.indices, m.scores, RerankConfig(), speeds=m.speeds, distinctness=m.distinctness
            )
            report("shift_seq", f"shift{shift}", weather, seed, idx, data[qname], data["map"], L=10)


def section_descriptors(seed: int, data: dict[str, Frames]) -> None:
    for descriptor in ("raw", "gprHOG", "HOVPS"):
        for weather, qname in QUERIES.items():
            sim = sim_of(data[qname], data["map"], descriptor)
            m = match_sequences(sim, SequenceMatchConfig(dl=10))
            idx, _ = rerank_matches(
                m.indices, m.scores, RerankConfig(), speeds=m.speeds, distinctness=m.distinctness
            )
            report(
                "descriptor_seq",
                descriptor,
                weather,
                seed,
                m.indices,
                data[qname],
                data["map"],
                L=10,
                rerank="none",
            )
            report(
                "descriptor_seq",
                descriptor,
                weather,
                seed,
                idx,
                data[qname],
                data["map"],
                L=10,
                rerank="default",
            )


def section_confidence(seed: int, data: dict[str, Frames]) -> None:
    from localizers.sequence.localizer import SequenceLocalizer

    m = data["map"]
    loc = SequenceLocalizer(m.scans, m.s, "raw")
    queries = {w: data[q] for w, q in QUERIES.items()}
    dead = Frames(np.zeros_like(data["rainy"].scans), data["rainy"].s)
    queries["dead_radar"] = dead
    for weather, q in queries.items():
        est = loc.localize(q.scans)
        conf = np.array([e.confident for e in est])
        truth = truth_frames(q, m)
        hit = np.abs(np.array([e.index for e in est]) - truth) <= PAPER_TOLERANCE_FRAMES
        precision = float(hit[conf].mean()) if conf.any() else None
        emit("confident_fraction", conf.mean(), "fraction", weather=weather, seed=seed, L=10)
        emit(
            "confident_precision",
            precision,
            "recall",
            weather=weather,
            seed=seed,
            L=10,
            recall_all=round(float(hit.mean()), 4),
            chance=round(chance_recall(len(m.s), 1, PAPER_TOLERANCE_FRAMES), 4),
            protocol="paper (every 20th scan, +-5 frames)",
        )


def section_precision(seed: int, data: dict[str, Frames]) -> None:
    for weather, qname in QUERIES.items():
        sim = sim_of(data[qname], data["map"])
        for length in LENGTHS:
            found = {}
            for precision in ("float32", "fixed16"):
                m = found[precision] = match_sequences(
                    sim, SequenceMatchConfig(dl=length, precision=precision)
                )
                idx, _ = rerank_matches(
                    m.indices,
                    m.scores,
                    RerankConfig(),
                    speeds=m.speeds,
                    distinctness=m.distinctness,
                )
                for rerank, cands in (("none", m.indices), ("default", idx)):
                    report(
                        "precision",
                        precision,
                        weather,
                        seed,
                        cands,
                        data[qname],
                        data["map"],
                        L=length,
                        rerank=rerank,
                    )
            same = found["float32"].indices[:, 0] == found["fixed16"].indices[:, 0]
            emit(
                "precision_top1_agreement",
                same.mean(),
                "fraction",
                weather=weather,
                seed=seed,
                L=length,
            )


SECTIONS = {
    "confidence": section_confidence,
    "single": section_single,
    "rerank": section_rerank,
    "adaptive": section_adaptive,
    "shift": section_shift,
    "descriptors": section_descriptors,
    "precision": section_precision,
}


def summarise(path: Path) -> str:
    """Markdown tables (means over seeds) from this script's JSON lines in ``path``."""
    rows = [json.loads(line) for line in path.read_text().splitlines() if line.startswith("{")]
    groups: dict[tuple, list[float]] = {}
    chance: dict[str, tuple[float, float]] = {}
    for r in rows:
        if "variant" not in r or r["value"] is None or "_R@" not in r["name"]:
            continue
        section, k = r["name"].split("_R@")
        key = (section, r["variant"], r.get("L", "-"), r.get("rerank", "-"), r["weather"], k)
        groups.setdefault(key, []).append(r["value"])
        chance[k] = (r["chance"], r["chance_contiguous"])
    seeds = sorted({r["seed"] for r in rows if "seed" in r})
    levels = ", ".join(f"R@{k} {a:.3f} / {b:.3f}" for k, (a, b) in sorted(chance.items()))
    head = (
        f"Seeds {seeds}; means over seeds; paper protocol (every 20th scan, +-5 frames, "
        f"plain top-K). Chance (random frames / one random run of K frames): {levels}"
    )
    out = [head, ""]
    firings: dict[tuple, list[int]] = {}
    for r in rows:
        if r.get("gate_firings") is not None and r["name"].endswith("_R@1"):
            key = (r["name"].split("_R@")[0], r["variant"], r.get("L", "-"), r["weather"])
            firings.setdefault(key, []).append(r["gate_firings"])
    for section in dict.fromkeys(k[0] for k in groups):
        out += [
            f"### {section}",
            "",
            "| variant | L | rerank | weather | R@1 | R@5 | R@15 | gate firings (per seed) |",
            "|---|---|---|---|---|---|---|---|",
        ]
        keys = sorted(
            {k[1:5] for k in groups if k[0] == section}, key=lambda x: (x[3], str(x[1]), x[0])
        )
        for variant, length, rerank, weather in keys:
            cells = []
            for k in ("1", "5", "15"):
                v = groups.get((section, variant, length, rerank, weather, k))
                cells.append(f"{np.mean(v):.3f}" if v else "-")
            fire = firings.get((section, variant, length, weather), "")
            out.append(
                f"| {variant} | {length} | {rerank} | {weather} | "
                + " | ".join(cells)
                + f" | {fire} |"
            )
        out.append("")
    return "\n".join(out)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[3, 4, 5])
    parser.add_argument("--sections", nargs="+", default=list(SECTIONS), choices=list(SECTIONS))
    parser.add_argument("--rebuild", action="store_true", help="rebuild the cached frames")
    parser.add_argument("--summarise", type=Path, help="print markdown tables of a saved run")
    args = parser.parse_args()
    if args.summarise:
        print(summarise(args.summarise))
        return
    for seed in args.seeds:
        _DESCRIPTORS.clear()
        data = build_frames(seed, args.rebuild)
        emit("map_frames", len(data["map"].s), "frames", seed=seed)
        for section in args.sections:
            SECTIONS[section](seed, data)


if __name__ == "__main__":
    main()
