"""The main job: run the localizers on the standard suite and score them.

This is glue between the simulator (runs with ground truth) and
:mod:`localizers` (which only sees arrays). For every query run of a suite it
reports the paper's single-scan Recall@1 of the raw descriptor (every 20th scan
a frame, +-5 frames; METHOD.md 2 gives the real-world levels), and runs the
sequence localizer and the particle filter through
:func:`lgpr_eval.commands.compare.run_comparison` on frames every ``frame_step`` scans,
from an unknown start, with one kidnapped query.
"""

from __future__ import annotations

import json
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from lgpr_common import (
    ConfigTypeError,
    FromDictMixin,
    check_choice,
    check_int,
    check_positive,
    config_to_dict,
)
from lgpr_common.progress import progress_bar
from lgpr_eval.core.protocols import Frames, cut_frames
from lgpr_sim.run import Run


@dataclass(frozen=True)
class EvaluationConfig(FromDictMixin):
    """How the suite is scored.

    Attributes
    ----------
    frame_step : int
        Localizers see every ``frame_step``-th scan (odometry summed in between).
    tolerance_m : float
        A fix counts as correct within this along-track distance [m].
    descriptor : str
        Registered descriptor name used by both localizers.
    kidnap_query : str
        Query run that is also run with a kidnapping (empty: none).
    paper_step : int
        Frame step of the paper's protocol (every 20th scan).
    """

    frame_step: int = 5
    tolerance_m: float = 2.0
    descriptor: str = "raw"
    kidnap_query: str = "sunny_slow"
    paper_step: int = 20

    def __post_init__(self) -> None:
        from localizers.descriptors.catalog import available_descriptors

        check_int("frame_step", self.frame_step, lo=1)
        check_int("paper_step", self.paper_step, lo=1)
        check_positive("tolerance_m [m]", self.tolerance_m)
        check_choice("descriptor", self.descriptor, available_descriptors())
        if not isinstance(self.kidnap_query, str):
            raise ConfigTypeError(
                f"kidnap_query must be a run name (str), got {self.kidnap_query!r}"
            )


def frames(run: Run, step: int) -> Frames:
    """Every ``step``-th scan of ``run``, with the odometry between frames summed
    (:func:`lgpr_eval.core.protocols.cut_frames` at scans ``0, step, 2 step, ...``)."""
    check_int("step", step, lo=1)
    return cut_frames(run, np.arange(0, run.n_scans, step))


#: Single-scan Recall@1 of the raw descriptor on GROUNDED, map on a sunny day (METHOD.md 2).
PAPER_RAW_RECALL = {"sunny": 0.78, "snowy": 0.15, "rainy": 0.17, "other_lane": 0.08}


def single_scan_descriptors() -> tuple[str, ...]:
    """The descriptors of the single-scan table: every registered one, in the paper's
    row order (:func:`lgpr_eval.core.methods.default_descriptors`)."""
    from lgpr_eval.core.methods import default_descriptors

    return default_descriptors()


def single_scan_recall(
    map_run: Run, query_run: Run, step: int = 20, descriptor: str = "raw"
) -> float:
    """Paper protocol Recall@1 of one descriptor, one scan against one scan.

    Every ``step``-th scan of both runs is a frame; a query frame is found when its
    best map frame lies within +-5 frames of the map frame nearest its true position.
    """
    from localizers.descriptors.catalog import get_descriptor
    from localizers.metrics import paper_recall_at_k
    from localizers.sequence.similarity import ncc_matrix

    m, q = frames(map_run, step), frames(query_run, step)
    desc = get_descriptor(descriptor)
    sim = ncc_matrix(desc.extract(q.scans), desc.extract(m.scans))
    best = np.argmax(sim, axis=1)[:, None]
    return float(paper_recall_at_k(best, q.s, m.s, ks=(1,))[0])


def evaluate_suite(
    runs: dict[str, Run],
    map_of: dict[str, str],
    config: EvaluationConfig,
    rng: np.random.Generator,
    *,
    progress: bool = False,
) -> dict[str, Any]:
    """Score every query of a suite; returns JSON-ready figures and the comparison results."""
    from lgpr_eval.commands.compare import run_comparison

    table: dict[str, Any] = {"config": config_to_dict(config), "queries": {}}
    results = {}
    descriptors = single_scan_descriptors()
    jobs = [(q, m, None) for q, m in map_of.items()]
    if config.kidnap_query in map_of:
        jobs.append((config.kidnap_query, map_of[config.kidnap_query], "kidnap"))
    # One generator per query, from one draw of ``rng`` and the query's name: a query's
    # numbers depend on the seed and its own runs only, not on which queries come before
    # it (their localizers' data-dependent draws) or whether they are there at all.
    root = int(rng.integers(0, 2**63 - 1))
    query_rngs = {
        job: np.random.default_rng([root, zlib.crc32(f"{job[0]}/{job[2]}".encode())])
        for job in jobs
    }
    overall = progress_bar(jobs, progress=progress, default="compare", overall=True, unit="query")
    for query, map_name, mode in overall:
        m = frames(runs[map_name], config.frame_step)
        q = frames(runs[query], config.frame_step)
        kidnap_at = kidnap_to = None
        if mode == "kidnap":
            kidnap_at, kidnap_to = len(q.s) // 2, len(q.s) // 8
        name = query if mode is None else f"{query}_kidnapped"
        overall.set_postfix_str(name, refresh=False)
        res = run_comparison(
            m.scans,
            m.s,
            q.scans,
            q.odometry,
            q.s,
            scan_period_s=q.period_s,
            rng=query_rngs[query, map_name, mode],
            tolerance_m=config.tolerance_m,
            kidnap_at=kidnap_at,
            kidnap_to=kidnap_to or 0,
            descriptor=config.descriptor,
            query_true_lateral=q.u,
            map_lateral=m.u,
            progress=name if progress else False,
            scans_per_frame=config.frame_step,
        )
        results[name] = res
        entry: dict[str, Any] = {"map": map_name, "frames": len(q.s)}
        if mode is None:
            entry["paper_single_scan_recall_at_1"] = {
                d: single_scan_recall(runs[map_name], runs[query], config.paper_step, d)
                for d in descriptors
            }
        entry["localizers"] = {row["localizer"]: row for row in res.rows()}
        table["queries"][name] = entry
    return {"table": table, "results": results}


def write_evaluation(evaluation: dict[str, Any], out: str | Path) -> dict[str, Path]:
    """Write ``summary.json`` and the comparison table and figures under ``out``."""
    from lgpr_eval.commands.compare import write_comparison_report

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = write_comparison_report(evaluation["results"], out)
    queries = evaluation["table"]["queries"].values()
    recalls = [
        q["paper_single_scan_recall_at_1"] for q in queries if "paper_single_scan_recall_at_1" in q
    ]
    descriptors = list(recalls[0]) if recalls else []
    lines = [
        "# Single-scan Recall@1, paper protocol (every 20th scan a frame, +-5 frames)",
        "",
        "| query | " + " | ".join(descriptors) + " | paper, raw on GROUNDED |",
        "|---|" + "---|" * (len(descriptors) + 1),
    ]
    for name, q in evaluation["table"]["queries"].items():
        recall = q.get("paper_single_scan_recall_at_1")
        if recall is None:
            continue
        cells = [f"{recall[d]:.2f}" for d in descriptors]
        paper = PAPER_RAW_RECALL.get("sunny" if name.startswith("sunny") else name)
        lines.append(f"| {name} | " + " | ".join(cells) + f" | {paper if paper else '-'} |")
    paths["single_scan"] = out / "single_scan.md"
    paths["single_scan"].write_text("\n".join(lines) + "\n")
    summary = out / "summary.json"
    summary.write_text(json.dumps(evaluation["table"], indent=1, sort_keys=True, default=float))
    paths["summary"] = summary
    return paths
