"""The benchmark's outputs: Table A and B (Markdown and CSV), errors, kidnapping, figures.

Every table says which protocol made it, the map's frame spacing and the
tolerance in metres, and carries a chance row. Cells are the mean over world
seeds with the range (min-max) in brackets when there are several.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path
from typing import Any

import numpy as np

from lgpr_eval.core.protocols import CHALLENGES, KS

Results = dict[str, Any]


def _seeds(results: Results) -> list[str]:
    return list(results["seeds"])


def _agg(values: list[float]) -> tuple[float, float, float]:
    a = np.asarray(values, np.float64)
    return float(a.mean()), float(a.min()), float(a.max())


def _cell(values: list[float], digits: int = 2) -> str:
    mean, lo, hi = _agg(values)
    text, low, high = (f"{v:.{digits}f}" for v in (mean, lo, hi))
    return text if low == high else f"{text} ({low}-{high})"


def _header(results: Results, protocol: str) -> list[str]:
    entries = [results["seeds"][s][protocol] for s in _seeds(results)]
    spacing = _agg([e["map_frame_spacing_m"] for e in entries])[0]
    tol = _agg([e["tolerance_frames_m"] for e in entries])[0]
    n = _agg([e["map_frames"] for e in entries])[0]
    done = ""
    if results.get("partial"):
        wanted = ", ".join(str(x) for x in results["config"]["world_seeds"])
        done = f"PARTIAL: only the seeds finished so far (of {wanted}). "
    return [
        f"{done}Protocol: {entries[0]['protocol']}. Map frames {n:.0f}, "
        f"frame spacing {spacing:.2f} m, "
        f"so the tolerance is +-{tol:.2f} m. Metric columns: within "
        f"{entries[0]['tolerance_m']:g} m of the true position. "
        f"World seeds {', '.join(_seeds(results))}: mean (min-max).",
    ]


def _methods(results: Results, protocol: str) -> list[str]:
    first = results["seeds"][_seeds(results)[0]][protocol]["challenges"][CHALLENGES[0]]
    return list(first["methods"])


def _values(results: Results, protocol: str, ch: str, method: str, key: str, k: int) -> list:
    return [
        results["seeds"][s][protocol]["challenges"][ch]["methods"][method][key][k - 1]
        for s in _seeds(results)
    ]


def _chance(results: Results, protocol: str, key: str, k: int) -> list[float]:
    return [results["seeds"][s][protocol]["chance"][key][k - 1] for s in _seeds(results)]


def table_a(results: Results, protocol: str, key: str = "recall_frames") -> tuple[list, list]:
    """Rows (label + cells) and header of Table A: methods x (challenge, R@K)."""
    head = ["method"] + [f"{ch} R@{k}" for ch in CHALLENGES for k in KS]
    rows = []
    for method in _methods(results, protocol):
        cells = [
            _cell(_values(results, protocol, ch, method, key, k)) for ch in CHALLENGES for k in KS
        ]
        rows.append([method, *cells])
    kind = key.split("_")[1]
    for label, suffix in (
        ("K random frames", ""),
        ("random place + K-1 neighbours", "_contiguous"),
    ):
        chance = [_cell(_chance(results, protocol, kind + suffix, k), 3) for k in KS]
        rows.append([f"chance ({label})", *(chance * len(CHALLENGES))])
    return head, rows


def table_b(results: Results, protocol: str) -> tuple[list, list]:
    """Rows of Table B: sequence length with/without reranking x challenge R@1 (raw)."""
    first = results["seeds"][_seeds(results)[0]][protocol]["challenges"][CHALLENGES[0]]
    head = ["raw, sequence", *CHALLENGES]
    rows = []
    for variant in first["table_b"]:
        cells = [
            _cell(
                [
                    results["seeds"][s][protocol]["challenges"][ch]["table_b"][variant][
                        "recall_frames"
                    ][0]
                    for s in _seeds(results)
                ]
            )
            for ch in CHALLENGES
        ]
        rows.append([variant, *cells])
    rows.append(["chance", *[_cell(_chance(results, protocol, "frames", 1), 3)] * len(CHALLENGES)])
    return head, rows


def errors_table(results: Results, protocol: str) -> tuple[list, list]:
    """Median absolute along- and across-track errors [m] per method and challenge."""
    head = ["method"] + [f"{ch} {a}" for ch in CHALLENGES for a in ("along m", "across m")]
    rows = []
    for method in _methods(results, protocol):
        cells = []
        for ch in CHALLENGES:
            for a in ("along_median_abs_m", "across_median_abs_m"):
                vals = [
                    results["seeds"][s][protocol]["challenges"][ch]["methods"][method][a]
                    for s in _seeds(results)
                ]
                cells.append(_cell(vals))
        rows.append([method, *cells])
    return head, rows


def kidnapped_table(results: Results) -> tuple[list, list]:
    """Recovery after the kidnapping per localizer: frames, scans, seconds, metres."""
    head = ["localizer", "recovered (seeds)", "frames", "scans", "seconds", "metres (odometry)"]
    seeds = _seeds(results)
    first = results["seeds"][seeds[0]]["kidnapped"]["localizers"]
    rows = []
    for name in first:
        per = [results["seeds"][s]["kidnapped"]["localizers"][name] for s in seeds]
        ok = [p for p in per if p["recovered"]]
        cells = [f"{len(ok)}/{len(per)}"]
        for key in ("frames", "scans", "seconds", "metres"):
            cells.append(_cell([p[key] for p in ok], 1) if ok else "not recovered")
        rows.append([name, *cells])
    return head, rows


def _markdown(title: str, notes: list[str], head: list, rows: list) -> str:
    lines = [f"## {title}", "", *notes, ""]
    lines.append("| " + " | ".join(head) + " |")
    lines.append("|" + "---|" * len(head))
    lines += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(lines) + "\n"


def _csv(path: Path, head: list, rows: list) -> Path:
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(head)
        w.writerows(rows)
    return path


def plot_recall_curves(results: Results, protocol: str, path: Path) -> Path:
    """Recall@K (K = 1..15, frame tolerance) per method, one panel per challenge."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    methods = _methods(results, protocol)
    fig = Figure(figsize=(15, 8.5), constrained_layout=True)
    FigureCanvasAgg(fig)
    axes = fig.subplots(2, 3, sharex=True, sharey=True).ravel()
    ks = np.arange(1, 16)
    cmap = _colours(len(methods))
    for ax, ch in zip(axes, CHALLENGES, strict=True):
        for i, method in enumerate(methods):
            curve = np.mean(
                [
                    results["seeds"][s][protocol]["challenges"][ch]["methods"][method][
                        "recall_frames"
                    ]
                    for s in _seeds(results)
                ],
                axis=0,
            )
            # single scans dashed, sequences thin, the streaming localizers (SeqSLAM, the
            # particle filters, the hybrid, any other registered one) thick
            single, seq = method.endswith(" single"), " seq " in method
            style, lw = ("--", 1.3) if single else ("-", 1.3) if seq else ("-", 2.4)
            ax.plot(ks, curve, style, color=cmap[i], lw=lw, label=method)
        chance = np.mean(
            [results["seeds"][s][protocol]["chance"]["frames"] for s in _seeds(results)], axis=0
        )
        ax.plot(ks, chance, ":", color="black", lw=1.5, label="chance (K random frames)")
        contiguous = np.mean(
            [results["seeds"][s][protocol]["chance"]["frames_contiguous"] for s in _seeds(results)],
            axis=0,
        )
        ax.plot(ks, contiguous, "-.", color="grey", lw=1.2, label="chance (place + neighbours)")
        ax.set_title(ch)
        ax.set_ylim(0, 1.02)
        ax.grid(alpha=0.3)
    for ax in axes[3:]:
        ax.set_xlabel("K (candidates)")
    for ax in axes[::3]:
        ax.set_ylabel("Recall@K")
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside right center", fontsize=8)
    note = _header(results, protocol)[0].split(". Metric")[0]
    fig.suptitle(f"Recall@K, mean over world seeds. {note}", fontsize=10)
    fig.savefig(path, dpi=100)
    return path


def _colours(n: int) -> list:
    from matplotlib import colormaps

    cmap = colormaps["tab20"]
    return [cmap(i % 20) for i in range(n)]


def write_benchmark(results: Results, out: str | Path) -> dict[str, Any]:
    """Write every table, figure and ``benchmark.json`` under ``out``; returns the paths."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths: dict[str, Any] = {}
    text: list[str] = []
    protocols = [p for p in results["config"]["protocols"]]
    for p in protocols:
        notes = _header(results, p)
        for key, label in (
            ("recall_frames", "frame tolerance"),
            ("recall_metric", "metric tolerance"),
        ):
            head, rows = table_a(results, p, key)
            suffix = "" if key == "recall_frames" else "_metric"
            md = _markdown(f"Table A, {p} protocol, {label}", notes, head, rows)
            (out / f"table_a_{p}{suffix}.md").write_text(md)
            paths[f"table_a_{p}{suffix}"] = _csv(out / f"table_a_{p}{suffix}.csv", head, rows)
            text.append(md)
        head, rows = table_b(results, p)
        md = _markdown(f"Table B, {p} protocol: Recall@1 (raw descriptor)", notes, head, rows)
        (out / f"table_b_{p}.md").write_text(md)
        paths[f"table_b_{p}"] = _csv(out / f"table_b_{p}.csv", head, rows)
        text.append(md)
        head, rows = errors_table(results, p)
        md = _markdown(f"Median absolute errors [m], {p} protocol", notes, head, rows)
        (out / f"errors_{p}.md").write_text(md)
        paths[f"errors_{p}"] = _csv(out / f"errors_{p}.csv", head, rows)
        paths[f"recall_curves_{p}"] = plot_recall_curves(results, p, out / f"recall_at_k_{p}.png")
    head, rows = kidnapped_table(results)
    first = results["seeds"][_seeds(results)[0]]["kidnapped"]
    notes = [
        f"Query {first['query']} (its first {first.get('query_frames', '?')} frames against the "
        f"whole map), a frame every {first['frame_step_scans']} scans, kidnapped at "
        f"frame {first['kidnap_at_frame']} (jump {first['jump_m']:.0f} m in seed "
        f"{_seeds(results)[0]}); recovered = error within {first['tolerance_m']} m for 3 frames.",
    ]
    md = _markdown("Kidnapped robot: time and distance to recover", notes, head, rows)
    (out / "kidnapped.md").write_text(md)
    paths["kidnapped"] = _csv(out / "kidnapped.csv", head, rows)
    text.append(md)
    (out / "benchmark.md").write_text("\n".join(text))
    paths["markdown"] = out / "benchmark.md"
    paths["json"] = out / "benchmark.json"
    paths["json"].write_text(json.dumps(results, indent=1, sort_keys=True, default=float))
    paths["table_a_text"] = text[0]
    return paths
