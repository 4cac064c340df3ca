"""``lgpr-sim sweep``: Recall@1 and error as continuous functions of weather, offset and speed.

A sweep is a list of independent points. Each point is one query drive over the
world of one seed, differing from the sunny map run in one parameter (or two,
for the weather x lane-offset heat map); :func:`evaluate_point` simulates the
map and the query, cuts both to the distance protocol's frames (a frame every
0.25 m of odometry) and scores every method: Recall@1 within ``tolerance_m``
and the median absolute along-track error [m].

Axes (defaults): rain amount 0-80 mm and hours since rain 1-96 h (on the rainy
preset), snow depth 0-0.2 m and frozen depth 0-0.8 m (on the snowy preset),
lateral offset from the mapped lane 0-2 m in 0.1 m steps, speed ratio
0.5-1.5. Every value of one axis uses the same query run seed (common random
numbers), so a curve shows the parameter, not the draw; seeds give the bands.

Points run in local processes (default), or as Ray tasks with ``ray=True``
(``pip install '.[distributed]'``), retried when a worker dies
(:func:`lgpr_eval.core.tasks.run_tasks`, shared with the benchmark). Results are
cached by the point's config hash under ``cache``: an interrupted sweep
resumes, and an entry whose checksum does not match is computed again.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from lgpr_common import ConfigError, FromDictMixin, check_int, check_positive
from lgpr_sim.mechanisms import sweep_axes

Point = dict[str, Any]

DEFAULT_AXES: dict[str, tuple[float, ...]] = {
    "rain_mm": (0.0, 5.0, 10.0, 20.0, 40.0, 60.0, 80.0),
    "hours_since_rain": (1.0, 3.0, 6.0, 12.0, 24.0, 48.0, 96.0),
    "snow_depth": (0.0, 0.025, 0.05, 0.1, 0.15, 0.2),
    "frozen_depth": (0.0, 0.1, 0.2, 0.4, 0.6, 0.8),
    "lateral_offset": tuple(round(0.1 * i, 1) for i in range(21)),
    "speed_ratio": tuple(round(0.5 + 0.1 * i, 1) for i in range(11)),
}
#: The preset each weather axis varies (declared by its weather mechanism), and every unit.
AXIS_BASE = {name: axis.preset for name, axis in sweep_axes().items()}
AXIS_UNIT = {name: axis.unit for name, axis in sweep_axes().items()}
AXIS_UNIT.update(lateral_offset="m", speed_ratio="query / map speed")
METHODS = ("raw single", "raw seq 10", "PF 1D")


def axis_labels() -> dict[str, str]:
    """Each axis's x label: name, unit and the preset it varies ("rain_mm [mm] (rainy preset)")."""
    return {
        axis: f"{axis} [{unit}]" + (f" ({AXIS_BASE[axis]} preset)" if axis in AXIS_BASE else "")
        for axis, unit in AXIS_UNIT.items()
    }


@dataclass(frozen=True)
class SweepConfig(FromDictMixin):
    """What a sweep runs.

    Attributes
    ----------
    map_length_m : float
        Length of the straight road [m].
    lanes : int
        Lanes; the map drives lane 1.
    map_speed : float
        Map speed [m/s].
    seeds : tuple[int, ...]
        World seeds (the error bands).
    methods : tuple[str, ...]
        Rows of :func:`lgpr_eval.core.methods.method_table` (descriptor ``raw``).
    axes : dict[str, tuple[float, ...]]
        Values per axis (keys of :data:`DEFAULT_AXES`).
    heat_rain_mm, heat_offsets : tuple[float, ...]
        The weather x lane-offset heat map's grid (empty: no heat map).
    tolerance_m : float
        Recall@1 tolerance [m].
    """

    map_length_m: float = 600.0
    lanes: int = 3
    map_speed: float = 15.0
    seeds: tuple[int, ...] = (0, 1, 2)
    methods: tuple[str, ...] = METHODS
    axes: dict[str, tuple[float, ...]] = field(default_factory=lambda: dict(DEFAULT_AXES))
    heat_rain_mm: tuple[float, ...] = (0.0, 10.0, 20.0, 40.0, 80.0)
    heat_offsets: tuple[float, ...] = (0.0, 0.25, 0.5, 1.0, 1.5, 2.0)
    tolerance_m: float = 1.0

    def __post_init__(self) -> None:
        check_positive("map_length_m [m]", self.map_length_m)
        check_int("lanes", self.lanes, lo=2)
        check_positive("tolerance_m [m]", self.tolerance_m)
        for axis in self.axes:
            if axis not in DEFAULT_AXES:
                raise ConfigError(
                    f"unknown sweep axis {axis!r}; expected one of {list(DEFAULT_AXES)}"
                )
        if not self.seeds:
            raise ConfigError("seeds must name at least one world seed")


def sweep_points(config: SweepConfig) -> list[Point]:
    """Every point of the sweep as a JSON-ready dict (its own cache key)."""
    base = {
        "map_length_m": config.map_length_m,
        "lanes": config.lanes,
        "map_speed": config.map_speed,
        "methods": list(config.methods),
        "tolerance_m": config.tolerance_m,
    }
    points = []
    for seed in config.seeds:
        for axis, values in config.axes.items():
            for v in values:
                points.append({**base, "seed": seed, "axis": axis, "set": {axis: float(v)}})
        for rain in config.heat_rain_mm:
            for off in config.heat_offsets:
                both = {"rain_mm": float(rain), "lateral_offset": float(off)}
                points.append({**base, "seed": seed, "axis": "heat", "set": both})
    return points


def point_key(point: Point) -> str:
    """sha256 of the point as canonical JSON (hex)."""
    return hashlib.sha256(json.dumps(point, sort_keys=True).encode()).hexdigest()


_LOCAL = {}  # per-process cache of runs (map runs shared by the points of one process)


def evaluate_point(point: Point) -> dict[str, Any]:
    """Simulate one point's map and query and score its methods (deterministic), with one
    OpenBLAS thread, as the benchmark's pairs (:mod:`lgpr_common.blas`: the same bits
    wherever the point runs, and no oversubscription of the cores by parallel points)."""
    from lgpr_common.blas import blas_threads

    with blas_threads(1):
        return _evaluate_point(point)


def _evaluate_point(point: Point) -> dict[str, Any]:
    from dataclasses import replace

    from lgpr_eval.core.methods import SimilarityCache, method_table
    from lgpr_eval.core.protocols import PROTOCOLS, cut_frames
    from lgpr_eval.core.runcache import RunCache, RunSpec
    from lgpr_eval.core.seeds import run_generator
    from lgpr_sim.driving import DrivePlan, constant_speed
    from lgpr_sim.route import straight_route
    from lgpr_sim.weather import get_weather
    from lgpr_sim.world import WorldConfig

    cache = _LOCAL.setdefault("cache", RunCache(workers=1))
    seed, values = int(point["seed"]), dict(point["set"])
    wc = WorldConfig(route=straight_route(point["map_length_m"]), lanes=point["lanes"])
    plan = DrivePlan(start_lane=1, speed=constant_speed(point["map_speed"]), wander_std=0.05)
    m_run = cache.run(RunSpec(wc, seed, get_weather("sunny"), plan, run_seed=1000 * seed))
    weather = get_weather("sunny")
    for axis in AXIS_BASE:
        if axis in values:
            base = AXIS_BASE[axis] if point["axis"] != "heat" else "rainy"
            weather = get_weather(base, **{axis: values[axis]})
    q_plan = replace(
        plan,
        wander_std=0.1,
        lane_offset=values.get("lateral_offset", 0.0),
        speed=constant_speed(point["map_speed"] * values.get("speed_ratio", 1.0)),
    )
    q_run = cache.run(RunSpec(wc, seed, weather, q_plan, run_seed=1000 * seed + 1))
    protocol = PROTOCOLS["distance"]
    m = cut_frames(m_run, protocol.frame_indices(m_run))
    q = cut_frames(q_run, protocol.frame_indices(q_run))
    from localizers.metrics import chance_recall

    table, sims, out = method_table(("raw",)), SimilarityCache(m, q), {}
    for name in point["methods"]:
        cands = table[name](sims, run_generator(10_000 + seed))
        err = np.abs(cands.position - q.s)
        out[name] = {
            "recall_at_1": float(np.mean(err <= point["tolerance_m"])),
            "median_abs_error_m": float(np.median(err)),
        }
    # a random map frame is within the tolerance of the truth this often
    chance = chance_recall(len(m.s), 1, round(point["tolerance_m"] / m.spacing_m))
    return {
        "point": point,
        "methods": out,
        "query_frames": len(q.s),
        "map_frames": len(m.s),
        "chance_recall_at_1": chance,
    }


# ----------------------------------------------------------------------------- the cache


def _checksum(payload: dict) -> str:
    return hashlib.sha256(json.dumps(payload, sort_keys=True).encode()).hexdigest()


def load_cached(folder: Path, point: Point) -> dict | None:
    """The cached result of ``point``, or None when missing or damaged (checksum)."""
    path = folder / f"{point_key(point)}.json"
    try:
        entry = json.loads(path.read_text())
        if entry["sha256"] == _checksum(entry["result"]) and entry["result"]["point"] == point:
            return entry["result"]
    except (OSError, ValueError, KeyError, TypeError):
        pass
    return None


def store(folder: Path, result: dict) -> None:
    """Write ``result`` with its checksum, atomically (write then rename)."""
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{point_key(result['point'])}.json"
    tmp = path.with_suffix(f".tmp{os.getpid()}")
    tmp.write_text(json.dumps({"sha256": _checksum(result), "result": result}, sort_keys=True))
    os.replace(tmp, path)


# ----------------------------------------------------------------------------- running


def run_sweep(
    points: Sequence[Point],
    *,
    cache: str | Path | None = None,
    ray: bool = False,
    workers: int | None = None,
    evaluate: Callable[[Point], dict] = evaluate_point,
    max_retries: int = 3,
    progress: bool = True,
) -> list[dict]:
    """Evaluate ``points`` (cached ones are read back), in order.

    Parameters
    ----------
    points : sequence of dict
        From :func:`sweep_points`.
    cache : str or Path, optional
        Folder of cached results (None: no cache).
    ray : bool
        Run the missing points as Ray tasks (``ray.init()`` unless already
        connected), each retried up to ``max_retries`` times if its worker dies.
    workers : int, optional
        Local processes (default: the cores; 1 runs in this process).
    evaluate : callable
        The point function (tests wrap it).
    """
    from lgpr_common.progress import progress_bar

    folder = None if cache is None else Path(cache)
    results: list[dict | None] = [None] * len(points)
    todo = []
    for i, p in enumerate(points):
        results[i] = load_cached(folder, p) if folder is not None else None
        if results[i] is None:
            todo.append(i)
    bar = progress_bar(
        progress=progress,
        default=f"sweep ({'ray' if ray else 'local'})",
        overall=True,
        total=len(todo),
        unit="point",
    )

    def done(i: int, res: dict) -> None:
        results[i] = res
        if folder is not None:
            store(folder, res)
        bar.set_postfix_str(f"{points[i]['axis']} {points[i]['set']}", refresh=False)
        bar.update()

    from lgpr_eval.core.tasks import run_tasks

    run_tasks(
        [points[i] for i in todo],
        evaluate,
        lambda j, res: done(todo[j], res),
        ray=ray,
        workers=workers,
        max_retries=max_retries,
    )
    bar.close()
    return [r for r in results if r is not None]


def _in_config_order(result: dict) -> list[tuple[str, dict]]:
    """A point's method results in the order the sweep lists its methods (stable colours)."""
    return [(m, result["methods"][m]) for m in result["point"]["methods"]]


def aggregate(results: Sequence[dict]) -> dict[str, Any]:
    """Curves per axis and method: values, mean, min and max over seeds; the heat map."""
    out: dict[str, Any] = {"curves": {}, "heat": {}, "chance_recall_at_1": []}
    for r in results:
        p = r["point"]
        if "chance_recall_at_1" in r:
            out["chance_recall_at_1"].append(r["chance_recall_at_1"])
        out["tolerance_m"] = p["tolerance_m"]
        if p["axis"] == "heat":
            key = (p["set"]["rain_mm"], p["set"]["lateral_offset"])
            for m, res in _in_config_order(r):
                out["heat"].setdefault(m, {}).setdefault(key, []).append(res["recall_at_1"])
            continue
        x = p["set"][p["axis"]]
        for m, res in _in_config_order(r):
            for figure, v in res.items():
                slot = out["curves"].setdefault(p["axis"], {}).setdefault(m, {})
                slot.setdefault(figure, {}).setdefault(x, []).append(v)
    return out


def cmd_sweep(args: argparse.Namespace) -> int:
    """``lgpr-sim sweep``."""
    from lgpr_eval.report.sweep_plots import plot_heat_map, plot_sweep_curves

    config = SweepConfig()
    if args.quick:
        axes = {
            k: tuple(v[i] for i in np.linspace(0, len(v) - 1, 4).round().astype(int))
            for k, v in DEFAULT_AXES.items()
        }
        config = SweepConfig(
            map_length_m=150.0,
            seeds=(0, 1),
            axes=axes,
            heat_rain_mm=(0.0, 20.0, 80.0),
            heat_offsets=(0.0, 1.0, 2.0),
        )
    if args.seeds is not None:
        config = SweepConfig(**{**_fields(config), "seeds": tuple(args.seeds)})
    if args.length is not None:
        config = SweepConfig(**{**_fields(config), "map_length_m": args.length})
    out = Path(args.out)
    results = run_sweep(
        sweep_points(config),
        cache=args.cache or out / "cache",
        ray=args.ray,
        workers=args.workers,
        progress=True,
    )
    agg = aggregate(results)
    labels = axis_labels()
    paths = [
        plot_sweep_curves(agg, out / "sweep_recall.png", "recall_at_1", labels),
        plot_sweep_curves(agg, out / "sweep_error.png", "median_abs_error_m", labels),
        plot_heat_map(agg, out / "sweep_heat_map.png"),
    ]
    (out / "sweep.json").write_text(
        json.dumps({"config": config.to_dict(), "results": results}, indent=1, sort_keys=True)
    )
    print(f"wrote {', '.join(str(p) for p in paths)} and {out / 'sweep.json'}")
    return 0


def _fields(config: SweepConfig) -> dict[str, Any]:
    return {k: getattr(config, k) for k in config.__dataclass_fields__}


def add_sweep_arguments(p: argparse.ArgumentParser) -> None:
    """Options of ``lgpr-sim sweep``."""
    p.add_argument("--out", default="out/sweep", help="output folder")
    p.add_argument("--quick", action="store_true", help="4 values per axis, 150 m, 2 seeds")
    p.add_argument("--seeds", type=int, nargs="+", default=None, help="world seeds")
    p.add_argument("--length", type=float, default=None, help="map length [m]")
    p.add_argument("--ray", action="store_true", help="run points as Ray tasks")
    p.add_argument("--workers", type=int, default=None, help="local processes (default: cores)")
    p.add_argument("--cache", default=None, help="result cache folder (default OUT/cache)")
