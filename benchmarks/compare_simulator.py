"""Simulator speed against a baseline revision, in one run: JSON lines ``{"name", "value", ...}``.

On a shared machine one figure means little; a ratio measured in the same run
does. This script times the workload of ``bench_simulator.py`` (default radar,
default 1 km world, one straight pass at 10 m/s, all cores) for the working tree
and for ``--baseline`` (a git revision, unpacked with ``git archive`` into a
temporary folder), in fresh processes, alternating the order (A B B A ...).

- ``wall_ratio``, ``cpu_ratio``: median scans per second (wall) and per CPU second
  (this process and its workers) of the working tree over the baseline's.
- ``same_bytes``: 1 when both trees render a 600-scan drive to the same bytes in every
  weather of ``--weathers`` (default: every preset and a rainy day with a water table).

Run from the repository root: ``python benchmarks/compare_simulator.py --baseline main``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent

CHILD = r"""
import hashlib, json, resource, sys, time
import numpy as np
from lgpr_sim import RadarConfig, WorldConfig, generate_world, get_weather
from lgpr_sim.forward import simulate_scans
radar = RadarConfig()
world = generate_world(WorldConfig(), np.random.default_rng(0))
s = np.arange(5.0, world.length - 5.0, 10.0 / radar.sweep_rate_hz)
poses = np.stack([s, np.full_like(s, -4.0), np.zeros_like(s)], axis=1)
sunny = get_weather("sunny")
hasher = hashlib.sha256()
for name in sys.argv[2].split(","):
    wx = get_weather(name) if name != "wet_table" else get_weather("rainy", water_table_depth=1.5)
    hasher.update(simulate_scans(world, wx, poses[:600], radar, np.random.default_rng(0)).tobytes())
digest = hasher.hexdigest()
rates = []
for rep in range(int(sys.argv[1])):
    before = [resource.getrusage(who) for who in (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN)]
    t0 = time.perf_counter()
    simulate_scans(world, sunny, poses, radar, np.random.default_rng(rep))
    wall = time.perf_counter() - t0
    after = [resource.getrusage(who) for who in (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN)]
    cpu = sum(b.ru_utime + b.ru_stime - a.ru_utime - a.ru_stime for a, b in zip(before, after))
    rates.append([len(poses) / wall, len(poses) / cpu])
print(json.dumps({"rates": rates, "digest": digest}))
"""


def emit(name: str, value: float, unit: str, **context: object) -> None:
    print(json.dumps({"name": name, "value": round(float(value), 3), "unit": unit, **context}))


def run_tree(tree: Path, reps: int, weathers: str) -> dict:
    env = dict(os.environ, PYTHONPATH=str(tree))
    done = subprocess.run(
        [sys.executable, "-c", CHILD, str(reps), weathers],
        env=env,
        capture_output=True,
        text=True,
        check=True,
        cwd=tempfile.gettempdir(),
    )
    return json.loads(done.stdout)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", default="main", help="git revision to compare against")
    parser.add_argument("--passes", type=int, default=4, help="processes per tree (alternating)")
    parser.add_argument("--reps", type=int, default=3, help="timed 1 km runs per process")
    parser.add_argument(
        "--weathers",
        default="sunny,rainy,snowy,wet_table",
        help="comma-separated presets rendered for the byte check (wet_table: rainy, table 1.5 m)",
    )
    args = parser.parse_args()
    if args.passes < 1 or args.reps < 1:
        parser.error(f"--passes and --reps must be >= 1, got {args.passes} and {args.reps}")
    with tempfile.TemporaryDirectory() as tmp:
        archive = subprocess.run(
            ["git", "-C", str(ROOT), "archive", args.baseline, "lgpr_sim", "lgpr_common"],
            capture_output=True,
            check=True,
        )
        subprocess.run(["tar", "-x", "-C", tmp], input=archive.stdout, check=True)
        trees = {"baseline": Path(tmp), "working tree": ROOT}
        results: dict[str, list] = {name: [] for name in trees}
        digests: dict[str, set] = {name: set() for name in trees}
        for p in range(args.passes):
            names = list(trees) if p % 2 == 0 else list(trees)[::-1]
            for name in names:
                out = run_tree(trees[name], args.reps, args.weathers)
                results[name] += out["rates"]
                digests[name].add(out["digest"])
    medians = {name: np.median(np.array(r), axis=0) for name, r in results.items()}
    context = {
        "baseline": args.baseline,
        "runs_each": args.passes * args.reps,
        "bytes_checked": args.weathers,
        "loadavg_1min": round(os.getloadavg()[0], 2),
        "cores": os.cpu_count(),
    }
    for name, (wall, cpu) in medians.items():
        emit(f"scans_per_s [{name}]", wall, "scans/s", **context)
        emit(f"scans_per_cpu_s [{name}]", cpu, "scans/CPU-s", **context)
    new, old = medians["working tree"], medians["baseline"]
    emit("wall_ratio", new[0] / old[0], "x", **context)
    emit("cpu_ratio", new[1] / old[1], "x", **context)
    same = digests["working tree"] == digests["baseline"] and len(digests["baseline"]) == 1
    emit("same_bytes", float(same), "bool", **context)


if __name__ == "__main__":
    main()
