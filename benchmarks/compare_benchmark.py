"""The benchmark's numbers against a baseline revision: JSON lines ``{"name", "value", ...}``.

Runs ``lgpr-sim benchmark`` on a small config (default 120 m, world seeds 0 and 1,
both protocols, every method and descriptor) for the working tree and for
``--baseline`` (a git revision, unpacked with ``git archive`` into a temporary
folder), each in a fresh process with its own run cache, and compares what they
wrote:

- ``same_numbers``: 1 when ``benchmark.json`` is equal with the wall-clock fields
  left out (each method's ``seconds`` and the total ``wall_s``, which are timings).
- ``same_tables``: 1 when every table (``*.md``, ``*.csv``) is byte-identical.
- ``wall_s [tree]`` and ``wall_ratio`` (baseline over working tree): one run each,
  on a shared machine only a rough figure.

Run from the repository root: ``python benchmarks/compare_benchmark.py --baseline main``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from lgpr_eval.core.benchmark import without_timings

ROOT = Path(__file__).resolve().parent.parent


def emit(name: str, value: float, unit: str, **context: object) -> None:
    """Print one figure as a JSON line."""
    print(json.dumps({"name": name, "value": round(float(value), 3), "unit": unit, **context}))
    sys.stdout.flush()


def run_tree(tree: Path, out: Path, args: argparse.Namespace) -> float:
    """``lgpr-sim benchmark`` of ``tree`` into ``out``; its wall time [s]."""
    env = dict(os.environ, PYTHONPATH=str(tree), MPLBACKEND="Agg")
    cmd = [sys.executable, *f"-m lgpr_eval.cli benchmark --length {args.length}".split()]
    cmd += ["--seeds", *map(str, args.seeds), "--out", str(out), "--no-progress"]
    t0 = time.perf_counter()
    subprocess.run(cmd, env=env, cwd=tempfile.gettempdir(), check=True, capture_output=True)
    return time.perf_counter() - t0


def without_rows(data: Any, labels: set[str]) -> Any:
    """``data`` less every entry named by one of ``labels``: dict keys, and list items
    (rows) holding such a name as a value."""
    if isinstance(data, dict):
        return {k: without_rows(v, labels) for k, v in data.items() if k not in labels}
    if isinstance(data, list):
        return [without_rows(x, labels) for x in data if not _names_one_of(x, labels)]
    return data


def _names_one_of(row: Any, labels: set[str]) -> bool:
    return isinstance(row, dict) and bool(labels & {v for v in row.values() if isinstance(v, str)})


def table_without_rows(text: bytes, labels: set[str]) -> bytes:
    """A Markdown or CSV table less the lines that have one of ``labels`` as a cell."""
    keep = []
    for line in text.decode().splitlines(keepends=True):
        cells = {c.strip().strip('"') for c in line.replace("|", ",").split(",")}
        if not labels & cells:
            keep.append(line)
    return "".join(keep).encode()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", default="main", help="git revision to compare against")
    parser.add_argument("--length", type=float, default=120.0, help="map length [m]")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1], help="world seeds")
    parser.add_argument(
        "--except-rows",
        nargs="+",
        default=[],
        metavar="LABEL",
        help="also compare without these rows (methods whose arithmetic changed on purpose)",
    )
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        base = Path(tmp) / "baseline"
        base.mkdir()
        archive = subprocess.run(
            ["git", "-C", str(ROOT), "archive", args.baseline],
            capture_output=True,
            check=True,
        )
        subprocess.run(["tar", "-x", "-C", str(base)], input=archive.stdout, check=True)
        trees = {"baseline": base, "working tree": ROOT}
        outs = {name: Path(tmp) / f"out_{i}" for i, name in enumerate(trees)}
        walls = {name: run_tree(tree, outs[name], args) for name, tree in trees.items()}
        data = {
            name: without_timings(json.loads((out / "benchmark.json").read_text()))
            for name, out in outs.items()
        }
        tables = {
            name: {p.name: p.read_bytes() for p in sorted(out.glob("*.[mc][ds]*"))}
            for name, out in outs.items()
        }
    context = {
        "baseline": args.baseline,
        "length_m": args.length,
        "seeds": args.seeds,
        "loadavg_1min": round(os.getloadavg()[0], 2),
        "cores": os.cpu_count(),
    }
    for name, wall in walls.items():
        emit(f"wall_s [{name}]", wall, "s", **context)
    emit("wall_ratio", walls["baseline"] / walls["working tree"], "x", **context)
    same = data["baseline"] == data["working tree"]
    emit("same_numbers", float(same), "bool", **context)
    same_tables, differ = compare_tables(tables)
    files = len(tables["baseline"])
    emit("same_tables", same_tables, "bool", files=files, differ=differ, **context)
    if args.except_rows:
        labels = set(args.except_rows)
        base, tree = (without_rows(data[k], labels) for k in ("baseline", "working tree"))
        context["except_rows"] = sorted(labels)
        emit("same_numbers_except_rows", float(base == tree), "bool", **context)
        cut = {
            name: {k: table_without_rows(v, labels) for k, v in t.items()}
            for name, t in tables.items()
        }
        same_tables, differ = compare_tables(cut)
        emit("same_tables_except_rows", same_tables, "bool", differ=differ, **context)


def compare_tables(tables: dict[str, dict[str, bytes]]) -> tuple[float, list[str]]:
    """``(1 or 0, the files that differ)`` of the two runs' tables."""
    base, tree = tables["baseline"], tables["working tree"]
    diff = sorted(set(base) ^ set(tree)) + [k for k in base if tree.get(k, b"") != base[k]]
    return float(not diff), diff


if __name__ == "__main__":
    main()
